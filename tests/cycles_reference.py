"""Cycles references for the light tests: render a blend_scenes/light_scenes.py Spec (built in
bpy by blend_scenes/make_light_scenes.py, the same numbers as its manyl_core.Scene) with
Cycles (the bpy module) to a float array.

Until the add-on's exporter exists, every test builds both scenes side by side this way. Images come back H×W×3 float64 with row 0 at the bottom, like our passes
(EXR rows run top to bottom, so they are flipped on reading).
"""
from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

import bpy
import OpenEXR

from blend_scenes.make_light_scenes import STUDIO_WORLDS, build_spec  # noqa: F401

# Cycles' BOX filter ignores its width (measured: edge pixels come out anti-aliased at 0.01);
# a GAUSSIAN of width 0.01 samples the pixel centre, as our gather points do.
FILTER = "GAUSSIAN"


def centres_only(scene):
    """Our renders of `scene` sample the pixel centres alone (Edge Samples 0; edges.py), as the
    default reference here does (a 0.01-pixel Gaussian): a per-pixel comparison needs the same
    sample positions on both sides. Returns the scene."""
    import blender_render
    blender_render.ensure_registered()
    scene.manyl.edge_spp = 0
    return scene


def render_cycles(scene, samples: int, max_bounces: int = 0, seed: int = 0, denoise: bool = False,
                  glossy: bool = False, pixel_filter: tuple = (FILTER, 0.01),
                  specular_bounces: int = 0) -> np.ndarray:
    """Render with Cycles on the CPU, no denoising (unless `denoise`: OpenImageDenoise), a Gaussian filter of width 0.01 pixel (one
    sample position per pixel centre, as our gather points), direct light only unless
    `max_bounces` > 0 (then diffuse bounces only; with `glossy`, glossy bounces and reflective
    caustics too, the light VPLs carry off glossy surfaces). `pixel_filter`: (type, width) of
    Cycles' film filter instead. `specular_bounces` > 0: camera paths through mirrors and glass
    (issue 14): that many glossy and transmission bounces, Total = max_bounces +
    specular_bounces, caustics off (our shadow rays stop at glass and mirrors). Returns H×W×3
    float64, row 0 at the bottom."""
    scene.render.engine = "CYCLES"
    cy = scene.cycles
    cy.device = "CPU"
    cy.samples = samples
    cy.use_adaptive_sampling = False
    cy.use_denoising = denoise
    if denoise:
        cy.denoiser = "OPENIMAGEDENOISE"
    cy.seed = seed
    cy.max_bounces = max_bounces + specular_bounces
    cy.diffuse_bounces = max_bounces
    cy.glossy_bounces = max_bounces if glossy else specular_bounces
    cy.transmission_bounces = specular_bounces
    cy.volume_bounces = 0
    # Cycles counts a ray through a light's own shape (a point or spot of some radius) as a
    # transparent bounce: at 0 the path ends there, so every sphere light blocks the indirect
    # light of the others (600 lights of 4 cm in a closed room read indirect 0.590 against 0.684
    # at 8, the same as with radius 0). Our lights have no shape: let paths through them.
    cy.transparent_max_bounces = 8
    cy.sample_clamp_direct = 0.0
    cy.sample_clamp_indirect = 0.0
    cy.caustics_reflective = glossy   # light reflected by glossy surfaces onto diffuse ones
    cy.caustics_refractive = False
    cy.blur_glossy = 0.0
    cy.pixel_filter_type, cy.filter_width = pixel_filter
    scene.render.filter_size = 0.01
    scene.render.film_transparent = False
    scene.view_settings.view_transform = "Standard"
    scene.render.threads_mode = "AUTO"
    return render_still_rgb(scene)


def render_still_rgb(scene) -> np.ndarray:
    """Render the scene with its engine to a single-layer 32-bit EXR and read back its RGB
    (H×W×3 float64, row 0 at the bottom)."""
    settings = scene.render.image_settings
    if hasattr(settings, "media_type"):  # 5.0: media type before file format
        settings.media_type = "IMAGE"
    settings.file_format = "OPEN_EXR"
    settings.color_depth = "32"
    settings.exr_codec = "ZIP"
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "render.exr"
        scene.render.filepath = str(path)
        scene.render.use_file_extension = False
        bpy.ops.render.render(write_still=True)
        return read_exr_rgb(path)


def read_exr_rgb(path) -> np.ndarray:
    """RGB of a single-part EXR as H×W×3 float64 with row 0 at the bottom."""
    with OpenEXR.File(str(path)) as f:
        channels = f.parts[0].channels
        if "RGB" in channels:
            rgb = np.asarray(channels["RGB"].pixels, np.float64)
        elif "RGBA" in channels:
            rgb = np.asarray(channels["RGBA"].pixels, np.float64)[..., :3]
        else:
            rgb = np.stack([np.asarray(channels[c].pixels, np.float64) for c in "RGB"], axis=-1)
    return rgb[::-1].copy()


def render_spec(spec, samples: int, max_bounces: int = 0) -> np.ndarray:
    """Cycles' image of a Spec (see render_cycles)."""
    return render_cycles(build_spec(spec), samples, max_bounces)
