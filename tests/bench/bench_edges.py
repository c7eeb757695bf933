"""Edge sampling against one sample per pixel and uniform filter samples (issue 13: anti-aliasing
by default at ≤ 2× the time of the one-sample render).

    python3 build.py bench edges [--scenes cornell,local] [--repeats 3] [--reference-spp 16]

Scenes (tests/scenes.py): `cornell` — the Cornell box's area light (10k samples) with 20k VPLs,
256², the default scene's make-up; `local` — 4,096 small point lights over a 40 m floor among 49
objects, 10k VPLs, 320×240 (hard shadows). Lightcuts at the defaults, 2 threads, Blackman–Harris
1.5 px (Blender's default filter). Modes, interleaved and repeated (the median shade time): the
pixel centres (edge_spp 0), edge samples (edge_spp 9, the add-on's default), uniform 4 spp. The
error is against a uniform --reference-spp render of the same lights (cached in build/bench),
on the pixels of sharp edges (3×3 neighbourhood of the reference spanning > 1.5× in luminance)
and on the rest: the mean absolute luminance difference over the reference's mean there.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
for p in (str(ROOT), str(ROOT / "tests")):
    if p not in sys.path:
        sys.path.insert(0, p)

import manyl_core as mc  # noqa: E402
from scenes import cornell_box, local_lights  # noqa: E402
from stats import edge_error, sharp_edges  # noqa: E402

CACHE = ROOT / "build" / "bench"
MODES = {"centres": dict(edge_spp=0), "edge samples 9": dict(edge_spp=9), "uniform 4 spp": dict(spp=4)}


def scene_of(name):
    if name == "cornell":
        return cornell_box(256, 256, light="area"), dict(light_budget=10000, vpls=20000)
    return local_lights(320, 240), dict(vpls=10000)


def settings(extra, **kw):
    return mc.RenderSettings(method="lightcuts", threads=2, pixel_filter="blackman_harris", filter_width=1.5,
                             error_pixels=0, **extra, **kw)


def reference(name, scene, extra, spp):
    path = CACHE / f"edges_reference_{name}_{spp}.npy"
    if path.exists():
        return np.load(path)
    img = mc.render(scene, settings(extra, spp=spp)).passes["Combined"][..., :3]
    CACHE.mkdir(parents=True, exist_ok=True)
    np.save(path, img)
    return img


def errors(img, ref):
    edges, rest = sharp_edges(ref)
    return edge_error(img, ref, edges), edge_error(img, ref, rest), int(edges.sum())


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenes", default="cornell,local")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--reference-spp", type=int, default=16)
    args = p.parse_args(argv)
    for name in args.scenes.split(","):
        scene, extra = scene_of(name)
        ref = reference(name, scene, extra, args.reference_spp)
        times = {m: [] for m in MODES}
        out = {}
        for _ in range(args.repeats):
            for mode, kw in MODES.items():
                o = mc.render(scene, settings(extra, **kw))
                times[mode].append(o.stats["times_s"]["shade"])
                out[mode] = o
        base = statistics.median(times["centres"])
        print(f"\n[{name}] {scene.camera.width}×{scene.camera.height}, {out['centres'].stats['lights']:,} lights; "
              f"reference: uniform {args.reference_spp} spp; shade time: median of {args.repeats}")
        print(f"  {'mode':<16} {'shade s':>8} {'× centres':>10} {'samples/px':>11} {'edge err':>9} {'rest err':>9}")
        for mode, o in out.items():
            e_edge, e_rest, n_edge = errors(o.passes["Combined"][..., :3], ref)
            es = o.stats["edge_sampling"]
            spp = es["samples_per_pixel"] if isinstance(es, dict) else float(o.stats["spp"])
            t = statistics.median(times[mode])
            print(f"  {mode:<16} {t:8.2f} {t / base:9.2f}× {spp:11.2f} {100 * e_edge:8.2f}% {100 * e_rest:8.2f}%")
        print(f"  ({n_edge:,} edge pixels in the reference; edge samples on "
              f"{100 * out['edge samples 9'].stats['edge_sampling']['fraction']:.1f} % of the pixels)")


if __name__ == "__main__":
    main()
