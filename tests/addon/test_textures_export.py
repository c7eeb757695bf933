"""Exporting textured materials (addon/shader_nodes.py, addon/export.py): what a user's node
graph becomes, how an unsupported node is reported (once per material, naming the node and
the fallback) and that it renders with that fallback; images read in their colour spaces."""
import bpy
import numpy as np
import pytest

import blender_render as br
import textured_scene
from addon import engine, export
from manyl_core import textures as tx


def voronoi_scene(scene, nodes_behind=True):
    """A plane whose Base Color comes from a Voronoi Texture (unsupported) through a Color Ramp
    (supported), and whose Roughness comes from a second Voronoi: one material, two nodes."""
    mat = bpy.data.materials.new("Voro")
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    bsdf = nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (0.2, 0.5, 0.7, 1.0)
    voro = nodes.new("ShaderNodeTexVoronoi")
    ramp = nodes.new("ShaderNodeValToRGB")
    links.new(voro.outputs["Distance"], ramp.inputs["Fac"])
    links.new(ramp.outputs["Color"], bsdf.inputs["Base Color"])
    voro2 = nodes.new("ShaderNodeTexVoronoi")
    voro2.name = "Voronoi Rough"
    links.new(voro2.outputs["Distance"], bsdf.inputs["Roughness"])
    br.add_plane("Plane", size=4.0, material=mat)
    light = bpy.data.objects.new("Point", bpy.data.lights.new("Point", "POINT"))
    light.data.energy = 200.0
    light.location = (0.0, 0.0, 2.0)
    scene.collection.objects.link(light)
    br.add_camera((0.0, -4.0, 3.0), (0.9, 0.0, 0.0), 24, 16)
    scene.manyl.method = "EXHAUSTIVE"
    scene.manyl.indirect = False
    return mat, ramp, voro, voro2


def test01_unsupported_node_is_reported_once_and_renders_with_the_fallback(scene, capfd):
    mat, ramp, voro, voro2 = voronoi_scene(scene)
    ours = br.render_array(scene, "MANYLIGHTS")
    printed = capfd.readouterr()
    messages = [m for m in engine.LAST_STATS["unsupported"] if "Voro" in m]
    assert len(messages) == 1, messages
    message = messages[0]
    assert "material 'Voro'" in message and "ShaderNodeTexVoronoi" in message
    assert "input 'Factor' of 'Color Ramp' uses its default value 0.5" in message
    assert "'Voronoi Rough'" in message and "input 'Roughness' of 'Principled BSDF' uses its default value 0.5" in message
    assert (printed.out + printed.err).count("Voronoi Rough") == 1   # one report in Blender
    # The fallback: the Voronoi's output replaced by the Factor default (the ramp at 0.5), and
    # the Principled Roughness default — the same image as the graph without those links.
    mat.node_tree.links.remove(voro.outputs["Distance"].links[0])
    mat.node_tree.links.remove(voro2.outputs["Distance"].links[0])
    ramp.inputs["Fac"].default_value = 0.5
    fallback = br.render_array(scene, "MANYLIGHTS")
    assert ours.mean() > 1e-3
    assert np.array_equal(ours, fallback)


def test02_principled_program_and_images(scene, tmp_path):
    """An 8-bit sRGB PNG on Base Color stays 8-bit and decodes as sRGB; a Non-Color one on
    Roughness is read as stored; the program drives exactly the linked inputs."""
    from PIL import Image
    path = tmp_path / "grey.png"
    Image.fromarray(np.full((4, 4, 3), 128, np.uint8)).save(path)
    mat = bpy.data.materials.new("Tex")
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    bsdf = nodes["Principled BSDF"]
    for socket, space in (("Base Color", "sRGB"), ("Roughness", "Non-Color")):
        node = nodes.new("ShaderNodeTexImage")
        node.image = bpy.data.images.load(str(path), check_existing=False)
        node.image.colorspace_settings.name = space
        links.new(node.outputs["Color"], bsdf.inputs[socket])
    br.add_plane("Plane", material=mat)
    br.add_camera((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), 8, 8)
    core = export.export_scene(bpy.context.evaluated_depsgraph_get())
    assert core.textures is not None and set(core.textures.programs[0].outputs) == {"base_color", "roughness"}
    srgb, raw = core.textures.images
    assert srgb.srgb and srgb.pixels.dtype == np.uint8 and not raw.srgb
    assert tx.sample_image(srgb, np.array([[0.5, 0.5]]))[0, 0] == pytest.approx(tx.srgb_to_linear(128 / 255))
    assert tx.sample_image(raw, np.array([[0.5, 0.5]]))[0, 0] == pytest.approx(128 / 255, abs=1e-6)
    assert not [w for w in core.warnings if "Tex" in w]


@pytest.mark.parametrize("space", ["sRGB", "Non-Color", "Linear Rec.709", "Linear Rec.2020", "ACEScg"])
def test03_colour_spaces_convert_as_blender_does(scene, tmp_path, space):
    """An 8-bit image in each colour space on an Emission colour, seen by the camera: our
    directly seen emission (the texel) equals Cycles' pixel (Closest interpolation, 1 sample):
    the conversion measured against Blender's."""
    from PIL import Image
    import cycles_reference as cr
    rng = np.random.default_rng(3)
    pixels = rng.integers(0, 256, (4, 4, 3), np.uint8)
    path = tmp_path / "c.png"
    Image.fromarray(pixels).save(path)
    mat = bpy.data.materials.new("E")
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    nodes.remove(nodes["Principled BSDF"])
    em = nodes.new("ShaderNodeEmission")
    tex = nodes.new("ShaderNodeTexImage")
    tex.image = bpy.data.images.load(str(path), check_existing=False)
    tex.image.colorspace_settings.name = space
    tex.interpolation = "Closest"
    links.new(tex.outputs["Color"], em.inputs["Color"])
    links.new(em.outputs[0], nodes["Material Output"].inputs["Surface"])
    plane = br.add_plane("Plane", size=2.0, material=mat)
    plane.data.uv_layers.new(name="UVMap").uv.foreach_set(
        "vector", np.array([(0, 0), (1, 0), (1, 1), (0, 1)], np.float32).ravel())
    cam = br.add_camera((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), 8, 8, type="ORTHO", ortho_scale=2.0)
    cr.centres_only(scene)
    scene.manyl.method = "EXHAUSTIVE"
    scene.manyl.indirect = False
    ours = br.render_array(scene, "MANYLIGHTS")
    cycles = cr.render_cycles(scene, samples=1)
    assert cycles.max() > 0.05
    # Wide-gamut colours outside Rec.709 come out negative: Cycles emits negative light
    # there, we emit none (negative emission is not rendered).
    assert np.all(ours[cycles < 0] == 0)
    # Cycles stores the converted image as half floats: agreement to their precision.
    positive = cycles >= 0
    assert np.abs(ours - cycles)[positive].max() <= 2e-3 * max(1.0, float(cycles.max())), space


def test04_textured_emitter_power_is_its_textures_mean(scene):
    """A two-triangle emissive quad under a 7× checker (Emission colour from the texture): each
    triangle's mean radiance, to which the samples' total power is scaled (surface_lights.py
    emissive_mesh), within 0.5 % of a 200,000-point average. Measured: 0.9974 (16 points a
    triangle, as before: 0.765)."""
    import math
    from manyl_core import surface_lights
    from manyl_core.light_arrays import luminance
    mat = textured_scene.checker_emission("Glow", 8.0, 7.0, (1, 1, 1, 1), (0, 0, 0, 1))
    quad = br.add_mesh("Glow", [(-1, 0, 0), (1, 0, 0), (1, 0, 1.2), (-1, 0, 1.2)], [(0, 1, 2, 3)], material=mat)
    quad.data.uv_layers.new(name="UVMap").uv.foreach_set("vector", np.array([0, 0, 1, 0, 1, 1, 0, 1], np.float32))
    br.add_camera((0, -4, 0.6), (math.radians(90), 0, 0), 16, 16)
    core = export.export_scene(bpy.context.evaluated_depsgraph_get())
    index, radiance = surface_lights.emissive_triangles(core)
    _, area, _ = surface_lights.triangle_geometry(core, index)
    rng = np.random.default_rng(0)
    dense = []
    for t in index:
        r = rng.random((200_000, 2))
        s = np.sqrt(r[:, 0])
        dense.append(tx.emission_at(core, np.full(len(r), t), s * (1 - r[:, 1]), s * r[:, 1]).mean(axis=0))
    ratio = luminance((radiance * area[:, None]).sum(axis=0)) / luminance((np.array(dense) * area[:, None]).sum(axis=0))
    print(f"textured emitter: power {ratio:.4f} of the dense average")
    assert len(index) == 2 and abs(ratio - 1) <= 0.005
