"""Multidimensional lightcuts (mdlc.h, gather_tree.h): threshold 0 is the exhaustive image at
the same spp, the pair bounds are bounds, far fewer rays than lightcuts on every sample at
spp = 4 for an image close to exhaustive, fake oracles, statistics and bad input."""
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import manyl_core as mc
from manyl_core._testing import check_mdlc_bounds
from manyl_core.gather import gather_points
from manyl_core.lights import LightArrays
from manyl_core.methods import REGISTRY
from manyl_core.render import core_gather, drive
from manyl_core.tracer import Tracer
from scenes import cornell_box
from method_harness import check_fake_oracles, context, glossy_cornell, mixed_lights, shade

KINDS = {"omni": 0, "oriented": 1, "directional": 2}


def samples(scene, spp, seed=7):
    g = gather_points(scene, Tracer(scene.vertices, scene.triangles), spp=spp, seed=seed)
    return g.subset(np.flatnonzero(g.hit))


def per_pixel(gather, values, pixels):
    """Σ weight × value per pixel, as the render loop adds it."""
    out = np.zeros((pixels, values.shape[1]), np.float64)
    np.add.at(out, gather.pixel, values * gather.weight[:, None])
    return out


@pytest.mark.parametrize("clamp", [0.0, 30.0])
def test01_threshold_zero_is_exhaustive(rng, clamp):
    """threshold 0: every pair with a positive bound is refined down to (gather point, light)
    pairs, which are exact, so each pixel's Direct and Indirect equal the exhaustive ones at
    the same spp (glossy materials, every kind of light, the clamp)."""
    scene = glossy_cornell(12)
    ctx = context(scene, mixed_lights(rng, 150), threshold=0.0, max_cut=1_000_000, clamp=clamp)
    gather = samples(scene, spp=4)
    tracer = Tracer(scene.vertices, scene.triangles)
    md, ex = shade("mdlc", ctx, gather, tracer.visible), shade("exhaustive", ctx, gather, tracer.visible)
    n = scene.camera.width * scene.camera.height
    for a, b in ((md.direct, ex.direct), (md.indirect, ex.indirect)):
        pa, pb = per_pixel(gather, a, n), per_pixel(gather, b, n)
        assert np.abs(pb).max() > 0
        np.testing.assert_allclose(pa, pb, rtol=1e-5, atol=1e-5 * np.abs(pb).max())
    assert md.clamped == ex.clamped and (clamp > 0) == (ex.clamped > 0)
    assert md.shadow_rays <= ex.shadow_rays


def run_checks(kind, bound_scale=1.0, configurations=100_000, gather_leaves=True):
    with ThreadPoolExecutor(2) as pool:
        jobs = [pool.submit(check_mdlc_bounds, 3000 + 7 * kind + glossy, configurations, kind, glossy,
                            4, 4, bound_scale, gather_leaves) for glossy in (False, True)]
        return [j.result() for j in jobs]


@pytest.mark.parametrize("kind", KINDS.values(), ids=KINDS.keys())
def test02_pair_bounds_are_bounds(kind):
    """No violation over 10^5 random (4 gather points × 4 lights) configurations × 7 × 7 pairs
    × 3 channels per material; pairs of a gather cluster alone are also tight for diffuse
    (truth/bound > 0.99 when the cluster's points coincide) and within 20 % for glossy."""
    for material, r in zip(("diffuse", "glossy"), run_checks(kind)):
        assert r["checks"] == 100_000 * 7 * 7 * 3
        assert r["violations"] == 0, (material, r)
    for material, r in zip(("diffuse", "glossy"), run_checks(kind, gather_leaves=False)):
        assert r["violations"] == 0, (material, r)
        assert r["max_ratio"] > (0.99 if material == "diffuse" else 0.8), (material, r)


@pytest.mark.parametrize("kind", KINDS.values(), ids=KINDS.keys())
def test03_a_bound_too_small_is_caught(kind):
    """The cluster-pair check with bounds scaled by 0.98 (diffuse) or 0.7 (glossy, whose
    bound is looser) finds violations: the test can fail."""
    diffuse, glossy = run_checks(kind, 0.98, 20_000, gather_leaves=False)
    assert diffuse["violations"] > 0, diffuse
    glossy = check_mdlc_bounds(3001 + 7 * kind, 20_000, kind, True, 4, 4, 0.7, False)
    assert glossy["violations"] > 0, glossy


def test04_fewer_rays_than_lightcuts_per_sample_close_to_exhaustive():
    """The method's point (Walter 2006, sec. 6): at spp = 4 on the Cornell box (area light and
    VPLs), one cut per pixel needs fewer shadow rays than a lightcut per sample. Measured (32×32,
    2000 area samples, 500 VPLs, 2 %), rays per pixel and relative error per pixel against
    exhaustive (mean, 99th percentile): mdlc (pixel rule, the default) 989, 0.32 %, 1.4 %;
    lightcuts 1516, 0.29 %, 1.1 % (mdlc's pixel rule draws and bounds through the light node's
    whole LightBounds, footprints and spreads included: 0.65× lightcuts' rays); mdlc with Walter's per-pair rule 558, 1.2 %, 5.8 %. At spp 16:
    mdlc 2646, 0.20 %; lightcuts 5856, 0.25 % (test10: mdlc's error falls with spp). Lightcuts
    here is Walter's per-cluster rule (the paper's comparison); its default pixel rule, one fresh
    light per cluster, took 953 rays per pixel (as few as mdlc's 989)."""
    scene = cornell_box(32, 32, light="area")
    base = dict(spp=4, light_budget=2000, indirect=True, vpls=500, seed=3)
    rule = {"lightcuts": dict(error_rule="cluster")}
    out = {m: mc.render(scene, mc.RenderSettings(method=m, **base, **rule.get(m, {})))
           for m in ("exhaustive", "lightcuts", "mdlc")}
    pixels = out["mdlc"].stats["mdlc"]["pixels"]
    rays = {m: o.stats["shadow_rays"] / pixels for m, o in out.items()}
    assert rays["mdlc"] < 0.7 * rays["lightcuts"] < 0.5 * rays["exhaustive"], rays
    assert out["mdlc"].stats["mdlc"]["shadow_rays_per_pixel"] == pytest.approx(rays["mdlc"])
    ref = out["exhaustive"].passes["Combined"][..., :3].sum(-1)
    img = out["mdlc"].passes["Combined"][..., :3].sum(-1)
    lit = ref > 1e-3 * ref.max()
    err = np.abs(img - ref)[lit] / ref[lit]
    assert err.mean() < 0.01 and np.percentile(err, 99) < 0.04, (err.mean(), np.percentile(err, 99))
    for o in out.values():
        assert all(np.isfinite(p).all() for p in o.passes.values())


def test05_fake_oracles(rng):
    """All occluded: exactly 0, and nothing meets the threshold, so every cut is at max cut.
    All visible: the same cuts whatever the ray buffer size (rounds resume; the smallest buffer
    holds the frontiers of the three roots, 3 × 4 rays)."""
    scene = glossy_cornell(12)
    gather = samples(scene, spp=4)
    ctx = context(scene, mixed_lights(rng, 800), threshold=0.02, max_cut=300, mdlc_error_rule="cluster")
    big = check_fake_oracles("mdlc", ctx, gather, max_cut=300, cut="pixel_cut_size")
    # Σ weight × cut_size over a pixel's samples is its cut size (the Cut Size pass).
    n = scene.camera.width * scene.camera.height
    cut = per_pixel(gather, big.cut_size[:, None], n)[np.unique(gather.pixel), 0]
    np.testing.assert_allclose(np.sort(cut), np.sort(big.pixel_cut_size), rtol=1e-5)


def test06_render_fills_cut_size_pass_and_statistics():
    """Through render(): one point light and spp = 4 — the cut is (root, light) refined
    until each gather point is alone or the bound is small; stats and passes are finite."""
    scene = cornell_box(16, 16, light="point")
    out = mc.render(scene, mc.RenderSettings(indirect=False, method="mdlc", spp=4, tile_size=8, threshold=0.0))
    s = out.stats["mdlc"]
    cut = out.passes["Cut Size"][..., 0]
    hit = out.passes["Depth"][..., 0] < 1e9
    assert s["pixels"] == hit.sum() and 1 <= s["average_cut_size"] <= 4 and s["max_cut_size"] <= 4
    np.testing.assert_allclose(cut[hit].mean(), s["average_cut_size"], rtol=1e-5)
    ref = mc.render(scene, mc.RenderSettings(indirect=False, method="exhaustive", spp=4))
    np.testing.assert_allclose(out.passes["Combined"], ref.passes["Combined"], rtol=1e-5, atol=1e-6)


def test07_bad_input_is_named(rng):
    scene = glossy_cornell(8)
    gather = samples(scene, spp=2)
    core = core_gather(gather)
    ctx = context(scene, mixed_lights(rng, 50))
    forest = ctx.prepared["forest"]
    pix, w = gather.pixel.astype(np.int64), gather.weight.astype(np.float32)
    with pytest.raises(ValueError, match="threshold"):
        mc.Mdlc(forest, core, ctx.materials, ctx.options, pix, w, threshold=1.5)
    with pytest.raises(ValueError, match="max_cut"):
        mc.Mdlc(forest, core, ctx.materials, ctx.options, pix, w, max_cut=0)
    with pytest.raises(ValueError, match="weight"):
        mc.Mdlc(forest, core, ctx.materials, ctx.options, pix, np.zeros_like(w))
    with pytest.raises(ValueError, match="pixel"):
        mc.Mdlc(forest, core, ctx.materials, ctx.options, pix[:-1], w)
    with pytest.raises(TypeError, match="client_for"):
        REGISTRY["mdlc"].client(ctx, core)


@pytest.mark.parametrize("depth", [0, 2])
def test08_one_sample_per_pixel_is_lightcuts(rng, depth):
    """spp = 1: every gather tree is a single leaf of weight 1, so a pair's bound is lightcuts'
    bound and the refinement (the same engine, refine.h) is lightcuts' at the same estimate depth
    (0: Walter's one representative, Walter 2006 sec. 3; 2: the light frontier), with the
    cluster rule: the same cuts, rays and image."""
    scene = glossy_cornell(12)
    ctx = context(scene, mixed_lights(rng, 600), threshold=0.02, max_cut=500, estimate_depth=depth,
                  error_rule="cluster", mdlc_error_rule="cluster")
    gather = samples(scene, spp=1)
    tracer = Tracer(scene.vertices, scene.triangles)
    md = shade("mdlc", ctx, gather, tracer.visible)
    lc = REGISTRY["lightcuts"].client(ctx, core_gather(gather))
    drive(lc, tracer.visible)
    np.testing.assert_array_equal(md.cut_size, lc.cut_size)
    np.testing.assert_allclose(md.direct, lc.direct, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(md.indirect, lc.indirect, rtol=1e-6, atol=1e-9)
    assert md.shadow_rays == lc.shadow_rays


def test09_lights_on_gather_points_stay_finite(rng):
    """Lights placed on gather points (d = 0) and pairs whose boxes overlap, with the clamp."""
    scene = glossy_cornell(12)
    gather = samples(scene, spp=4)
    pick = rng.choice(len(gather), 200, replace=False)
    base = mixed_lights(rng, 200)
    lights = LightArrays.make(gather.position[pick], -gather.normal[pick], base.intensity,
                              rng.choice([0, 1], 200))
    ctx = context(scene, lights, threshold=0.02, max_cut=1000, clamp=10.0)
    c = shade("mdlc", ctx, gather, Tracer(scene.vertices, scene.triangles).visible)
    for values in (c.direct, c.indirect, c.cut_size):
        assert np.all(np.isfinite(values))
    assert c.direct.sum() > 0


def test05b_pixel_rule_fake_oracles(rng):
    """The pixel rule (fresh draws per pair, rays that come back after the pixel's cut is
    chosen): all occluded gives exactly 0; all visible gives the same image, cuts and rays for
    any ray buffer size, and a positive image."""
    scene = glossy_cornell(12)
    gather = samples(scene, spp=4)
    ctx = context(scene, mixed_lights(rng, 800), threshold=0.02, max_cut=300, mdlc_error_rule="pixel")
    from method_harness import all_occluded, all_visible
    dark = shade("mdlc", ctx, gather, all_occluded)
    assert np.all(dark.direct == 0) and np.all(dark.indirect == 0)
    big = shade("mdlc", ctx, gather, all_visible)
    small = shade("mdlc", ctx, gather, all_visible, capacity=12)
    np.testing.assert_array_equal(big.pixel_cut_size, small.pixel_cut_size)
    np.testing.assert_array_equal(big.direct, small.direct)
    assert big.shadow_rays == small.shadow_rays and big.direct.sum() > 0


def spp_errors(scene, lights, spp_list, pixels, runs):
    """Relative RMSE against exhaustive at the same spp on a seeded subset of pixels, per run
    (method, settings) and spp, and the shadow rays per pixel."""
    tracer = Tracer(scene.vertices, scene.triangles)
    n = scene.camera.width * scene.camera.height
    out = {}
    for spp in spp_list:
        g = gather_points(scene, tracer, spp=spp, seed=1)
        lit = np.unique(g.pixel[g.hit])
        pick = np.random.default_rng(2).choice(lit, min(pixels, len(lit)), replace=False)
        gather = g.subset(np.flatnonzero(g.hit & np.isin(g.pixel, pick)))
        images = {}
        for name, method, extra in [("exhaustive", "exhaustive", {})] + runs:
            ctx = context(scene, lights, spp=spp, seed=1, **extra)
            c = shade(method, ctx, gather, tracer.visible)
            images[name] = per_pixel(gather, np.asarray(c.direct) + np.asarray(c.indirect), n)[pick]
            out.setdefault(name, []).append((spp, c.shadow_rays / len(pick)))
        for name, _, _ in runs:
            a, b = images[name], images["exhaustive"]
            spp_, rays = out[name][-1]
            out[name][-1] = (spp_, rays, float(np.sqrt(np.sum((a - b) ** 2) / np.sum(b ** 2))))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("scene_name", ["cornell", "local"])
def test10_error_falls_with_samples(scene_name):
    """Issue 13, target 3: at spp 1 / 4 / 16 / 64 the error against exhaustive (at the same spp)
    falls at every step for lightcuts and mdlc, both with the pixel rule (fresh representatives:
    the samples' errors are independent; mdlc stops a pixel of N samples at threshold / √N),
    and for lightcuts' shared pixel cut (share_cut: each sample refines the pixel's cut by its own
    bounds to the first sample's Σσ², lightcuts.h).
    Walter's rules do not: lightcuts' cluster rule stays flat (every sample uses the tree's
    representatives) and mdlc's per-pair rule grows (one gather representative stands for a
    pair's samples), which the test also shows. Measured (tests/bench/bench_mdlc.py, larger):
    Cornell mdlc 0.54 / 0.26 / 0.24 / 0.10 %, local lights 1.5 / 0.97 / 0.50 / 0.23 %."""
    from manyl_core.lights import generate_lights
    from scenes import local_lights
    if scene_name == "cornell":  # area-light samples and one-bounce VPLs (tests/bench/cornell_lights.py)
        scene = cornell_box(16, 16, light="area")
        settings = mc.RenderSettings(light_budget=2000, indirect=True, vpls=2000, bounces=1, clamp=0.0)
    else:
        scene = local_lights(32, 24, lights=1024, objects=16)
        settings = mc.RenderSettings()
    lights, _ = generate_lights(scene, settings, Tracer(scene.vertices, scene.triangles))
    runs = [("lightcuts pixel", "lightcuts", {"error_rule": "pixel"}),
            ("lightcuts shared", "lightcuts", {"error_rule": "pixel", "share_cut": True}),
            ("mdlc pixel", "mdlc", {"mdlc_error_rule": "pixel"}),
            ("mdlc cluster", "mdlc", {"mdlc_error_rule": "cluster"})]
    # 120 pixels: with 40 one pixel's rare large draw (a VPL close to a corner, clamp off) held the
    # RMSE at 16 → 64 spp flat for one VPL set (0.124 / 0.125 %) while its mean error fell.
    out = spp_errors(scene, lights, [1, 4, 16, 64], 120, runs)
    for name in ("lightcuts pixel", "lightcuts shared", "mdlc pixel"):
        err = [e for _, _, e in out[name]]
        assert all(b < a for a, b in zip(err, err[1:])), (name, out[name])
    # Walter 2006's per-pair rule: worse at 64 spp than at 1 (the growth this rule fixes).
    assert out["mdlc cluster"][-1][2] > out["mdlc cluster"][0][2], out["mdlc cluster"]
    # mdlc's point stays: fewer rays than a lightcut per sample at high spp.
    assert out["mdlc pixel"][-1][1] < 0.6 * out["lightcuts pixel"][-1][1], (out["mdlc pixel"], out["lightcuts pixel"])
