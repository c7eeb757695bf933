"""Camera and export are exact: our camera rays are Blender's (its own view frame), and the
primary hit points equal Blender's Scene.ray_cast along the same rays, within 1e-4 of the
scene size, for perspective, orthographic and shifted cameras and for instanced objects."""
import math

import bpy
import numpy as np
import pytest
from mathutils import Vector

import blender_render as br
from addon.export import export_scene
from manyl_core.camera import camera_rays, pixel_grid
from manyl_core.gather import gather_points
from manyl_core.tracer import Tracer

CAMERAS = {
    "perspective": dict(type="PERSP", lens=35.0),
    "orthographic": dict(type="ORTHO", ortho_scale=5.0),
    "shifted": dict(type="PERSP", lens=50.0, shift_x=0.15, shift_y=-0.1, sensor_fit="VERTICAL"),
    "ortho_shifted": dict(type="ORTHO", ortho_scale=4.0, shift_x=-0.2, sensor_fit="HORIZONTAL"),
}


def build_scene(camera_props, width=40, height=30, pixel_aspect=(1.0, 1.0)):
    scene = bpy.context.scene
    mat = br.diffuse_material("grey", (0.5, 0.5, 0.5))
    br.add_plane("Ground", size=20.0, material=mat)
    # A bumpy, rotated, scaled object with modifiers (evaluated mesh is exported).
    bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=2, radius=1.0, location=(0.5, 0.2, 1.2))
    ico = bpy.context.active_object
    ico.scale = (1.0, 0.6, 1.3)
    ico.rotation_euler = (0.3, 0.2, 0.9)
    ico.modifiers.new("sub", "SUBSURF").levels = 1
    # Instances: a collection instanced twice by empties.
    coll = bpy.data.collections.new("Instanced")
    bpy.ops.mesh.primitive_cube_add(size=0.8, location=(0, 0, 0))
    cube = bpy.context.active_object
    for c in cube.users_collection:
        c.objects.unlink(cube)
    coll.objects.link(cube)
    for i, loc in enumerate([(-1.5, 1.0, 0.4), (1.8, -1.2, 0.6)]):
        empty = bpy.data.objects.new(f"Inst{i}", None)
        empty.instance_type = "COLLECTION"
        empty.instance_collection = coll
        empty.location = loc
        empty.rotation_euler = (0, 0, 0.5 * i + 0.2)
        scene.collection.objects.link(empty)
    br.add_camera((6.0, -5.0, 4.0), (math.radians(62), 0, math.radians(50)), width, height, **camera_props)
    scene.render.pixel_aspect_x, scene.render.pixel_aspect_y = pixel_aspect
    return scene


@pytest.mark.parametrize("name", list(CAMERAS))
def test01_camera_rays_are_blenders(scene, name):
    """Directions (perspective) or origins (orthographic) through the four frame corners and
    the centre match the camera's own view_frame."""
    build_scene(CAMERAS[name], pixel_aspect=(1.0, 1.3) if name == "shifted" else (1.0, 1.0))
    depsgraph = bpy.context.evaluated_depsgraph_get()
    core = export_scene(depsgraph)
    cam_ob = scene.camera
    frame = [np.array(v) for v in cam_ob.data.view_frame(scene=scene)]  # TR, BR, BL, TL (local)
    w, h = core.camera.width, core.camera.height
    # Image positions of the frame's corners: (w, h), (w, 0), (0, 0), (0, h).
    px = np.array([w, w, 0, 0, w / 2], np.float64)
    py = np.array([h, 0, 0, h, h / 2], np.float64)
    origins, directions, _ = camera_rays(core.camera, px, py)
    m = np.array(cam_ob.matrix_world)
    corners = frame + [0.25 * sum(frame)]
    for i, local in enumerate(corners):
        if core.camera.type == "PERSP":
            expected = m[:3, :3] @ local
            expected /= np.linalg.norm(expected)
            np.testing.assert_allclose(directions[i], expected, atol=2e-6)
        else:
            expected = m[:3, :3] @ np.array([local[0], local[1], 0.0]) + m[:3, 3]
            got = origins[i] + core.origin - directions[i] * core.camera.clip_start
            np.testing.assert_allclose(got, expected, atol=2e-5)


@pytest.mark.parametrize("name", list(CAMERAS))
def test02_hits_equal_blender_ray_cast(scene, name):
    build_scene(CAMERAS[name])
    depsgraph = bpy.context.evaluated_depsgraph_get()
    core = export_scene(depsgraph)
    tracer = Tracer(core.vertices, core.triangles)
    g = gather_points(core, tracer)
    assert g.hit.mean() > 0.5
    origins, directions, _ = camera_rays(core.camera, *[a[g.pixel] for a in pixel_grid(core.camera)])
    tolerance = 1e-4 * core.extent
    checked = 0
    for k in np.flatnonzero(g.hit)[::7]:
        o = origins[k] + core.origin
        ok, location, *_ = scene.ray_cast(depsgraph, Vector(o), Vector(directions[k]))
        assert ok, f"Blender misses the ray of pixel {g.pixel[k]} that we hit"
        ours = g.position[k].astype(np.float64) + core.origin
        assert np.linalg.norm(np.array(location) - ours) <= tolerance
        checked += 1
    assert checked > 100
    for k in np.flatnonzero(~g.hit)[::5]:
        ok, *_ = scene.ray_cast(depsgraph, Vector(origins[k] + core.origin), Vector(directions[k]))
        assert not ok, f"Blender hits the ray of pixel {g.pixel[k]} that we miss"
    # Both instances of the collection are in the export.
    assert core.object_names.count("Cube") == 2


def test03_export_reads_lights_materials_world(scene):
    mat = bpy.data.materials.new("Gold")
    mat.use_nodes = True
    bsdf = mat.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (1.0, 0.7, 0.2, 1.0)
    bsdf.inputs["Metallic"].default_value = 1.0
    bsdf.inputs["Roughness"].default_value = 0.3
    bsdf.inputs["Emission Strength"].default_value = 0.0
    br.add_plane("P", material=mat)
    br.add_camera((0, 0, 5), (0, 0, 0), 16, 16)
    light = br.add_light("Spot", "SPOT", (1, 2, 3), energy=50.0, color=(1.0, 0.5, 0.25),
                         spot_size=math.radians(40), spot_blend=0.2)
    light.data.exposure = 1.0
    scene.world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.1, 0.2, 0.3, 1)
    scene.world.node_tree.nodes["Background"].inputs["Strength"].default_value = 2.0
    core = export_scene(bpy.context.evaluated_depsgraph_get())
    m = core.materials[core.tri_material[0]]
    assert m.name == "Gold" and m.metallic == 1.0 and abs(m.roughness - 0.3) < 1e-6
    np.testing.assert_allclose(m.base_color, (1.0, 0.7, 0.2), rtol=1e-6)
    (l,) = core.lights
    assert l.type == "SPOT" and l.power == 50.0
    np.testing.assert_allclose(l.color, (2.0, 1.0, 0.5), rtol=1e-6)  # × 2^exposure
    np.testing.assert_allclose(l.matrix_world[:3, 3] + core.origin, (1, 2, 3), atol=1e-6)
    assert abs(l.spot_size - math.radians(40)) < 1e-6
    np.testing.assert_allclose(np.asarray(core.world.color) * core.world.strength, (0.2, 0.4, 0.6), rtol=1e-6)


def test04_export_reads_glass_and_the_light_path_bounces():
    """Principled Transmission Weight and the Glass BSDF (colour, roughness, IOR) reach the
    Scene as transmission materials, and Cycles' Total/Glossy/Transmission bounces reach the
    RenderSettings (issue 14)."""
    from addon.export import cycles_path_bounces
    from blend_scenes import light_scenes as ls
    from blend_scenes.make_light_scenes import build_spec
    spec = ls.cornell_specular_spec(8, 8, segments=8, rings=4)
    spec.meshes[-1].material = ls.Material("glassbsdf", base_color=(0.9, 0.8, 0.7), roughness=0.02, ior=1.6,
                                           transmission=1.0, glass=True)
    spec.meshes.append(ls.MeshSpec("Principled", *ls.quad((0, 0.3, 0.3), (0.05, 0, 0), (0, 0, 0.05)),
                                   ls.Material("clear", base_color=(0.5, 0.9, 1.0), roughness=0.0, ior=1.33,
                                               transmission=0.75)))
    scene = build_spec(spec)
    scene.cycles.max_bounces, scene.cycles.glossy_bounces, scene.cycles.transmission_bounces = 7, 3, 5
    core = export_scene(bpy.context.evaluated_depsgraph_get())
    mats = {m.name: m for m in core.materials}
    g, c, mirror = mats["glassbsdf"], mats["clear"], mats["mirror"]
    assert g.glass and g.transmission == 1.0 and g.ior == pytest.approx(1.6)
    assert g.base_color == pytest.approx((0.9, 0.8, 0.7)) and g.roughness == pytest.approx(0.02)
    assert not c.glass and c.transmission == pytest.approx(0.75) and c.ior == pytest.approx(1.33)
    assert mirror.metallic == 1.0 and mirror.roughness == 0.0 and mirror.transmission == 0.0
    assert not any("Transmission" in w for w in core.warnings)
    assert cycles_path_bounces(scene) == {"max_bounces": 7, "glossy_bounces": 3, "transmission_bounces": 5}
    from addon import engine
    br.ensure_registered()
    settings = engine.render_settings(scene.manyl, 1, scene)
    assert (settings.max_bounces, settings.glossy_bounces, settings.transmission_bounces) == (7, 3, 5)


def test05_materials_without_a_surface_render_black_and_others_are_named(scene):
    """A node material whose output has no Surface link, or that has no Material Output, is
    black in Cycles: exported black (no reflection, no emission) and said; an unsupported
    shader is named by its label (a Glossy BSDF, not 'ShaderNodeBsdfAnisotropic'); the light
    soft falloff is read (on by default)."""
    unlinked = bpy.data.materials.new("Unlinked")
    unlinked.use_nodes = True
    tree = unlinked.node_tree
    tree.links.remove(tree.nodes["Material Output"].inputs["Surface"].links[0])
    no_output = bpy.data.materials.new("NoOutput")
    no_output.use_nodes = True
    no_output.node_tree.nodes.remove(no_output.node_tree.nodes["Material Output"])
    glossy = bpy.data.materials.new("Shiny")
    glossy.use_nodes = True
    nodes = glossy.node_tree.nodes
    node = nodes.new("ShaderNodeBsdfGlossy")
    glossy.node_tree.links.new(node.outputs[0], nodes["Material Output"].inputs["Surface"])
    for i, mat in enumerate((unlinked, no_output, glossy)):
        plane = br.add_plane(f"P{i}", size=1.0, material=mat)
        plane.location.x = 1.5 * i
    br.add_camera((0, 0, 5), (0, 0, 0), 16, 16)
    light = br.add_light("Bulb", "POINT", (0, 0, 2), energy=10.0, shadow_soft_size=0.2)
    core = export_scene(bpy.context.evaluated_depsgraph_get())
    mats = {m.name: m for m in core.materials}
    for name in ("Unlinked", "NoOutput"):
        assert mats[name].base_color == (0.0, 0.0, 0.0) and mats[name].specular_ior_level == 0.0
        assert not any(mats[name].emission)
    assert any("'Unlinked'" in w and "Surface" in w and "black" in w for w in core.warnings), core.warnings
    assert any("'NoOutput'" in w and "no Material Output" in w for w in core.warnings), core.warnings
    assert any("'Shiny'" in w and "'Glossy BSDF'" in w for w in core.warnings), core.warnings
    (bulb,) = core.lights
    assert bulb.soft_falloff and bulb.radius == pytest.approx(0.2)
    light.data.use_soft_falloff = False
    assert not export_scene(bpy.context.evaluated_depsgraph_get()).lights[0].soft_falloff
