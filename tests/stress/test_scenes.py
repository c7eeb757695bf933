"""Hostile scenes and requests to the core: empty scenes, a camera inside geometry, missing
materials, 10⁴ co-located lights and suns, grazing and back-facing lights, spread 0, MRCS on
a few pixels, huge requests (issue 15, classes 5, 7–9)."""
import re

import numpy as np
import pytest

import manyl_core as mc
from blend_scenes import light_scenes as ls
from checks import METHODS, WHITE, at, closed_box, compare_to_exhaustive, plane_and_blocker, render_checked, render_each
from manyl_core import Camera, Light, Scene
from manyl_core.lights import DIRECTIONAL, LightArrays


def test01_empty_scenes_render_black_with_every_method():
    """No geometry, or geometry and no light, or a camera looking away: black, finite, and
    the statistics say what was skipped."""
    lamp = Light("P", "POINT", at((0, 0, 2)), power=10.0)
    empty = Scene(np.zeros((0, 3)), np.zeros((0, 3), np.int64), Camera(width=8, height=8), lights=[lamp])
    unlit = plane_and_blocker([], 8, 8)
    away = plane_and_blocker([lamp], 8, 8)
    away.camera.matrix_world = away.camera.matrix_world @ np.diag([1.0, -1.0, -1.0, 1.0])  # looks up
    for scene, reason in ((empty, "no pixel sees geometry"), (unlit, "no lights"), (away, "no pixel sees geometry")):
        for method, out in render_each(scene).items():
            assert np.all(out.passes["Combined"][..., :3] == 0), method
            assert any(reason in s for s in out.stats["skipped"]), (method, out.stats["skipped"])


def test02_camera_inside_geometry():
    """A camera inside a closed box with the light outside sees black; with the light inside
    as well, every method matches exhaustive."""
    outside = closed_box(12, 12)
    outside.camera.matrix_world = at(np.array([0.3, 0.2, 1.2]) - outside.origin)
    outside.lights[0].matrix_world = at(np.array([5.0, 0.0, 3.0]) - outside.origin)
    for method, out in render_each(outside).items():
        assert np.all(out.passes["Combined"][..., :3] == 0), method
    inside = closed_box(12, 12)
    inside.camera.matrix_world = at(np.array([0.3, 0.2, 1.2]) - inside.origin)
    for method, err in compare_to_exhaustive(render_each(inside)).items():
        assert err < 0.02, (method, err)


def test03_missing_and_out_of_range_materials_use_the_default():
    """No materials at all, or material indices past the list: the default material, a warning."""
    base = plane_and_blocker([Light("P", "POINT", at((0, 0, 3)), power=50.0)], 8, 8)
    world_cam = Camera(**{**base.camera.__dict__, "matrix_world": base.camera.matrix_world + np.pad(
        base.origin[:, None], ((0, 1), (3, 0)))})
    v = base.vertices + base.origin
    light = Light("P", "POINT", at((0, 0, 3)), power=50.0)
    none = Scene(v, base.triangles, world_cam, lights=[light])
    past = Scene(v, base.triangles, world_cam, materials=[WHITE], tri_material=np.full(len(base.triangles), 7),
                 lights=[light])
    assert any("out of range" in w for w in past.warnings)
    a = render_checked(none, "lightcuts").passes["Combined"]
    b = render_checked(past, "lightcuts").passes["Combined"]
    assert a.max() > 0 and np.array_equal(a, b)


def test04_ten_thousand_co_located_lights_and_suns():
    """10⁴ point lights at one spot, and 10⁴ suns from one direction: every method gives the
    image of one light of the summed power (a tree of identical lights, zero-size boxes)."""
    n = 10_000
    pos = (0.3, 0.2, 3.0)
    many = plane_and_blocker([Light(f"P{i}", "POINT", at(pos), power=1.0) for i in range(n)], 16, 12)
    one = plane_and_blocker([Light("P", "POINT", at(pos), power=float(n))], 16, 12)
    ref = render_checked(one).passes["Combined"]
    sun_dir = np.array([0.3, -0.2, 1.0]) / np.linalg.norm([0.3, -0.2, 1.0])
    suns = LightArrays.make(np.zeros(3), sun_dir, np.full((n, 3), 1e-3), DIRECTIONAL)
    sun_ref = LightArrays.make(np.zeros(3), sun_dir, [[10.0, 10.0, 10.0]], DIRECTIONAL)
    dark = plane_and_blocker([], 16, 12)
    ref_sun = mc.render(dark, mc.RenderSettings(method="exhaustive", indirect=False), extra_lights=sun_ref).passes["Combined"]
    for method in METHODS:
        got = render_checked(many, method).passes["Combined"]
        np.testing.assert_allclose(got, ref, rtol=2e-3, err_msg=method)
        out = mc.render(dark, mc.RenderSettings(method=method, exhaustive_below=0, rows=64, columns=64, indirect=False),
                        extra_lights=suns)
        np.testing.assert_allclose(out.passes["Combined"], ref_sun, rtol=2e-3, err_msg=method)


def test05_grazing_and_back_facing_lights():
    """A sun 0.01° above the horizon and a spot just above the plane aimed along it light it
    finitely (the sun: E·cos θ); a sun and a light below the plane light nothing."""
    elev = np.radians(0.01)
    d = np.array([np.cos(elev), 0.0, np.sin(elev)])
    grazing = plane_and_blocker([Light("Sun", "SUN", ls.look_at(d * 10, (0, 0, 0)), power=1000.0)], 12, 8)
    out = render_checked(grazing)
    lit = out.passes["Direct"][..., 0]
    expected = 0.8 / np.pi * 1000.0 * np.sin(elev)
    assert np.isclose(np.median(lit[lit > 0]), expected, rtol=1e-3)
    below = plane_and_blocker([Light("Under", "SUN", ls.look_at((0.2, 0.1, -1.0), (0, 0, 0)), power=10.0),
                               Light("Low", "POINT", at((0.0, 0.0, -0.5)), power=100.0)], 12, 8)
    spot = plane_and_blocker([Light("Spot", "SPOT", ls.look_at((-4.9, 0, 1e-3), (5, 0, 1e-3)), power=100.0,
                                    spot_size=np.radians(10))], 12, 8)
    for method in METHODS:
        assert np.all(render_checked(below, method).passes["Combined"][..., :3] == 0), method
        render_checked(spot, method)


def test06_spread_zero_renders_as_the_narrowest_cone_naming_the_light():
    """Blender allows spread 0 and Cycles renders it; it renders here as the narrowest cone
    (1°), finite with every method, and the statistics name the light."""
    for spread in (0.0, 1e-6):
        spec = ls.ground_and_box(12, 12)
        spec.lights.append(Light("Beam", "AREA", ls.look_at((0.0, -0.5, 1.5), (0.0, -0.5, 0.0)),
                                 power=100.0, size=1.0, spread=spread))
        scene = ls.to_scene(spec)
        for method, out in render_each(scene, light_budget=2000).items():
            assert any("'Beam'" in n and "narrowest" in n for n in out.stats["light_notes"]), method
            assert out.passes["Direct"].max() > 0


def test07_mrcs_on_fewer_pixels_than_rows_lowers_the_rows_and_says_so():
    """A 6×6 image (36 gather points) with the default 300 rows, and an image whose few
    pixels see geometry: MRCS samples every gather point, exact, and says so."""
    small = plane_and_blocker([Light("P", "POINT", at((0.3, 0.2, 3)), power=100.0)], 6, 6)
    out = mc.render(small, mc.RenderSettings(method="mrcs", indirect=False))
    assert out.stats["mrcs"]["rows"] == 36 and out.stats["mrcs"]["rows_requested"] == 300
    assert "lowered from 300 to 36" in out.stats["mrcs"]["note"]
    ref = render_checked(small, "exhaustive").passes["Combined"]
    np.testing.assert_allclose(out.passes["Combined"], ref, rtol=1e-5)
    sliver = plane_and_blocker([Light("P", "POINT", at((0.3, 0.2, 3)), power=100.0)], 40, 40)
    sliver.camera.matrix_world = at(np.array([0.0, 0.0, 300.0]) - sliver.origin)  # the plane: a few pixels
    sliver.camera.clip_end = 1000.0
    out = mc.render(sliver, mc.RenderSettings(method="mrcs"))
    assert 0 < out.stats["gather_points"] < 300 and out.stats["mrcs"]["rows"] == out.stats["gather_points"]


@pytest.mark.parametrize("request_kw, what", [
    (dict(width=20000, height=20000), "20000×20000 pixels"),
    (dict(indirect=True, vpls=2_000_000_000), "2,000,000,000 of them VPLs"),
    (dict(method="mrcs", spp=4096), "4096 sample(s)"),   # MRCS keeps every sample of the image
])
def test08_huge_requests_are_refused_up_front(request_kw, what):
    """Refused before any allocation (in well under a second), with the estimate, what is
    available and what to lower. (Many samples per pixel alone are not refused for the tiled
    methods: their tiles shrink to hold at most MAX_TILE_SAMPLES, test08b.)"""
    import time
    scene = plane_and_blocker([Light("P", "POINT", at((0, 0, 3)), power=10.0)], 640, 480)
    if "width" in request_kw:
        scene.camera.width, scene.camera.height = request_kw.pop("width"), request_kw.pop("height")
    t0 = time.perf_counter()
    with pytest.raises(mc.MemoryBudgetError, match=rf"needs about .* GiB \(.*{re.escape(what)}.*more than the .* available"):
        mc.render(scene, mc.RenderSettings(**request_kw))
    assert time.perf_counter() - t0 < 1.0


def test08b_many_samples_shrink_the_tiles_not_the_budget():
    """4096 samples per pixel: lightcuts' tiles hold at most MAX_TILE_SAMPLES camera samples
    (8×8 pixels), so the estimate stays small; MRCS needs every sample at once."""
    from manyl_core.memory import estimate_bytes
    from manyl_core.settings import MAX_TILE_SAMPLES
    s = mc.RenderSettings(spp=4096, threads=2)
    assert s.tile_side() ** 2 * 4096 <= MAX_TILE_SAMPLES and s.tile_side() == 8
    assert mc.RenderSettings(spp=16).tile_side() == 64
    tiled = estimate_bytes(640, 480, 4096, 1000, "lightcuts", threads=2)
    whole = estimate_bytes(640, 480, 4096, 1000, "mrcs", rows=300, threads=2)
    assert tiled < 0.3 * 2**30 < 300 * 2**30 < whole


def test09_memory_budget_is_a_setting_of_the_environment(monkeypatch):
    """MANYL_MEMORY_BUDGET (bytes) replaces the machine's available memory: a 64×48 render
    fits 100 MB and not 1 MB."""
    scene = plane_and_blocker([Light("P", "POINT", at((0, 0, 3)), power=10.0)], 64, 48)
    monkeypatch.setenv("MANYL_MEMORY_BUDGET", "1e8")
    render_checked(scene)
    monkeypatch.setenv("MANYL_MEMORY_BUDGET", "1e6")
    with pytest.raises(mc.MemoryBudgetError, match="more than the 0.0 GiB available"):
        mc.render(scene)


@pytest.mark.parametrize("bad", [dict(threshold=1.0), dict(threshold=-0.1), dict(clamp=-1.0), dict(spp=0),
                                 dict(rows=0), dict(max_cut=0), dict(bounces=-1), dict(method="fast")])
def test10_out_of_range_settings_are_refused_naming_them(bad):
    name = next(iter(bad))
    with pytest.raises(ValueError, match=name if name != "method" else "unknown method"):
        mc.RenderSettings(**bad)


def narrow_spread(deg: float):
    spec = ls.ground_and_box(24, 24)
    spec.lights.append(Light("Beam", "AREA", ls.look_at((0.0, -0.5, 1.5), (0.0, -0.5, 0.0)), power=100.0,
                             size=1.0, spread=np.radians(deg)))
    return render_each(ls.to_scene(spec), light_budget=2000)


@pytest.mark.parametrize("deg", [0.0, 1.0, 10.0])
def test11_narrow_spreads_stay_finite_and_lightcuts_bounded(deg):
    """Spread 0°, 1°, 10° (2000 samples, each with Cycles' profile): finite with every method;
    lightcuts and mdlc within 2 % RMSE of exhaustive."""
    errors = compare_to_exhaustive(narrow_spread(deg))
    assert errors["lightcuts"] < 0.02 and errors["mdlc"] < 0.02, errors


def test11b_every_spread_as_close_to_exhaustive_as_no_spread():
    """Issue 13, target 6: at spread 1°, 5°, 20°, 60° lightcuts and mdlc are as close to
    exhaustive as at 180° (within 2× its error or 0.5 %), because every sample carries the
    exact profile and the bounds cover it; MRCS (64 rows / 64 columns) within 1.5× its 180°
    error, where per-sample hard cones gave it 58 % at 1° and 35 % at 10°. Measured (this
    scene): lightcuts 0.00 / 0.00 / 0.30 / 0.31 % against 0.13 % at 180°; MRCS 0.0 / 0.0 / 0.0
    / 0.98 % against 0.87 % at 180° — it was 0.0 / 0.0 / 2.7 / 3.2 % when only beams reaching at
    most one row were exact columns: beams reaching a few rows were clustered, and two beams
    through the same rows light different pixels between them (mrcs.h, kSparseShare)."""
    errors = {deg: compare_to_exhaustive(narrow_spread(deg)) for deg in (1.0, 5.0, 20.0, 60.0, 180.0)}
    for deg, e in errors.items():
        print(f"spread {deg:5.1f}°: " + ", ".join(f"{m} {100 * v:.2f} %" for m, v in e.items()))
    full = errors.pop(180.0)
    for deg, e in errors.items():
        for method in ("lightcuts", "mdlc"):
            assert e[method] <= max(2 * full[method], 0.005), (deg, method, e, full)
        assert e["mrcs"] <= 1.5 * full["mrcs"], (deg, e, full)


def test12_mrcs_with_narrow_spreads_matches_exhaustive():
    """A 1° beam lights pixels between MRCS's rows: its samples reach at most one sampled row
    even unshadowed and become exact columns (mrcs.h, kSparseRows), which cost a ray only
    where they reach; the stats count them."""
    outs = narrow_spread(1.0)
    assert compare_to_exhaustive(outs)["mrcs"] < 0.1
    assert outs["mrcs"].stats["mrcs"]["unreached_exact"] > 0
