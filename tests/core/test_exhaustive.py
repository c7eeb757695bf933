"""The exhaustive method: analytic radiance, the visibility protocol with fake oracles and
with embreex, and the same image at any scale or distance from the origin."""
import dataclasses

import numpy as np
import pytest

import manyl_core as mc
from manyl_core import Camera, Light, Material, Scene
from manyl_core.gather import gather_points
from manyl_core.tracer import Tracer
from scenes import cornell_box
from stats import relative_rmse

DIRECT = mc.RenderSettings(indirect=False)   # these tests measure direct light


def plane_scene(light: Light, albedo=0.5, width=24, height=16, occluder=False) -> Scene:
    """A 10×10 plane at z = 0 seen from z = 6 by a perspective camera; optionally a small
    square occluder at z = 1."""
    verts = [(-5, -5, 0), (5, -5, 0), (5, 5, 0), (-5, 5, 0)]
    tris = [(0, 1, 2), (0, 2, 3)]
    if occluder:
        verts += [(-0.5, -0.5, 1), (0.5, -0.5, 1), (0.5, 0.5, 1), (-0.5, 0.5, 1)]
        tris += [(4, 5, 6), (4, 6, 7)]
    cam = np.eye(4)
    cam[:3, 3] = (0, 0, 6)
    return Scene(verts, tris, Camera(matrix_world=cam, width=width, height=height),
                 materials=[Material(base_color=(albedo,) * 3, specular_ior_level=0.0)], lights=[light])


def at(position):
    m = np.eye(4)
    m[:3, 3] = position
    return m


def test01_point_light_on_a_plane_is_analytic():
    """L = albedo/π · I·cosθ/d² with I = P/(4π), at every pixel."""
    P, pos = 200.0, np.array([0.7, -0.4, 2.0])
    scene = plane_scene(Light("P", "POINT", at(pos), power=P))
    out = mc.render(scene, mc.RenderSettings(indirect=False, method="exhaustive"))
    g = gather_points(scene, Tracer(scene.vertices, scene.triangles))
    p = g.position.astype(np.float64) + scene.origin
    to_light = pos - p
    d2 = np.sum(to_light ** 2, axis=1)
    cos = to_light[:, 2] / np.sqrt(d2)
    expected = 0.5 / np.pi * P / (4 * np.pi) * cos / d2
    got = out.passes["Combined"].reshape(-1, 4)[g.pixel, 0]
    np.testing.assert_allclose(got, expected, rtol=2e-5)


def soft_disc_irradiance(p, normal, centre, radius, intensity, n=400_000, seed=1):
    """Cycles' Soft Falloff point light at `p` (rows) with unit `normal` (rows): a disc of
    `radius` and radiance I/(πr²) facing p, i.e. a cone of sin²α = r²/(d² + r²) of constant
    radiance, its projected solid angle integrated over the cone's directions above the horizon
    (Monte Carlo, the same directions for every point)."""
    rng = np.random.default_rng(seed)
    u1, u2 = rng.random(n), rng.random(n)
    out = np.empty(len(p))
    for i, (x, nrm) in enumerate(zip(p, normal)):
        w = centre - x
        d2 = float(w @ w)
        w /= np.sqrt(d2)
        cos_a = np.sqrt(d2 / (d2 + radius ** 2))
        ct = 1 - u1 * (1 - cos_a)
        st = np.sqrt(1 - ct * ct)
        t = np.cross(w, [1.0, 0, 0] if abs(w[0]) < 0.9 else [0, 1.0, 0])
        t /= np.linalg.norm(t)
        b = np.cross(w, t)
        dirs = ct[:, None] * w + (st * np.cos(2 * np.pi * u2))[:, None] * t + (st * np.sin(2 * np.pi * u2))[:, None] * b
        out[i] = intensity / (np.pi * radius ** 2) * np.mean(np.maximum(dirs @ nrm, 0)) * 2 * np.pi * (1 - cos_a)
    return out


def test01b_soft_falloff_is_cycles_disc_facing_the_receiver():
    """Blender's Soft Falloff (its default): Cycles' disc of radius r facing each receiver. As
    one light at the centre (a small share of the budget) it is exact on receivers that face it
    and within 1 % elsewhere on a floor 1.25 r below; as the ball of samples that gives its
    penumbrae (lights.py SOFT_BALL, SOFT_S2), within 1.5 % at every pixel and 1 % on the image
    mean (measured: 0.03 % / 0.00 % and 0.94 % / +0.52 %). The sphere light (Soft Falloff off) is
    60 % brighter right below (d²/(d² + r²))."""
    P, r, pos = 200.0, 0.4, np.array([0.3, -0.2, 0.5])
    light = Light("Soft", "POINT", at(pos), power=P, radius=r, soft_falloff=True)
    scene = plane_scene(light)
    g = gather_points(scene, Tracer(scene.vertices, scene.triangles))
    p = g.position.astype(np.float64) + scene.origin
    exact = 0.5 / np.pi * soft_disc_irradiance(p, np.tile([0, 0, 1.0], (len(p), 1)), pos, r, P / (4 * np.pi))
    for budget, pixel_tol, mean_tol in ((16, 0.01, 0.005), (4096, 0.015, 0.01)):
        out = mc.render(scene, mc.RenderSettings(indirect=False, method="exhaustive", light_budget=budget))
        got = out.passes["Combined"].reshape(-1, 4)[g.pixel, 0]
        rel = got / exact - 1
        print(f"budget {budget}: worst pixel {np.abs(rel).max():.4f}, mean {got.mean() / exact.mean() - 1:+.4f}")
        assert np.abs(rel).max() < pixel_tol and abs(got.mean() / exact.mean() - 1) < mean_tol
    sphere = mc.render(plane_scene(dataclasses.replace(light, soft_falloff=False)),
                       mc.RenderSettings(indirect=False, method="exhaustive", light_budget=4096))
    below = np.argmin(np.sum((p[:, :2] - pos[:2]) ** 2, axis=1))
    ratio = sphere.passes["Combined"].reshape(-1, 4)[g.pixel, 0][below] / exact[below]
    assert 1.5 < ratio < 1.7


def test02_sun_on_a_plane_is_analytic():
    """L = albedo/π · E·cosθ for a sun of strength E."""
    m = np.eye(4)
    angle = 0.6
    m[:3, :3] = [[1, 0, 0], [0, np.cos(angle), -np.sin(angle)], [0, np.sin(angle), np.cos(angle)]]
    scene = plane_scene(Light("S", "SUN", m, power=3.0))
    out = mc.render(scene, mc.RenderSettings(indirect=False, method="exhaustive"))
    np.testing.assert_allclose(out.passes["Combined"][..., 0], 0.5 / np.pi * 3.0 * np.cos(angle), rtol=2e-5)


def test03_spot_cone_and_blend():
    """Inside the inner cone: the point-light value; outside the cone: 0; in the blend band:
    between (Blender's smoothstep)."""
    pos = np.array([0.0, 0.0, 3.0])
    spot = Light("S", "SPOT", at(pos), power=100.0, spot_size=np.radians(60), spot_blend=0.5)
    point = Light("P", "POINT", at(pos), power=100.0)
    a = mc.render(plane_scene(spot, width=48, height=32), mc.RenderSettings(indirect=False)).passes["Combined"][..., 0]
    b = mc.render(plane_scene(point, width=48, height=32), mc.RenderSettings(indirect=False)).passes["Combined"][..., 0]
    scene = plane_scene(spot, width=48, height=32)
    g = gather_points(scene, Tracer(scene.vertices, scene.triangles))
    p = g.position.astype(np.float64) + scene.origin
    cos_axis = (pos - p)[:, 2] / np.linalg.norm(pos - p, axis=1)
    cos_half = np.cos(np.radians(30))
    t = (cos_axis - cos_half) / ((1 - cos_half) * 0.5)
    factor = np.where(t <= 0, 0, np.where(t >= 1, 1, np.clip(t, 0, 1) ** 2 * (3 - 2 * np.clip(t, 0, 1))))
    np.testing.assert_allclose(a.ravel()[g.pixel], b.ravel()[g.pixel] * factor, rtol=1e-4, atol=1e-7)
    assert (factor == 0).any() and ((factor > 0) & (factor < 1)).any() and (factor == 1).any()


def test04_fake_oracle_all_visible_and_all_occluded():
    scene = plane_scene(Light("P", "POINT", at((0, 0, 2)), power=50.0), occluder=True)
    free = mc.render(scene, DIRECT, visibility=lambda o, d, t: np.ones(len(o), np.uint8))
    none = mc.render(scene, DIRECT, visibility=lambda o, d, t: np.zeros(len(o), np.uint8))
    real = mc.render(scene, DIRECT)
    unshadowed = mc.render(plane_scene(Light("P", "POINT", at((0, 0, 2)), power=50.0)), DIRECT)
    assert np.all(none.passes["Direct"] == 0)
    # All visible: the occluder's shadow disappears; the floor equals the scene without it.
    mask = free.passes["Depth"][..., 0] > 5.5  # floor pixels (the occluder is nearer)
    np.testing.assert_allclose(free.passes["Direct"][mask], unshadowed.passes["Direct"][mask], rtol=1e-6)
    # Through embreex: the floor under the occluder is black, elsewhere unshadowed.
    floor_dark = mask & (real.passes["Direct"][..., 0] == 0)
    assert floor_dark.sum() > 4
    lit = mask & ~floor_dark
    np.testing.assert_allclose(real.passes["Direct"][lit], unshadowed.passes["Direct"][lit], rtol=1e-6)
    assert free.stats["shadow_rays"] == real.stats["shadow_rays"] > 0


def test05_protocol_answers_must_match_requests():
    scene = plane_scene(Light("P", "POINT", at((0, 0, 2)), power=50.0))
    with pytest.raises(ValueError, match="expected .* answers"):
        mc.render(scene, DIRECT, visibility=lambda o, d, t: np.ones(len(o) + 1, np.uint8))


@pytest.mark.parametrize("offset, scale", [((1e5, -1e5, 1e5), 1.0), ((0, 0, 0), 1e-3), ((0, 0, 0), 1e3)])
def test06_same_image_at_any_scale_or_offset(offset, scale):
    """The Cornell box moved 1e5 away or scaled by 1e-3 renders the unit-scale image
    (relative RMSE ≤ 1e-3), with no shadow acne: the lit walls equal the all-visible render."""
    unit = mc.render(cornell_box(48, 48), DIRECT).passes["Combined"]
    moved_scene = cornell_box(48, 48, offset=offset, scale=scale)
    moved = mc.render(moved_scene, DIRECT).passes["Combined"]
    assert relative_rmse(moved, unit) <= 1e-3
    free = mc.render(moved_scene, DIRECT, visibility=lambda o, d, t: np.ones(len(o), np.uint8)).passes["Combined"]
    # Pixels lit in the free render but black in the traced one are shadows or acne; the
    # count must equal the unit-scale count (the same shadows), not more.
    unit_free = mc.render(cornell_box(48, 48), DIRECT, visibility=lambda o, d, t: np.ones(len(o), np.uint8)).passes["Combined"]
    dark = lambda img, ref: int(np.sum((img[..., 0] < 0.5 * ref[..., 0]) & (ref[..., 0] > 0)))
    assert abs(dark(moved, free) - dark(unit, unit_free)) <= 2


def test07_no_lights_or_no_geometry_is_skipped_not_an_error():
    scene = plane_scene(Light("P", "POINT", at((0, 0, 2)), power=0.0))
    out = mc.render(scene, DIRECT)
    assert out.stats["lights_dropped_zero_power"] == 1
    assert any("no lights" in s for s in out.stats["skipped"])
    assert np.all(out.passes["Combined"][..., :3] == 0)
    empty = Scene(np.zeros((0, 3)), np.zeros((0, 3), np.int64), Camera(width=8, height=8),
                  lights=[Light("P", "POINT", at((0, 0, 2)), power=10.0)])
    out = mc.render(empty)
    assert any("no pixel sees geometry" in s for s in out.stats["skipped"])


def test08_stopping_ends_within_a_tile():
    """should_stop() turning True after the first finished tile stops the render: the tiles
    in flight finish their current batch, no new tile starts, the partial result is finite."""
    scene = plane_scene(Light("P", "POINT", at((0, 0, 2)), power=50.0), width=96, height=96)
    scene.lights = [Light(f"P{i}", "POINT", at((np.cos(i), np.sin(i), 2.0)), power=5.0) for i in range(300)]
    tiles_seen = []
    out = mc.render(scene, mc.RenderSettings(indirect=False, method="exhaustive", tile_size=16, threads=1),
                    on_tile=lambda output, done, total: tiles_seen.append((done, total)),
                    should_stop=lambda: len(tiles_seen) >= 1)
    assert out.cancelled and out.stats["cancelled"]
    total = tiles_seen[0][1]
    assert len(tiles_seen) <= 3 < total, f"{len(tiles_seen)} of {total} tiles ran after the stop"
    assert np.all(np.isfinite(out.passes["Combined"]))
    assert (out.passes["Direct"][..., 0] == 0).mean() > 0.5  # most tiles were never shaded


def test09_samples_per_pixel_antialias_edges():
    """spp = 4: smooth regions keep the one-sample value (the pixel average of a smooth
    function: within 0.5 % on average, 3 % at most at this coarse resolution), shadow edges get
    fractional coverage, and each pixel's weights sum to one (Normal stays unit length)."""
    light = Light("P", "POINT", at((0, 0, 2)), power=50.0)
    one = mc.render(plane_scene(light, occluder=True, width=64, height=48), DIRECT)
    four = mc.render(plane_scene(light, occluder=True, width=64, height=48), mc.RenderSettings(indirect=False, spp=4))
    a, b = one.passes["Direct"][..., 0], four.passes["Direct"][..., 0]
    lit = mc.render(plane_scene(light, width=64, height=48), mc.RenderSettings(indirect=False, spp=4)).passes["Direct"][..., 0]
    smooth = (a > 0) & (np.abs(b - lit) < 1e-9)
    assert smooth.sum() > 100
    rel = np.abs(b[smooth] - a[smooth]) / a[smooth]
    assert rel.mean() < 0.005 and rel.max() < 0.03
    partial = (b > 0.05 * lit) & (b < 0.95 * lit)
    assert partial.sum() >= 4, "a shadow edge should be partly covered"
    normal_len = np.linalg.norm(four.passes["Normal"], axis=-1)
    np.testing.assert_allclose(normal_len[four.passes["Depth"][..., 0] < 1e9], 1.0, rtol=1e-5)


def test10_light_on_the_surface_gives_no_inf():
    """A point light exactly on the shaded surface (d = 0) or a hair above it (1/d² overflows
    float) never writes Inf or NaN."""
    for z in (0.0, 1e-30, 1e-20):
        scene = plane_scene(Light("P", "POINT", at((0.0, 0.0, z)), power=1e3), width=9, height=9)
        out = mc.render(scene, mc.RenderSettings(indirect=False, method="exhaustive"))
        assert np.all(np.isfinite(out.passes["Combined"])), z


def test11_second_render_reuses_lights_unless_the_scene_changed():
    from manyl_core import reuse
    reuse.forget()
    scene = cornell_box(24, 24, light="area")
    settings = mc.RenderSettings(indirect=False, method="exhaustive", light_budget=300)
    first = mc.render(scene, settings)
    assert not any("reused" in s for s in first.stats["skipped"])
    again = mc.render(scene, settings)
    assert any("light generation: reused" in s for s in again.stats["skipped"])
    np.testing.assert_array_equal(again.passes["Combined"], first.passes["Combined"])
    moved = cornell_box(32, 32, light="area")  # another camera resolution: same lights
    assert any("reused" in s for s in mc.render(moved, settings).stats["skipped"])
    brighter = cornell_box(24, 24, light="area")
    brighter.lights[0].power *= 2
    out = mc.render(brighter, settings)
    assert not any("reused" in s for s in out.stats["skipped"])
    np.testing.assert_allclose(out.passes["Direct"], 2 * first.passes["Direct"], rtol=1e-5, atol=1e-7)
    other_budget = mc.render(scene, mc.RenderSettings(indirect=False, method="exhaustive", light_budget=301))
    assert not any("reused" in s for s in other_budget.stats["skipped"])


def test12_stop_before_the_first_tile_shades_nothing():
    """A stop seen once lights and trees are ready (Esc during a long light generation) shades
    no tile and still returns finite passes."""
    out = mc.render(cornell_box(16, 16), mc.RenderSettings(indirect=False, method="lightcuts"), should_stop=lambda: True)
    assert out.cancelled and out.stats["shadow_rays"] == 0
    assert any("stopped before the first tile" in s for s in out.stats["skipped"])
    assert np.all(np.isfinite(out.passes["Combined"]))


@pytest.mark.parametrize("budget, method", [(1023, "exhaustive"), (1024, "lightcuts")])
def test13_auto_is_exhaustive_for_fewer_than_1024_lights(budget, method):
    """Below 1024 lights exhaustive is exact and about as fast as lightcuts (settings.py), so
    'auto' picks it; from 1024 on, lightcuts."""
    scene = cornell_box(8, 8, light="area")
    out = mc.render(scene, mc.RenderSettings(method="auto", light_budget=budget, indirect=False))
    assert out.stats["lights"] == budget and out.stats["method"] == method


def test14_indirect_lights_see_a_rougher_lobe():
    """A VPL on a near-mirror metal would be a visible dot: indirect lights see a GGX lobe no
    sharper than roughness 0.3 (shading.h, kIndirectMinAlpha), direct lights the material's.
    The same light above a roughness-0.15 metal plane: as a direct light its highlight peaks
    far higher than as an indirect one, which spreads about the same energy."""
    from manyl_core.light_arrays import ORIENTED, LightArrays
    scene = plane_scene(Light("Off", "POINT", at((0, 0, 2)), power=0.0), width=96, height=64)
    scene.materials[0] = Material(base_color=(0.9, 0.9, 0.9), metallic=1.0, roughness=0.15)
    lamp = dict(position=(0.5, 0.3, 1.0), direction=(0.0, 0.0, -1.0), intensity=(1.0, 1.0, 1.0), kind=ORIENTED)
    out = {flag: mc.render(scene, mc.RenderSettings(method="exhaustive", indirect=False, spp=4),
                           extra_lights=LightArrays.make(**lamp, indirect=flag)) for flag in (False, True)}
    direct, indirect = out[False].passes["Direct"].sum(-1), out[True].passes["Indirect"].sum(-1)
    assert out[False].passes["Indirect"].max() == 0 and out[True].passes["Direct"].max() == 0
    assert direct.max() > 4 * indirect.max() > 0
    assert 0.5 < indirect.sum() / direct.sum() < 2.0
