"""What the exporter reads as Cycles renders it, or says where it does not: lights under
transforms Blender users make (parented to a non-uniformly scaled empty, scaled themselves),
and material values outside [0, 1] that Cycles keeps."""
import math

import numpy as np
import pytest

import blender_render as br
import bpy
import cycles_reference as cr
from addon.export import export_scene
from blend_scenes.make_light_scenes import diffuse_material
from stats import luminance

CYCLES_SAMPLES = 512


def floor_wall_box(scene):
    """A grey floor, a warm wall behind it and a red box, 64×48, direct light only."""
    br.add_mesh("Floor", [(-8, -8, 0), (8, -8, 0), (8, 4, 0), (-8, 4, 0)], [(0, 1, 2, 3)],
                material=diffuse_material("floor", (0.6, 0.6, 0.6)))
    br.add_mesh("Wall", [(-8, 2, 0), (8, 2, 0), (8, 2, 6), (-8, 2, 6)], [(0, 1, 2, 3)],
                material=diffuse_material("wall", (0.7, 0.6, 0.4)))
    br.add_box("Box", 0.4, 0.4, 0.8, diffuse_material("box", (0.8, 0.2, 0.2)), location=(0.5, 0, 0))
    br.add_camera((0, -7, 3), (math.radians(72.6), 0, 0), 64, 48, lens=35)
    scene.render.engine = "MANYLIGHTS"
    scene.manyl.indirect = False
    cr.centres_only(scene)


def compare(scene) -> tuple[float, float]:
    """(our image mean / Cycles', the largest |difference| of a pixel over Cycles' mean)."""
    ours = br.render_array(scene, "MANYLIGHTS")
    cycles = cr.render_cycles(scene, samples=CYCLES_SAMPLES, max_bounces=0)
    lo, lc = luminance(ours), luminance(cycles)
    return float(lo.mean() / lc.mean()), float(np.abs(lo - lc).max() / lc.mean())


def sheared_area_light(scene, parent_scale):
    """A rectangle area light, rotated, under an empty scaled `parent_scale`."""
    parent = bpy.data.objects.new("Parent", None)
    scene.collection.objects.link(parent)
    parent.location, parent.rotation_euler, parent.scale = (-1.0, -1.0, 2.5), (0.3, 0.0, 0.4), parent_scale
    light = br.add_light("Area", "AREA", (0, 0, 0), rotation=(0, 0.2, 0), energy=300.0, shape="RECTANGLE",
                         size=1.0, size_y=0.6)
    light.parent = parent


def export_warnings() -> list[str]:
    return export_scene(bpy.context.evaluated_depsgraph_get()).warnings


def test01_sheared_area_light_and_stretched_spot_are_reported(scene):
    """Under a parent scaled (3, 0.5, 1) a rotated area light's transform is sheared: Cycles
    emits along its −Z, 27° from the normal of its x–y plane along which ours emits (against
    Cycles: image mean 1.07, a wedge of floor Cycles leaves dark is lit; emitting along −Z
    from the same samples measured 0.82, as Cycles' area and sampling under shear are not the
    parallelogram's). A spot scaled (2, 1, 1) has a cone Cycles stretches and ours keeps round
    (a patch 38 × 20 pixels against our 20 × 20). Both are said; uniform scale is not."""
    floor_wall_box(scene)
    sheared_area_light(scene, (3.0, 0.5, 1.0))
    spot = br.add_light("Spot", "SPOT", (0.0, 0.0, 3.0), energy=800.0, spot_size=math.radians(40))
    spot.scale = (2.0, 1.0, 1.0)
    warnings = export_warnings()
    area = [w for w in warnings if w.startswith("area light 'Area'")]
    assert len(area) == 1 and "sheared" in area[0] and "27°" in area[0], warnings
    assert any(w.startswith("spot light 'Spot'") and "(2, 1, 1)" in w for w in warnings), warnings
    bpy.data.objects["Parent"].scale = (2.0, 2.0, 2.0)
    spot.scale = (1.5, 1.5, 1.5)
    assert not any(w.startswith(("area light", "spot light")) for w in export_warnings())


@pytest.mark.slow
def test02_area_light_under_a_uniformly_scaled_parent_matches_cycles(scene):
    """The same light under a parent scaled (2, 2, 2) (no shear): image mean within 1 % of
    Cycles', no pixel off by more than 15 % of the mean. Measured: 0.9993, 0.009."""
    floor_wall_box(scene)
    sheared_area_light(scene, (2.0, 2.0, 2.0))
    mean, worst = compare(scene)
    print(f"scaled area light: image mean {mean:.4f}, worst pixel {worst:.3f} of the mean")
    assert abs(mean - 1) <= 0.01 and worst <= 0.15


@pytest.mark.slow
def test03_base_colour_above_one_is_kept_as_cycles_keeps_it(scene):
    """A Principled base colour (1.6, 0.5, 0.2) on the box under a point light: Cycles keeps a
    diffuse base above 1 (it clamps only the metal's F0 and transmission tints), so do we — the
    red channel within 1 % of Cycles' on the box. Measured: 1.0000 (clamped to 1, as before:
    0.625 = 1/1.6)."""
    floor_wall_box(scene)
    bsdf = bpy.data.materials["box"].node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (1.6, 0.5, 0.2, 1.0)
    br.add_light("Key", "POINT", (-1.5, -1.5, 3.0), energy=800.0, shadow_soft_size=0.0)
    ours = br.render_array(scene, "MANYLIGHTS")
    cycles = cr.render_cycles(scene, samples=CYCLES_SAMPLES, max_bounces=0)
    box = cycles[..., 0] > 1.5 * cycles[..., 1]     # the box's pixels (direct light only)
    red = float(ours[..., 0][box].mean() / cycles[..., 0][box].mean())
    print(f"base colour above 1: red {red:.4f} of Cycles' on {int(box.sum())} box pixels")
    assert abs(red - 1) <= 0.01
