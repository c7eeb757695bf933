"""Multidimensional lightcuts against lightcuts and exhaustive as samples grow (issue 13, target 3),
and the anti-aliasing default (issue 13: a pixel filter over several samples at ≤ 2× the time).

    python3 build.py bench mdlc [--scenes cornell,local] [--spp 1,4,16,64] [--pixels 96]
                                [--cornell-lights 20000] [--seed 1] [--default 4,16] [--share -1]
                                [--default-mdlc 1] [--default-cluster 1] [--repeats 3] [--skip sweep]

Scenes: `cornell` — the Cornell box 32×32 with its real area light, --cornell-lights lights
(half area-light samples, half one-bounce VPLs: cornell_lights.py); `local` — tests/scenes.py
local_lights at 48×36 (4,096 small lights over a floor among boxes and spheres, direct light).
Sweep: per spp, every method shades the same camera samples of a seeded subset of --pixels lit
pixels (the embreex tracer, one thread); printed per method: relative RMSE, mean relative error
per pixel and image mean against exhaustive at the same spp, shadow rays per pixel. Methods:
lightcuts with Walter's cluster rule (RenderSettings' default) and the pixel rule, mdlc with
its pixel rule (the default, mdlc.h) and Walter 2006's per-pair rule.
Default: the whole image, camera rays and shading timed (the lights and trees are the same for
every setting), for today's default (lightcuts, spp 1) and, at the --default spps, lightcuts'
pixel rule with the shared pixel cut (each --share depth) and without, and mdlc; the time
ratio to today's default and to the pixel rule at spp 1, the camera samples' Python gather
time (included in the seconds), and the error against exhaustive at the same spp on the subset.
Exhaustive references are cached in build/bench (keyed by scene, spp, pixels and lights).
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
for p in (str(ROOT), str(ROOT / "tests"), str(ROOT / "tests" / "bench")):
    if p not in sys.path:
        sys.path.insert(0, p)

import manyl_core as mc  # noqa: E402
from cornell_lights import cornell_lights  # noqa: E402
from manyl_core.gather import gather_points  # noqa: E402
from manyl_core.lights import generate_lights  # noqa: E402
from manyl_core.methods import REGISTRY, MethodContext  # noqa: E402
from manyl_core.render import core_gather, drive, make_materials  # noqa: E402
from manyl_core.tracer import Tracer  # noqa: E402
from scenes import cornell_box, local_lights  # noqa: E402
from stats import mean_relative_error, relative_rmse  # noqa: E402

CACHE = ROOT / "build" / "bench"

# (label, method, settings) of the sweep.
RUNS = [("lightcuts cluster", "lightcuts", {"error_rule": "cluster"}),
        ("lightcuts pixel", "lightcuts", {"error_rule": "pixel"}),   # a shared pixel cut at spp > 1
        ("lightcuts own cuts", "lightcuts", {"error_rule": "pixel", "share_cut": False}),
        ("mdlc pixel", "mdlc", {"mdlc_error_rule": "pixel"}),
        ("mdlc cluster", "mdlc", {"mdlc_error_rule": "cluster"})]


def make_context(scene, lights, settings) -> MethodContext:
    """The MethodContext Renderer.run builds (the clamp off: the lights are the same for all)."""
    options = mc.ShadingOptions()
    options.clamp = 0.0
    options.far = float(1e4 * scene.extent + 1e4)
    return MethodContext(lights=lights, core_lights=lights.to_core(), materials=make_materials(scene),
                         options=options, settings=settings, glossy=False,
                         image_size=(scene.camera.width, scene.camera.height))


def shade(method, ctx, gather, tracer, pixels, chunk=4096):
    """Per-pixel Direct + Indirect (pixels × 3), shadow rays and seconds; chunks as tiles (a
    pixel's samples stay in one chunk: gather points are in pixel order)."""
    image = np.zeros((pixels, 3), np.float64)
    rays, t0 = 0, time.perf_counter()
    starts = np.flatnonzero(np.r_[True, gather.pixel[1:] != gather.pixel[:-1]])
    per_pixel = max(1, len(gather) // max(1, len(starts)))
    edges = list(starts[:: max(1, chunk // per_pixel)]) + [len(gather)]
    for start, end in zip(edges[:-1], edges[1:]):
        sub = gather.subset(np.arange(start, end))
        client = REGISTRY[method].client_for(ctx, sub, core_gather(sub))
        rays += drive(client, tracer.visible)
        np.add.at(image, sub.pixel, (np.asarray(client.direct) + np.asarray(client.indirect)) * sub.weight[:, None])
    return image, rays, time.perf_counter() - t0


def setup(name, args):
    if name == "cornell":
        scene = cornell_box(32, 32, light="area")
        lights = cornell_lights(scene, args.cornell_lights, seed=0)
        key = f"cornell32_{args.cornell_lights}"
    else:
        scene = local_lights(48, 36)
        lights, _ = generate_lights(scene, mc.RenderSettings(), Tracer(scene.vertices, scene.triangles))
        key = "local48x36"
    return scene, lights, Tracer(scene.vertices, scene.triangles), key


def samples(scene, tracer, spp, args):
    """All lit camera samples, and those of a seeded subset of lit pixels (pixel ids)."""
    g = gather_points(scene, tracer, spp=spp, seed=args.seed)
    lit = g.subset(np.flatnonzero(g.hit))
    pixels = np.unique(lit.pixel)
    pick = np.sort(np.random.default_rng(2).choice(pixels, min(args.pixels, len(pixels)), replace=False))
    return lit, lit.subset(np.flatnonzero(np.isin(lit.pixel, pick))), pick


def reference(scene, lights, tracer, gather, key, spp, args):
    path = CACHE / f"mdlc_exhaustive_{key}_spp{spp}_{args.pixels}_{args.seed}.npz"
    if path.exists():
        d = np.load(path)
        return d["img"], int(d["rays"])
    ctx = make_context(scene, lights, mc.RenderSettings(spp=spp, seed=args.seed))
    img, rays, _ = shade("exhaustive", ctx, gather, tracer, scene.camera.width * scene.camera.height, chunk=512)
    CACHE.mkdir(parents=True, exist_ok=True)
    np.savez(path, img=img, rays=rays)
    return img, rays


def sweep(name, args):
    scene, lights, tracer, key = setup(name, args)
    n = scene.camera.width * scene.camera.height
    print(f"\n[{name}] {len(lights)} lights; error against exhaustive at the same spp on {args.pixels} pixels")
    print(f"  {'spp':>4}  {'method':<18}{'rel RMSE':>10}{'mean rel':>10}{'img mean':>10}{'rays/px':>10}{'exh/rays':>10}")
    for spp in map(int, args.spp.split(",")):
        _, gather, pick = samples(scene, tracer, spp, args)
        ref, ex_rays = reference(scene, lights, tracer, gather, key, spp, args)
        base = mc.RenderSettings(spp=spp, seed=args.seed)
        ctx = make_context(scene, lights, base)
        REGISTRY["lightcuts"].prepare(ctx)
        for label, method, extra in RUNS:
            ctx.settings = dataclasses.replace(base, **extra)
            img, rays, _ = shade(method, ctx, gather, tracer, n)
            a, b = img[pick], ref[pick]
            print(f"  {spp:>4}  {label:<18}{100 * relative_rmse(a, b):>9.3f}%{100 * mean_relative_error(a, b):>9.3f}%"
                  f"{100 * (a.mean() / b.mean() - 1):>+9.3f}%{rays / len(pick):>10.0f}{ex_rays / max(rays, 1):>9.1f}×")


def default(name, args):
    """Today's default (lightcuts, spp 1) against anti-aliased candidates at the --default spps,
    whole image: lightcuts' pixel rule with the shared pixel cut (lightcuts.h; each --share
    depth), without it, and mdlc."""
    scene, lights, tracer, key = setup(name, args)
    n = scene.camera.width * scene.camera.height
    spps = [int(s) for s in args.default.split(",")]
    candidates = [("lightcuts", 1, {}), ("lightcuts", 1, {"error_rule": "pixel"})]
    for s in spps:
        candidates += [("lightcuts", s, {"error_rule": "pixel", "share_cut": True, "share_depth": int(d)})
                       for d in args.share.split(",")]
        candidates += [("lightcuts", s, {"error_rule": "pixel", "share_cut": False})]
        if args.default_mdlc:
            candidates += [("mdlc", s, {})]
    if args.default_cluster:  # the cheap ways to share work among samples, with Walter's rules
        candidates += [(m, s, {"error_rule": "cluster", "mdlc_error_rule": "cluster"})
                       for s in spps for m in ("lightcuts", "mdlc")]
    print(f"\n[{name}] anti-aliasing default: camera rays + shading of the whole image ({n} pixels), "
          f"medians of {args.repeats} alternating runs; error on {args.pixels} pixels against exhaustive at the same spp")
    print(f"  {'method':<10}{'spp':>4}  {'rule':<16}{'seconds':>9}{'gather':>8}{'× today':>9}{'× px 1':>8}"
          f"{'rel RMSE':>10}{'mean rel':>10}{'img mean':>10}{'rays/px':>10}")
    times = {i: [] for i in range(len(candidates))}
    gather_times = {i: [] for i in range(len(candidates))}
    results = {}
    for _ in range(args.repeats):
        for i, (method, spp, extra) in enumerate(candidates):
            settings = mc.RenderSettings(spp=spp, seed=args.seed, **extra)
            ctx = make_context(scene, lights, settings)
            REGISTRY["lightcuts"].prepare(ctx)
            t0 = time.perf_counter()
            lit, gather, pick = samples(scene, tracer, spp, args)
            gather_times[i].append(time.perf_counter() - t0)
            img, rays, _ = shade(method, ctx, lit, tracer, n)
            times[i].append(time.perf_counter() - t0)
            results[i] = (img, rays, gather, pick, len(np.unique(lit.pixel)))
    today, pixel1 = np.median(times[0]), np.median(times[1])
    for i, (method, spp, extra) in enumerate(candidates):
        img, rays, gather, pick, lit_pixels = results[i]
        ref, _ = reference(scene, lights, tracer, gather, key, spp, args)
        a, b = img[pick], ref[pick]
        if method == "mdlc":
            rule = extra.get("mdlc_error_rule", "pixel")
        else:
            rule = extra.get("error_rule", "cluster")
            if rule == "pixel" and spp > 1:
                shared = mc.RenderSettings(spp=spp, **extra)
                rule += f" share d{extra['share_depth']}" if shared.shares_cut() else " own cuts"
        t = np.median(times[i])
        print(f"  {method:<10}{spp:>4}  {rule:<16}{t:>9.3f}{np.median(gather_times[i]):>8.3f}{t / today:>8.2f}×"
              f"{t / pixel1:>7.2f}×{100 * relative_rmse(a, b):>9.3f}%{100 * mean_relative_error(a, b):>9.3f}%"
              f"{100 * (a.mean() / b.mean() - 1):>+9.3f}%{rays / lit_pixels:>10.0f}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenes", default="cornell,local")
    p.add_argument("--spp", default="1,4,16,64")
    p.add_argument("--pixels", type=int, default=96, help="pixels of the exhaustive reference")
    p.add_argument("--cornell-lights", type=int, default=20000)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--default", default="4,16", help="mdlc spps against today's default ('' for none)")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--default-cluster", type=int, default=1, help="also lightcuts and mdlc with Walter's rules")
    p.add_argument("--default-mdlc", type=int, default=1, help="also mdlc's pixel rule")
    p.add_argument("--share", default="-1",
                   help="share_depth of the shared pixel cut's candidates (-1: auto, lightcuts.h)")
    p.add_argument("--skip", default="", help="comma list of: sweep, default")
    args = p.parse_args()
    print(f"bench_mdlc: {' '.join(sys.argv[1:]) or '(defaults)'}")
    for name in args.scenes.split(","):
        if "sweep" not in args.skip:
            sweep(name, args)
        if "default" not in args.skip and args.default:
            default(name, args)


if __name__ == "__main__":
    main()
