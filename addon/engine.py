"""The Many Lights RenderEngine: export the evaluated scene, render it with manyl_core tile by
tile, write the passes. Always begins and ends a result (docs/BLENDER_NOTES.md: a render that raises
without ending its result crashes Blender when it writes a multilayer EXR)."""
from __future__ import annotations

import os
import time
from pathlib import Path

import bpy
import numpy as np  # before embreex, always in the normal way (see below)


def _load_embreex_apart() -> None:
    """Debian's Blender 3.4 links Embree 3 into its executable, and its exported rtc* functions
    (the same names as Embree 4's, another ABI) would take the place of those of embreex's own
    Embree 4 and crash at the first ray. When such symbols are already in the process, load
    embreex's extension modules with RTLD_DEEPBIND so they bind to their bundled libembree4.
    numpy is imported before, normally: deep-binding numpy's bundled libgfortran mixes two
    allocators and aborts Blender at exit. Builds that keep their Embree hidden (the official
    ones, the bpy module) take the normal path."""
    import ctypes
    import importlib
    import importlib.machinery
    import importlib.util
    import os
    import pkgutil
    import sys

    if "embreex" in sys.modules or not hasattr(os, "RTLD_DEEPBIND"):
        return
    try:
        foreign_embree = hasattr(ctypes.CDLL(None), "rtcOccluded1")
    except OSError:
        return
    if not foreign_embree:
        return
    spec = importlib.util.find_spec("embreex")
    if spec is None or not spec.submodule_search_locations:
        return  # manyl_core's import will say that embreex is missing
    native = [m.name for m in pkgutil.iter_modules(spec.submodule_search_locations, "embreex.")
              if any(Path(loc, m.name.split(".")[-1] + suffix).exists()
                     for loc in spec.submodule_search_locations
                     for suffix in importlib.machinery.EXTENSION_SUFFIXES)]
    flags = sys.getdlopenflags()
    sys.setdlopenflags(flags | os.RTLD_DEEPBIND)
    try:
        for name in native:
            importlib.import_module(name)
    finally:
        sys.setdlopenflags(flags)


_load_embreex_apart()

import manyl_core  # noqa: E402  (after embreex is loaded the right way)
# Every pass the engine writes (the core's list: name → (channels, chan_id, type)), registered
# always, so the compositor's Render Layers node keeps its sockets whatever the method.
from manyl_core.render import PASSES  # noqa: E402
from manyl_core.viewport import STAGES, View, ViewportSession  # noqa: E402

from . import export, viewport  # noqa: E402

METHOD_NAMES = {"AUTO": "auto", "LIGHTCUTS": "lightcuts", "MDLC": "mdlc", "MRCS": "mrcs",
                "EXHAUSTIVE": "exhaustive"}
ERROR_RULE_NAMES = {"PIXEL": "pixel", "CLUSTER": "cluster"}

#: Statistics of the last render in this process (for headless callers and tests).
LAST_STATS: dict = {}
#: What render_frame renders an exported scene with: manyl_core.render, or the same call
#: served by Dask workers, one render region each (addon/distributed.py sets it).
RENDERER = manyl_core.render

#: The frame a 3D view drew last: stage, seconds since its view was set, image size (tests).
VIEWPORT_STATS: dict = {}


def render_threads(render) -> int:
    """Blender's render threads setting (Render Properties ▸ Performance): AUTO is every core."""
    if render.threads_mode == "AUTO":
        return os.cpu_count() or 1
    return max(1, render.threads)


def render_settings(props, threads: int = 0, scene=None) -> manyl_core.RenderSettings:
    """scene.manyl → RenderSettings; `threads` 0 = every core. Bounces and clamp the user never
    set here follow the scene (`scene`): its Cycles diffuse bounces, and the clamp derived from
    the VPLs' spacing; camera samples follow its Cycles pixel filter."""
    bounces = props.bounces
    if scene is not None and not props.is_property_set("bounces"):
        bounces = export.cycles_diffuse_bounces(scene)
    clamp = props.clamp if props.is_property_set("clamp") else None
    # Camera samples are spread by the scene's Cycles pixel filter (gather.py, filter_table).
    pixel_filter, filter_width = export.cycles_pixel_filter(scene) if scene is not None else ("box", 1.0)
    paths = export.cycles_path_bounces(scene) if scene is not None else {}
    return manyl_core.RenderSettings(threads=threads, pixel_filter=pixel_filter, filter_width=filter_width, **paths,
        method=METHOD_NAMES[props.method], threshold=props.threshold / 100.0, max_cut=props.max_cut,
        error_rule=ERROR_RULE_NAMES[props.error_rule], mdlc_error_rule=ERROR_RULE_NAMES[props.mdlc_error_rule],
        share_cut=props.share_cut, rows=props.rows, columns=props.columns,
        light_budget=props.light_budget, indirect=props.indirect, vpls=props.vpls, bounces=bounces, clamp=clamp,
        spp=props.spp, edge_spp=props.edge_spp, edge_contrast=props.edge_contrast,
        edge_budget=props.edge_budget, seed=props.seed)


def write_passes(result, output) -> None:
    layer = result.layers[0]
    for name, image in output.passes.items():
        render_pass = layer.passes.find_by_name(name, "")
        if render_pass is None:
            continue
        flat = np.ascontiguousarray(image, np.float32).ravel()
        try:
            render_pass.rect.foreach_set(flat)
        except (TypeError, ValueError):  # Blender 3.x counts `rect` in pixels, not floats
            render_pass.rect = flat.reshape(-1, render_pass.channels)


def average_cut_size(output) -> float | None:
    """Mean of the Cut Size pass over the pixels shaded so far (None when the method has no
    cuts)."""
    cut = output.passes.get("Cut Size")
    if cut is None:
        return None
    shaded = cut[cut > 0]
    return float(shaded.mean()) if shaded.size else None


def stats_line(stats: dict, cut: float | None = None) -> str:
    """The status-bar line after a render: method, lights, rays, cut size when there is one."""
    parts = [f"method {stats.get('method', '?')}", f"{stats.get('lights', 0):,} lights",
             f"{stats.get('shadow_rays', 0):,} rays",
             f"{stats.get('shadow_rays_per_gather_point', 0):.1f} rays/pixel"]
    cut = stats.get("average_cut_size", cut)
    if cut is not None:
        parts.append(f"cut {cut:.1f}")
    reused = stats.get("reused", {})  # an animation's frames after the first, when only the camera moves
    names = [name for key, name in (("lights", "lights"), ("prepared", "trees")) if reused.get(key)]
    if names:
        parts.append(" and ".join(names) + " reused")
    edge = stats.get("edge_sampling")
    if isinstance(edge, dict):
        parts.append(f"edge samples on {100 * edge['fraction']:.1f} % of pixels")
    m = stats.get("measured_error")
    if m:
        parts.append(f"error {100 * m['mean_rel_err']:.2f} % mean, {100 * m['rel_rmse']:.2f} % RMSE, "
                     f"{100 * m['frac_over_threshold']:.1f} % of {m['pixels']} checked pixels over "
                     f"{100 * m['threshold']:g} % ({m['seconds']:.2f} s)")
    return " | ".join(parts)


#: The measured error's fields (render.py, _measure_error) Blender writes into the image's
#: header (EXR attributes) as `manyl.measured_error.<name>`.
MEASURED_FIELDS = ("mean_rel_err", "rel_rmse", "frac_over_threshold", "threshold", "pixels", "seconds")


def stamp_fields(stats: dict) -> dict[str, str]:
    """The render's header fields: method, and the measured error when the render checked
    itself (and its warning when the error exceeded the threshold)."""
    fields = {"manyl.method": str(stats.get("method", "?"))}
    m = stats.get("measured_error")
    if isinstance(m, dict):
        for name in MEASURED_FIELDS:
            if name in m:
                fields[f"manyl.measured_error.{name}"] = f"{m[name]:.9g}"
    if stats.get("error_warning"):
        fields["manyl.error_warning"] = str(stats["error_warning"])
    return fields


def stamp_header(engine, stats: dict) -> None:
    """Add stamp_fields to the render's stamp data, which Blender writes into the header of
    the file it saves (the EXR's attributes), as Cycles adds `cycles.<layer>.samples`. Stamp
    data belongs to the engine's final result (`get_result`), not to the tile being written."""
    get_result = getattr(engine, "get_result", None)
    if get_result is None:   # before Blender 2.9x: no engine stamp data
        return
    full = get_result()
    for key, value in stamp_fields(stats).items():
        full.stamp_data_add_field(key, value)


def tile_line(stats: dict, done: int, total: int, cut: float | None) -> str:
    """The status-bar line while tiles finish."""
    parts = [f"method {stats.get('method', '?')}", f"tile {done}/{total}",
             f"{stats.get('shadow_rays', 0):,} rays"]
    if cut is not None:
        parts.append(f"cut {cut:.1f}")
    return " | ".join(parts)


def unsupported_message(message: str) -> str:
    """Light generation names what it skipped ("AREA light 'Lamp'"); the exporter writes whole
    sentences."""
    if message.endswith("'") and " light '" in message:
        return f"{message} is not supported yet and is not rendered"
    return message


class ManylightsRenderEngine(bpy.types.RenderEngine):
    bl_idname = "MANYLIGHTS"
    bl_label = "Many Lights"
    bl_use_preview = False
    bl_use_shading_nodes_custom = False  # keep the Principled BSDF and the stock node panels

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)

    def __del__(self):
        close_viewport(self)

    def render(self, depsgraph):
        render_frame(self, depsgraph)

    def view_update(self, context, depsgraph):
        viewport_update(self, context, depsgraph)

    def view_draw(self, context, depsgraph):
        viewport_draw(self, context, depsgraph)

    def update_render_passes(self, scene=None, renderlayer=None):
        for name, (channels, chan_id, kind) in PASSES.items():
            self.register_pass(scene, renderlayer, name, channels, chan_id, kind)


def render_depsgraph(depsgraph, region=None) -> manyl_core.RenderOutput:
    """Export the evaluated scene and render it (or a render region of it) with its own
    settings, without a RenderEngine or a result: what a Dask worker runs."""
    scene = depsgraph.scene
    core_scene = export.export_scene(depsgraph)
    return manyl_core.render(core_scene, render_settings(scene.manyl, render_threads(scene.render), scene),
                             region=region)


class TileWriter:
    """Writes the passes into the open result as tiles finish, at most as often as keeps the
    copying under ~10 % of the render time (a full-image write per 64×64 tile would dominate
    at 1080p)."""

    def __init__(self, engine, result):
        self.engine, self.result = engine, result
        self.next_write = 0.0
        self.cut = None

    def __call__(self, output, done: int, total: int) -> None:
        engine = self.engine
        engine.update_progress(done / total)
        now = time.perf_counter()
        if now >= self.next_write or done == total:
            passes = output.passes  # Combined is summed at the end: show the sum so far
            passes["Combined"][..., :3] = passes["Direct"] + passes["Indirect"] + passes["Emission"]
            passes["Combined"][..., 3] = 1.0
            write_passes(self.result, output)
            engine.update_result(self.result)
            self.cut = average_cut_size(output)
            self.next_write = now + 9.0 * (time.perf_counter() - now)
        engine.update_stats("", "Many Lights | " + tile_line(output.stats, done, total, self.cut))


def render_region(r, width: int, height: int) -> tuple | None:
    """The render border in pixels (x0, y0, x1, y1), y from the bottom, or None without one.
    Blender's rounding (float32 border × pixels, truncated; checked against the result Blender
    gives over 40 random borders and resolutions). With or without Crop to Render Region the
    result Blender opens is the region's size: without crop Blender places it in the full
    frame itself and leaves the rest empty (alpha 0)."""
    if not r.use_border:
        return None
    f = np.float32
    region = (int(f(r.border_min_x) * f(width)), int(f(r.border_min_y) * f(height)),
              int(f(r.border_max_x) * f(width)), int(f(r.border_max_y) * f(height)))
    return None if region == (0, 0, width, height) else region


def render_frame(engine, depsgraph) -> None:
    """Export, render tile by tile (only the render region when there is one), write the
    passes; the result is always ended."""
    scene = depsgraph.scene
    r = scene.render
    scale = r.resolution_percentage / 100.0
    width, height = int(r.resolution_x * scale), int(r.resolution_y * scale)
    region = render_region(r, width, height)
    refusal = None
    try:  # before Blender allocates the full-size result (manyl_core/memory.py)
        props = scene.manyl
        vpls = props.vpls if props.indirect else 0
        manyl_core.memory.check_request(width, height, props.spp, props.light_budget + vpls,
                                        props.method.lower(), props.rows,
                                        f", {vpls:,} of them VPLs" if vpls else "")
    except manyl_core.MemoryBudgetError as error:
        refusal = f"Many Lights: {error}"
        width = height = 1  # a result must still be begun and ended (BLENDER_NOTES.md, "Crash")
    except Exception:  # noqa: BLE001 (anything else is reported by the render below)
        pass
    # Blender clamps the result to the frame it renders: the whole image, or the region.
    result = engine.begin_result(0, 0, width, height, layer=depsgraph.view_layer.name)
    if refusal is not None:
        engine.report({"ERROR"}, refusal)
        engine.error_set(refusal)
        LAST_STATS.clear()
        LAST_STATS["error"] = refusal.removeprefix("Many Lights: ")
        engine.end_result(result)
        return
    reported: set[str] = set()

    def warn(message: str) -> None:
        if message not in reported:
            reported.add(message)
            engine.report({"WARNING"}, f"Many Lights: {message}")

    try:
        opened = (result.resolution_x, result.resolution_y)
        x0, y0, x1, y1 = region or (0, 0, width, height)
        if opened != (x1 - x0, y1 - y0):
            raise RuntimeError(f"Blender opened a {opened[0]}×{opened[1]} result for the render "
                               f"region {region} of a {width}×{height} frame")
        t0 = time.perf_counter()
        engine.update_stats("", "Many Lights | exporting scene")
        core_scene = export.export_scene(depsgraph)
        t_export = time.perf_counter() - t0
        for message in core_scene.warnings:
            warn(message)
        settings = render_settings(scene.manyl, render_threads(r), scene)
        engine.update_stats("", "Many Lights | preparing lights and gather points")
        output = RENDERER(core_scene, settings, on_tile=TileWriter(engine, result),
                          should_stop=engine.test_break, region=region)
        output.stats["times_s"]["export"] = t_export
        write_passes(result, output)
        stamp_header(engine, output.stats)
        LAST_STATS.clear()
        LAST_STATS.update(output.stats)
        for message in output.stats.get("unsupported", []):
            warn(unsupported_message(message))
        if "auto" in output.stats:   # Auto's measured error exceeded the threshold: what it did
            warn(output.stats["auto"]["note"])
        if "error_warning" in output.stats:
            warn(output.stats["error_warning"])
        line = stats_line(output.stats, average_cut_size(output))
        if output.cancelled:
            line += " | cancelled"
        engine.update_stats("", "Many Lights | " + line)
    except Exception as error:  # report, never leave the result open
        message = f"Many Lights: {error}"
        engine.report({"ERROR"}, message)
        engine.error_set(message)
        LAST_STATS.clear()
        LAST_STATS["error"] = str(error)
    finally:
        engine.end_result(result)


# Viewport (Rendered shading) --------------------------------------------------------------
# The engine instance of a 3D view keeps its ViewportSession (`_viewport`) and the texture of
# the frame it drew last (`_drawn`).

def viewport_update(engine, context, depsgraph) -> None:
    """view_update: export the scene again and start a new session, unless only cameras
    changed (the view replaces the camera). An unchanged export keeps its lights and trees
    (reuse.py), so only the BVH is built again."""
    session = getattr(engine, "_viewport", None)
    if session is not None and viewport.only_cameras_changed(depsgraph):
        return
    close_viewport(engine)
    scene = depsgraph.scene
    try:
        core_scene = export.export_scene(depsgraph, camera=manyl_core.Camera())
        settings = render_settings(scene.manyl, render_threads(scene.render), scene)
        engine._viewport = ViewportSession(core_scene, settings)
    except Exception as error:
        engine._viewport = None
        engine.update_stats("", f"Many Lights: {error}")


def viewport_draw(engine, context, depsgraph) -> None:
    """view_draw: hand the session the current view, draw its newest frame, and redraw again
    while the view has not converged."""
    session = getattr(engine, "_viewport", None)
    if session is None:
        return
    view_matrix, window_matrix, width, height = viewport.region_view(context)
    session.set_view(View.of(view_matrix, window_matrix, width, height))
    frame = session.latest()
    if frame is not None:
        drawn = getattr(engine, "_drawn", None)
        if drawn is None or drawn.image is not frame.image:
            drawn = engine._drawn = viewport.DrawnImage(frame.image)
        drawn.draw(engine, depsgraph.scene, width, height)
        VIEWPORT_STATS.update(stage=frame.stage, done=frame.done, converged=frame.converged,
                              seconds=frame.seconds, size=frame.image.shape[:2], view=(width, height))
        engine.update_stats("", f"Many Lights | viewport stage {frame.stage}/{len(STAGES)} "
                                f"({frame.done:.0%}) | "
                                f"{frame.seconds:.2f} s | " + stats_line(frame.stats))
    if session.error is not None:
        engine.update_stats("", f"Many Lights: {session.error}")
    elif session.busy():
        engine.tag_redraw()


def close_viewport(engine) -> None:
    session = getattr(engine, "_viewport", None)
    if session is not None:
        session.close()
        engine._viewport = None
