"""Error you can trust (issue 13): lightcuts' cut rules against exhaustive on two scenes.

    python3 build.py bench error [--scenes local,cornell] [--thresholds 0.02] [--seeds 4]
                                 [--rules pixel,cluster] [--cornell-lights 100000]

Scenes: `local` — tests/scenes.py local_lights (4,096 small coloured point lights 0.3–3 m
above a 40 m floor among 49 boxes and spheres, with the default 10k VPLs, 160×120, exhaustive
on every pixel; `local_direct`: the same, direct light only, the issue's own make-up);
`cornell` — the Cornell box's area light samples + one-bounce VPLs (cornell_lights.py,
128×128, exhaustive on a seeded subset of --cornell-pixels pixels); `principled` — the same box
with Blender's default Principled BSDF (roughness 0.5, specular 0.5) on every surface, so its
VPLs are BSDF VPLs with glossy lobes and its gather points are glossy. Each rule renders the same
gather points with --seeds tree seeds (settings.seed: the light tree's representatives and
the pixel rule's fresh representatives); the printout gives per seed and for the seed mean:
pixels within 2 % of exhaustive, mean relative error, the image mean's difference (bias),
shadow rays per pixel and exhaustive's / the rule's rays. Exhaustive references are cached in
build/bench (keyed by the scene's parameters).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
for p in (str(ROOT), str(ROOT / "tests"), str(ROOT / "tests" / "bench")):
    if p not in sys.path:
        sys.path.insert(0, p)

import manyl_core as mc  # noqa: E402
from manyl_core import Material  # noqa: E402
from cornell_lights import cornell_lights  # noqa: E402
from manyl_core.gather import gather_points  # noqa: E402
from manyl_core.lights import generate_lights  # noqa: E402
from manyl_core.methods import REGISTRY, MethodContext  # noqa: E402
from manyl_core.render import core_gather, drive, make_materials  # noqa: E402
from manyl_core.tracer import Tracer  # noqa: E402
from scenes import cornell_box, local_lights  # noqa: E402
from stats import fraction_above, luminance, mean_relative_error, relative_rmse  # noqa: E402

CACHE = ROOT / "build" / "bench"


def make_context(scene, lights, settings) -> MethodContext:
    options = mc.ShadingOptions()
    options.clamp = settings.clamp if settings.clamp is not None else 0.0  # None: the lights carry no clamp here
    options.far = float(1e4 * scene.extent + 1e4)
    glossy = any(m.metallic > 0 or m.specular_ior_level > 0 for m in scene.materials)
    return MethodContext(lights=lights, core_lights=lights.to_core(), materials=make_materials(scene),
                         options=options, settings=settings, glossy=glossy,
                         image_size=(scene.camera.width, scene.camera.height))


def run(method, ctx, gather, tracer, chunk=4096):
    """Direct + indirect per gather point, shadow rays and seconds (one thread, chunks as tiles)."""
    m = len(gather)
    img, rays, t0 = np.zeros((m, 3)), 0, time.perf_counter()
    for idx in np.array_split(np.arange(m), max(1, m // chunk)):
        sub = gather.subset(idx)
        client = method.client_for(ctx, sub, core_gather(sub))
        drive(client, tracer.visible)
        img[idx] = np.asarray(client.direct) + np.asarray(client.indirect)
        rays += client.shadow_rays
    return img, rays, time.perf_counter() - t0


def setup(name, args):
    """(scene, lights, gather points, tracer, cache key) of a bench scene."""
    if name in ("local", "local_direct"):
        scene = local_lights(160, 120)
        tracer = Tracer(scene.vertices, scene.triangles)
        lights, _ = generate_lights(scene, mc.RenderSettings(indirect=name == "local"), tracer)
        full = gather_points(scene, tracer)
        gather = full.subset(np.flatnonzero(full.hit))
        key = "local_160x120_4096" + ("" if name == "local" else "_direct")
    else:
        scene = cornell_box(128, 128, light="area")
        if name == "principled":  # Blender's default Principled BSDF on every surface: BSDF VPLs
            scene.materials = [Material(m.name, m.base_color, emission=m.emission) for m in scene.materials]
        tracer = Tracer(scene.vertices, scene.triangles)
        lights = cornell_lights(scene, args.cornell_lights, seed=0)
        full = gather_points(scene, tracer)
        hit = np.flatnonzero(full.hit)
        rng = np.random.default_rng(1)
        pick = np.sort(rng.choice(len(hit), size=min(args.cornell_pixels, len(hit)), replace=False))
        gather = full.subset(hit[pick])
        key = f"{name}_128_{args.cornell_lights}_{args.cornell_pixels}"
    return scene, lights, gather, tracer, key


def reference(name, scene, lights, gather, tracer, key):
    path = CACHE / f"exhaustive_{key}.npz"
    if path.exists():
        d = np.load(path)
        return d["img"], int(d["rays"]), float(d["seconds"])
    ctx = make_context(scene, lights, mc.RenderSettings(method="exhaustive"))
    img, rays, seconds = run(REGISTRY["exhaustive"], ctx, gather, tracer, chunk=512)
    CACHE.mkdir(parents=True, exist_ok=True)
    np.savez(path, img=img, rays=rays, seconds=seconds)
    return img, rays, seconds


def metrics(img, ref):
    a, b = img[:, None], ref[:, None]
    return {"within": 1.0 - fraction_above(a, b, 0.02), "mre": mean_relative_error(a, b),
            "rrmse": relative_rmse(img, ref),
            "bias": float(luminance(img).mean() / luminance(ref).mean() - 1.0)}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenes", default="local,cornell")
    p.add_argument("--rules", default="pixel,cluster")
    p.add_argument("--thresholds", default="0.02")
    p.add_argument("--seeds", type=int, default=4)
    p.add_argument("--estimate-depth", type=int, default=None, help="default: RenderSettings'")
    p.add_argument("--error-z", type=float, default=None, help="default: RenderSettings'")
    p.add_argument("--cornell-lights", type=int, default=100_000)
    p.add_argument("--cornell-pixels", type=int, default=1000)
    p.add_argument("--mrcs", default="1:300:900,16:64:600",
                   help="MRCS runs slices:rows:columns on each scene ('' for none; Cornell: all its pixels' tile)")
    args = p.parse_args(argv)
    print(f"bench_error: {' '.join(sys.argv[1:]) or '(defaults)'}")
    for name in args.scenes.split(","):
        scene, lights, gather, tracer, key = setup(name, args)
        ref, ex_rays, ex_s = reference(name, scene, lights, gather, tracer, key)
        ex_rpp = ex_rays / len(gather)
        print(f"\n[{name}] {len(lights)} lights, {len(gather)} gather points; exhaustive "
              f"{ex_rpp:.0f} rays/px, {1e6 * ex_s / len(gather):.0f} µs/px")
        print("  rule     thresh  seed  within2%   mean rel  rel RMSE   img mean   rays/px  ray ratio  µs/px")
        for rule in args.rules.split(","):
            for threshold in map(float, args.thresholds.split(",")):
                rows, imgs = [], []
                for seed in range(args.seeds):
                    extra = {k: v for k, v in (("estimate_depth", args.estimate_depth),
                                               ("error_z", args.error_z)) if v is not None}
                    s = mc.RenderSettings(method="lightcuts", threshold=threshold, seed=seed,
                                          error_rule=rule, **extra)
                    ctx = make_context(scene, lights, s)
                    REGISTRY["lightcuts"].prepare(ctx)
                    img, rays, secs = run(REGISTRY["lightcuts"], ctx, gather, tracer)
                    imgs.append(img)
                    m = metrics(img, ref)
                    rpp = rays / len(gather)
                    rows.append((m, rpp))
                    print(f"  {rule:7s}  {threshold:6.4f}  {seed:4d}  {100 * m['within']:7.2f} %  "
                          f"{100 * m['mre']:7.3f} %  {100 * m['rrmse']:7.3f} %  {100 * m['bias']:+7.3f} %  "
                          f"{rpp:8.1f}  {ex_rpp / rpp:8.1f}×  {1e6 * secs / len(gather):6.1f}")
                mean_img = np.mean(imgs, axis=0)
                mm = metrics(mean_img, ref)
                avg = {k: np.mean([r[0][k] for r in rows]) for k in rows[0][0]}
                rpp = np.mean([r[1] for r in rows])
                print(f"  {rule:7s}  {threshold:6.4f}  mean  {100 * avg['within']:7.2f} %  "
                      f"{100 * avg['mre']:7.3f} %  {100 * avg['rrmse']:7.3f} %  {100 * avg['bias']:+7.3f} %  "
                      f"{rpp:8.1f}  {ex_rpp / rpp:8.1f}×   (image of the {args.seeds}-seed mean: "
                      f"bias {100 * mm['bias']:+.3f} %)")
        if name == "local":  # the Cornell subset is scattered pixels: MRCS's rows need an image
            mrcs_runs(args, name, scene, lights, gather, tracer, ref, ex_rays, ex_s)


def mrcs_runs(args, name, scene, lights, gather, tracer, ref, ex_rays, ex_s):
    """MRCS on the same gather points (the whole set is one image for it), per slices:rows:columns."""
    for spec in filter(None, args.mrcs.split(",")):
        slices, rows, columns = (int(v) for v in spec.split(":"))
        s = mc.RenderSettings(method="mrcs", rows=rows, columns=columns, mrcs_slices=slices)
        ctx = make_context(scene, lights, s)
        img, rays, secs = run(REGISTRY["mrcs"], ctx, gather, tracer, chunk=10 ** 9)
        m = metrics(img, ref)
        print(f"  mrcs {slices:2d} slices × {rows} rows × {columns} columns: within 2 % {100 * m['within']:.2f} %, "
              f"mean rel {100 * m['mre']:.3f} %, rel RMSE {100 * m['rrmse']:.2f} %, image mean {100 * m['bias']:+.3f} %, "
              f"{ex_rays / rays:.1f}× fewer rays, {ex_s / secs:.1f}× less time than exhaustive")


if __name__ == "__main__":
    main()
