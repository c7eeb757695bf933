"""Lightcuts (lightcuts.h): threshold 0 is the exhaustive image, the protocol with fake
oracles, the Direct/Indirect split, the Cut Size pass and statistics, and bad input."""
import numpy as np
import pytest

import manyl_core as mc
from manyl_core.lights import LightArrays
from manyl_core.methods import MethodContext
from manyl_core.render import core_gather, drive
from manyl_core.gather import gather_points
from manyl_core.tracer import Tracer
from scenes import cornell_box
from blend_scenes import light_scenes as ls
from method_harness import all_visible, check_fake_oracles, context, glossy_cornell, mixed_lights, shade

OMNI, ORIENTED, DIRECTIONAL = 0, 1, 2


def hits(scene):
    g = gather_points(scene, Tracer(scene.vertices, scene.triangles))
    return g.subset(np.flatnonzero(g.hit))


@pytest.mark.parametrize("rule", ["cluster", "pixel"])
@pytest.mark.parametrize("clamp", [0.0, 30.0])
@pytest.mark.parametrize("depth", [0, 2])
def test01_threshold_zero_is_exhaustive(rng, clamp, depth, rule):
    """threshold → 0: every cluster with a positive bound is refined; leaves are exact, so
    Direct and Indirect equal the exhaustive ones (glossy materials, every kind, the clamp),
    with either error rule."""
    scene = glossy_cornell()
    ctx = context(scene, mixed_lights(rng, 400), threshold=0.0, max_cut=100_000, clamp=clamp,
                  estimate_depth=depth, error_rule=rule)
    gather = hits(scene)
    tracer = Tracer(scene.vertices, scene.triangles)
    lc, ex = shade("lightcuts", ctx, gather, tracer.visible), shade("exhaustive", ctx, gather, tracer.visible)
    for a, b in ((lc.direct, ex.direct), (lc.indirect, ex.indirect)):
        assert np.abs(b).max() > 0
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-5 * np.abs(b).max())
    assert lc.clamped == ex.clamped and (clamp > 0) == (ex.clamped > 0)
    assert lc.shadow_rays <= ex.shadow_rays


def test02_the_cut_stops_at_the_threshold_or_max_cut(rng):
    """A larger threshold gives smaller cuts; max_cut caps every cut. Every cluster of a
    finished cut has |error| ≤ bound ≤ threshold × estimate, so a point's error is at most
    cut size × threshold × its value (Walter 2005, sec. 3); typically it is far smaller."""
    scene = glossy_cornell()
    gather = hits(scene)
    lights = mixed_lights(rng, 2000)
    sizes, images = {}, {}
    for threshold, max_cut in ((0.0, 100_000), (0.02, 1000), (0.1, 1000), (0.02, 20)):
        c = shade("lightcuts", context(scene, lights, threshold=threshold, max_cut=max_cut), gather, all_visible)
        sizes[threshold, max_cut], images[threshold, max_cut] = c.cut_size, c.direct + c.indirect
    assert sizes[0.1, 1000].mean() < sizes[0.02, 1000].mean() < sizes[0.0, 100_000].mean()
    assert sizes[0.02, 20].max() == 20
    exact, approx = images[0.0, 100_000].sum(1), images[0.02, 1000].sum(1)
    assert np.all(np.abs(approx - exact) <= 0.02 * sizes[0.02, 1000] * approx * 1.001)
    assert np.median(np.abs(approx - exact) / exact) < 0.02


def test02b_many_points_and_spots_meet_the_threshold():
    """many_lights.blend's scene (2,000 coloured points and 200 spots over the ground and box),
    small: at 2 % lightcuts stays within 2 % of exhaustive nearly everywhere, with far fewer
    shadow rays."""
    scene = ls.to_scene(ls.many_lights_spec(32, 32))
    runs = {m: mc.render(scene, mc.RenderSettings(method=m, indirect=False)) for m in ("lightcuts", "exhaustive")}
    lc, ex = (runs[m].passes["Combined"][..., :3].reshape(-1, 3) for m in ("lightcuts", "exhaustive"))
    lit = ex.sum(1) > 0
    rel = np.abs(lc.sum(1) - ex.sum(1))[lit] / ex.sum(1)[lit]
    assert lit.mean() > 0.9 and np.mean(rel < 0.02) > 0.97 and rel.mean() < 0.01
    assert runs["lightcuts"].stats["shadow_rays"] < 0.5 * runs["exhaustive"].stats["shadow_rays"]


@pytest.mark.parametrize("depth", [0, 2])
def test03b_a_frontier_of_leaves_is_exact(rng, depth):
    """At estimate depth 2 a cluster whose descendants two levels down are leaves (any tree
    of 3 lights) is estimated from its lights themselves, each with its own shadow ray: exact,
    so its bound is 0 and it is never refined. With 3 lights of each kind the cut stays at the
    three roots, even at threshold 0, and the image is the exhaustive one; the paper's
    one-representative estimate refines towards the leaves."""
    scene = glossy_cornell()
    gather = hits(scene)
    lights = mixed_lights(rng, 200)
    keep = np.concatenate([np.flatnonzero(lights.kind == k)[:m] for k, m in ((OMNI, 3), (ORIENTED, 3), (DIRECTIONAL, 3))])
    ctx = context(scene, lights.select(keep), threshold=0.0, max_cut=100_000, estimate_depth=depth)
    tracer = Tracer(scene.vertices, scene.triangles)
    lc = shade("lightcuts", ctx, gather, tracer.visible)
    ex = shade("exhaustive", ctx, gather, tracer.visible)
    if depth == 2:
        assert np.all(lc.cut_size == 3)
    else:
        assert lc.cut_size.mean() > 4 and lc.cut_size.max() <= 9
    for a, b in ((lc.direct, ex.direct), (lc.indirect, ex.indirect)):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6 * np.abs(b).max())
    assert np.abs(ex.direct).max() > 0 and lc.shadow_rays <= ex.shadow_rays


def test03c_spots_pointing_away_cost_nothing(rng):
    """A cluster of spots bounds its light by the union of their cones: points outside every
    cone get bound 0 at the root, a cut of 1 and no shadow ray, even at threshold 0, and the
    image is the exhaustive one."""
    scene = glossy_cornell()
    gather = hits(scene)
    n = 300
    up = np.tile([0.0, 0.0, 1.0], (n, 1)) + rng.normal(scale=0.02, size=(n, 3))
    up /= np.linalg.norm(up, axis=1, keepdims=True)
    at = rng.uniform([-0.05, -0.05, 0.0], [0.05, 0.05, 0.05], (n, 3))  # the box's middle, shining up
    lights = LightArrays.make(at, up, rng.uniform(1e-4, 1e-3, (n, 3)),
                              np.full(n, OMNI), np.full(n, 0.95), np.full(n, 0.02))
    ctx = context(scene, lights, threshold=0.0, max_cut=100_000)
    tracer = Tracer(scene.vertices, scene.triangles)
    lc = shade("lightcuts", ctx, gather, tracer.visible)
    ex = shade("exhaustive", ctx, gather, tracer.visible)
    np.testing.assert_allclose(lc.direct, ex.direct, rtol=1e-5, atol=1e-6 * np.abs(ex.direct).max())
    unlit = shade("exhaustive", ctx, gather, all_visible).direct.sum(1) == 0  # outside every cone
    assert 0.5 < unlit.mean() < 0.99
    assert np.mean(lc.cut_size[unlit] == 1) > 0.95
    assert lc.shadow_rays <= ex.shadow_rays


@pytest.mark.parametrize("rule,max_cut", [("cluster", 150), ("pixel", 400)])
def test03_fake_oracles(rng, rule, max_cut):
    """All occluded: exactly 0, and only a cut with bound 0 everywhere (every cluster a leaf,
    a frontier of leaves or out of reach: over 200 clusters for these 1500 lights) meets the
    threshold, so every cut is at max cut. All visible: the same cuts whatever the tile's ray buffer size (rounds
    resume; the smallest buffer holds the frontiers of the three roots, 3 × 4 rays). The pixel
    rule's cuts are larger here (mean 364 of at most 400 when all is visible; at 150 nearly
    every cut reaches max cut with either rule)."""
    scene = glossy_cornell()
    gather = hits(scene)
    ctx = context(scene, mixed_lights(rng, 1500), threshold=0.02, max_cut=max_cut, error_rule=rule)
    check_fake_oracles("lightcuts", ctx, gather, max_cut=max_cut)


def test04_a_single_cluster_splits_direct_and_indirect_exactly(rng):
    """max_cut = 1 with only oriented lights and Walter's rule and estimate (estimate_depth 0): the
    root's estimate is the representative's unit contribution × cluster intensity, so
    Direct / Indirect = I_direct / I_indirect per channel."""
    scene = glossy_cornell()
    lights = mixed_lights(rng, 300)
    lights = lights.select(lights.kind == ORIENTED)
    ctx = context(scene, lights, threshold=0.02, max_cut=1, estimate_depth=0, error_rule="cluster")
    c = shade("lightcuts", ctx, hits(scene), all_visible)
    root = ctx.prepared["forest"].nodes(ORIENTED)
    ratio = root["intensity_direct"][-1] / root["intensity_indirect"][-1]
    lit = c.indirect.min(1) > 0
    assert lit.sum() > 10 and np.all(c.cut_size == 1)
    np.testing.assert_allclose(c.direct[lit] / c.indirect[lit], np.broadcast_to(ratio, c.direct[lit].shape), rtol=1e-5)


def frontier(nodes, node, depth):
    """The node's descendants `depth` levels down (leaves where shallower), left first."""
    out = [node]
    for _ in range(depth):
        out = [c for k in out for c in ((k,) if nodes["child"][k][0] < 0 else tuple(nodes["child"][k]))]
    return out


@pytest.mark.parametrize("depth", [1, 2])
def test04b_a_cluster_is_estimated_from_its_frontier(rng, depth):
    """Walter's rule (the pixel rule evaluates afresh: test09), max_cut = 1, estimate_depth k: the root's estimate is Σ over its descendants k levels
    down of (their representative's M·G) × (their intensity) — the exhaustive image of those
    representatives carrying those intensities (lightcuts.h). Each representative shades with
    its own lobe (an indirect one sees kIndirectMinAlpha, shading.h), so Direct + Indirect is
    compared; their split is test04's."""
    scene = glossy_cornell()
    lights = mixed_lights(rng, 300)
    lights = lights.select(lights.kind == ORIENTED)
    ctx = context(scene, lights, threshold=0.02, max_cut=1, estimate_depth=depth, error_rule="cluster")
    gather = hits(scene)
    c = shade("lightcuts", ctx, gather, all_visible)
    nodes = ctx.prepared["forest"].nodes(ORIENTED)
    f = frontier(nodes, len(nodes["rep"]) - 1, depth)
    assert len(f) == 2 ** depth and np.all(c.cut_size == 1)
    src = nodes["source"][nodes["rep"][f]]
    reps = lights.select(src)
    carried = LightArrays.make(reps.position, reps.direction, nodes["intensity_direct"][f] + nodes["intensity_indirect"][f],
                               reps.kind, reps.cone_cos, reps.cone_smooth, indirect=reps.indirect)
    sub = MethodContext(**{**ctx.__dict__, "lights": carried, "core_lights": carried.to_core()})
    ref = shade("exhaustive", sub, gather, all_visible)
    np.testing.assert_allclose(c.direct + c.indirect, ref.direct + ref.indirect, rtol=1e-5, atol=1e-12)
    assert c.direct.sum() > 0 and c.indirect.sum() > 0


def test04c_steps_per_round_change_the_rounds_not_the_cut(rng):
    """Refining many steps a round with rays in flight counted visible (lightcuts.h, Rounds)
    gives the cuts of one step a round that waits for every ray: same cut sizes and images,
    fewer rounds; also whatever the number of points refined at once."""
    scene = glossy_cornell(24)
    gather = core_gather(hits(scene))
    ctx = context(scene, mixed_lights(rng, 3000), threshold=0.02, max_cut=1000)
    tracer = Tracer(scene.vertices, scene.triangles)
    runs = {}
    for steps, active in ((1, 1 << 30), (32, 256), (1000, 7)):
        client = mc.Lightcuts(ctx.prepared["forest"], gather, ctx.materials, ctx.options, threshold=0.02,
                              max_cut=1000, steps_per_round=steps, active_points=active)
        drive(client, tracer.visible)
        runs[steps] = client
    one = runs[1]
    assert one.cut_size.mean() > 20 and one.rounds > 4 * runs[32].rounds
    for other in (runs[32], runs[1000]):
        np.testing.assert_array_equal(other.cut_size, one.cut_size)
        np.testing.assert_allclose(other.direct, one.direct, rtol=1e-5, atol=1e-12)
        np.testing.assert_allclose(other.indirect, one.indirect, rtol=1e-5, atol=1e-12)
        assert other.shadow_rays == one.shadow_rays


def test05_render_fills_cut_size_pass_and_statistics(rng):
    """Through render(): a Cut Size pass equal to the cuts, lightcuts statistics, finite passes."""
    scene = cornell_box(24, 24, light="point")
    out = mc.render(scene, mc.RenderSettings(indirect=False, method="lightcuts", tile_size=8))
    cut = out.passes["Cut Size"][..., 0]
    assert np.all(cut[out.passes["Depth"][..., 0] < 1e9] == 1)      # one light: a cut of 1
    s = out.stats["lightcuts"]
    assert s["average_cut_size"] == pytest.approx(1.0) and s["max_cut_size"] == 1
    assert s["gather_points"] == out.stats["gather_points"] and s["tree_build_s"] >= 0
    assert s["skipped_trees"] == ["oriented", "directional"]
    ref = mc.render(scene, mc.RenderSettings(indirect=False, method="exhaustive"))
    np.testing.assert_allclose(out.passes["Combined"], ref.passes["Combined"], rtol=1e-5, atol=1e-7)


def test06_lights_on_gather_points_stay_finite(rng):
    """Lights placed on the gather points (d = 0) and clusters whose box holds the point."""
    scene = glossy_cornell()
    gather = hits(scene)
    pick = rng.choice(len(gather), 200, replace=False)
    base = mixed_lights(rng, 200)
    lights = LightArrays.make(gather.position[pick], -gather.normal[pick], base.intensity,
                              rng.choice([OMNI, ORIENTED], 200))
    ctx = context(scene, lights, threshold=0.02, max_cut=1000, clamp=10.0)
    tracer = Tracer(scene.vertices, scene.triangles)
    c = shade("lightcuts", ctx, gather, tracer.visible)
    assert np.all(np.isfinite(c.direct)) and np.all(np.isfinite(c.cut_size))


def test07_bad_input_is_named(rng):
    scene = glossy_cornell()
    gather = core_gather(hits(scene))
    ctx = context(scene, mixed_lights(rng, 50))
    forest = ctx.prepared["forest"]
    with pytest.raises(ValueError, match="threshold"):
        mc.Lightcuts(forest, gather, ctx.materials, ctx.options, threshold=1.5)
    with pytest.raises(ValueError, match="max_cut"):
        mc.Lightcuts(forest, gather, ctx.materials, ctx.options, max_cut=0)
    k = len(ctx.materials)
    bad = mc.Materials(np.array([[-0.1, 0.5, 0.5]] * k, np.float32), np.zeros(k, np.float32),
                       np.ones(k, np.float32), np.full(k, 1.5, np.float32), np.zeros(k, np.float32),
                       np.ones((k, 3), np.float32), np.ones(k, np.float32))
    with pytest.raises(ValueError, match="base_color"):
        mc.Lightcuts(forest, gather, bad, ctx.options)
    client = mc.Lightcuts(forest, gather, ctx.materials, ctx.options)
    with pytest.raises(ValueError, match="estimate_depth"):
        mc.Lightcuts(forest, gather, ctx.materials, ctx.options, estimate_depth=3)
    buf = [np.zeros((64, 3), np.float32), np.zeros((64, 3), np.float32), np.zeros(64, np.float32)]
    with pytest.raises(ValueError, match="at least 12"):
        client.fill_rays(buf[0][:2], buf[1][:2], buf[2][:2])
    n = client.fill_rays(*buf)
    with pytest.raises(ValueError, match=f"expected {n} answers"):
        client.submit(np.ones(n + 1, np.uint8))


def test08_a_reused_forest_gives_the_same_render_and_statistics():
    """The second render of an unchanged scene reuses the light trees (render.py, reuse.py):
    same passes, same per-render statistics (not accumulated over the two renders)."""
    scene = cornell_box(16, 16, light="area")
    settings = mc.RenderSettings(indirect=False, method="lightcuts", light_budget=500, seed=5)
    first, second = mc.render(scene, settings), mc.render(scene, settings)
    assert any("lightcuts: prepared state" in s for s in second.stats["skipped"])
    for name in ("Combined", "Cut Size"):
        np.testing.assert_array_equal(first.passes[name], second.passes[name])
    a, b = first.stats["lightcuts"], second.stats["lightcuts"]
    assert a["gather_points"] == b["gather_points"] == first.stats["gather_points"]
    assert a["average_cut_size"] == b["average_cut_size"] > 1


def test09_the_pixel_rule_is_unbiased(rng):
    """The pixel rule evaluates its chosen cut with fresh lights drawn inside the frontier nodes
    (lightcuts.h, ErrorRule::kPixel), so the stop test cannot bias it: over 16 seeds the mean of
    each image quadrant's luminance matches exhaustive (z-test, stats.z_test), and the same
    test rejects the estimates scaled by 1.005 (a 0.5 % bias), so it has the power to see one;
    the 16 seeds' mean image is within 0.1 % of exhaustive. With one fresh light per cluster
    (the default) that mean's standard error is ~0.065 % here: seeds 0–15 / 16–31 / 32–47 /
    48–63 read +0.010 / −0.144 / +0.063 / +0.012 % (64 seeds: −0.015 %; the scaled estimates'
    z 5.6 / 7.1 / 5.5 / 8.2 against the threshold 4.8), so the 0.1 % check has little margin;
    the per-seed images' means are skewed (a bright cluster's rare draw): at 32² seeds 0–15 read
    +0.097 % with a standard error of 0.021 % (64 seeds: +0.036 %)."""
    from stats import luminance, z_test
    side = 16
    scene = cornell_box(side, side, light=None)
    lights = mixed_lights(rng, 3000)
    gather = hits(scene)
    tracer = Tracer(scene.vertices, scene.triangles)
    ctx0 = context(scene, lights)
    ref = shade("exhaustive", ctx0, gather, tracer.visible)
    ref_l = luminance(np.asarray(ref.direct) + np.asarray(ref.indirect))
    quadrant = (gather.pixel % side >= side // 2).astype(int) + 2 * (gather.pixel // side >= side // 2)
    sums = lambda lum: np.array([lum[quadrant == q].sum() for q in range(4)])
    samples = []
    for seed in range(16):
        ctx = context(scene, lights, error_rule="pixel", threshold=0.02, max_cut=300, seed=seed)
        c = shade("lightcuts", ctx, gather, tracer.visible)
        samples.append(sums(luminance(np.asarray(c.direct) + np.asarray(c.indirect))))
        assert c.shadow_rays < ref.shadow_rays
    samples, expected = np.array(samples), sums(ref_l)
    assert samples.std(0).min() > 0  # the estimates are random
    assert z_test(samples, expected)["passed"]
    assert not z_test(samples * 1.005, expected)["passed"]
    assert abs(samples.mean(0).sum() / expected.sum() - 1) < 1e-3


@pytest.mark.parametrize("scene_name", ["cornell", "local"])
def test10_every_render_measures_its_own_error(scene_name):
    """stats["measured_error"] (render.py, _measure_error): 256 stratified pixels rendered again
    exhaustively estimate the whole image's mean relative error against exhaustive within a
    factor 1.5, for lightcuts (both rules), mdlc (4 samples a pixel, against exhaustive at the
    same samples) and MRCS; the exhaustive method measures nothing."""
    from scenes import local_lights
    from stats import mean_relative_error
    scene = cornell_box(48, 48, light="area") if scene_name == "cornell" else local_lights(64, 48)
    refs = {}
    for spp in (1, 4):
        ex = mc.render(scene, mc.RenderSettings(method="exhaustive", spp=spp))
        assert "measured_error" not in ex.stats
        refs[spp] = ex.passes["Direct"] + ex.passes["Indirect"]
    seen = ex.passes["Depth"][..., 0] < 1e9
    for kw in (dict(method="lightcuts", error_rule="cluster", estimate_depth=0),
               dict(method="lightcuts", error_rule="pixel"),
               dict(method="mdlc", spp=4), dict(method="mrcs")):   # MRCS 300/900, its slices chosen
        out = mc.render(scene, mc.RenderSettings(**kw, error_pixels=256, error_budget=100.0))
        m = out.stats["measured_error"]
        assert m["pixels"] == 256 and m["seconds"] > 0
        assert set(m) >= {"mean_rel_err", "rel_rmse", "frac_over_threshold", "pixels", "seconds"}
        ref = refs[kw.get("spp", 1)]
        full = mean_relative_error((out.passes["Direct"] + out.passes["Indirect"])[seen], ref[seen])
        print(scene_name, kw, f"measured {m['mean_rel_err']:.4%}, full {full:.4%}")
        assert full / 1.5 <= m["mean_rel_err"] <= full * 1.5, (kw, m["mean_rel_err"], full)


def test11_a_measured_error_above_the_threshold_is_reported():
    """Cuts stopped by a max cut of 2 miss the 2 % threshold: the measured error says so in
    stats["error_warning"] (which the add-on reports); the default render's does not."""
    scene = cornell_box(32, 32, light="area")
    capped = mc.render(scene, mc.RenderSettings(method="lightcuts", max_cut=2, light_budget=3000))
    assert capped.stats["measured_error"]["mean_rel_err"] > 0.02
    assert "exceeds the threshold (2 %)" in capped.stats["error_warning"]
    default = mc.render(scene, mc.RenderSettings(method="lightcuts", light_budget=3000))
    assert default.stats["measured_error"]["mean_rel_err"] < 0.02 and "error_warning" not in default.stats
