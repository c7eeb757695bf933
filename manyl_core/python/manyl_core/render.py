"""render(): a Scene and RenderSettings in, passes and statistics out (docs/DESIGN.md, pipeline).

lights → gather points → a method per tile, its shadow rays traced here with embreex in
batches → passes. Tiles bound memory, report progress, and give a place to stop.
"""
from __future__ import annotations

import threading
import time
from concurrent.futures import FIRST_COMPLETED, CancelledError, ThreadPoolExecutor, wait
from dataclasses import dataclass, field, replace

import numpy as np

from . import _core, memory, reuse
from .edges import choose_samples, image_contrast, samples_for
from .gather import GatherBuffer, gather_points
from .light_arrays import luminance
from .materials import core_materials, has_glossy_lobe, make_materials, material_rows, textured_rows  # noqa: F401 (make_materials: re-exported)
from .lights import DIRECTIONAL, OMNI, ORIENTED, LightArrays, generate_lights
from .methods import REGISTRY, MethodContext, refine_auto, resolve_method, stratified_rows
from .scene import Scene
from .settings import RenderSettings
from .specular import gathered_material
from .tracer import Tracer

RAY_BATCH = 1 << 18
#: Every pass a render can hold, in the order the add-on registers them (addon/engine.py):
#: name → (channels, Blender's channel ids, Blender's pass type), plain strings.
PASSES = {
    "Combined": (4, "RGBA", "COLOR"),
    "Direct": (3, "RGB", "COLOR"),
    "Indirect": (3, "RGB", "COLOR"),
    "Emission": (3, "RGB", "COLOR"),
    "Depth": (1, "Z", "VALUE"),
    "Normal": (3, "XYZ", "VECTOR"),
    "Cut Size": (1, "X", "VALUE"),
}
_METHOD_PASSES = {name: channels for method in REGISTRY.values() for name, channels in method.passes}
assert all(PASSES[name][0] == channels for name, channels in _METHOD_PASSES.items())
#: The passes every render fills (the methods add theirs: methods.Method.passes).
BASE_PASSES = {name: spec[0] for name, spec in PASSES.items() if name not in _METHOD_PASSES}


class RenderCancelled(Exception):
    """Raised inside a tile when the user stopped the render."""


@dataclass
class _Shaded:
    """Part of a tile's result: `gather`'s entries go into the gather passes (emission, normal,
    depth), `sub`'s (those that see geometry) into the method's; `client` shaded them (None: no
    entry sees geometry)."""
    gather: GatherBuffer
    sub: GatherBuffer | None = None
    client: object = None


@dataclass
class RenderOutput:
    """Passes are H×W×C float32 with row 0 at the bottom (Blender's `rect` order); with a
    region they cover only it (W, H its size, `region` its (x0, y0, x1, y1) in the image)."""
    width: int
    height: int
    region: tuple | None = None
    passes: dict = field(default_factory=dict)
    stats: dict = field(default_factory=dict)
    cancelled: bool = False


def drive(client, visibility, stop: threading.Event | None = None, capacity: int = RAY_BATCH) -> int:
    """Run the visibility protocol (ray_client.h) to the end; returns the rays traced."""
    origins = np.empty((capacity, 3), np.float32)
    directions = np.empty((capacity, 3), np.float32)
    tmax = np.empty(capacity, np.float32)
    total = 0
    while True:
        if stop is not None and stop.is_set():
            raise RenderCancelled()
        n = client.fill_rays(origins, directions, tmax)
        if n == 0:
            return total
        visible = visibility(origins[:n], directions[:n], tmax[:n])
        client.submit(np.ascontiguousarray(visible, np.uint8))
        total += n


def core_gather(buffer: GatherBuffer, material=None) -> _core.GatherPoints:
    bumped = buffer.textured.any() and not np.array_equal(buffer.smooth_normal, buffer.normal)
    return _core.GatherPoints(buffer.position, buffer.normal, buffer.geo_normal, buffer.wo,
                              buffer.material if material is None else material, buffer.error,
                              buffer.smooth_normal if bumped else None)


def core_inputs(ctx, buffer: GatherBuffer):
    """(the context, the core's gather points) for `buffer`: textured points get materials of
    their own (materials.textured_rows), so the context's Materials grow by one row each."""
    if ctx.material_rows is None or not buffer.textured.any():
        return ctx, core_gather(buffer)
    rows, material = textured_rows(ctx.material_rows, buffer.material, buffer.textured, buffer.texel)
    return replace(ctx, materials=core_materials(rows)), core_gather(buffer, material)


def tiles_of(width: int, height: int, size: int, region: tuple | None = None) -> list[np.ndarray]:
    """Image pixel indices (row-major from the bottom) of each tile of the image (or of the
    region (x0, y0, x1, y1) of a width × height image), in reading order."""
    rx0, ry0, rx1, ry1 = region or (0, 0, width, height)
    out = []
    for y0 in range(ry0, ry1, size):
        for x0 in range(rx0, rx1, size):
            ys, xs = np.mgrid[y0:min(y0 + size, ry1), x0:min(x0 + size, rx1)]
            out.append((ys * width + xs).ravel())
    return out


class Renderer:
    """One render of one scene; `render()` below is the one-call form."""

    def __init__(self, scene: Scene, settings: RenderSettings, visibility=None,
                 extra_lights: LightArrays | None = None, tracer: Tracer | None = None):
        """`extra_lights`: point lights added to the scene's own, in the scene's re-centred
        frame (Scene.origin subtracted), e.g. light sets made by a benchmark. `tracer`: the
        scene's BVH when the caller keeps one (the viewport renders one scene many times)."""
        self.scene = scene
        self.settings = settings
        self.extra_lights = extra_lights
        self.timings: dict[str, float] = {}
        self.skipped: list[str] = []
        t0 = time.perf_counter()
        self.tracer = tracer or Tracer(scene.vertices, scene.triangles)
        self.visibility = visibility or self.tracer.visible
        self.timings["bvh"] = time.perf_counter() - t0

    def _lights(self):
        t0 = time.perf_counter()
        lights, light_stats = generate_lights(self.scene, self.settings, self.tracer)
        if self.extra_lights is not None and len(self.extra_lights):
            rows = getattr(lights, "material_rows", None)
            lights = LightArrays.concat([lights, self.extra_lights])
            if rows is not None:  # the VPLs' textured material rows (vpl.py) stay with them
                lights.material_rows = rows
            light_stats.per_kind = {name: int(np.sum(lights.kind == k)) for k, name in
                                    ((OMNI, "omni"), (ORIENTED, "oriented"), (DIRECTIONAL, "directional"))}
        self.timings["lights"] = time.perf_counter() - t0
        self.skipped.extend(light_stats.skipped)
        return lights, light_stats

    def run(self, on_tile=None, should_stop=None, region=None) -> RenderOutput:
        scene, settings = self.scene, self.settings
        cam = scene.camera
        x0, y0, x1, y1 = self.region = checked_region(region, cam.width, cam.height)
        w, h = x1 - x0, y1 - y0
        out = RenderOutput(w, h, region=None if region is None else self.region)
        vpls = settings.vpls if settings.indirect else 0
        memory.check_request(w, h, settings.spp, settings.light_budget + len(scene.lights) + vpls,
                             settings.method, settings.rows, f", {vpls:,} of them VPLs" if vpls else "")
        key = reuse.scene_fingerprint(scene, settings, self.extra_lights)
        kept = reuse.lookup(key)
        self.reused = {"lights": kept is not None, "prepared": False}   # for the stats (animation)
        if kept is None:
            lights, light_stats = self._lights()
            kept = reuse.Reusable(key, lights, light_stats, lights.to_core())
            reuse.remember(kept)
        else:
            lights, light_stats = kept.lights, kept.light_stats
            self.skipped.append("light generation: reused from the previous render (unchanged scene)")
        method = resolve_method(settings, len(lights))
        # Edge sampling (edges.py) needs tiles: a whole-image method (MRCS) renders the centres.
        self.edge_spp = settings.edge_samples() if not method.whole_image and len(lights) > 0 else 0
        # … and each pixel's camera samples (1: its centre), as chosen from the centres.
        self.pixel_spp = np.ones(cam.width * cam.height, np.uint16) if self.edge_spp else None
        self.edge_budget_bound = False   # whether edge_budget lowered some pixels' samples
        for name, channels in {**BASE_PASSES, **dict(method.passes)}.items():
            out.passes[name] = np.zeros((h, w, channels), np.float32)
        out.passes["Depth"][:] = 1e10

        options = _core.ShadingOptions()
        clamp = settings.clamp if settings.clamp is not None else light_stats.vpl.get("default_clamp", 0.0)
        options.clamp = clamp
        options.far = float(1e4 * scene.extent + 1e4)
        rows = getattr(lights, "material_rows", None)  # the VPLs' textured rows (vpl.py) come last
        rows = material_rows(scene) if rows is None else rows
        ctx = MethodContext(lights=lights, core_lights=kept.core_lights, materials=core_materials(rows),
                            material_rows=rows,
                            options=options, settings=settings,
                            glossy=any(has_glossy_lobe(gathered_material(m)) for m in scene.materials),
                            image_size=(cam.width, cam.height))
        # Gather points are made tile by tile (memory bounded by the tiles in flight, not by
        # resolution × samples), except for whole-image methods (MRCS), which need every point.
        if method.whole_image:
            t0 = time.perf_counter()
            tiles = [region_pixels(self.region, cam.width)]
            gathers = [gather_points(scene, self.tracer, pixels=tiles[0], **settings.camera_samples())]
            self.timings["gather"] = time.perf_counter() - t0
        else:
            gathers, tiles = None, tiles_of(cam.width, cam.height, settings.tile_side(), self.region)
        lit = len(lights) > 0
        if not lit:
            self.skipped.append("shading: the scene has no lights")
        if should_stop is not None and should_stop():  # Esc during light generation
            out.cancelled = True
            self.skipped.append("shading: stopped before the first tile")

        totals = {"shadow_rays": 0, "clamped": 0, "clamped_energy_removed": 0.0, "gather_points": 0,
                  "gather_s": 0.0}
        # Known before the first tile, for progress lines (replaced by the full stats below).
        out.stats = {"method": method.name, "lights": len(lights), "shadow_rays": 0}
        t0 = time.perf_counter()
        rays_before = self.tracer.seconds
        if not out.cancelled:
            out.cancelled = self._shade_tiles(out, gathers, tiles, method if lit else None, ctx, kept,
                                              totals, on_tile, should_stop)
        if totals["gather_points"] == 0 and lit and not out.cancelled:
            self.skipped.append("shading: no pixel sees geometry")
        self.timings["shade"] = time.perf_counter() - t0
        # Where the shade stage's time goes: inside embreex (camera and shadow rays) against
        # the rest (light evaluation, bounds, refinement, Python), in thread-seconds.
        self.timings["shade_rays"] = self.tracer.seconds - rays_before
        self.timings["shade_other"] = max(self.timings["shade"] * min(settings.worker_threads(), len(tiles))
                                          - self.timings["shade_rays"], 0.0)
        measured = None
        if lit and not out.cancelled and totals["gather_points"] > 0:
            measured = self._measure_error(out, method, ctx)
        auto = None
        if measured is not None and settings.method == "auto" and measured["mean_rel_err"] > measured["threshold"]:
            measured, auto = refine_auto(self, out, method, ctx, kept, totals, measured, should_stop)
        combined = out.passes["Combined"]
        combined[..., :3] = out.passes["Direct"] + out.passes["Indirect"] + out.passes["Emission"]
        combined[..., 3] = 1.0
        for name, image in out.passes.items():
            if not np.all(np.isfinite(image)):
                raise FloatingPointError(f"pass {name!r} has non-finite values: a bug in the core")
        hits = totals["gather_points"]
        if not method.whole_image:
            self.timings["gather"] = totals["gather_s"]  # summed over the tiles' threads
        out.stats = {
            "method": method.name,
            "lights": len(lights), "lights_per_kind": light_stats.per_kind,
            "lights_dropped_zero_power": light_stats.dropped_zero,
            "unsupported": light_stats.unsupported + scene.warnings,
            "emitters": light_stats.emitters, "light_notes": light_stats.notes,
            "vpl": light_stats.vpl, "clamp": clamp,
            "clamp_source": "user" if settings.clamp is not None else "auto: VPL spacing",
            "pixels": w * h, "region": out.region, "spp": settings.spp, "seed": settings.seed,
            "pixel_filter": ([settings.pixel_filter, settings.filter_width]
                             if settings.spp > 1 or self.edge_spp else "pixel centre"),
            "edge_sampling": self._edge_stats(method),
            "threads": settings.worker_threads(),
            "gather_points": hits,
            "shadow_rays": totals["shadow_rays"],
            "shadow_rays_per_gather_point": totals["shadow_rays"] / max(hits, 1),
            "clamped_evaluations": totals["clamped"],
            "clamped_energy_removed": totals["clamped_energy_removed"],
            "times_s": dict(self.timings), "skipped": self.skipped, "reused": self.reused,
            "cancelled": out.cancelled, **ctx.stats,
        }
        if auto is not None:
            out.stats["auto"] = auto
        if measured is not None:
            out.stats["measured_error"] = measured
            # The threshold bounds each pixel's error; a check that finds the mean above it
            # (e.g. cuts stopped by max_cut in shadow) says so, and the add-on reports it.
            if measured["mean_rel_err"] > measured["threshold"]:
                out.stats["error_warning"] = (
                    f"{method.name}: the measured error ({100 * measured['mean_rel_err']:.2f} % mean over "
                    f"{measured['pixels']} pixels checked exhaustively) exceeds the threshold "
                    f"({100 * measured['threshold']:g} %): lower the threshold or raise the max cut")
        return out

    def _measure_error(self, out: RenderOutput, method, ctx, stream: int = 0) -> dict | None:
        """Every render checks itself: a seeded random subset of the pixels that see geometry
        (`error_pixels`) is rendered again exhaustively — every light, every camera sample —
        and compared with the rendered Direct + Indirect. The subset is cut short so that the
        check costs at most `error_budget` × the shading time (measured on its first 64 pixels, which are always checked);
        `pixels` says how many were checked. None for the exhaustive method or error_pixels 0.
        `stream` > 0 draws another subset (an independent check after Auto's refinement);
        `self.checked` keeps (checked output pixels, their relative errors)."""
        s = self.settings
        if s.error_pixels <= 0 or method.name == "exhaustive":
            return None
        t0 = time.perf_counter()
        w = out.width
        # The pixels that see geometry; their gather points are made again (a pixel's samples
        # depend on the seed and the pixel alone, gather.py), identical to the render's.
        pixels = np.flatnonzero(out.passes["Depth"][..., 0].ravel() < 1e9)
        rng = np.random.default_rng([s.seed, 0x4D455252] + ([stream] if stream else []))
        # Stratified over the image (one pixel per compact block, methods.stratified_rows), in
        # random order, so that a check cut short by the budget still covers the image.
        pick = pixels[stratified_rows(pixels, w, min(s.error_pixels, len(pixels)), rng)]
        pick = rng.permutation(pick)
        budget = s.error_budget * self.timings.get("shade", 0.0)
        done = []
        ref_parts = []
        start = 0
        while start < len(pick):
            elapsed = time.perf_counter() - t0
            size = 64 if not done else max(1, min(len(pick) - start, int((budget - elapsed) / (elapsed / len(np.concatenate(done))))))
            if done and elapsed >= budget:
                break
            chunk = pick[start:start + size]
            start += len(chunk)
            image_chunk = self._image_pixels(chunk, w)
            slot = np.full(self.scene.camera.width * self.scene.camera.height, -1, np.int64)
            slot[image_chunk] = np.arange(len(chunk))
            sub = self.camera_gather(image_chunk)
            sub = sub.subset(np.flatnonzero(sub.hit))
            sub_ctx, core = core_inputs(ctx, sub)
            client = _core.Exhaustive(ctx.core_lights, core, sub_ctx.materials, ctx.options)
            drive(client, self.visibility)
            ref = np.zeros((len(chunk), 3))
            np.add.at(ref, slot[sub.pixel], (np.asarray(client.direct) + np.asarray(client.indirect))
                      * sub.weight[:, None] * sub.throughput)
            done.append(chunk)
            ref_parts.append(ref)
        checked = np.concatenate(done)
        ref = np.concatenate(ref_parts)
        py, px = np.divmod(checked, w)
        img = (out.passes["Direct"] + out.passes["Indirect"])[py, px].astype(np.float64)
        la, lb = luminance(img), luminance(ref)
        floor = 1e-3 * max(float(lb.mean()), 1e-300)  # as tests/stats.py pixel_relative_error
        rel = np.abs(la - lb) / np.maximum(lb, floor)
        threshold = s.threshold if method.name in ("lightcuts", "mdlc") else 0.02
        self.checked = (checked, rel)
        return {"pixels": int(len(checked)), "mean_rel_err": float(rel.mean()),
                "rel_rmse": float(np.sqrt(np.sum((img - ref) ** 2) / max(np.sum(ref ** 2), 1e-300))),
                "frac_over_threshold": float(np.mean(rel > threshold)), "threshold": float(threshold),
                "seconds": time.perf_counter() - t0}

    def camera_gather(self, pixels: np.ndarray) -> GatherBuffer:
        """The gather points of image `pixels` as this render sampled them: settings'
        camera_samples(), or with edge sampling each pixel's samples as chosen from the image of
        centres (pixel_spp)."""
        if not self.edge_spp:
            return gather_points(self.scene, self.tracer, pixels=pixels, **self.settings.camera_samples())
        pixels = np.asarray(pixels, np.int64)
        return GatherBuffer.concat(self._edge_gathers(pixels, self.pixel_spp[pixels]))

    def _edge_gathers(self, pixels: np.ndarray, counts: np.ndarray) -> list[GatherBuffer]:
        """Edge sampling's gather points of `pixels` with `counts` camera samples each: the
        centre where 1, else that many filter samples; one buffer per count, the centres first.
        Every sample's key has edge_spp's stride (sample_keys), so none is another's."""
        samples = self.settings.camera_samples()
        return [gather_points(self.scene, self.tracer, pixels=pixels[counts == n], key_stride=self.edge_spp,
                              **dict(samples, spp=int(n)))
                for n in np.unique(counts)]

    def _edge_stats(self, method) -> dict | str:
        """stats["edge_sampling"]: what edge sampling did, or why it did not run."""
        s = self.settings
        if self.edge_spp:
            pixels = (self.region[2] - self.region[0]) * (self.region[3] - self.region[1])
            counts = self.pixel_spp[region_pixels(self.region, self.scene.camera.width)]
            flagged = int(np.sum(counts > 1))
            return {"edge_spp": self.edge_spp, "contrast": s.edge_contrast, "edge_pixels": flagged,
                    "fraction": flagged / max(pixels, 1),
                    "pixels_by_samples": {int(n): int(np.sum(counts == n)) for n in np.unique(counts)},
                    "budget": s.edge_budget, "budget_bound": self.edge_budget_bound,
                    "samples_per_pixel": float(counts.mean()) if len(counts) else 0.0}
        if s.edge_spp <= 1:
            return "off"
        if s.spp > 1:
            return f"off: spp {s.spp} filter-samples every pixel"
        if method.whole_image:
            return f"off: {method.name} renders the whole image at once (its pixel centres); set spp for filter samples"
        return "off: the scene has no lights"

    def _local(self, pixel: np.ndarray):
        """(row, column) in the output of image pixels (gather points keep image indices: MRCS
        samples and mdlc seeds by them, so a region's pixels render as in the whole image)."""
        x0, y0 = self.region[:2]
        py, px = np.divmod(pixel, self.scene.camera.width)
        return py - y0, px - x0

    def _image_pixels(self, local: np.ndarray, width: int) -> np.ndarray:
        """Image indices of output pixels (row-major over the output's `width`)."""
        x0, y0 = self.region[:2]
        py, px = np.divmod(np.asarray(local, np.int64), width)
        return (py + y0) * self.scene.camera.width + px + x0

    def _write_gather_passes(self, out: RenderOutput, gather: GatherBuffer) -> None:
        py, px = self._local(gather.pixel)
        wt = gather.weight[:, None]
        np.add.at(out.passes["Emission"], (py, px), gather.emission * wt)
        np.add.at(out.passes["Normal"], (py, px), gather.pass_normal * wt)
        depth = out.passes["Depth"][..., 0]
        np.minimum.at(depth, (py, px), gather.depth)

    def _prepare(self, method, ctx, kept) -> None:
        """Build what every tile of `method` shares (light trees), or take it from the previous
        render of the same light set."""
        if method.name in kept.prepared:
            ctx.prepared = kept.prepared[method.name]
            self.reused["prepared"] = True
            self.skipped.append(f"{method.name}: prepared state (light trees) reused from the previous render")
            return
        t0 = time.perf_counter()
        method.prepare(ctx)
        self.timings["prepare"] = time.perf_counter() - t0
        kept.prepared[method.name] = ctx.prepared

    def _shade_tiles(self, out, gathers, tiles, method, ctx, kept, totals, on_tile, should_stop) -> bool:
        """Gather and shade every tile (`method` None: gather only, for a scene without
        lights); returns True when stopped early. The method is prepared by the first tile that
        sees geometry (nothing is built for an image of background only)."""
        stop = threading.Event()
        prepare_lock = threading.Lock()
        prepared = []
        scene, settings = self.scene, self.settings

        def ensure_prepared():
            with prepare_lock:
                if not prepared:
                    self._prepare(method, ctx, kept)
                    prepared.append(True)

        def run_method(gather):
            """(the entries that see geometry, the client that shaded them), or (None, None)."""
            samples = np.flatnonzero(gather.hit)
            if len(samples) == 0 or method is None:
                return None, None
            if stop.is_set():
                raise RenderCancelled()
            ensure_prepared()
            sub = gather.subset(samples)
            tile_ctx, core = core_inputs(ctx, sub)
            client = method.client_for(tile_ctx, sub, core)
            drive(client, self.visibility, stop)
            return sub, client

        def shade(i, edge_pass):
            """The tile's gather points, shaded. Edge sampling (edges.py): the first pass shades
            the pixels' centres, the second the filter samples of the pixels chosen then."""
            t0 = time.perf_counter()
            pixels = tiles[i]
            if self.edge_spp:
                counts = self.pixel_spp[pixels] if edge_pass else np.ones(len(pixels), np.int64)
                if edge_pass:
                    pixels, counts = pixels[counts > 1], counts[counts > 1]
                parts = self._edge_gathers(pixels, counts)
            else:
                parts = [gather_points(scene, self.tracer, pixels=pixels, **settings.camera_samples())
                         if gathers is None else gathers[i]]
            seconds = time.perf_counter() - t0
            return [_Shaded(g, *run_method(g)) for g in parts], seconds, pixels if edge_pass else None

        def collect(parts, seconds, replaced):
            totals["gather_s"] += seconds
            if replaced is not None:   # the edge pixels' centres make way for their filter samples
                py, px = self._local(replaced)
                for name, image in out.passes.items():
                    image[py, px] = 1e10 if name == "Depth" else 0.0
            for part in parts:
                self._write_gather_passes(out, part.gather)
                if part.client is not None:
                    add_shaded(part.sub, part.client)

        def add_shaded(sub, client):
            totals["gather_points"] += len(sub)
            py, px = self._local(sub.pixel)
            wt = sub.weight[:, None]
            path_wt = wt * sub.throughput  # through mirrors and glass (gather.py)
            np.add.at(out.passes["Direct"], (py, px), client.direct * path_wt)
            np.add.at(out.passes["Indirect"], (py, px), client.indirect * path_wt)
            for name, values in method.extra(client).items():
                np.add.at(out.passes[name], (py, px), np.asarray(values, np.float32).reshape(len(sub), -1) * wt)
            totals["shadow_rays"] += client.shadow_rays
            out.stats["shadow_rays"] = totals["shadow_rays"]
            totals["clamped"] += client.clamped
            totals["clamped_energy_removed"] += client.clamped_energy_removed
            method.finish(ctx, client)

        cancelled = False

        def run_tiles(indices, edge_pass, done, total) -> int:
            """Shade tiles `indices` on the pool; on_tile counts from `done` of `total`."""
            nonlocal cancelled

            def poll_stop() -> None:
                nonlocal cancelled
                if should_stop is not None and not cancelled and should_stop():
                    cancelled = True
                    stop.set()
                    for f in pending:
                        f.cancel()

            with ThreadPoolExecutor(max_workers=self.settings.worker_threads()) as pool:
                pending = {pool.submit(shade, i, edge_pass) for i in indices}
                while pending:
                    finished, pending = wait(pending, timeout=0.05, return_when=FIRST_COMPLETED)
                    poll_stop()
                    for f in finished:
                        if cancelled:  # nothing is added after the stop, even a finished tile
                            break
                        try:
                            collect(*f.result())
                        except (RenderCancelled, CancelledError):
                            continue
                        done += 1
                        if on_tile is not None:
                            on_tile(out, done, total)
                        poll_stop()  # also after each tile: small tiles may all finish in one wait
            return done

        if not self.edge_spp:
            run_tiles(range(len(tiles)), False, 0, len(tiles))
            return cancelled
        # Edge sampling (edges.py): every tile's centres, then the samples of each pixel from the
        # contrast of the centres (over these tiles, within the budget), then the tiles that hold
        # an edge pixel again, for its filter samples (collect takes its centre out of the passes
        # first, so a render stopped meanwhile keeps the centres of the tiles not done).
        # Progress counts tile shadings: until the edge tiles are known, as if every tile were
        # shaded twice (at most it is), so that done / total never goes back.
        done = run_tiles(range(len(tiles)), False, 0, 2 * len(tiles))
        if cancelled:
            return cancelled
        pixels = np.concatenate(tiles)
        py, px = self._local(pixels)
        image = out.passes["Direct"] + out.passes["Indirect"] + out.passes["Emission"]
        contrast = image_contrast(self._with_ring(image, run_method, totals))[1:-1, 1:-1][py, px]
        # A pixel's cost per sample: its centre's cut (lightcuts, mdlc; rays go with it) plus the
        # mean over the pixels, so that a background pixel beside an object is not free.
        cut = out.passes["Cut Size"][py, px, 0].astype(np.float64) if "Cut Size" in out.passes else np.ones(len(py))
        counts = choose_samples(contrast, settings.edge_contrast, self.edge_spp, settings.edge_budget,
                                cut + cut.mean())
        self.edge_budget_bound = bool(np.any(counts != samples_for(contrast, settings.edge_contrast, self.edge_spp)))
        self.pixel_spp[pixels] = counts
        again = [i for i, t in enumerate(tiles) if np.any(self.pixel_spp[t] > 1)]
        run_tiles(again, True, done, len(tiles) + len(again))
        return cancelled


    def _with_ring(self, image: np.ndarray, run_method, totals: dict) -> np.ndarray:
        """The region's image of centres with a one-pixel border: the centres of the image's
        pixels just outside the region, shaded here (`run_method`; their shadow rays are added
        to `totals`), so that the region's border pixels are decided as in the whole frame;
        beyond the image's own border, each pixel repeats (its contrast with it is 0, as
        image_contrast pads)."""
        ext = np.pad(image.astype(np.float64), ((1, 1), (1, 1), (0, 0)), mode="edge")
        cam = self.scene.camera
        x0, y0, x1, y1 = self.region
        ys, xs = np.mgrid[max(y0 - 1, 0):min(y1 + 1, cam.height), max(x0 - 1, 0):min(x1 + 1, cam.width)]
        outside = ~((xs >= x0) & (xs < x1) & (ys >= y0) & (ys < y1))
        ring = np.sort((ys[outside] * cam.width + xs[outside]).ravel())
        if not len(ring):
            return ext
        gather = self._edge_gathers(ring, np.ones(len(ring), np.int64))[0]
        sub, client = run_method(gather)
        if client is not None:
            totals["shadow_rays"] += client.shadow_rays
        shaded = (np.zeros(0, np.int64), np.zeros((0, 3))) if client is None else (
            sub.pixel, (np.asarray(client.direct) + np.asarray(client.indirect)) * sub.throughput * sub.weight[:, None])
        values = np.zeros((len(ring), 3))
        np.add.at(values, np.searchsorted(ring, gather.pixel), gather.emission * gather.weight[:, None])
        if len(shaded[0]):
            np.add.at(values, np.searchsorted(ring, shaded[0]), shaded[1])
        ry, rx = np.divmod(ring, cam.width)
        ext[ry - y0 + 1, rx - x0 + 1] = values
        return ext


def checked_region(region, width: int, height: int) -> tuple:
    """(x0, y0, x1, y1) pixels, y from the bottom, x1 and y1 exclusive; None is the whole image."""
    if region is None:
        return 0, 0, width, height
    x0, y0, x1, y1 = (int(v) for v in region)
    if not (0 <= x0 < x1 <= width and 0 <= y0 < y1 <= height):
        raise ValueError(f"region {tuple(region)} is not inside the {width}×{height} image "
                         "(x0, y0, x1, y1 with x0 < x1 ≤ width, y0 < y1 ≤ height)")
    return x0, y0, x1, y1


def region_pixels(region: tuple, width: int) -> np.ndarray:
    """Image indices (row-major from the bottom) of a region's pixels, in its row order."""
    x0, y0, x1, y1 = region
    ys, xs = np.mgrid[y0:y1, x0:x1]
    return (ys * width + xs).ravel()


def render(scene: Scene, settings: RenderSettings | None = None, on_tile=None, should_stop=None,
           visibility=None, extra_lights: LightArrays | None = None, region=None) -> RenderOutput:
    """Render `scene`. on_tile(output, tiles_done, tiles_total) after each tile (with edge
    samples a tile counts once per pass, and tiles_total is twice the tiles until the edge tiles
    are known, then the tiles and the edge tiles: done / total never goes back); should_stop()
    polled while tiles run (True stops within a tile); visibility(o, d, tmax) -> uint8 replaces
    embreex (a fake oracle in tests); extra_lights are added to the scene's (see Renderer);
    region (x0, y0, x1, y1) renders only those pixels (y from the bottom; see checked_region):
    the passes are the region's size, and equal those pixels of the whole render except with
    MRCS, which samples its rows in the region, and with Auto's refinement (methods.refine_auto),
    which follows the region's own error check."""
    return Renderer(scene, settings or RenderSettings(), visibility, extra_lights).run(
        on_tile, should_stop, region)
