"""A textured Blender scene that uses every node the exporter compiles (addon/shader_nodes.py):
Image Texture (Linear, Closest, Cubic; Repeat, Extend, Clip; a packed and an external image;
sRGB and Non-Color), Mapping, Texture Coordinate (UV, Generated, Object), UV Map, Checker,
Mix (colour), Color Ramp, Invert, Math, Normal Map (tangent space) and Bump — lit by an area
light, a point light and a textured emitter. Images are made here with numpy (seeded) and
written as 8-bit PNGs into `directory`.
"""
from __future__ import annotations

import math
from pathlib import Path

import bpy
import numpy as np
from PIL import Image

import blender_render as br


def write_png(path: Path, rgb: np.ndarray) -> Path:
    """H×W×3 floats in [0, 1], row 0 at the top as PNGs store it."""
    Image.fromarray(np.round(np.clip(rgb, 0, 1) * 255).astype(np.uint8)).save(path)
    return path


def make_images(directory: Path, size: int = 64) -> dict:
    rng = np.random.default_rng(14)
    y, x = np.mgrid[0:size, 0:size] / size
    # A colour image with smooth gradients and sharp tiles (Linear filtering matters).
    colour = np.stack([0.5 + 0.5 * np.sin(6.28 * x), 0.2 + 0.6 * y, 0.3 + 0.5 * ((x * 4).astype(int) % 2)], -1)
    # A roughness map (Non-Color): blocky noise.
    rough = np.repeat(np.repeat(rng.random((8, 8)), size // 8, 0), size // 8, 1)
    # A tangent-space normal map: bumps of a height h = sin·sin, n ∝ (−∂h/∂x, −∂h/∂y, 1).
    hx = 0.6 * np.cos(2 * np.pi * 3 * x) * np.sin(2 * np.pi * 3 * y)
    hy = 0.6 * np.sin(2 * np.pi * 3 * x) * np.cos(2 * np.pi * 3 * y)
    n = np.stack([-hx, hy, np.ones_like(hx)], -1)  # PNG rows run top-down: v = 1 − y
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return {"colour": write_png(directory / "colour.png", colour),
            "rough": write_png(directory / "rough.png", np.repeat(rough[..., None], 3, -1)),
            "normal": write_png(directory / "normal.png", 0.5 * n + 0.5)}


def principled(name):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nodes = mat.node_tree.nodes
    return mat, nodes, mat.node_tree.links, nodes["Principled BSDF"]


def image_node(nodes, path, colour_space, interpolation, extension, pack=False):
    node = nodes.new("ShaderNodeTexImage")
    image = bpy.data.images.load(str(path), check_existing=False)
    image.colorspace_settings.name = colour_space
    if pack:
        image.pack()
    node.image, node.interpolation, node.extension = image, interpolation, extension
    return node


def multiply_into(nodes, links, a, b, target):
    """A Mix node (RGBA, Multiply, factor 1) of sockets `a` × `b`, linked into `target`."""
    mix = nodes.new("ShaderNodeMix")
    mix.data_type, mix.blend_type = "RGBA", "MULTIPLY"
    mix.inputs["Factor"].default_value = 1.0
    links.new(a, mix.inputs[6])
    links.new(b, mix.inputs[7])
    links.new(mix.outputs[2], target)
    return mix


def checker_emission(name: str, strength: float, scale: float, color1, color2):
    """An Emission material whose colour is a Checker texture (scale `scale`) on the UV map."""
    mat = bpy.data.materials.new(name)
    if mat.node_tree is None:   # Blender < 5.0
        mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    nodes.remove(nodes["Principled BSDF"])
    em = nodes.new("ShaderNodeEmission")
    em.inputs["Strength"].default_value = strength
    ch = nodes.new("ShaderNodeTexChecker")
    ch.inputs["Scale"].default_value = scale
    ch.inputs["Color1"].default_value, ch.inputs["Color2"].default_value = color1, color2
    links.new(nodes.new("ShaderNodeTexCoord").outputs["UV"], ch.inputs["Vector"])
    links.new(ch.outputs["Color"], em.inputs["Color"])
    links.new(em.outputs[0], nodes["Material Output"].inputs["Surface"])
    return mat


def build(directory: Path, width: int = 64, height: int = 48, emitter: bool = True):
    directory = Path(directory)
    paths = make_images(directory)
    scene = br.fresh_file()

    # Floor: Base Color = Mix(MULTIPLY, image via UV Map → Mapping, Checker on Generated);
    # Roughness = Math(MULTIPLY_ADD) of a Non-Color map (Closest, Extend).
    mat, nodes, links, bsdf = principled("Floor")
    uvmap = nodes.new("ShaderNodeUVMap")
    uvmap.uv_map = "UVMap"
    mapping = nodes.new("ShaderNodeMapping")
    mapping.inputs["Scale"].default_value = (2.0, 2.0, 1.0)
    mapping.inputs["Rotation"].default_value = (0.0, 0.0, math.radians(20))
    links.new(uvmap.outputs["UV"], mapping.inputs["Vector"])
    colour = image_node(nodes, paths["colour"], "sRGB", "Linear", "REPEAT", pack=True)
    links.new(mapping.outputs["Vector"], colour.inputs["Vector"])
    coords = nodes.new("ShaderNodeTexCoord")
    checker = nodes.new("ShaderNodeTexChecker")
    checker.inputs["Scale"].default_value = 3.0
    checker.inputs["Color1"].default_value = (0.9, 0.9, 0.9, 1)
    checker.inputs["Color2"].default_value = (0.35, 0.4, 0.5, 1)
    links.new(coords.outputs["Generated"], checker.inputs["Vector"])
    multiply_into(nodes, links, colour.outputs["Color"], checker.outputs["Color"], bsdf.inputs["Base Color"])
    rough = image_node(nodes, paths["rough"], "Non-Color", "Closest", "EXTEND")
    math_node = nodes.new("ShaderNodeMath")
    math_node.operation = "MULTIPLY_ADD"
    math_node.inputs[1].default_value, math_node.inputs[2].default_value = 0.6, 0.3
    links.new(rough.outputs["Color"], math_node.inputs[0])
    links.new(math_node.outputs[0], bsdf.inputs["Roughness"])
    floor = br.add_plane("Floor", size=6.0, material=mat)
    layer = floor.data.uv_layers.new(name="UVMap")
    layer.uv.foreach_set("vector", np.array([(0, 0), (1, 0), (1, 1), (0, 1)], np.float32).ravel())

    # Wall: Base Color = Color Ramp(fac from the roughness map, Cubic, Clip, on Object coords
    # through a TEXTURE Mapping); Metallic = Invert(image) through Math (clamped).
    mat, nodes, links, bsdf = principled("Wall")
    coords = nodes.new("ShaderNodeTexCoord")
    mapping = nodes.new("ShaderNodeMapping")
    mapping.vector_type = "TEXTURE"
    mapping.inputs["Location"].default_value = (-1.5, -1.2, 0.0)
    mapping.inputs["Scale"].default_value = (3.0, 2.4, 1.0)
    links.new(coords.outputs["Object"], mapping.inputs["Vector"])
    tex = image_node(nodes, paths["rough"], "Non-Color", "Cubic", "CLIP")
    links.new(mapping.outputs["Vector"], tex.inputs["Vector"])
    ramp = nodes.new("ShaderNodeValToRGB")
    ramp.color_ramp.elements[0].color = (0.8, 0.2, 0.1, 1)
    ramp.color_ramp.elements[1].color = (0.1, 0.5, 0.9, 1)
    links.new(tex.outputs["Color"], ramp.inputs["Fac"])
    links.new(ramp.outputs["Color"], bsdf.inputs["Base Color"])
    inv = nodes.new("ShaderNodeInvert")
    links.new(tex.outputs["Color"], inv.inputs["Color"])
    clamp = nodes.new("ShaderNodeMath")
    clamp.operation, clamp.use_clamp = "SUBTRACT", True
    clamp.inputs[1].default_value = 0.4
    links.new(inv.outputs["Color"], clamp.inputs[0])
    links.new(clamp.outputs[0], bsdf.inputs["Metallic"])
    bsdf.inputs["Roughness"].default_value = 0.45
    br.add_mesh("Wall", [(-1.5, 0, -1.2), (1.5, 0, -1.2), (1.5, 0, 1.2), (-1.5, 0, 1.2)], [(0, 1, 2, 3)], mat,
                location=(0.0, 1.8, 1.2))

    # A box with a tangent-space normal map, and a ball with Bump from a Math sine of Object z.
    mat, nodes, links, bsdf = principled("Bumpy")
    bsdf.inputs["Base Color"].default_value = (0.7, 0.7, 0.65, 1)
    nmap = nodes.new("ShaderNodeNormalMap")
    ntex = image_node(nodes, paths["normal"], "Non-Color", "Linear", "REPEAT")
    links.new(ntex.outputs["Color"], nmap.inputs["Color"])
    links.new(nmap.outputs["Normal"], bsdf.inputs["Normal"])
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=(-1.1, 0.3, 0.5))
    box = bpy.context.active_object
    box.rotation_euler = (0, 0, math.radians(30))
    box.data.materials.append(mat)

    mat, nodes, links, bsdf = principled("Ball")
    bsdf.inputs["Base Color"].default_value = (0.2, 0.6, 0.3, 1)
    coords = nodes.new("ShaderNodeTexCoord")
    sine = nodes.new("ShaderNodeMath")
    sine.operation = "SINE"
    stretch = nodes.new("ShaderNodeMapping")   # (0, 0, 36 z): a vector read as a float is its average, 12 z
    stretch.vector_type = "VECTOR"
    stretch.inputs["Scale"].default_value = (0.0, 0.0, 36.0)
    links.new(coords.outputs["Object"], stretch.inputs["Vector"])
    links.new(stretch.outputs["Vector"], sine.inputs[0])
    bump = nodes.new("ShaderNodeBump")
    bump.inputs["Distance"].default_value = 0.05
    links.new(sine.outputs[0], bump.inputs["Height"])
    links.new(bump.outputs["Normal"], bsdf.inputs["Normal"])
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.55, location=(1.0, 0.2, 0.55), segments=32, ring_count=16)
    ball = bpy.context.active_object
    bpy.ops.object.shade_smooth()
    ball.data.materials.append(mat)

    if emitter:  # a textured emitter: Emission Color from a checker on UV
        mat = checker_emission("Glow", 3.0, 2.0, (1.0, 0.6, 0.2, 1), (0.05, 0.05, 0.05, 1))
        glow = br.add_plane("Glow", size=0.8, material=mat)
        glow.data.uv_layers.new(name="UVMap").uv.foreach_set(
            "vector", np.array([(0, 0), (1, 0), (1, 1), (0, 1)], np.float32).ravel())
        glow.location, glow.rotation_euler = (2.2, 1.0, 1.2), (math.radians(90), 0, math.radians(-40))

    area = bpy.data.objects.new("Area", bpy.data.lights.new("Area", "AREA"))
    area.data.energy, area.data.size = 150.0, 1.0
    area.location, area.rotation_euler = (-1.5, -1.5, 3.2), (math.radians(30), math.radians(-25), 0)
    scene.collection.objects.link(area)
    point = bpy.data.objects.new("Point", bpy.data.lights.new("Point", "POINT"))
    point.data.energy, point.data.shadow_soft_size = 120.0, 0.0
    point.location = (1.8, -1.0, 2.5)
    scene.collection.objects.link(point)
    br.add_camera((0.0, -5.2, 2.6), (math.radians(66), 0.0, 0.0), width, height)
    return scene
