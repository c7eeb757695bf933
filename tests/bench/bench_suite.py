"""The shipped benchmark: run time against error for every method and for Cycles, per scene.

    python3 build.py bench suite [--quick] [--scenes cornell_box many_lights ...] [--out DIR]
                                 [--resolution N] [--repeats N]

For each scene of blend_scenes/ (default: the Cornell box with area light + indirect light, the
2,200-light scene, the HDRI-lit and the emissive-mesh scenes, and the glossy scene when it
exists) it renders two references —

- **exhaustive**: every light of the same light set (the methods' own error), at each sample
  count a run uses;
- **cycles**: a converged Cycles render from the same bpy module, pixel centres, the scene's
  diffuse bounces (the physical answer, which includes our bias: light budget, VPLs, clamp); for
  runs with several samples per pixel (mdlc spp > 1), one with the scene's film filter, as their
  samples are spread by it —

then sweeps lightcuts' threshold (and error rule, where the core has a choice), mdlc's samples
per pixel, MRCS's rows/columns, the light budget, the thread count, and Cycles' samples with and
without its denoiser. Runs are interleaved over `--repeats` rounds and timed by their median
(wall time of export + render; Cycles' includes its own scene sync). Each run is measured
against both references: relative RMSE, mean relative error, the fraction of pixels over 2 %
and FLIP (the `flip-evaluator` package, HDR mode).

Exhaustive references too slow for the whole image (lights × gather points over
MAX_EXHAUSTIVE_WORK) are rendered on a seeded subset of 8×8 blocks (reference
`exhaustive-subset`); references are cached in build/bench/cache, keyed by a hash of what they
depend on (`--no-cache` renders them again). Every timed run starts cold (reuse.forget()), in
tiles of a quarter of the image side so that every thread has work at these small sizes.
Several scenes run as one process each, one after another, writing DIR/<scene>/; then the
merged report (`--merge DIR/<scene> ...` redoes it from their rows.json).

Writes DIR/results.csv (columns CSV_COLUMNS), DIR/error_vs_time_<scene>.png (log-log, one
line per method), DIR/cut_vs_lights.png and DIR/time_vs_threads.png, DIR/table.md and
DIR/equal_time.txt, and prints the table. `--quick` (small images, short sweeps) finishes
within 15 minutes on a 2-core machine.
"""
from __future__ import annotations

import argparse
import csv
import dataclasses
import hashlib
import json
import math
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
for p in (str(ROOT), str(ROOT / "tests")):
    if p not in sys.path:
        sys.path.insert(0, p)

import bpy  # noqa: E402

import blender_render as br  # noqa: E402
import cycles_reference as cr  # noqa: E402
import manyl_core  # noqa: E402
from addon import engine, export  # noqa: E402
from stats import fraction_above, mean_relative_error, relative_rmse  # noqa: E402

CSV_COLUMNS = ("scene", "method", "setting", "threads", "time_s", "shadow_rays", "rel_rmse",
               "mean_rel_err", "frac_over_2pct", "flip", "reference")
#: Light evaluations (lights × gather points) above which an exhaustive reference is rendered
#: on a seeded subset of SUBSET_BLOCK² pixel blocks only (as many as this work allows).
MAX_EXHAUSTIVE_WORK = 3e8   # ~20 s here (~60 s under load)
SUBSET_BLOCK = 8
#: At least this many pixels in a subset; a light set too large for them gets no exhaustive reference.
MIN_SUBSET_PIXELS = 256
#: References cached across runs (Cycles: scene file, resolution, samples, bounces, Blender
#: version; exhaustive: also the settings and the renderer's sources).
CACHE = ROOT / "build" / "bench" / "cache"
DEFAULT_SCENES = ("cornell_box", "many_lights", "hdri_scene", "emissive_scene", "glossy_scene")


@dataclasses.dataclass
class Sweep:
    """What one pass of the suite renders (full or --quick)."""
    resolution: int
    reference_samples: int
    repeats: int
    thresholds: tuple
    mdlc_spp: tuple
    mrcs: tuple
    budgets: tuple
    threads: tuple
    cycles_samples: tuple


FULL = Sweep(resolution=128, reference_samples=4096, repeats=3, thresholds=(0.005, 0.01, 0.02, 0.05),
             mdlc_spp=(1, 4, 16), mrcs=((100, 300), (300, 900), (600, 1800)),
             budgets=(10_000, 100_000, 1_000_000), threads=(1, 2), cycles_samples=(1, 4, 16, 64, 256))
QUICK = Sweep(resolution=48, reference_samples=512, repeats=1, thresholds=(0.01, 0.02, 0.05),
              mdlc_spp=(1, 4), mrcs=((64, 192), (300, 900)), budgets=(2_000, 10_000), threads=(1, 2),
              cycles_samples=(1, 4, 16, 64, 256))


@dataclasses.dataclass
class Run:
    """One configuration: a method with settings, or Cycles with a sample count."""
    method: str
    setting: str
    settings: manyl_core.RenderSettings | None = None   # None: Cycles
    cycles_samples: int = 0
    denoise: bool = False
    times: list = dataclasses.field(default_factory=list)
    shade_times: list = dataclasses.field(default_factory=list)   # the shade stage alone
    image: np.ndarray | None = None
    stats: dict = dataclasses.field(default_factory=dict)

    @property
    def threads(self) -> int:
        return self.settings.worker_threads() if self.settings else 0


def open_scene(name: str, size: int):
    bpy.ops.wm.open_mainfile(filepath=str(ROOT / "blend_scenes" / f"{name}.blend"))
    br.ensure_registered()
    scene = bpy.context.scene
    scene.render.resolution_x = scene.render.resolution_y = size
    scene.render.resolution_percentage = 100
    # Centre samples against Cycles' centre-sampled references (cycles_reference.py): these
    # benches measure the methods' error and time; anti-aliasing is bench_edges'.
    cr.centres_only(scene)
    # A scene that never set Indirect Light is measured direct-only, as before indirect became
    # the default (issue 12), so that the suite's numbers stay comparable across versions.
    if not scene.manyl.is_property_set("indirect"):
        scene.manyl.indirect = False
    return scene


def render_ours(scene, settings) -> tuple[np.ndarray, dict, float]:
    """(Combined RGB, stats, seconds for export + render) through the add-on's exporter. Every
    run starts cold: without reuse.forget() a run would take the previous run's lights and light
    tree (manyl_core/python/manyl_core/reuse.py keeps the last scene's), so that all but the first of
    the thresholds, mdlc and MRCS runs were timed without light generation and tree building."""
    manyl_core.reuse.forget()
    t0 = time.perf_counter()
    core_scene = export.export_scene(bpy.context.evaluated_depsgraph_get())
    out = manyl_core.render(core_scene, settings)
    seconds = time.perf_counter() - t0
    return np.asarray(out.passes["Combined"], np.float64)[..., :3].copy(), out.stats, seconds


def render_cycles(scene, samples: int, bounces: int, denoise: bool) -> tuple[np.ndarray, float]:
    t0 = time.perf_counter()
    image = cr.render_cycles(scene, samples, max_bounces=bounces, denoise=denoise)
    return image, time.perf_counter() - t0


def flip(image, reference) -> float:
    """Mean FLIP (HDR) of `image` against `reference`."""
    import flip_evaluator
    ref = np.ascontiguousarray(np.maximum(reference, 0.0), np.float32)
    test = np.ascontiguousarray(np.maximum(image, 0.0), np.float32)
    _, mean, _ = flip_evaluator.evaluate(ref, test, "HDR", inputsRGB=False, applyMagma=False)
    return float(mean)


def scene_runs(base: manyl_core.RenderSettings, sweep: Sweep) -> list[Run]:
    """Every configuration of one scene, in the order they alternate."""
    def with_(**kw):
        return dataclasses.replace(base, **kw)

    runs = [Run("exhaustive", "default", with_(method="exhaustive"))]
    rules = ("pixel", "cluster") if hasattr(base, "error_rule") else (None,)
    for rule in rules:
        for t in sweep.thresholds:
            extra = {"error_rule": rule} if rule else {}
            label = f"threshold={t:g}" + (f" rule={rule}" if rule else "")
            runs.append(Run("lightcuts", label, with_(method="lightcuts", threshold=t, **extra)))
    for spp in sweep.mdlc_spp:
        runs.append(Run("mdlc", f"spp={spp}", with_(method="mdlc", spp=spp)))
    for rows, columns in sweep.mrcs:
        runs.append(Run("mrcs", f"rows={rows} columns={columns}", with_(method="mrcs", rows=rows, columns=columns)))
    for budget in sweep.budgets:
        if budget != base.light_budget:
            runs.append(Run("lightcuts", f"budget={budget}", with_(method="lightcuts", light_budget=budget)))
    for threads in sweep.threads:
        runs.append(Run("lightcuts", f"threads={threads}", with_(method="lightcuts", threads=threads)))
    for samples in sweep.cycles_samples:
        for denoise in (False, True):
            runs.append(Run("cycles", f"samples={samples}" + (" denoised" if denoise else ""),
                            cycles_samples=samples, denoise=denoise))
    return runs


def measure(run: Run, reference: np.ndarray, name: str, blocks: list | None = None) -> dict:
    image = run.image if blocks is None else mosaic(run.image, blocks)
    return {"method": run.method, "setting": run.setting, "threads": run.threads,
            "time_s": statistics.median(run.times),
            "shadow_rays": int(run.stats.get("shadow_rays", 0)),
            "rel_rmse": relative_rmse(image, reference), "mean_rel_err": mean_relative_error(image, reference),
            "frac_over_2pct": fraction_above(image, reference, 0.02), "flip": flip(image, reference),
            "reference": name}


def bench_scene(name: str, sweep: Sweep, resolution: int) -> list[dict]:
    scene = open_scene(name, resolution)
    base = engine.render_settings(scene.manyl, 0)
    # Tiles of a quarter of the image side: at the suite's small sizes a scene's 64-px tile is the
    # whole image, one tile for one thread, so the methods ran on one core while Cycles used all
    # (a 1080p render has hundreds of 64-px tiles). 16 tiles give every thread work.
    base = dataclasses.replace(base, tile_size=max(8, min(base.tile_size, resolution // 4)))
    bounces = scene.manyl.bounces if scene.manyl.indirect else 0
    t0 = time.perf_counter()
    key = digest(name, resolution, sweep.reference_samples, bounces, bpy.app.version_string,
                 files=[ROOT / "blend_scenes" / f"{name}.blend", ROOT / "tests" / "cycles_reference.py"])
    cycles_ref, cached = cached_image(f"cycles-{name}-{resolution}-{sweep.reference_samples}-{key}", lambda: (
        cr.render_cycles(scene, sweep.reference_samples, max_bounces=bounces)))
    print(f"{name}: {resolution}² in {base.tile_size}-px tiles — Cycles reference {sweep.reference_samples} samples, {bounces} bounces, "
          f"{time.perf_counter() - t0:.1f} s" + (" (cached)" if cached else ""), flush=True)
    scene = open_scene(name, resolution)
    runs = scene_runs(base, sweep)
    # Runs with several camera samples per pixel (mdlc spp > 1) spread them by the scene's Cycles
    # film filter (Blackman-Harris 1.5 px by default; gather.py): their physical answer is a
    # converged Cycles render with that filter, not the pixel-centre one.
    filtered_ref = cycles_ref
    if any(r.settings is not None and r.settings.spp > 1 for r in runs):
        film = (scene.cycles.pixel_filter_type, float(scene.cycles.filter_width))
        t0 = time.perf_counter()
        fkey = digest(name, resolution, sweep.reference_samples, bounces, film, bpy.app.version_string,
                      files=[ROOT / "blend_scenes" / f"{name}.blend", ROOT / "tests" / "cycles_reference.py"])
        filtered_ref, cached = cached_image(f"cycles-{name}-{resolution}-{sweep.reference_samples}-{fkey}", lambda: (
            cr.render_cycles(scene, sweep.reference_samples, max_bounces=bounces, pixel_filter=film)))
        print(f"{name}: Cycles reference with the film's {film[0]} {film[1]:g} px filter (for spp > 1), "
              f"{time.perf_counter() - t0:.1f} s" + (" (cached)" if cached else ""), flush=True)
        scene = open_scene(name, resolution)
    for _ in range(sweep.repeats):   # interleaved: every configuration once per round
        for run in runs:
            if run.settings is None:
                image, seconds = render_cycles(open_scene(name, resolution), run.cycles_samples, bounces,
                                               run.denoise)
                scene = open_scene(name, resolution)
            else:
                image, run.stats, seconds = render_ours(scene, run.settings)
                run.shade_times.append(run.stats["times_s"]["shade"])
            run.times.append(seconds)
            run.image = image
    # The exhaustive reference of each light set and sample count that a run used: the whole
    # image, or a seeded subset of pixel blocks where the whole image is too slow.
    exhaustive = {}
    for run in runs:
        if run.settings is None:
            continue
        key = (run.settings.light_budget, run.settings.spp)
        if key in exhaustive:
            continue
        done = next((r for r in runs if r.method == "exhaustive" and
                     (r.settings.light_budget, r.settings.spp) == key), None)
        if done is not None:
            exhaustive[key] = Reference(done.image)
            continue
        exhaustive[key] = exhaustive_reference(name, scene, resolution, run)
    threads = [r for r in runs if r.setting.startswith("threads=")]
    if len(threads) >= 2:
        shade = [(r.threads, statistics.median(r.shade_times), r.stats["times_s"].get("shade_rays", 0.0))
                 for r in threads]
        parts = ", ".join(f"{n} thread{'s' * (n > 1)} {t:.3f} s (in embreex {e:.3f} thread-s)" for n, t, e in shade)
        print(f"{name}: lightcuts shade stage (median of {sweep.repeats}) {parts}; {shade[0][0]} → {shade[-1][0]} threads: "
              f"{shade[0][1] / max(shade[-1][1], 1e-9):.2f}× faster", flush=True)
    rows = []
    for run in runs:
        extra = {"lights": run.stats["lights"]} if "lights" in run.stats else {}
        cut = run.stats.get(run.method, {})   # the method's own stats: lightcuts' and mdlc's cut size
        if isinstance(cut, dict) and "average_cut_size" in cut:
            extra["average_cut_size"] = cut["average_cut_size"]
        physical = filtered_ref if run.settings is not None and run.settings.spp > 1 else cycles_ref
        rows.append({"scene": name, **measure(run, physical, "cycles"), **extra})
        ref = exhaustive.get((run.settings.light_budget, run.settings.spp)) if run.settings else None
        if ref is not None and run.method != "exhaustive":
            rows.append({"scene": name, **measure(run, ref.image, ref.name, ref.blocks), **extra})
    return rows


@dataclasses.dataclass
class Reference:
    """An exhaustive reference: the whole image, or (blocks) the mosaic of a pixel subset."""
    image: np.ndarray
    blocks: list | None = None   # [(x0, y0, x1, y1)] of the subset, in the mosaic's order

    @property
    def name(self) -> str:
        return "exhaustive" if self.blocks is None else "exhaustive-subset"


def mosaic(image: np.ndarray, blocks: list) -> np.ndarray:
    """The blocks (x0, y0, x1, y1) of `image` (row 0 at the bottom) side by side."""
    return np.concatenate([image[y0:y1, x0:x1] for x0, y0, x1, y1 in blocks], axis=1)


def subset_blocks(resolution: int, count: int, seed: int) -> list:
    """`count` distinct SUBSET_BLOCK² blocks of the resolution² image, seeded, in reading order."""
    n = resolution // SUBSET_BLOCK
    pick = np.sort(np.random.default_rng(seed).choice(n * n, size=min(count, n * n), replace=False))
    return [(int(i % n) * SUBSET_BLOCK, int(i // n) * SUBSET_BLOCK,
             int(i % n + 1) * SUBSET_BLOCK, int(i // n + 1) * SUBSET_BLOCK) for i in pick]


def exhaustive_reference(name: str, scene, resolution: int, run: Run) -> Reference | None:
    """Exhaustive on the light set and samples of `run` (cached on disk): the whole image when
    lights × gather points ≤ MAX_EXHAUSTIVE_WORK, else the seeded pixel blocks that work allows."""
    settings = dataclasses.replace(run.settings, method="exhaustive", threads=0)
    lights, gathers = run.stats.get("lights", 0), run.stats.get("gather_points", 0)
    per_pixel = lights * gathers / max(resolution * resolution, 1)
    blocks = None
    if lights * gathers > MAX_EXHAUSTIVE_WORK:
        count = int(MAX_EXHAUSTIVE_WORK / max(per_pixel, 1e-9)) // SUBSET_BLOCK ** 2
        if count * SUBSET_BLOCK ** 2 < MIN_SUBSET_PIXELS:
            print(f"{name}: no exhaustive reference for {run.setting} ({lights:,} lights × {gathers:,} gather "
                  f"points; even {MIN_SUBSET_PIXELS} pixels are too slow here); Cycles only", flush=True)
            return None
        blocks = subset_blocks(resolution, count, settings.seed)
    key = digest(name, resolution, repr(settings), blocks, files=[ROOT / "blend_scenes" / f"{name}.blend",
                 *sorted(p for p in (ROOT / "manyl_core" / "src").rglob("*") if p.is_file()),
                 *sorted((ROOT / "manyl_core" / "python" / "manyl_core").glob("*.py")),
                 *sorted((ROOT / "addon").glob("*.py"))])
    t0 = time.perf_counter()

    def render():
        if blocks is None:
            return render_ours(scene, settings)[0]
        core_scene = export.export_scene(bpy.context.evaluated_depsgraph_get())
        return np.concatenate([np.asarray(manyl_core.render(core_scene, settings, region=b).passes["Combined"],
                                          np.float64)[..., :3] for b in blocks], axis=1)
    image, cached = cached_image(f"exhaustive-{name}-{resolution}-{key}", render)
    if blocks is not None:
        print(f"{name}: exhaustive reference for {run.setting} on a seeded subset of {len(blocks)} "
              f"{SUBSET_BLOCK}×{SUBSET_BLOCK} blocks ({len(blocks) * SUBSET_BLOCK ** 2:,} of {resolution ** 2:,} "
              f"pixels; {lights:,} lights × {gathers:,} gather points is too slow for the whole image), "
              f"{time.perf_counter() - t0:.1f} s" + (" (cached)" if cached else ""), flush=True)
    return Reference(image, blocks)


def digest(*parts, files=()) -> str:
    """A short hash of `parts` and the contents of `files`: the key of a cached reference."""
    h = hashlib.sha1(repr(parts).encode())
    for f in files:
        h.update(str(f.relative_to(ROOT)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def cached_image(stem: str, render) -> tuple[np.ndarray, bool]:
    """(image, True) from CACHE/stem.npy, else (render(), False) saved there (unless --no-cache)."""
    path = CACHE / f"{stem}.npy"
    if USE_CACHE and path.exists():
        return np.load(path), True
    image = np.asarray(render(), np.float64)
    if USE_CACHE:
        CACHE.mkdir(parents=True, exist_ok=True)
        np.save(path, image)
    return image, False


USE_CACHE = True


def write_csv(rows: list[dict], path: Path) -> None:
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=CSV_COLUMNS, extrasaction="ignore")
        w.writeheader()
        for row in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})


def plot(rows: list[dict], out: Path) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    written = []
    for scene in sorted({r["scene"] for r in rows}):
        fig, ax = plt.subplots(figsize=(6, 4.2))
        mine = [r for r in rows if r["scene"] == scene and r["reference"] == "cycles"]
        lines = {}
        for r in mine:
            family = r["method"]
            if r["method"] == "lightcuts" and not r["setting"].startswith("threshold"):
                continue   # budgets and threads have plots of their own
            if r["method"] == "cycles":
                family = "cycles (denoised)" if "denoised" in r["setting"] else "cycles"
            if "rule=" in r["setting"]:
                family += f" ({r['setting'].split('rule=')[1]} rule)"
            lines.setdefault(family, []).append((sweep_value(r["setting"]), r["time_s"], max(r["rel_rmse"], 1e-6)))
        for family, points in sorted(lines.items()):
            points.sort()   # along the sweep (samples, threshold, rows), not by time
            ax.loglog([p[1] for p in points], [p[2] for p in points], marker="o", label=family,
                      linestyle="--" if family.startswith("cycles") else "-")
        for axis in (ax.xaxis, ax.yaxis):
            axis.set_major_locator(matplotlib.ticker.LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
            axis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}"))
            axis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("time (s), median of the interleaved rounds")
        ax.set_ylabel("relative RMSE vs converged Cycles")
        ax.set_title(f"{scene}: error against time")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        path = out / f"error_vs_time_{scene}.png"
        fig.tight_layout()
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)
    # Cut size against light count, and time against threads (lightcuts).
    for kind, key, xlabel, ylabel, name, title in (
            ("budget", "lights", "point lights (light budget 10k / 100k / 1M)", "average cut size", "cut_vs_lights.png",
             "lightcuts at 2 %: cut size against light count"),
            ("threads", "threads", "threads", "time (s), export + render", "time_vs_threads.png",
             "lightcuts at 2 %: time against threads")):
        fig, ax = plt.subplots(figsize=(6, 4.2))
        ax.set_title(title)
        for scene in sorted({r["scene"] for r in rows}):
            pts = []
            for r in rows:
                if r["scene"] != scene or r["method"] != "lightcuts" or r["reference"] != "cycles":
                    continue
                if kind == "budget" and "average_cut_size" in r and "lights" in r and (
                        r["setting"].startswith("budget") or r["setting"] == "threshold=0.02"
                        or r["setting"] == "threshold=0.02 rule=cluster"):   # the budgets' own rule
                    pts.append((r["lights"], r["average_cut_size"]))
                elif kind == "threads" and r["setting"].startswith("threads"):
                    pts.append((r["threads"], r["time_s"]))
            if pts:
                pts.sort()
                ax.plot(*zip(*pts), marker="o", label=scene)
        if kind == "budget":
            ax.set_xscale("log")
        else:
            ax.set_ylim(bottom=0)
            ax.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out / name, dpi=90)
        plt.close(fig)
        written.append(out / name)
    return written


def sweep_value(setting: str) -> float:
    """The swept number of a setting ("samples=64 denoised" → 64, "threshold=0.02 rule=pixel" →
    0.02), so that a method's line joins its runs in sweep order."""
    try:
        return float(setting.split()[0].split("=")[1])
    except (IndexError, ValueError):
        return 0.0


def print_table(rows: list[dict]) -> None:
    print(f"{'scene':<15} {'method':<10} {'setting':<26} {'thr':>3} {'time s':>8} {'rays':>10} "
          f"{'relRMSE':>8} {'meanrel':>8} {'>2%':>6} {'FLIP':>6}  reference")
    for r in rows:
        print(f"{r['scene']:<15} {r['method']:<10} {r['setting']:<26} {r['threads']:>3} {r['time_s']:>8.3f} "
              f"{r['shadow_rays']:>10,} {100 * r['rel_rmse']:>7.2f}% {100 * r['mean_rel_err']:>7.2f}% "
              f"{100 * r['frac_over_2pct']:>5.1f}% {r['flip']:>6.3f}  {r['reference']}")


METHODS = ("lightcuts", "mdlc", "mrcs", "exhaustive")


def frontier(rows: list[dict], scene: str, method: str) -> list[tuple]:
    """(time_s, rel_rmse vs Cycles, setting) of every distinct run of `method` on `scene`
    (every setting a user can choose: thresholds, rules, samples, rows, budgets). Left out: the
    threads runs and a budget that does not change the light set (the scene has fewer lights),
    which repeat the default configuration — taking the fastest of repeats would pick noise."""
    mine = [r for r in rows if r["scene"] == scene and r["method"] == method and r["reference"] == "cycles"]
    swept = {r.get("lights") for r in mine if not r["setting"].startswith(("budget=", "threads="))}
    return sorted((r["time_s"], r["rel_rmse"], r["setting"]) for r in mine
                  if not r["setting"].startswith("threads=")
                  and not (r["setting"].startswith("budget=") and r.get("lights") in swept))


def error_at(points: list[tuple], t: float):
    """The best error among runs that took ≤ t (None: every run is slower)."""
    done = [p for p in points if p[0] <= t]
    return min(done, key=lambda p: p[1]) if done else None


def time_for(points: list[tuple], e: float):
    """The fastest run whose error is ≤ e (None: no run reaches it)."""
    good = [p for p in points if p[1] <= e]
    return min(good) if good else None


def equal_time_summary(rows: list[dict]) -> list[str]:
    """Per scene and Cycles sample count (with and without its denoiser), said plainly: at
    Cycles' time, the error each method reaches (its best run that took no longer), and the
    time each method needs for Cycles' error (its fastest run that is as accurate). Runs, not
    interpolation: every number is a measured run, named by its setting."""
    lines = []
    for scene in sorted({r["scene"] for r in rows}):
        cycles = sorted(((r["time_s"], r["rel_rmse"], r["setting"]) for r in rows if r["scene"] == scene
                         and r["method"] == "cycles" and r["reference"] == "cycles"),
                        key=lambda c: ("denoised" in c[2], int(c[2].split()[0].split("=")[1])))
        for t, e, setting in cycles:
            parts = []
            for method in METHODS:
                pts = frontier(rows, scene, method)
                if not pts:
                    continue
                at, need = error_at(pts, t), time_for(pts, e)
                first = (f"{100 * at[1]:.2f} % ({at[2]})" if at else
                         f"none as fast (fastest {pts[0][0]:.2f} s)")
                best = min(pts, key=lambda p: p[1])
                ratio = (f"{t / need[0]:.2g}× faster" if need and t >= need[0] else
                         f"{need[0] / t:.2g}× slower" if need else "")
                second = (f"{need[0]:.2f} s ({need[2]}, {ratio})" if need else
                          f"never (best {100 * best[1]:.2f} % at {best[0]:.2f} s)")
                parts.append(f"{method}: at that time {first}; for that error {second}")
            lines.append(f"equal time  {scene}: Cycles {setting} takes {t:.2f} s for {100 * e:.2f} %  |  "
                         + "  |  ".join(parts))
    for line in lines:
        print(line)
    return lines


def markdown_table(rows: list[dict]) -> str:
    """Per scene: each method's most efficient run (least time × error², against Cycles), its
    time and relative RMSE against Cycles (against exhaustive on the same lights in brackets),
    and Cycles at 16 / 64 / 256 samples (denoised at 64)."""
    def err(r, ref):
        m = [x for x in rows if x["scene"] == r["scene"] and x["method"] == r["method"]
             and x["setting"] == r["setting"] and x["reference"].startswith(ref)]
        if not m:
            return ""
        tag = "" if m[0]["reference"] != "exhaustive-subset" else " subset"
        return f"{100 * m[0]['rel_rmse']:.2g} %{tag}"

    out = ["| scene | " + " | ".join(METHODS) + " | Cycles 16 / 64 / 256 (64 denoised) |",
           "| --- |" + " --- |" * (len(METHODS) + 1)]
    for scene in sorted({r["scene"] for r in rows}):
        cells = []
        for method in METHODS:
            pts = frontier(rows, scene, method)
            if not pts:
                cells.append("")
                continue
            t, e, setting = min(pts, key=lambda p: p[0] * p[1] ** 2)
            r = {"scene": scene, "method": method, "setting": setting}
            exh = err(r, "exhaustive") if method != "exhaustive" else ""
            cells.append(f"{setting}: {t:.2f} s, {100 * e:.2g} %" + (f" ({exh})" if exh else ""))
        cyc = {r["setting"]: r for r in rows if r["scene"] == scene and r["method"] == "cycles"}
        c = [cyc.get(k) for k in ("samples=16", "samples=64", "samples=256", "samples=64 denoised")]
        cells.append(" / ".join(f"{r['time_s']:.2f} s {100 * r['rel_rmse']:.2g} %" if r else "–" for r in c[:3])
                     + (f" ({c[3]['time_s']:.2f} s {100 * c[3]['rel_rmse']:.2g} %)" if c[3] else ""))
        out.append(f"| {scene} | " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="small images and short sweeps (≤ 15 min here)")
    ap.add_argument("--scenes", nargs="+", help=f"scene names in blend_scenes/ (default: {', '.join(DEFAULT_SCENES)})")
    ap.add_argument("--out", default=str(ROOT / "build" / "bench" / "suite"), help="folder for results.csv and plots")
    ap.add_argument("--resolution", type=int, help="width = height in pixels (default 128; --quick 48)")
    ap.add_argument("--repeats", type=int, help="interleaved rounds; times are medians (default 3; --quick 1)")
    ap.add_argument("--no-cache", action="store_true", help=f"render the references again (cache: {CACHE})")
    ap.add_argument("--merge", nargs="+", metavar="DIR", help="only merge the rows.json of these runs into --out")
    args, passed = ap.parse_args(argv), list(sys.argv[1:] if argv is None else argv)
    global USE_CACHE
    USE_CACHE = not args.no_cache
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.merge:
        return report([row for d in args.merge for row in json.loads((Path(d) / "rows.json").read_text())], out)
    sweep = QUICK if args.quick else FULL
    if args.repeats:
        sweep = dataclasses.replace(sweep, repeats=args.repeats)
    resolution = args.resolution or sweep.resolution
    names = args.scenes or [n for n in DEFAULT_SCENES if (ROOT / "blend_scenes" / f"{n}.blend").exists()]
    missing = [n for n in names if not (ROOT / "blend_scenes" / f"{n}.blend").exists()]
    if missing:
        sys.exit(f"bench suite: no blend_scenes/{missing[0]}.blend")
    t0 = time.perf_counter()
    if len(names) > 1:
        # One process per scene, one after another (a fresh bpy and memory for each; a long run
        # keeps every scene it finished), each writing DIR/<scene>/; then the merged report.
        keep = strip_options(passed, ("--scenes", "--out", "--merge"))
        for name in names:
            print(f"=== {name} ({time.perf_counter() - t0:.0f} s)", flush=True)
            done = subprocess.run([sys.executable, __file__, *keep, "--scenes", name, "--out", str(out / name)])
            if done.returncode != 0:
                print(f"bench suite: {name} failed (exit {done.returncode}); the others are reported", flush=True)
        dirs = [out / n for n in names if (out / n / "rows.json").exists()]
        return report([row for d in dirs for row in json.loads((d / "rows.json").read_text())], out, t0)
    rows = bench_scene(names[0], sweep, resolution)
    (out / "rows.json").write_text(json.dumps(rows, default=float))
    return report(rows, out, t0)


def strip_options(argv: list[str], names: tuple) -> list[str]:
    """argv without the options `names` and their values."""
    kept, skip = [], False
    for a in argv:
        if a.startswith("--"):
            skip = a.split("=")[0] in names
            if skip and "=" in a:
                skip = False
                continue
        if not skip:
            kept.append(a)
    return kept


def report(rows: list[dict], out: Path, t0: float | None = None) -> int:
    """results.csv, the table, the equal-time summary and the plots of `rows` in `out`."""
    write_csv(rows, out / "results.csv")
    print_table(rows)
    (out / "equal_time.txt").write_text("\n".join(equal_time_summary(rows)) + "\n")
    table = markdown_table(rows)
    (out / "table.md").write_text(table)
    print(table)
    plots = plot(rows, out)
    took = f" ({time.perf_counter() - t0:.0f} s)" if t0 is not None else ""
    print(f"wrote {out / 'results.csv'} and {len(plots)} plots in {out}{took}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
