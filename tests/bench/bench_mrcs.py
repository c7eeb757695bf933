"""Benchmark of matrix row-column sampling (Hašan 2007) against the exhaustive oracle.

    python3 build.py bench mrcs [--size 512] [--lights 100000] [--rows 300] [--columns 900]
                                [--clamp 100] [--repeats 3] [--exhaustive-pixels 2000]
                                [--slices auto|1|N]
    python3 build.py bench mrcs --scene local [--repeats 3] [--slices auto,1]

`--scene local` (issue 13, target 5): tests/scenes.py local_lights(160, 120) — 4,096 small
coloured point lights over a 40 m floor among 49 objects, direct light — against the exhaustive
method on every gather point, timed in the same run (medians of --exhaustive-repeats), MRCS per
--slices value (auto = the default rule, methods.choose_slices) for seeds 0..--repeats-1: relative
RMSE, mean relative error, image mean, time and the ratio to exhaustive's, then the medians.

The Cornell box (tests/scenes.py) lit by ~100k point lights: its area light's samples and
one-bounce VPLs, half each, from the engine's light generation (cornell_lights.py). MRCS renders the
whole image; the exhaustive method renders a seeded random subset of pixels and its time is
extrapolated per pixel to the whole image. Errors are measured on that subset. Timings are
medians over --repeats runs made in the same process, so their ratio is measured under the same
machine load.

The default clamp (cos/d² ≤ 100 m⁻², i.e. a light's geometric term is bounded as if it were no
closer than 10 cm, the box being 55 cm wide) is the usual VPL clamp (docs/DESIGN.md, "VPL
singularity"): both methods render the same clamped light set, and the printout says how much
light the clamp removes. Without it the wall lights' 1/d² spikes along the box's edges dominate
the error of any method that samples lights (run with --clamp 0 to see it).
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
for p in (str(ROOT), str(ROOT / "tests"), str(ROOT / "tests" / "bench")):
    if p not in sys.path:
        sys.path.insert(0, p)

from blend_scenes import cornell_data as cb  # noqa: E402
from manyl_core import RenderSettings, _core  # noqa: E402
from manyl_core.gather import gather_points  # noqa: E402
from cornell_lights import cornell_lights  # noqa: E402
from manyl_core.lights import LightArrays  # noqa: E402
from manyl_core.render import Renderer, core_gather, drive, make_materials  # noqa: E402
from manyl_core.tracer import Tracer  # noqa: E402
from scenes import cornell_box  # noqa: E402
from stats import fraction_above, luminance, mean_relative_error, relative_rmse  # noqa: E402

def shading_options(scene, settings) -> _core.ShadingOptions:
    """The options Renderer.run uses (render.py), for the exhaustive subset below."""
    options = _core.ShadingOptions()
    options.clamp = settings.clamp if settings.clamp is not None else 0.0  # no VPL footprint here: off
    options.far = float(1e4 * scene.extent + 1e4)
    return options


def exhaustive_subset(scene, lights: LightArrays, settings, pixels: np.ndarray):
    """Direct and indirect radiance (len(pixels)×3 each) of `pixels`, one camera ray each, by
    the exhaustive method, the seconds of shading, and the gather points shaded."""
    tracer = Tracer(scene.vertices, scene.triangles)
    buffer = gather_points(scene, tracer, pixels=pixels)
    hit = np.flatnonzero(buffer.hit)
    sub = buffer.subset(hit)
    core_lights, materials = lights.to_core(), make_materials(scene)
    t0 = time.perf_counter()
    client = _core.Exhaustive(core_lights, core_gather(sub), materials, shading_options(scene, settings))
    drive(client, tracer.visible)
    seconds = time.perf_counter() - t0
    direct, indirect = np.zeros((len(pixels), 3)), np.zeros((len(pixels), 3))
    direct[hit], indirect[hit] = client.direct, client.indirect
    removed = client.clamped_energy_removed / max(float(np.sum(luminance(direct + indirect))), 1e-300)
    return (direct, indirect), seconds, len(hit), removed


def run_mrcs(scene, lights, settings):
    """One whole-image MRCS render: (direct, indirect) per pixel (W·H×3 each), shading
    seconds, statistics."""
    out = Renderer(scene, settings, extra_lights=lights).run()
    passes = tuple(out.passes[p].reshape(-1, 3).astype(np.float64) for p in ("Direct", "Indirect"))
    return passes, out.stats["times_s"]["shade"], out.stats


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=512, help="image width = height in pixels")
    ap.add_argument("--lights", type=int, default=100000, help="area-light samples + VPLs, half each")
    ap.add_argument("--rows", type=int, default=300)
    ap.add_argument("--columns", type=int, default=900)
    ap.add_argument("--clamp", type=float, default=100.0, help="geometric-term clamp, 1/m² (0 = off)")
    ap.add_argument("--repeats", type=int, default=3, help="MRCS runs (seeds 0..n-1)")
    ap.add_argument("--exhaustive-repeats", type=int, default=3)
    ap.add_argument("--exhaustive-pixels", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=0, help="seed of the lights and the pixel subset")
    ap.add_argument("--scene", choices=("cornell", "local"), default="cornell")
    ap.add_argument("--slices", default=None,
                    help="MRCS slicing: auto (the default rule), 1 (one image-wide clustering) or a count; "
                         "comma-separated for several (local: default auto,1; cornell: auto)")
    args = ap.parse_args(argv)
    if args.scene == "local":
        return local_main(args)

    # The lights are made once, from the lit box; both methods render them on the unlit box, so
    # that every MRCS seed renders the exhaustive reference's light set.
    lights = cornell_lights(cornell_box(args.size, args.size, light="area"), args.lights, args.seed, args.clamp)
    scene = cornell_box(args.size, args.size, light=None)
    direct = lights.select(lights.indirect == 0)
    expected = np.pi * np.asarray(cb.LIGHT_RADIANCE) * cb.LIGHT_SIZE[0] * cb.LIGHT_SIZE[1]
    print(f"Cornell box {args.size}×{args.size}, {len(lights)} lights: {len(direct)} area-light samples "
          f"(power {direct.power().astype(np.float64).sum(0).round(4)} W, area light {expected.round(4)} W) "
          f"+ {len(lights) - len(direct)} one-bounce VPLs (cornell_lights.py)")
    print(f"rows {args.rows}, columns {args.columns}, slices {args.slices or 'auto'}, clamp {args.clamp} (cos/d² bound of oriented "
          f"lights, 1/m², the same for both methods); "
          f"{args.repeats} MRCS runs, {args.exhaustive_repeats} exhaustive runs")

    rng = np.random.default_rng(args.seed)
    pixels = np.sort(rng.choice(args.size * args.size, args.exhaustive_pixels, replace=False))
    ex_settings = RenderSettings(indirect=False, method="exhaustive", clamp=args.clamp)
    ex_times = []
    for _ in range(args.exhaustive_repeats):
        reference, seconds, ex_points, removed = exhaustive_subset(scene, lights, ex_settings, pixels)
        ex_times.append(seconds)
    print(f"the clamp removes {100 * removed:.2f} % of the exhaustive subset's luminance "
          f"(both methods render the clamped light set)")

    runs = []
    for seed in range(args.repeats):
        settings = RenderSettings(indirect=False, method="mrcs", rows=args.rows, columns=args.columns,
                                  clamp=args.clamp, seed=seed, mrcs_slices=slice_count(args.slices or "auto"))
        (direct, indirect), seconds, stats = run_mrcs(scene, lights, settings)
        image, ref = direct[pixels] + indirect[pixels], reference[0] + reference[1]
        runs.append({"seconds": seconds, "stats": stats, "rmse": relative_rmse(image, ref),
                     "mre": mean_relative_error(image, ref), "above": fraction_above(image, ref, 0.02),
                     "rmse_direct": relative_rmse(direct[pixels], reference[0]),
                     "rmse_indirect": relative_rmse(indirect[pixels], reference[1])})
    report(args, runs, ex_times, ex_points)
    return 0


def slice_count(text: str) -> int:
    """RenderSettings.mrcs_slices of a --slices value: 'auto' is 0."""
    return 0 if text == "auto" else int(text)


def local_main(args) -> int:
    """MRCS against exhaustive on the local-lights scene, every gather point (module docstring)."""
    from manyl_core.methods import REGISTRY, MethodContext
    from scenes import local_lights
    from stats import mean_relative_error as mre
    from manyl_core.lights import generate_lights
    scene = local_lights(160, 120)
    tracer = Tracer(scene.vertices, scene.triangles)
    lights, _ = generate_lights(scene, RenderSettings(), tracer)
    full = gather_points(scene, tracer)
    gather = full.subset(np.flatnonzero(full.hit))
    core = core_gather(gather)

    def shade(settings):
        options = shading_options(scene, settings)
        ctx = MethodContext(lights=lights, core_lights=lights.to_core(), materials=make_materials(scene),
                            options=options, settings=settings, glossy=False,
                            image_size=(scene.camera.width, scene.camera.height))
        method = REGISTRY[settings.method]
        t0 = time.perf_counter()
        client = method.client_for(ctx, gather, core)
        drive(client, tracer.visible)
        seconds = time.perf_counter() - t0
        method.finish(ctx, client)
        return np.asarray(client.direct, np.float64) + np.asarray(client.indirect, np.float64), seconds, ctx.stats

    print(f"local_lights 160×120: {len(lights)} lights ({int(np.sum(lights.kind == 0))} point lights, the rest "
          f"the world), {len(gather)} gather points, direct light; rows {args.rows}, columns {args.columns}")
    ex_times = []
    for _ in range(args.exhaustive_repeats):
        ref, seconds, _ = shade(RenderSettings(indirect=False, method="exhaustive", clamp=None))
        ex_times.append(seconds)
    ex = statistics.median(ex_times)
    print(f"exhaustive: median {ex:.2f} s of {[round(t, 2) for t in ex_times]}")
    print("  slices   seed  rel RMSE  mean rel  image mean  seconds  vs exhaustive  (chosen slices)")
    for spec in (args.slices or "auto,1").split(","):
        runs = []
        for seed in range(args.repeats):
            s = RenderSettings(indirect=False, method="mrcs", rows=args.rows, columns=args.columns, clamp=None,
                               seed=seed, mrcs_slices=slice_count(spec))
            img, seconds, stats = shade(s)
            r = {"rmse": relative_rmse(img, ref), "mre": mre(img[:, None], ref[:, None]),
                 "bias": float(luminance(img).mean() / luminance(ref).mean() - 1.0), "s": seconds}
            runs.append(r)
            print(f"  {spec:>6s}  {seed:5d}  {100 * r['rmse']:6.2f} %  {100 * r['mre']:6.2f} %  "
                  f"{100 * r['bias']:+7.2f} %  {seconds:7.2f}  {ex / seconds:6.2f}× faster  "
                  f"({stats['mrcs']['slices']}; {stats['mrcs'].get('slices_auto', {}).get('reason', '')})")
        med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
        print(f"  {spec:>6s} median {100 * med['rmse']:6.2f} %  {100 * med['mre']:6.2f} %  {100 * med['bias']:+7.2f} %  "
              f"{med['s']:7.2f}  {ex / med['s']:6.2f}× faster")
    return 0


def report(args, runs, ex_times, ex_points) -> None:
    full_points = runs[0]["stats"]["gather_points"]
    ex_median = statistics.median(ex_times)
    ex_full = ex_median * full_points / ex_points
    mrcs_median = statistics.median(r["seconds"] for r in runs)
    print(f"\nexhaustive: {ex_points} of {full_points} gather points (seeded random pixel subset), "
          f"median {ex_median:.2f} s of {[round(t, 2) for t in ex_times]}; extrapolated per "
          f"gather point to the whole image: {ex_full:.1f} s")
    print(f"MRCS shading (rows + clustering + columns): median {mrcs_median:.2f} s of "
          f"{[round(r['seconds'], 2) for r in runs]} (whole render with BVH, lights and camera rays: "
          f"median {statistics.median(sum(r['stats']['times_s'].values()) for r in runs):.2f} s)")
    print(f"speed-up vs exhaustive (extrapolated): {ex_full / mrcs_median:.1f}×")
    print("\nerror of Direct + Indirect on the exhaustive subset, per run (seed): relative RMSE / "
          "mean relative error / pixels above 2 % (relative RMSE of the Direct and Indirect passes)")
    for seed, r in enumerate(runs):
        print(f"  seed {seed}: {100 * r['rmse']:.3f} % / {100 * r['mre']:.3f} % / {100 * r['above']:.1f} %"
              f"   (direct {100 * r['rmse_direct']:.3f} %, indirect {100 * r['rmse_indirect']:.3f} %)")
    print(f"  median relative RMSE {100 * statistics.median(r['rmse'] for r in runs):.3f} %, "
          f"worst {100 * max(r['rmse'] for r in runs):.3f} %")
    phases = ("rows", "clustering", "columns")
    split = {p: statistics.median(r["stats"]["mrcs"]["times_s"][p] for r in runs) for p in phases}
    total = sum(split.values())
    m = runs[0]["stats"]["mrcs"]
    print("\nMRCS time split (medians): " + ", ".join(
        f"{p} {split[p]:.2f} s ({100 * split[p] / total:.0f} %)" for p in phases) +
        f"; dominated by {max(split, key=split.get)}")
    print(f"  rays: rows {m['row_rays']:,}, columns {m['column_rays']:,}; clusters {m['clusters']}, "
          f"zero columns {m['zero_columns']}; slices {m['slices']} "
          f"({m.get('slices_auto', {}).get('reason', 'set')})")
    per_light = m["matrix_bytes"] / runs[0]["stats"]["lights"]
    print(f"  reduced matrix (float32 luminance): {m['matrix_bytes'] / 1e6:.1f} MB = {per_light:.0f} B "
          f"per light; at 1M lights {per_light * 1e6 / 1e9:.2f} GB")


if __name__ == "__main__":
    sys.exit(main())
