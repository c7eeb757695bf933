"""Render settings: one dataclass shared by the add-on panel, build.py render and the tests."""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, fields

#: Camera samples one tile holds at most (about 300 bytes each with their rays: ~80 MB).
MAX_TILE_SAMPLES = 1 << 18

#: The most filter samples an edge pixel may get (RenderSettings.edge_spp).
MAX_EDGE_SPP = 1024

METHODS = ("auto", "exhaustive", "lightcuts", "mdlc", "mrcs")
ERROR_RULES = ("pixel", "cluster")
PIXEL_FILTERS = ("box", "gaussian", "blackman_harris")   # Cycles' film filter types


#: (method, error rule) → the estimate_depth and error_z that None stands for. Lightcuts' pixel
#: rule: one fresh light per cluster, σ ≤ bound/2, z measured on bench_error's scenes (issue 13:
#: ≥ 95 % of pixels within 2 %, ≥ 10× fewer rays than exhaustive); Walter's rule: four
#: representatives (issue 4's accuracy, bench_lightcuts); mdlc: z 0.3 (bench_mdlc).
RULE_DEFAULTS = {("lightcuts", "pixel"): (0, 0.6), ("lightcuts", "cluster"): (2, 0.6),
                 ("mdlc", "pixel"): (2, 0.3), ("mdlc", "cluster"): (2, 0.3)}


@dataclass
class RenderSettings:
    method: str = "auto"          # auto | exhaustive | lightcuts | mdlc | mrcs
    threshold: float = 0.02       # lightcuts relative error threshold (Weber's law, 2 %)
    max_cut: int = 1000           # lightcuts largest cut per gather point
    estimate_depth: int | None = None  # lightcuts and mdlc: a cluster is estimated from its descendants
                                  # this deep (0 = one representative, Walter 2005; 2 = four, see
                                  # lightcuts.h); None: the rule's own (RULE_DEFAULTS)
    error_rule: str = "cluster"   # lightcuts stop test: "cluster" is Walter 2005's (every cluster below
                                  # the threshold); "pixel" bounds the pixel's total error and evaluates
                                  # the cut with fresh representatives (unbiased; fewer rays, more CPU)
    mdlc_error_rule: str = "pixel"  # mdlc's stop test: "pixel" (fresh gather and light draws per pair,
                                  # threshold / √spp: its error falls with samples, mdlc.h) or
                                  # "cluster" (Walter 2006, per pair; its error grows with spp)
    error_z: float | None = None  # pixel rules: stop when error_z × √Σσ² ≤ threshold × estimate;
                                  # None: the method's own (RULE_DEFAULTS)
    share_cut: bool = False       # pixel rule, spp > 1: a pixel's camera samples share one cut, chosen
                                  # at its first sample and evaluated at each (lightcuts.h, shared cut)
    share_depth: int = -1         # … the frontier depth of each sample's draws; -1: estimate_depth −
                                  # ⌊log2 samples⌋ (the first stage's deviation bound; 0 at 4 spp)
    rows: int = 300               # MRCS sampled rows (pixels)
    columns: int = 900            # MRCS clusters (rendered columns), per slice
    mrcs_slices: int = 0          # MRCS: image slices, each with its own rows, clustering and columns
                                  # (LightSlice-like); 0 = chosen from a probe of the lights' footprints
                                  # (methods.choose_slices), 1 = the paper's one image-wide clustering
    light_budget: int = 10000     # total point lights for area/emissive/world/sun emitters
    # Indirect light is on by default, with Cycles' default diffuse bounces (4), as a scene
    # rendered by Cycles would be (the add-on reads the scene's own Cycles bounces).
    indirect: bool = True         # instant-radiosity indirect light (VPLs)
    vpls: int = 10000             # VPL count
    bounces: int = 4              # indirect bounces (VPL path length)
    clamp: float | None = None    # bound on cos/d² of VPLs; None = derived from the VPL footprint
                                  # (vpl.py, vpl_clamp), 0 = off
    # Camera paths through mirrors and glass (specular.py), Cycles' Light Paths defaults (the
    # add-on reads the scene's): Total, Glossy and Transmission bounces; the first
    # `specular_splits` reflect-and-refract events of a path follow both branches.
    max_bounces: int = 12
    glossy_bounces: int = 4
    transmission_bounces: int = 12
    specular_splits: int = 4
    spp: int = 1                  # camera samples per pixel
    pixel_filter: str = "box"     # spp > 1: Cycles' pixel filter, box | gaussian | blackman_harris
    filter_width: float = 1.0     # … its width in pixels (the add-on takes the scene's Cycles film
                                  # settings: Blackman-Harris 1.5 by default; box is always 1)
    # Edge sampling (edges.py), with spp = 1: every pixel's centre is shaded, and a pixel whose
    # centre value differs from a neighbour's by more than edge_contrast (|a − b| / (a + b), in
    # some channel) gets edge_spp filter samples instead (4 on a weak edge). 0 = off (the pixel
    # centres alone). The add-on's panel and build.py render default to 9 (anti-aliasing by
    # default); RenderSettings keeps 0, the plain centre samples, for scripts and the tests that
    # compare methods pixel by pixel.
    edge_spp: int = 0
    edge_contrast: float = 0.2
    edge_budget: float = 1.0      # … their cost (samples × the centre's cut size) at most this × the
                                  # centres' (edges.choose_samples); 0 = no limit
    tile_size: int = 64           # pixels per tile side
    threads: int = 0              # tiles rendered at once; 0 = every core (VPL tracing: vpl.TRACE_THREADS)
    seed: int = 0
    error_pixels: int = 256       # pixels rendered again exhaustively at the end: stats["measured_error"]
    error_budget: float = 0.1     # … at most this fraction of the shading time (fewer pixels if needed)
    # 'auto' renders exhaustively when the scene has fewer lights: there it is exact and as fast
    # (Cornell box, direct light, 96²: exhaustive 0.30 s vs lightcuts 0.39 s at 512 lights, 0.67 vs
    # 0.40 s at 2048; with spot cones culling, exhaustive wins to ~1000 lights and beyond).
    exhaustive_below: int = 1024

    def __post_init__(self):
        if self.method not in METHODS:
            raise ValueError(f"unknown method {self.method!r}; one of {', '.join(METHODS)}")
        for name, low in (("max_cut", 1), ("rows", 1), ("columns", 1), ("mrcs_slices", 0), ("light_budget", 1),
                          ("vpls", 0), ("bounces", 0), ("max_bounces", 0), ("glossy_bounces", 0),
                          ("transmission_bounces", 0), ("specular_splits", 0), ("error_pixels", 0), ("spp", 1), ("edge_spp", 0), ("tile_size", 1), ("threads", 0)):
            value = getattr(self, name)
            if int(value) != value or value < low:
                raise ValueError(f"{name} must be an integer ≥ {low}, got {value!r}")
        if self.mdlc_error_rule not in ERROR_RULES:
            raise ValueError(f"mdlc_error_rule must be one of {', '.join(ERROR_RULES)}, got {self.mdlc_error_rule!r}")
        if self.error_rule not in ERROR_RULES:
            raise ValueError(f"error_rule must be one of {', '.join(ERROR_RULES)}, got {self.error_rule!r}")
        if self.pixel_filter not in PIXEL_FILTERS:
            raise ValueError(f"pixel_filter must be one of {', '.join(PIXEL_FILTERS)}, got {self.pixel_filter!r}")
        if not (math.isfinite(self.filter_width) and self.filter_width > 0.0):
            raise ValueError(f"filter_width must be a finite number > 0 (pixels), got {self.filter_width!r}")
        if self.edge_spp > MAX_EDGE_SPP:
            raise ValueError(f"edge_spp must be at most {MAX_EDGE_SPP} (use spp for uniform samples), got {self.edge_spp!r}")
        if not (math.isfinite(self.edge_budget) and self.edge_budget >= 0.0):
            raise ValueError(f"edge_budget must be a finite number ≥ 0 (0 = no limit), got {self.edge_budget!r}")
        if not (math.isfinite(self.edge_contrast) and 0.0 < self.edge_contrast < 1.0):
            raise ValueError(f"edge_contrast must be in (0, 1), got {self.edge_contrast!r}")
        if not self.error_budget > 0.0:
            raise ValueError(f"error_budget must be > 0, got {self.error_budget!r}")
        if self.error_z is not None and not (math.isfinite(self.error_z) and self.error_z > 0.0):
            raise ValueError(f"error_z must be a finite number > 0 or None (the rule's own), got {self.error_z!r}")
        if self.estimate_depth is not None and self.estimate_depth not in (0, 1, 2):
            raise ValueError(f"estimate_depth must be 0, 1, 2 or None (the rule's own), got {self.estimate_depth!r}")
        depth = self.rule_settings("lightcuts")[0]
        if self.share_depth != -1 and self.share_depth not in range(depth + 1):
            raise ValueError(f"share_depth must be -1 (auto) or 0 … estimate_depth ({depth}), "
                             f"got {self.share_depth!r}")
        if not 0.0 <= self.threshold < 1.0:
            raise ValueError(f"threshold must be in [0, 1), got {self.threshold!r}")
        self.path_limits()  # validates the bounces and splits
        if self.clamp is not None and not self.clamp >= 0.0:
            raise ValueError(f"clamp must be ≥ 0 (0 = off) or None (auto), got {self.clamp!r}")

    def shares_cut(self) -> bool:
        """Whether lightcuts shares each pixel's cut among its camera samples (share_cut)."""
        return bool(self.share_cut) and self.error_rule == "pixel" and self.spp > 1

    def rule_settings(self, method: str) -> tuple[int, float]:
        """(estimate_depth, error_z) of `method` ("lightcuts" or "mdlc") under its error rule:
        the ones set, else RULE_DEFAULTS'."""
        rule = self.mdlc_error_rule if method == "mdlc" else self.error_rule
        depth, z = RULE_DEFAULTS[method, rule]
        return (depth if self.estimate_depth is None else self.estimate_depth,
                z if self.error_z is None else self.error_z)

    def edge_samples(self) -> int:
        """The filter samples of an edge pixel (edges.py): edge_spp with spp = 1 and
        edge_spp > 1, else 0 (no edge sampling: spp samples every pixel)."""
        return self.edge_spp if self.spp == 1 and self.edge_spp > 1 else 0

    def samples_per_pixel_at_most(self) -> int:
        """The most camera samples one pixel may get (spp, or edge_spp where edge sampling is on)."""
        return max(self.spp, self.edge_samples())

    def tile_side(self) -> int:
        """Pixels per tile side: `tile_size`, smaller when there are many samples per pixel, so
        that a tile's gather points (made tile by tile) stay within MAX_TILE_SAMPLES."""
        return max(1, min(self.tile_size, math.isqrt(MAX_TILE_SAMPLES // self.samples_per_pixel_at_most())))

    def camera_samples(self) -> dict:
        """gather_points' keyword arguments for this render's camera samples."""
        return dict(spp=self.spp, seed=self.seed, pixel_filter=self.pixel_filter, filter_width=self.filter_width,
                    limits=self.path_limits())

    def path_limits(self):
        """The camera paths' bounce limits (specular.PathLimits)."""
        from .specular import PathLimits
        return PathLimits(self.max_bounces, self.glossy_bounces, self.transmission_bounces,
                          self.specular_splits)

    def worker_threads(self) -> int:
        """The number of threads `threads` asks for (0: every core of this machine)."""
        return self.threads or os.cpu_count() or 1

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}
