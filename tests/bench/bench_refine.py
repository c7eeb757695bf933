"""The refinement alone (issue 16, "time where it belongs"): the C++ side of the visibility
protocol — `fill_rays` (bounds, light evaluations, heaps) and `submit` — timed around each call
of render.drive, Embree and the Python loop left out, on the many-light scene (and others), at
one thread, in CPU time of the thread (time.thread_time: the machine is shared, and wall
time counts the moments another process had the core). With `--baseline DIR` (a manyl_core package copied aside, e.g. main's build) the
two cores run in separate processes, interleaved A B A B …, and the ratio of their medians is
printed, with whether their passes are bit-identical (SHA-256 of every pass) and their shadow
ray counts equal.

    python3 build.py bench refine [--resolution 64] [--repeats 5] [--baseline DIR]
        [--cases many_lights:lightcuts:cluster,...]

DIR is a directory with a `manyl_core` package in it, e.g. before changing the core:
`mkdir -p build/baseline-site && cp -a .venv/lib/python3.11/site-packages/manyl_core build/baseline-site/`.

A case is scene:method:rule (scene: many_lights, many_lights_glossy (its ground and box glossy), cornell, local_lights; method: lightcuts or
mdlc; rule: the method's error rule, cluster or pixel).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_CASES = ("many_lights:lightcuts:cluster", "many_lights:lightcuts:pixel", "many_lights:mdlc:pixel",
                 "many_lights_glossy:lightcuts:cluster", "many_lights_glossy:lightcuts:pixel",
                 "cornell:lightcuts:cluster", "local_lights:lightcuts:cluster")


def make_scene(name: str, resolution: int):
    sys.path[:0] = [str(ROOT), str(ROOT / "tests")]
    from blend_scenes import light_scenes as ls
    if name in ("many_lights", "many_lights_glossy"):
        spec = ls.many_lights_spec(resolution, resolution)
        if name == "many_lights_glossy":  # the ground and box glossy (a specular layer, roughness 0.3)
            from manyl_core import Material
            glossy = Material("glossy", base_color=(0.8, 0.8, 0.8), roughness=0.3)
            spec.meshes = [replace(m, material=glossy) for m in spec.meshes]
        return ls.to_scene(spec)
    if name == "cornell":
        import scenes
        return scenes.cornell_box(resolution, resolution, light="area")
    if name == "local_lights":
        import scenes
        return scenes.local_lights(resolution, resolution * 3 // 4)
    raise SystemExit(f"bench_refine: unknown scene {name!r} (many_lights, many_lights_glossy, cornell, local_lights)")


def worker(case: str, resolution: int) -> dict:
    """One render of `case`: seconds inside fill_rays and submit, shadow rays, pass hashes."""
    import numpy as np
    import manyl_core as mc
    import importlib
    R = importlib.import_module("manyl_core.render")
    scene_name, method, rule = case.split(":")
    scene = make_scene(scene_name, resolution)
    rules = {"error_rule": rule} if method == "lightcuts" else {"mdlc_error_rule": rule}
    settings = mc.RenderSettings(method=method, threads=1, error_pixels=0, **rules)
    from drive_timing import TIMED_KEYS, timed_drive   # after this worker's manyl_core (no bpy)
    parts = dict.fromkeys(TIMED_KEYS, 0.0)
    R.drive = timed_drive(parts, R.drive, clock=time.thread_time)
    renderer = R.Renderer(scene, settings)
    out = renderer.run()
    t = out.stats["times_s"]
    digest = hashlib.sha256()
    for name in sorted(out.passes):
        digest.update(name.encode())
        digest.update(np.ascontiguousarray(out.passes[name]).tobytes())
    return {"core_s": parts["fill_rays"] + parts["submit"], "shade_s": t["shade"], "shade_rays_s": t["shade_rays"],
            "shadow_rays": out.stats["shadow_rays"], "hash": digest.hexdigest()[:16]}


def run_worker(case: str, resolution: int, site: str | None) -> dict:
    env = dict(os.environ)
    if site:
        env["PYTHONPATH"] = site + os.pathsep + env.get("PYTHONPATH", "")
    cmd = [sys.executable, __file__, "--worker", case, "--resolution", str(resolution)]
    res = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if res.returncode != 0:
        raise SystemExit(f"bench_refine: worker failed for {case}:\n{res.stderr}")
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--resolution", type=int, default=64)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--baseline", default=None, help="a directory holding a manyl_core package to compare with")
    p.add_argument("--cases", default=",".join(DEFAULT_CASES))
    p.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    a = p.parse_args()
    if a.worker:
        print(json.dumps(worker(a.worker, a.resolution)))
        return
    cores = [("this", None)] + ([("baseline", str(Path(a.baseline).resolve()))] if a.baseline else [])
    print(f"fill_rays + submit (C++, thread CPU time), 1 thread, {a.resolution}² (local_lights {a.resolution}×{a.resolution * 3 // 4}), "
          f"median of {a.repeats}, cores interleaved")
    for case in a.cases.split(","):
        runs = {name: [] for name, _ in cores}
        for _ in range(a.repeats):
            for name, site in cores:
                runs[name].append(run_worker(case, a.resolution, site))
        line = f"  {case:32s}"
        for name, _ in cores:
            r = runs[name]
            core = statistics.median(x["core_s"] for x in r)
            shade = statistics.median(x["shade_s"] for x in r)
            embree = statistics.median(x["shade_rays_s"] for x in r)
            line += (f" {name}: core {core:6.3f} s, shade {shade:6.3f} s, in Embree {100 * embree / shade:4.1f} %,"
                     f" {r[0]['shadow_rays']:,} rays, {r[0]['hash']};")
        if a.baseline:
            this, base = runs["this"], runs["baseline"]
            ratio = statistics.median(x["core_s"] for x in base) / statistics.median(x["core_s"] for x in this)
            same = this[0]["hash"] == base[0]["hash"] and this[0]["shadow_rays"] == base[0]["shadow_rays"]
            line += f" baseline/this core time {ratio:.2f}×, passes {'bit-identical' if same else 'DIFFER'}"
        print(line, flush=True)


if __name__ == "__main__":
    main()
