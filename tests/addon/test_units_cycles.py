"""Units are right: for a diffuse scene, our exhaustive render with direct light only — through
the Render-button path (build the .blend scene, export, render with the MANYLIGHTS engine) —
matches a converged Cycles render of the same Blender scene (max_bounces = 0, radius 0),
separately for a point, a spot and a sun light (docs/DESIGN.md, "Units and the oracle for them").

The measures: the worst channel's relative difference of the image means (≤ 2 %) and the
per-pixel relative RMSE (≤ 2 %), so a wrong falloff or cone cannot hide behind a right mean.
Measured: ≤ 1e-4 for both (Cycles point-samples the pixel centres, as we do).
"""
import bpy
import numpy as np
import pytest

import blender_render as br
import cycles_reference as cr
from blend_scenes import light_scenes as ls
from blend_scenes.make_light_scenes import build_spec
from stats import mean_relative_difference, relative_rmse

SPECS = {"point": ls.point_spec, "spot": ls.spot_spec,
         "sun": lambda w, h: ls.sun_spec(w, h, angle=0.0)}


@pytest.mark.slow
@pytest.mark.parametrize("kind", list(SPECS))
def test01_direct_light_matches_cycles(kind):
    spec = SPECS[kind](48, 36)
    scene = build_spec(spec)
    br.ensure_registered()
    cr.centres_only(scene)
    scene.manyl.method = "EXHAUSTIVE"
    scene.manyl.indirect = False   # direct light against Cycles' max_bounces = 0
    ours = br.render_array(scene, "MANYLIGHTS")
    cycles = cr.render_cycles(scene, samples=64)
    assert np.all(np.isfinite(ours))
    assert ours.mean() > 1e-3, "the scene should be lit"
    mrd, rmse = mean_relative_difference(ours, cycles), relative_rmse(ours, cycles)
    print(f"{kind}: mean relative difference {mrd:.2e}, relative RMSE {rmse:.2e}")
    assert mrd <= 0.02 and rmse <= 0.02
    if kind == "spot":  # the cone edge and its blend band are in view
        lum = ours.sum(axis=-1)
        assert (lum == 0).mean() > 0.1 and ((lum > 0) & (lum < 0.5 * lum.max())).mean() > 0.05


def metal_spheres_scene(distribution: str):
    """Two white metal spheres (roughness 0.4 and 0.7, shaded smooth) and a blue dielectric
    under one point light, nothing else in view: the glossy lobe's energy, seen from the
    camera, against Cycles."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    for i, (roughness, metallic, colour) in enumerate(((0.4, 1.0, (0.9, 0.9, 0.9)), (0.7, 1.0, (0.9, 0.9, 0.9)),
                                                       (0.5, 0.0, (0.1, 0.3, 0.8)))):
        bpy.ops.mesh.primitive_uv_sphere_add(radius=0.7, location=(-1.6 + 1.6 * i, 0, 0.7), segments=48, ring_count=24)
        obj = bpy.context.active_object
        bpy.ops.object.shade_smooth()
        mat = bpy.data.materials.new(f"m{i}")
        mat.use_nodes = True
        bsdf = mat.node_tree.nodes["Principled BSDF"]
        bsdf.inputs["Base Color"].default_value = (*colour, 1.0)
        bsdf.inputs["Metallic"].default_value = metallic
        bsdf.inputs["Roughness"].default_value = roughness
        bsdf.distribution = distribution
        obj.data.materials.append(mat)
    light = bpy.data.objects.new("Point", bpy.data.lights.new("Point", "POINT"))
    light.data.energy, light.data.shadow_soft_size = 800.0, 0.0
    light.location = (0.0, -4.0, 3.0)
    scene.collection.objects.link(light)
    cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    cam.location = (0.0, -6.0, 2.2)
    cam.rotation_euler = (np.radians(78), 0.0, 0.0)
    scene.collection.objects.link(cam)
    scene.camera = cam
    scene.world = bpy.data.worlds.new("World")
    scene.world.color = (0.0, 0.0, 0.0)
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 96, 48, 100
    return scene


@pytest.mark.slow
def test02_glossy_metals_match_cycles_multiscatter_and_single():
    """Rough metals in Blender's default Multiscatter GGX and in GGX (shading.h: single
    scattering, and its energy-compensated form) against Cycles: image means within 2 %. The
    two distributions differ by more than 5 % here, so the test tells them apart."""
    means = {}
    for distribution in ("MULTI_GGX", "GGX"):
        scene = metal_spheres_scene(distribution)
        br.ensure_registered()
        cr.centres_only(scene)
        scene.manyl.method = "EXHAUSTIVE"
        scene.manyl.indirect = False
        ours = br.render_array(scene, "MANYLIGHTS")
        cycles = cr.render_cycles(scene, samples=128)
        mrd = mean_relative_difference(ours, cycles)
        print(f"{distribution}: mean relative difference {mrd:.2e}")
        assert mrd <= 0.02
        means[distribution] = cycles.mean()
    assert means["MULTI_GGX"] > 1.05 * means["GGX"]
