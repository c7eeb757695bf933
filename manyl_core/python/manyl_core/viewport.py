"""The viewport's Rendered shading mode without Blender: a Scene and the 3D view's matrices in,
progressively refined images out (the add-on draws them, `addon/viewport.py`).

Progressive stages, each a whole image of the view:
  1. a quarter of the resolution on each side (1/16 of the pixels), a coarse cut (10 %, 100);
  2. half the resolution, the same coarse cut;
  3. the full resolution with the scene's own settings, in bands of rows from the top, each
     shown over the previous stage as it finishes (a render region each: the band's pixels are
     those of the whole render), the last one the converged image. MRCS, which samples the
     whole image, renders stage 3 at once.
Every stage uses the scene's light set, so the point lights, VPLs and light trees are built
once (`reuse.py`); a camera move only re-runs the stages. The scene's BVH is built once per
session. A `ViewportSession` renders the stages on a thread of its own, always for the latest
view, and drops a view's stage as soon as the view changes.
"""
from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, replace

import numpy as np

from .render import Renderer
from .scene import Camera, Scene
from .settings import RenderSettings
from .tracer import Tracer

#: (pixel step, coarse cut) per stage; the last stage is the scene's own settings.
STAGES = ((4, True), (2, True), (1, False))
COARSE_THRESHOLD, COARSE_MAX_CUT = 0.10, 100
BAND_ROWS = 64   # rows per band of stage 3 (a tile's height)


def view_camera(view_matrix, window_matrix, width: int, height: int) -> Camera:
    """The camera whose rays are those of a 3D view (RegionView3D's view_matrix, world → view,
    and window_matrix, the OpenGL projection): pixel (px, py) from the bottom, centre at +0.5,
    looks along the un-projection of NDC (2 (px + ½)/W − 1, 2 (py + ½)/H − 1). Perspective:
    half extents at unit distance 1/P₀₀, 1/P₁₁, centre P₀₂/P₀₀, P₁₂/P₁₁; orthographic: half
    extents 1/P₀₀, 1/P₁₁, centre −P₀₃/P₀₀, −P₁₃/P₁₁ (OpenGL's glFrustum / glOrtho). They become
    a horizontal-fit camera: size = 2/P₀₀, the aspect of the extents in pixel_aspect_y."""
    view = np.asarray(view_matrix, np.float64)
    p = np.asarray(window_matrix, np.float64)
    ortho = p[3, 3] == 1.0 and p[3, 2] == 0.0
    size = 2.0 / p[0, 0]
    aspect = (p[0, 0] / p[1, 1]) * (width / height)   # hy/hx · W/H
    common = dict(matrix_world=np.linalg.inv(view), sensor_fit="HORIZONTAL", sensor_width=36.0,
                  width=int(width), height=int(height), pixel_aspect_x=1.0, pixel_aspect_y=aspect)
    if ortho:
        return Camera(type="ORTHO", ortho_scale=size, shift_x=-p[0, 3] / 2.0,
                      shift_y=-p[1, 3] / p[1, 1] * p[0, 0] / 2.0,
                      clip_start=(p[2, 3] + 1.0) / p[2, 2], clip_end=(p[2, 3] - 1.0) / p[2, 2], **common)
    return Camera(type="PERSP", lens=36.0 / size, shift_x=p[0, 2] / 2.0,
                  shift_y=p[1, 2] / p[1, 1] * p[0, 0] / 2.0,
                  clip_start=p[2, 3] / (p[2, 2] - 1.0), clip_end=p[2, 3] / (p[2, 2] + 1.0), **common)


def stage_settings(settings: RenderSettings, coarse: bool, pixels: int) -> RenderSettings:
    """A stage's settings: the scene's, or for a coarse stage one sample and a coarse cut
    (lightcuts for multidimensional lightcuts, fewer rows and columns for MRCS). The light
    set's settings (budget, VPLs, seed) never change, so every stage reuses the same lights.
    MRCS rows are kept below the stage's pixel count."""
    if not coarse:
        staged = settings
    else:
        method = "lightcuts" if settings.method == "mdlc" else settings.method
        staged = replace(settings, spp=1, edge_spp=0, method=method,
                         threshold=max(settings.threshold, COARSE_THRESHOLD),
                         max_cut=min(settings.max_cut, COARSE_MAX_CUT),
                         rows=min(settings.rows, 100), columns=min(settings.columns, 300))
    # No exhaustive self-check of the error (render.py, _measure_error) in the viewport.
    return replace(staged, rows=max(1, min(staged.rows, pixels // 4)), error_pixels=0)


@dataclass
class Frame:
    """One stage's image of a view."""
    image: np.ndarray     # h×w×4 float32 RGBA (Combined), row 0 at the bottom; h, w ≤ the view's
    stage: int            # 1 … len(STAGES)
    seconds: float        # since the view was set
    stats: dict           # the render's (in stage 3: the last band's)
    done: float = 1.0     # share of the stage's pixels rendered (stage 3 comes in bands)

    @property
    def converged(self) -> bool:
        return self.stage == len(STAGES) and self.done == 1.0


@dataclass(frozen=True)
class View:
    view_matrix: tuple
    window_matrix: tuple
    width: int
    height: int

    @staticmethod
    def of(view_matrix, window_matrix, width: int, height: int) -> "View":
        as_tuple = lambda m: tuple(map(tuple, np.asarray(m, np.float64)))  # noqa: E731
        return View(as_tuple(view_matrix), as_tuple(window_matrix), int(width), int(height))


def render_stages(scene: Scene, settings: RenderSettings, view: View, tracer: Tracer | None = None,
                  should_stop=None):
    """Yield the view's Frames, coarse to converged (synchronous; the session's thread runs
    it). Stops early, yielding nothing more, when should_stop() turns True."""
    tracer = tracer or Tracer(scene.vertices, scene.triangles)
    stopped = lambda out: out.cancelled or (should_stop is not None and should_stop())  # noqa: E731
    t0 = time.perf_counter()
    previous = None
    for i, (step, coarse) in enumerate(STAGES, start=1):
        w, h = math.ceil(view.width / step), math.ceil(view.height / step)
        staged_scene = scene.with_camera(view_camera(view.view_matrix, view.window_matrix, w, h))
        staged = stage_settings(settings, coarse, w * h)
        bands = 1 if coarse or staged.method == "mrcs" or previous is None else math.ceil(h / BAND_ROWS)
        if bands == 1:
            out = Renderer(staged_scene, staged, tracer=tracer).run(should_stop=should_stop)
            if stopped(out):
                return
            previous = out.passes["Combined"]
            yield Frame(previous, i, time.perf_counter() - t0, out.stats)
            continue
        image = upsampled(previous, w, h)
        for band in range(bands):   # from the top row down
            y1 = h - band * BAND_ROWS
            y0 = max(0, y1 - BAND_ROWS)
            out = Renderer(staged_scene, staged, tracer=tracer).run(should_stop=should_stop,
                                                                    region=(0, y0, w, y1))
            if stopped(out):
                return
            image[y0:y1] = out.passes["Combined"]
            previous = image.copy()   # a new array per frame: the add-on draws each once
            yield Frame(previous, i, time.perf_counter() - t0, out.stats, done=(band + 1) / bands)


def upsampled(image: np.ndarray, width: int, height: int) -> np.ndarray:
    """A coarse stage's image blown up (nearest pixel) to width × height."""
    h, w = image.shape[:2]
    rows = np.minimum((np.arange(height) + 0.5) * h // height, h - 1).astype(np.int64)
    cols = np.minimum((np.arange(width) + 0.5) * w // width, w - 1).astype(np.int64)
    return image[rows][:, cols].copy()


class ViewportSession:
    """Renders the latest view's stages on a thread; `latest()` is the newest finished Frame."""

    def __init__(self, scene: Scene, settings: RenderSettings):
        self.scene, self.settings = scene, settings
        self.tracer = Tracer(scene.vertices, scene.triangles)
        self._view: View | None = None
        self._generation = 0
        self._frame: Frame | None = None
        self._frame_generation = -1
        self.error: str | None = None
        self._wake = threading.Condition()
        self._closed = False
        self._thread = threading.Thread(target=self._loop, name="manylights-viewport", daemon=True)
        self._thread.start()

    def set_view(self, view: View) -> None:
        """Render this view next (nothing happens when it is the current one)."""
        with self._wake:
            if view == self._view:
                return
            self._view, self.error = view, None
            self._generation += 1
            self._wake.notify()

    def latest(self) -> Frame | None:
        """The newest Frame of the current view (None before its first stage)."""
        with self._wake:
            return self._frame if self._frame_generation == self._generation else None

    def busy(self) -> bool:
        """True while the current view is not converged (the add-on then keeps redrawing)."""
        frame = self.latest()
        return self.error is None and not (frame is not None and frame.converged)

    def wait(self, timeout: float = 60.0) -> Frame | None:
        """Block until the current view converges (tests, benchmarks)."""
        end = time.perf_counter() + timeout
        while self.busy() and time.perf_counter() < end:
            time.sleep(0.005)
        return self.latest()

    def close(self) -> None:
        with self._wake:
            self._closed = True
            self._generation += 1
            self._wake.notify()
        self._thread.join(timeout=10.0)

    def _loop(self) -> None:
        done = 0
        while True:
            with self._wake:
                while not self._closed and (self._view is None or self._generation == done):
                    self._wake.wait()
                if self._closed:
                    return
                view, generation = self._view, self._generation
            stale = lambda: self._generation != generation  # noqa: E731
            try:
                for frame in render_stages(self.scene, self.settings, view, self.tracer, stale):
                    with self._wake:
                        if stale():
                            break
                        self._frame, self._frame_generation = frame, generation
            except Exception as error:  # shown by the add-on; the session stays usable
                self.error = str(error)
            done = generation
