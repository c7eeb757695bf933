"""Headless render through the add-on's engine in the `bpy` module: the same code path as
Blender's Render button. `python3 build.py render [SCENE.blend] [options]` runs this.

Writes a multilayer EXR (every pass) and a PNG preview beside it (the scene's colour
management applied, as Blender would save it), prints the time and the statistics, and with
--stats writes them as JSON.
"""
from __future__ import annotations

import argparse
import json
import re
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_SCENE = ROOT / "blend_scenes" / "cornell_box.blend"
METHODS = {"auto": "AUTO", "exhaustive": "EXHAUSTIVE", "lightcuts": "LIGHTCUTS", "mdlc": "MDLC",
           "mrcs": "MRCS"}


def parse_args(argv):
    p = argparse.ArgumentParser(prog="build.py render", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scene", nargs="?", default=str(DEFAULT_SCENE), help="the .blend to render")
    p.add_argument("-o", "--output", help="EXR path (default out/<scene>.exr)")
    p.add_argument("--method", choices=sorted(METHODS), help="many-light method (default: the scene's)")
    p.add_argument("--resolution", help="WxH in pixels (default: the scene's)")
    p.add_argument("--stats", help="also write the statistics as JSON here")
    p.add_argument("--threshold", type=float, help="lightcuts error threshold, a fraction (0.02 = 2 %%)")
    p.add_argument("--max-cut", type=int, help="lightcuts largest cut")
    p.add_argument("--error-rule", choices=("pixel", "cluster"),
                   help="lightcuts stop test: every cluster's error (Walter 2005, the default) or the pixel's total")
    p.add_argument("--mdlc-error-rule", choices=("pixel", "cluster"),
                   help="mdlc stop test: the pixel's total error (the default) or every pair's (Walter 2006)")
    p.add_argument("--rows", type=int, help="MRCS sampled rows")
    p.add_argument("--columns", type=int, help="MRCS clusters")
    p.add_argument("--lights", type=int, help="light budget: point lights for area/emissive/world/sun")
    p.add_argument("--indirect", action=argparse.BooleanOptionalAction, default=None,
                   help="instant-radiosity indirect light")
    p.add_argument("--vpls", type=int, help="VPL count")
    p.add_argument("--bounces", type=int, help="indirect bounces (default: the scene's, else its Cycles diffuse bounces)")
    p.add_argument("--clamp", type=float, help="bound on cos/d² of VPLs (0 = off; default: the scene's, else "
                                               "derived from the VPL footprint)")
    p.add_argument("--spp", type=int, help="camera samples per pixel; given, it is every pixel's (--spp 1: "
                                           "the pixel centre alone, no edge samples)")
    p.add_argument("--edge-spp", type=int, help="with --spp 1 (the default): camera samples of a pixel on "
                                                "an edge (0 = off; default: the scene's, else 9)")
    p.add_argument("--edge-budget", type=float, help="edge samples' cost at most this × the centres' (0 = no "
                                                     "limit; default: the scene's, else 1)")
    p.add_argument("--seed", type=int, help="random seed")
    p.add_argument("--threads", type=int,
                   help="tiles rendered at once (default: the scene's render threads; auto = every core)")
    p.add_argument("--dask", metavar="SCHEDULER",
                   help="render the frame's bands on this Dask scheduler's workers (addon/distributed.py)")
    p.add_argument("--bands", type=int, default=8, help="with --dask: bands of rows, one task each")
    return p.parse_args(argv)


def checked(props, name: str, value, flag: str, scale: float = 1.0):
    """`value` × scale for the property `name`, or exit with a message when it is outside the
    property's range (Blender would clamp it silently)."""
    rna = props.bl_rna.properties[name]
    lo, hi = getattr(rna, "hard_min", None), getattr(rna, "hard_max", None)
    v = value * scale if scale != 1.0 else value  # an IntProperty keeps an int
    if lo is not None and hi is not None and not (lo <= v <= hi):
        integer = isinstance(value, int)
        if integer:  # Blender's IntProperty is 32-bit: name the top too, beyond it is refused
            allowed = f"{lo} … {hi}" if v > hi or hi < 2**31 - 1 else f"at least {lo}"
        else:
            allowed = f"at least {lo / scale:g}" if hi >= 3e38 else f"{lo / scale:g} … {hi / scale:g}"
        hint = " (a fraction: 0.02 means 2 %; the panel shows percent)" if flag == "--threshold" else ""
        shown = f"{value}" if integer else f"{value:g}"
        sys.exit(f"{flag} {shown} is out of range{hint}: it must be {allowed}")
    return v


def apply_settings(scene, args) -> None:
    props = scene.manyl
    if args.method:
        props.method = METHODS[args.method]
    if args.error_rule:
        props.error_rule = args.error_rule.upper()
    if args.mdlc_error_rule:
        props.mdlc_error_rule = args.mdlc_error_rule.upper()
    if args.threshold is not None:
        props.threshold = checked(props, "threshold", args.threshold, "--threshold", scale=100.0)
    for flag, name in (("max_cut", "max_cut"), ("rows", "rows"), ("columns", "columns"),
                       ("lights", "light_budget"), ("indirect", "indirect"), ("vpls", "vpls"),
                       ("bounces", "bounces"), ("clamp", "clamp"), ("spp", "spp"), ("edge_spp", "edge_spp"),
                       ("edge_budget", "edge_budget"),
                       ("seed", "seed")):
        value = getattr(args, flag)
        if value is None:
            continue
        if not isinstance(value, bool):
            value = checked(props, name, value, "--" + flag.replace("_", "-"))
        setattr(props, name, value)
    if args.spp is not None and args.edge_spp is None:
        props.edge_spp = 0   # --spp N: N samples at every pixel, as before edge samples existed
    if not props.indirect and (args.vpls is not None or args.bounces is not None):
        flags = " and ".join(f for f, v in (("--vpls", args.vpls), ("--bounces", args.bounces)) if v is not None)
        print(f"warning: {flags} has no effect: indirect light is off in this scene (add --indirect)",
              file=sys.stderr)
    if args.threads is not None:
        if not 1 <= args.threads <= 1024:
            sys.exit(f"--threads {args.threads} is out of range: it must be 1 … 1024 (Blender's limit)")
        scene.render.threads_mode = "FIXED"
        scene.render.threads = args.threads
    if args.resolution:
        try:
            w, h = (int(v) for v in args.resolution.lower().split("x"))
        except ValueError:
            sys.exit(f"--resolution must look like 320x240, got {args.resolution!r}")
        if min(w, h) < 4:
            sys.exit(f"--resolution {args.resolution}: each side must be at least 4 pixels (Blender's minimum)")
        scene.render.resolution_x, scene.render.resolution_y = w, h
        scene.render.resolution_percentage = 100


def save_preview(scene, png_path: Path) -> None:
    import bpy

    settings = scene.render.image_settings
    saved = (settings.media_type, settings.file_format) if hasattr(settings, "media_type") else (None, settings.file_format)
    if hasattr(settings, "media_type"):
        settings.media_type = "IMAGE"
    settings.file_format = "PNG"
    try:
        bpy.data.images["Render Result"].save_render(str(png_path), scene=scene)
    finally:
        if saved[0] is not None:
            settings.media_type = saved[0]
        settings.file_format = saved[1]


def set_multilayer_exr(scene) -> None:
    settings = scene.render.image_settings
    if hasattr(settings, "media_type"):  # 5.0: media type first (docs/BLENDER_NOTES.md)
        settings.media_type = "MULTI_LAYER_IMAGE"
    settings.file_format = "OPEN_EXR_MULTILAYER"
    settings.color_depth = "32"


class Progress:
    """Blender's status lines (bpy.app.handlers.render_stats, what the status bar shows) as
    progress on the terminal: the stage, the tiles done and an estimate of the time left. On a
    terminal one line is rewritten; otherwise (a log, CI) a line is printed per stage and per
    tenth of the tiles."""

    TILE = re.compile(r"tile (\d+)/(\d+)")

    def __init__(self, stream=None):
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty()
        self.t0 = time.perf_counter()
        self.first_tile = None
        self.last = ""
        self.printed_tenth = -1

    def __call__(self, text, *_):
        text = str(text).removeprefix("Many Lights | ")
        now = time.perf_counter()
        m = self.TILE.search(text)
        line = f"[{now - self.t0:6.1f} s] {text}"
        if m:
            done, total = int(m.group(1)), int(m.group(2))
            if self.first_tile is None:
                self.first_tile = (now, done)
            t_first, d_first = self.first_tile
            if done > d_first:
                left = (now - t_first) / (done - d_first) * (total - done)
                line += f" | {100 * done / total:3.0f} % | ETA {left:5.1f} s"
            if not self.tty:
                tenth = 10 * done // total
                if tenth == self.printed_tenth:
                    return
                self.printed_tenth = tenth
        elif text == self.last:
            return
        self.last = text
        if self.tty:
            self.stream.write("\r\x1b[K" + line[:200])
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def close(self):
        if self.tty and self.last:
            self.stream.write("\n")
            self.stream.flush()


def summary(stats: dict) -> str:
    """The statistics a person reads after a render (the whole record is `--stats` JSON)."""
    lines = []
    kinds = ", ".join(f"{n:,} {k}" for k, n in (stats.get("lights_per_kind") or {}).items() if n)
    lines.append(f"method {stats.get('method', '?')}: {stats.get('lights', 0):,} point lights ({kinds or 'none'})"
                 + (f", {stats['vpl'].get('vpls', 0):,} of them VPLs" if stats.get("vpl") else ""))
    per = stats.get("shadow_rays_per_gather_point", 0.0)
    line = (f"{stats.get('gather_points', 0):,} gather points, {stats.get('shadow_rays', 0):,} shadow rays "
            f"({per:.1f} per gather point)")
    cut = next((v["average_cut_size"] for v in stats.values() if isinstance(v, dict) and "average_cut_size" in v), None)
    if cut is not None:
        line += f", average cut {cut:.1f}"
    lines.append(line)
    edge = stats.get("edge_sampling")
    if isinstance(edge, dict):
        lines.append(f"edge samples: {edge['edge_pixels']:,} pixels ({100 * edge['fraction']:.1f} %) got up to "
                     f"{edge['edge_spp']} filter samples, {edge['samples_per_pixel']:.2f} a pixel on average")
    times = stats.get("times_s") or {}
    if times:
        lines.append("time: " + ", ".join(f"{k} {v:.2f} s" for k, v in times.items()))
    measured = stats.get("measured_error")
    if isinstance(measured, dict) and measured.get("pixels"):
        lines.append(f"measured error on {measured['pixels']} pixels against exhaustive: mean "
                     f"{100 * measured.get('mean_rel_err', 0):.2f} %, rel. RMSE {100 * measured.get('rel_rmse', 0):.2f} %")
    if stats.get("error_warning"):
        lines.append(f"warning: {stats['error_warning']}")
    if stats.get("clamped_energy_removed"):
        lines.append(f"clamp: {stats.get('clamped_evaluations', 0):,} light evaluations clamped "
                     f"(clamped_energy_removed {stats['clamped_energy_removed']:.3g} in --stats)")
    for name, value in stats.items():   # a method's own notes (e.g. MRCS lowering its rows)
        if isinstance(value, dict) and isinstance(value.get("note"), str):
            lines.append(f"{name}: {value['note']}")
    for key, label in (("skipped", "skipped"), ("unsupported", "not rendered"), ("light_notes", "note")):
        items = stats.get(key) or []
        for item in items[:5]:
            lines.append(f"{label}: {item}")
        if len(items) > 5:
            lines.append(f"{label}: … and {len(items) - 5} more (see --stats)")
    return "\n".join(lines)


def output_paths(scene_path: Path, output: str | None) -> tuple[Path, Path]:
    """(EXR, PNG preview beside it) for `-o`, or exit with a message: the EXR must end in .exr
    (`-o x.png` wrote the preview over the EXR), must not be the scene itself, and its folder
    must be a folder (made when missing)."""
    out = Path(output) if output else ROOT / "out" / (scene_path.stem + ".exr")
    if out.suffix.lower() != ".exr":
        sys.exit(f"error: -o {out} must name an .exr file (the multilayer EXR; the PNG preview is "
                 f"written beside it as {out.with_suffix('.png').name if out.suffix else out.name + '.png'})")
    if out.resolve() == scene_path.resolve() or out.with_suffix(".png").resolve() == scene_path.resolve():
        sys.exit(f"error: -o {out} would overwrite the scene {scene_path}")
    if out.is_dir():
        sys.exit(f"error: -o {out} is a folder; name the .exr file")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        sys.exit(f"error: -o {out}: {next(p for p in [out.parent, *out.parent.parents] if p.is_file())} "
                 f"is a file, not a folder")
    except OSError as error:
        sys.exit(f"error: -o {out}: cannot make its folder ({error.strerror})")
    return out, out.with_suffix(".png")


def check_memory(scene) -> None:
    """Refuse up front a request that cannot fit in memory (manyl_core.memory)."""
    from manyl_core.memory import MemoryBudgetError, check_request

    r, props = scene.render, scene.manyl
    scale = r.resolution_percentage / 100.0
    w, h = int(r.resolution_x * scale), int(r.resolution_y * scale)
    vpls = props.vpls if props.indirect else 0
    lights = props.light_budget + sum(1 for ob in scene.objects if ob.type == "LIGHT") + vpls
    try:
        check_request(w, h, props.spp, lights, props.method.lower(), props.rows,
                      f", {vpls:,} of them VPLs" if vpls else "")
    except MemoryBudgetError as error:
        sys.exit(f"error: {error}")


def open_scene(bpy, scene_path: Path) -> None:
    """Open the .blend, or exit with one line when it is not one (truncated, another format)."""
    try:
        bpy.ops.wm.open_mainfile(filepath=str(scene_path))
    except RuntimeError as error:
        reason = str(error).strip().splitlines()[-1] if str(error).strip() else "unreadable"
        reason = reason.split("failed: ", 1)[-1].removeprefix("Error: ")  # Blender's prefixes
        sys.exit(f"error: cannot open {scene_path} as a .blend file (truncated or not a .blend?): {reason}")


def main(argv=None) -> int:
    args = parse_args(sys.argv[1:] if argv is None else argv)
    scene_path = Path(args.scene)
    if not scene_path.exists():
        print(f"error: scene {scene_path} does not exist", file=sys.stderr)
        return 2
    if scene_path.is_dir():
        print(f"error: scene {scene_path} is a folder, not a .blend file", file=sys.stderr)
        return 2
    out, png = output_paths(scene_path, args.output)

    import bpy
    import addon

    if not hasattr(bpy.types.Scene, "manyl"):   # before the file: it names our engine
        addon.register()
    open_scene(bpy, scene_path)
    scene = bpy.context.scene
    scene.render.engine = "MANYLIGHTS"
    apply_settings(scene, args)
    check_memory(scene)
    set_multilayer_exr(scene)
    scene.render.filepath = str(out)
    scene.render.use_file_extension = False

    from addon import engine

    engine.LAST_STATS.clear()
    renderer, client = engine.RENDERER, None
    if args.dask:  # the same render, its bands on the cluster's workers
        from addon import distributed
        if args.bands < 1:
            sys.exit(f"--bands {args.bands} is out of range: it must be at least 1")
        client = distributed.connect(args.dask)
        engine.RENDERER = distributed.ClusterRenderer(
            client, str(scene_path.resolve()),
            distributed.worker_flags(sys.argv[1:] if argv is None else argv, args.scene), args.bands)
    progress = Progress()
    bpy.app.handlers.render_stats.append(progress)
    t0 = time.perf_counter()
    try:
        bpy.ops.render.render(write_still=True)
    except RuntimeError as error:  # the engine's error_set; its message is in LAST_STATS
        engine.LAST_STATS.setdefault("error", str(error))
    finally:
        engine.RENDERER = renderer
        if client is not None:
            client.close()
        bpy.app.handlers.render_stats.remove(progress)
        progress.close()
    elapsed = time.perf_counter() - t0

    stats = dict(engine.LAST_STATS)
    stats["wall_time_s"] = elapsed
    if "error" in stats:
        print(f"render failed: {stats['error']}", file=sys.stderr)
        return 1
    save_preview(scene, png)
    print(f"rendered {scene_path.name} in {elapsed:.2f} s → {out} (+ {png.name})")
    print(summary(stats))
    if args.stats:
        Path(args.stats).write_text(json.dumps(stats, indent=2, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
