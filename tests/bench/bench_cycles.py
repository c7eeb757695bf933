"""Many Lights against Cycles at equal time, on a .blend scene (default: the Cornell box with
its indirect-light settings), both through the bpy module.

    python3 build.py bench cycles [SCENE.blend] [--resolution 128] [--method lightcuts]
                                  [--reference-samples 4096] [--repeats 3]

1. A converged Cycles reference (--reference-samples, the scene's diffuse bounces = our
   --bounces, glossy and transmission off: the light transport Many Lights computes).
2. Many Lights renders the scene (median time of --repeats).
3. Cycles renders it with the sample count that takes the same time (found by timing a short
   render and scaling), then its error is measured the same way.
Errors are relative RMSE against the reference: Many Lights' includes its bias (the clamp,
the light budget's discretisation), Cycles' is Monte Carlo noise.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
for p in (str(ROOT), str(ROOT / "tests")):
    if p not in sys.path:
        sys.path.insert(0, p)

import bpy  # noqa: E402

import blender_render as br  # noqa: E402
import cycles_reference as cr  # noqa: E402
from addon import engine  # noqa: E402
from stats import relative_rmse  # noqa: E402

METHODS = {"auto": "AUTO", "exhaustive": "EXHAUSTIVE", "lightcuts": "LIGHTCUTS", "mdlc": "MDLC", "mrcs": "MRCS"}


def open_scene(path: Path, size: int):
    bpy.ops.wm.open_mainfile(filepath=str(path))
    br.ensure_registered()
    scene = bpy.context.scene
    scene.render.resolution_x = scene.render.resolution_y = size
    scene.render.resolution_percentage = 100
    # Centre samples against Cycles' centre-sampled references (cycles_reference.py): these
    # benches measure the methods' error and time; anti-aliasing is bench_edges'.
    cr.centres_only(scene)
    return scene


def timed(fn):
    t0 = time.perf_counter()
    result = fn()
    return result, time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene", nargs="?", default=str(ROOT / "blend_scenes" / "cornell_box.blend"))
    ap.add_argument("--resolution", type=int, default=128, help="width = height in pixels")
    ap.add_argument("--method", choices=sorted(METHODS), default="lightcuts")
    ap.add_argument("--reference-samples", type=int, default=4096)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)

    scene = open_scene(Path(args.scene), args.resolution)
    props = scene.manyl
    bounces = props.bounces if props.indirect else 0
    print(f"{Path(args.scene).name} at {args.resolution}×{args.resolution}; Many Lights: method {args.method}, "
          f"light budget {props.light_budget}, indirect {props.indirect} ({props.vpls} VPLs, {props.bounces} "
          f"bounces), clamp {props.clamp}; Cycles: {bounces} diffuse bounces")

    reference, t_ref = timed(lambda: cr.render_cycles(scene, args.reference_samples, max_bounces=bounces))
    print(f"Cycles reference: {args.reference_samples} samples in {t_ref:.1f} s")

    scene = open_scene(Path(args.scene), args.resolution)
    scene.manyl.method = METHODS[args.method]
    times, ours = [], None
    for _ in range(args.repeats):
        ours, seconds = timed(lambda: br.render_array(scene, "MANYLIGHTS"))
        times.append(seconds)
    t_ours = statistics.median(times)
    stats = dict(engine.LAST_STATS)
    if "error" in stats:
        sys.exit(f"Many Lights failed: {stats['error']}")

    probe_samples = 16
    _, t_probe = timed(lambda: cr.render_cycles(scene, probe_samples, max_bounces=bounces))
    _, t_zero = timed(lambda: cr.render_cycles(scene, 1, max_bounces=bounces))
    per_sample = max((t_probe - t_zero) / (probe_samples - 1), 1e-6)
    equal = max(1, int(round((t_ours - t_zero) / per_sample)))
    cycles_eq, t_cycles = timed(lambda: cr.render_cycles(scene, equal, max_bounces=bounces))
    e_ours, e_cycles = relative_rmse(ours, reference), relative_rmse(cycles_eq, reference)
    print(f"Many Lights ({stats.get('method')}, {stats.get('lights', 0):,} lights): median {t_ours:.2f} s of "
          f"{[round(t, 2) for t in times]}, relative RMSE vs the reference {100 * e_ours:.2f} %")
    print(f"Cycles at equal time: {equal} samples in {t_cycles:.2f} s, relative RMSE {100 * e_cycles:.2f} %")
    print(f"error ratio Cycles / Many Lights at equal time: {e_cycles / max(e_ours, 1e-12):.2f}×")
    return 0


if __name__ == "__main__":
    sys.exit(main())
