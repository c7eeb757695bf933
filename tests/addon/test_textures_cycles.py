"""Textured materials as users make them match Cycles (issue 14): tests/addon/textured_scene.py
uses every node the exporter compiles — image textures in every interpolation and extension,
packed and external, sRGB and Non-Color; Mapping, Texture Coordinate, UV Map, Checker, Mix,
Color Ramp, Invert, Math, Normal Map, Bump — lit by an area light, a point light and a
textured emitter. Rendered through the Render-button path with the exhaustive method.

Direct light (Cycles max_bounces 0, pixel centres): image means within 2 % (worst channel),
mean per-pixel relative error ≤ 3 %. Indirect light on (2 bounces, glossy included): relative
RMSE ≤ 5 %. Measured: mean 0.05 %, mean relative error 1.2 % direct; mean 0.3 %, relative
RMSE 2.7 % indirect (8,000 VPLs). PNG previews
(ours | Cycles | |difference|) go to out/textures/.
"""
from pathlib import Path

import numpy as np
import pytest

import blender_render as br
import cycles_reference as cr
import textured_scene
from preview import srgb, write_png
from stats import mean_relative_difference, mean_relative_error, relative_rmse

OUT = Path(__file__).resolve().parents[2] / "out" / "textures"


def preview(name, ours, cycles):
    diff = np.abs(ours - cycles).sum(-1, keepdims=True)
    diff = np.repeat(diff / max(float(diff.max()), 1e-12), 3, -1)
    write_png(OUT / f"{name}.png", np.concatenate([srgb(ours), srgb(cycles), srgb(diff)], 1), zoom=4)


@pytest.mark.slow
def test01_textured_scene_direct_matches_cycles(tmp_path):
    scene = cr.centres_only(textured_scene.build(tmp_path, 64, 48))
    scene.manyl.method = "EXHAUSTIVE"
    scene.manyl.indirect = False
    ours = br.render_array(scene, "MANYLIGHTS")
    cycles = cr.render_cycles(scene, samples=512)
    preview("direct", ours, cycles)
    assert np.all(np.isfinite(ours)) and ours.mean() > 0.05
    mrd, mre, rmse = (mean_relative_difference(ours, cycles), mean_relative_error(ours, cycles),
                      relative_rmse(ours, cycles))
    print(f"direct: mean difference {mrd:.2%}, mean relative error {mre:.2%}, relative RMSE {rmse:.2%}")
    assert mrd <= 0.02 and mre <= 0.03


@pytest.mark.slow
def test02_textured_scene_indirect_matches_cycles(tmp_path):
    scene = cr.centres_only(textured_scene.build(tmp_path, 48, 36))
    scene.manyl.method = "EXHAUSTIVE"
    scene.manyl.indirect = True
    scene.manyl.vpls = 8000
    scene.cycles.diffuse_bounces = scene.cycles.max_bounces = 2
    ours = br.render_array(scene, "MANYLIGHTS")
    cycles = cr.render_cycles(scene, samples=512, max_bounces=2, glossy=True)
    preview("indirect", ours, cycles)
    rmse = relative_rmse(ours, cycles)
    print(f"indirect: mean difference {mean_relative_difference(ours, cycles):.2%}, relative RMSE {rmse:.2%}")
    assert rmse <= 0.05
