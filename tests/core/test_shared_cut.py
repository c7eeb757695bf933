"""The shared pixel cut (lightcuts.h; RenderSettings.share_cut): with the pixel rule and several
camera samples, a pixel's samples share one cut chosen at its first sample and each evaluates it
with its own fresh draws. Unbiased, its error falls with samples, the image does not depend on
threads or tiles, and bad input is named."""
import dataclasses

import numpy as np
import pytest

import manyl_core as mc
from manyl_core.gather import gather_points
from manyl_core.render import core_gather
from manyl_core.tracer import Tracer
from method_harness import context, mixed_lights, shade
from scenes import cornell_box
from stats import luminance, relative_rmse, z_test


def lit_samples(scene, spp, seed=0):
    g = gather_points(scene, Tracer(scene.vertices, scene.triangles), spp=spp, seed=seed)
    return g.subset(np.flatnonzero(g.hit))


def pixel_image(client, gather, pixels):
    """Direct + Indirect per pixel (pixels × 3): the samples' weighted sum."""
    out = np.zeros((pixels, 3))
    np.add.at(out, gather.pixel, (np.asarray(client.direct) + np.asarray(client.indirect)) * gather.weight[:, None])
    return out


def shared_context(scene, lights, **settings):
    ctx = context(scene, lights, **{"error_rule": "pixel", "share_cut": True, **settings})
    return dataclasses.replace(ctx, image_size=(scene.camera.width, scene.camera.height))


def test01_a_shared_cut_is_unbiased(rng):
    """Over 16 seeds the mean of each image quadrant matches exhaustive at the same 4 samples
    (z-test, stats.z_test), and the same test rejects the estimates scaled by 1.005 (a 0.5 %
    bias); one cut per pixel, with fewer rays than a cut per sample."""
    scene = cornell_box(10, 10, light=None)
    lights = mixed_lights(rng, 2000)
    gather = lit_samples(scene, 4)
    tracer = Tracer(scene.vertices, scene.triangles)
    n = 10 * 10
    ref = pixel_image(shade("exhaustive", shared_context(scene, lights, spp=4), gather, tracer.visible), gather, n)
    quadrant = (np.arange(n) % 10 >= 5).astype(int) + 2 * (np.arange(n) // 10 >= 5)
    sums = lambda img: np.array([luminance(img[quadrant == q]).sum() for q in range(4)])
    own = shade("lightcuts", shared_context(scene, lights, spp=4, share_cut=False), gather, tracer.visible)
    samples = []
    for seed in range(16):
        c = shade("lightcuts", shared_context(scene, lights, spp=4, seed=seed, max_cut=300), gather, tracer.visible)
        assert c.cuts == len(np.unique(gather.pixel)) < len(gather)
        assert c.shadow_rays < own.shadow_rays
        samples.append(sums(pixel_image(c, gather, n)))
    samples, expected = np.array(samples), sums(ref)
    assert samples.std(0).min() > 0  # the estimates are random
    assert z_test(samples, expected)["passed"]
    assert not z_test(samples * 1.005, expected)["passed"]
    total = samples.sum(1)  # the image's mean within 4 standard errors of the 16 seeds
    assert abs(total.mean() - expected.sum()) < 4 * total.std(ddof=1) / np.sqrt(len(total))


@pytest.mark.slow
def test02_the_error_falls_with_samples(rng):
    """Relative RMSE against exhaustive at the same samples falls from 4 to 16 to 64 spp (each
    sample draws afresh, so the pixel's error falls as 1/√spp); at 4 spp, members that draw
    from the frontier at estimate_depth (share_depth 2) have less error than the automatic
    depth 0 (one draw a sample per cluster). The first stage's frontier is set to 2 here (the
    pixel rule's own is 0, where the automatic share depth is 0 at any spp)."""
    scene = cornell_box(10, 10, light=None)
    lights = mixed_lights(rng, 2000)
    tracer = Tracer(scene.vertices, scene.triangles)
    n = 100
    errors = {}
    for spp, depth in ((4, -1), (4, 2), (16, -1), (64, -1)):
        gather = lit_samples(scene, spp)
        ref = pixel_image(shade("exhaustive", shared_context(scene, lights, spp=spp), gather, tracer.visible),
                          gather, n)
        err = []
        for seed in range(3):
            ctx = shared_context(scene, lights, spp=spp, seed=seed, share_depth=depth, estimate_depth=2)
            err.append(relative_rmse(pixel_image(shade("lightcuts", ctx, gather, tracer.visible), gather, n), ref))
        errors[spp, depth] = float(np.mean(err))
    assert errors[4, -1] > errors[16, -1] > errors[64, -1] > 0, errors
    assert errors[4, 2] < errors[4, -1], errors


@pytest.mark.parametrize("change", ["threads", "tile_size", "glass"])
def test03_image_does_not_depend_on_threads_or_tiles(change):
    """The shared cut's draws are keyed by the pixel and the sample's rank in it, not by the tile:
    1 or 3 threads, tiles of 5 or 24 pixels, bit-identical passes; through mirrors and glass a
    specular path's entry has a cut of its own (GatherBuffer.groups), so there are more cuts
    than pixels and fewer than gather points."""
    from blend_scenes import light_scenes as ls
    box = (ls.to_scene(ls.cornell_specular_spec(16, 16, light="area", segments=16, rings=8)) if change == "glass"
           else cornell_box(24, 24, light="area"))
    base = dict(method="lightcuts", error_rule="pixel", share_cut=True, spp=4, light_budget=600, vpls=600, bounces=1, seed=5)
    pairs = {"threads": ({"threads": 1, "tile_size": 8}, {"threads": 3, "tile_size": 8}),
             "tile_size": ({"threads": 1, "tile_size": 5}, {"threads": 1, "tile_size": 24}),
             "glass": ({"threads": 1, "tile_size": 5}, {"threads": 2, "tile_size": 16})}[change]
    a, b = (mc.render(box, mc.RenderSettings(**base, **extra)) for extra in pairs)
    assert a.stats["lightcuts"]["share_cut"] and a.stats["lightcuts"]["cuts"] < a.stats["gather_points"]
    if change == "glass":
        assert a.stats["lightcuts"]["cuts"] > np.sum(a.passes["Depth"] < 1e9)
    for name in a.passes:
        np.testing.assert_array_equal(a.passes[name], b.passes[name], err_msg=name)
    assert a.passes["Combined"][..., :3].max() > 0


def test04_bad_input_is_named(rng):
    scene = cornell_box(6, 6, light=None)
    lights = mixed_lights(rng, 200)
    gather = lit_samples(scene, 4)
    ctx = shared_context(scene, lights, spp=4)
    forest = ctx.prepared["forest"]
    args = (forest, core_gather(gather), ctx.materials, ctx.options)
    with pytest.raises(ValueError, match="groups has 3 entries"):
        mc._core.Lightcuts(*args, error_rule="pixel", groups=np.zeros(3, np.int64))
    with pytest.raises(ValueError, match="needs error_rule 'pixel'"):
        mc._core.Lightcuts(*args, error_rule="cluster", groups=np.asarray(gather.pixel, np.int64))
    # Groups that only key the draws (a cut per point) are any rule's.
    assert mc._core.Lightcuts(*args, error_rule="cluster", groups=np.asarray(gather.pixel, np.int64),
                              share_groups=False).cuts == len(gather.pixel)
    with pytest.raises(ValueError, match="member_depth"):
        mc._core.Lightcuts(*args, error_rule="pixel", groups=np.asarray(gather.pixel, np.int64), member_depth=3)
    with pytest.raises(ValueError, match="share_depth"):
        mc.RenderSettings(share_depth=3)
    assert not mc.RenderSettings(error_rule="pixel", spp=1).shares_cut()      # one centre sample: its own cut
    assert not mc.RenderSettings(error_rule="cluster", spp=4).shares_cut()    # Walter's rule has no second stage
    assert not mc.RenderSettings(error_rule="pixel", spp=4).shares_cut()     # off by default (README)
    assert mc.RenderSettings(error_rule="pixel", spp=4, share_cut=True).shares_cut()


def test07_samples_on_another_surface_refine_the_cut():
    """A pixel over an edge: its first sample on one surface chooses the cut, others lie on
    another that sees other lights close up. Each refines the cut by its own bounds (lightcuts.h),
    so the pixel's error at 4 spp is near a cut per sample's and below its own 1-spp error:
    relative RMSE on these pixels 0.27 % (a cut per sample 0.27 %, 1 spp 0.54 %). Before (the
    leader's clusters, split into ≤ 16 pieces) it was 0.70 %, worse than 1 spp."""
    from manyl_core.lights import generate_lights
    scene = cornell_box(12, 12, light="area")
    tracer = Tracer(scene.vertices, scene.triangles)
    settings = mc.RenderSettings(light_budget=1000, indirect=True, vpls=1000, bounces=1, clamp=0.0)
    lights, _ = generate_lights(scene, settings, tracer)
    n = 144
    gather = lit_samples(scene, 4, seed=1)
    # Pixels whose lit samples do not all share the first one's normal.
    first = {}
    edge = set()
    for p, normal in zip(gather.pixel, np.round(gather.normal, 3)):
        if p in first and not np.array_equal(first[p], normal):
            edge.add(int(p))
        first.setdefault(p, normal)
    edge = np.array(sorted(edge))
    assert len(edge) >= 10
    ref = pixel_image(shade("exhaustive", shared_context(scene, lights, spp=4), gather, tracer.visible), gather, n)
    err = {}
    for share in (True, False):
        images = [pixel_image(shade("lightcuts", shared_context(scene, lights, spp=4, seed=s, share_cut=share), gather,
                                    tracer.visible), gather, n) for s in range(4)]
        err["shared" if share else "own"] = float(np.mean([relative_rmse(img[edge], ref[edge]) for img in images]))
    one = lit_samples(scene, 1, seed=1)
    ref1 = pixel_image(shade("exhaustive", shared_context(scene, lights, spp=1), one, tracer.visible), one, n)
    err["spp 1"] = float(np.mean([relative_rmse(pixel_image(shade("lightcuts", shared_context(scene, lights, spp=1, seed=s),
                                                            one, tracer.visible), one, n)[edge], ref1[edge])
                            for s in range(4)]))
    assert err["shared"] < 1.5 * err["own"], err
    assert err["shared"] < err["spp 1"], err
