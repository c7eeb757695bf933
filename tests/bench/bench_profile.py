"""Where a render's time goes (issue 16, "time where it belongs"): `blend_scenes/many_lights.blend`
(2,000 coloured points + 200 spots) exported through the add-on, rendered by the core with
lightcuts, direct light, on `--threads` threads; per stage (the render's own `times_s`), and
inside the shade stage the visibility protocol's parts (render.drive timed around each call):
the method's `fill_rays` (the C++ refinement: bounds, light evaluations, heaps), embreex, the
Python wrapper around it, `submit`. Best of `--repeats` runs; the first run's light generation
is reported (later ones reuse the lights).

    python3 build.py bench profile [--resolution 128] [--threads 1] [--repeats 3] [--method lightcuts]
"""
from __future__ import annotations

import argparse
import importlib
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

import bpy  # noqa: E402

import manyl_core as mc  # noqa: E402
from drive_timing import TIMED_KEYS, timed_drive  # noqa: E402

R = importlib.import_module("manyl_core.render")
DRIVE = R.drive   # the loop each run wraps (timed_drive), never a previous run's wrapper
PARTS = ("fill_rays", "visibility", "embree", "submit")


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--resolution", type=int, default=128)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--method", default="lightcuts")
    a = p.parse_args()
    bpy.ops.wm.open_mainfile(filepath=str(ROOT / "blend_scenes" / "many_lights.blend"))
    import addon
    if not hasattr(bpy.types.Scene, "manyl"):
        addon.register()
    from addon import export
    scene = bpy.context.scene
    scene.render.resolution_x = scene.render.resolution_y = a.resolution
    scene.render.resolution_percentage = 100
    t0 = time.perf_counter()
    core = export.export_scene(bpy.context.evaluated_depsgraph_get())
    t_export = time.perf_counter() - t0
    # The error check (error_pixels) is off: its exhaustive rays would run through the same drive.
    settings = mc.RenderSettings(method=a.method, indirect=False, threads=a.threads, error_pixels=0)
    runs = []
    for _ in range(a.repeats):
        parts = dict.fromkeys(TIMED_KEYS, 0.0)
        R.drive = timed_drive(parts, DRIVE)
        renderer = R.Renderer(core, settings)
        t0 = time.perf_counter()
        out = renderer.run()
        wall = time.perf_counter() - t0
        runs.append((wall, out.stats, parts))
    first = runs[0][1]["times_s"]
    wall, stats, parts = min(runs, key=lambda r: r[0])
    t = stats["times_s"]
    print(f"many_lights.blend {a.resolution}², {stats['lights']:,} lights, {a.method}, {a.threads} thread(s), "
          f"best of {a.repeats}: {wall:.3f} s ({stats['shadow_rays']:,} shadow rays)")
    print(f"  export {t_export:.3f} s; lights {first.get('lights', 0):.3f} s (first run); " +
          ", ".join(f"{k} {v:.3f} s" for k, v in t.items() if k not in ("lights", "shade_rays", "shade_other")))
    drive = parts["drive"]
    wrapper = parts["visibility"] - parts["embree"]
    print(f"  shade stage {t['shade']:.3f} s; inside the tiles' visibility protocol ({drive:.3f} thread-s, "
          f"{int(parts['batches']):,} batches of {parts['rays'] / max(parts['batches'], 1):,.0f} rays):")
    for name, value in (("fill_rays (C++ refinement)", parts["fill_rays"]), ("embreex (shadow rays)", parts["embree"]),
                        ("Python around embreex", wrapper), ("submit (C++)", parts["submit"])):
        print(f"    {name:32s} {value:7.3f} s  {100 * value / drive:5.1f} %")
    print(f"    {'the rest of drive (Python loop)':32s} {drive - parts['fill_rays'] - parts['visibility'] - parts['submit']:7.3f} s")
    print(f"  in Embree (camera and shadow rays, times_s.shade_rays): {100 * t['shade_rays'] / (t['shade'] * a.threads):.1f} % "
          f"of the shade stage's thread-time" + ("" if a.threads == 1 else
                                                 "; with several threads the protocol's parts overlap (read them at --threads 1)"))

    batch_cost(core)


def batch_cost(core, n: int = 1 << 18) -> None:
    """embreex's cost a ray against the batch size: n random occlusion rays in the scene's box
    (a third of its diagonal long), traced in batches of each size, best of 3."""
    from manyl_core.tracer import Tracer
    tracer = Tracer(core.vertices, core.triangles)
    rng = np.random.default_rng(0)
    lo, hi = core.vertices.min(axis=0), core.vertices.max(axis=0)
    o = (lo + rng.random((n, 3)) * (hi - lo)).astype(np.float32)
    d = rng.normal(size=(n, 3)).astype(np.float32)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    tm = np.full(n, np.linalg.norm(hi - lo) / 3, np.float32)
    costs = []
    for b in (500, 2000, 8000, 65536, n):
        best = 1e9
        for _ in range(3):
            t0 = time.perf_counter()
            for i in range(0, n, b):
                tracer.visible(o[i:i + b], d[i:i + b], tm[i:i + b])
            best = min(best, time.perf_counter() - t0)
        costs.append(f"{b:,}: {best / n * 1e9:.0f} ns")
    print("  embreex a ray by batch size (Tracer.visible, random rays): " + ", ".join(costs))


if __name__ == "__main__":
    main()
