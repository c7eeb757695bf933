"""Render region (Render Properties ▸ Format ▸ Render Region, `render.use_border`) with and
without Crop to Render Region: only the region is rendered, it lands where Blender puts it,
and its pixels are those of the whole render."""

import bpy
import numpy as np

import blender_render as br
from addon import engine

BORDER = (0.26, 0.74, 0.1, 0.55)   # min x, max x, min y, max y (fractions of the frame)


def region_scene(scene):
    br.ground_box_point(scene, "Box")
    # Edge samples stay on (the default), their budget off: one that binds is the region's own
    # (edges.py), and this 40×30 frame is mostly edges.
    scene.manyl.edge_budget = 0.0


def render_passes(scene, path, border=None, crop=False):
    r = scene.render
    r.use_border = border is not None
    r.use_crop_to_border = crop
    if border is not None:
        r.border_min_x, r.border_max_x, r.border_min_y, r.border_max_y = border
    br.set_multilayer_output(scene, path)
    bpy.ops.render.render(write_still=True)
    # "ViewLayer.Depth.ViewLayer.Depth.Z" → "Depth.Z"; rows from the bottom, like rect
    return {k.split("ViewLayer.")[-1]: v[::-1] for k, v in br.read_multilayer(path).items()}


def test01_border_renders_only_the_region_where_blender_puts_it(scene, tmp_path):
    region_scene(scene)
    whole = render_passes(scene, tmp_path / "whole.exr")
    whole_points = engine.LAST_STATS["gather_points"]
    x0, y0, x1, y1 = 10, 3, 29, 16   # int(0.26·40), int(0.1·30), int(0.74·40), int(0.55·30)
    assert engine.render_region(scene.render, 40, 30) is None  # use_border is off
    border = render_passes(scene, tmp_path / "border.exr", BORDER)
    assert engine.LAST_STATS["region"] == (x0, y0, x1, y1)
    assert engine.LAST_STATS["pixels"] == (x1 - x0) * (y1 - y0)
    assert engine.LAST_STATS["gather_points"] < whole_points
    inside = np.zeros((30, 40), bool)
    inside[y0:y1, x0:x1] = True
    for name, image in whole.items():
        assert border[name].shape == image.shape, name  # without crop: the whole frame
        assert np.array_equal(border[name][inside], image[inside]), f"{name} differs in the region"
        # Outside, Blender's empty pixel: 0 (alpha 0 too), its 1e11 "no depth" for Depth.
        empty = 1e11 if name.endswith("Depth.Z") else 0.0
        assert np.all(border[name][~inside] == np.float32(empty)), f"{name} outside the region"
    assert whole["Combined"][inside][:, 3].min() == 1.0 and whole["Combined"][inside][:, 0].max() > 0


def test02_crop_gives_an_image_of_the_region(scene, tmp_path):
    region_scene(scene)
    whole = render_passes(scene, tmp_path / "whole.exr")
    crop = render_passes(scene, tmp_path / "crop.exr", BORDER, crop=True)
    for name, image in whole.items():
        assert crop[name].shape == (13, 19) + image.shape[2:], name
        assert np.array_equal(crop[name], image[3:16, 10:29]), f"{name} differs in the cropped region"
