"""The .blend scenes of the light tests (issue 3), built with bpy from the plain-data specs
of blend_scenes/light_scenes.py, so that a test's manyl_core.Scene and its Blender scene hold
the same numbers. make_scenes.py saves the project's .blend files with `build_spec`; the Cycles references of
the tests (tests/cycles_reference.py) build their scenes with it too.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import bpy
from mathutils import Matrix

from blend_scenes import light_scenes as ls

STUDIO_WORLDS = Path(bpy.utils.system_resource("DATAFILES")) / "studiolights" / "world"


def new_file() -> bpy.types.Scene:
    """An empty file (docs/BLENDER_NOTES.md: every bpy test starts from one)."""
    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    return bpy.context.scene


def diffuse_material(name: str, base_color, emission=(0.0, 0.0, 0.0), strength=1.0):
    """Principled BSDF with no specular lobe (Specular IOR Level 0): a Lambertian surface of
    albedo `base_color`, optionally emitting radiance Emission Color × Strength."""
    mat = bpy.data.materials.new(name)
    if mat.node_tree is None:   # Blender < 5.0 (5.0 always has one; use_nodes is deprecated)
        mat.use_nodes = True
    bsdf = mat.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (*base_color, 1.0)
    bsdf.inputs["Roughness"].default_value = 1.0
    inputs = bsdf.inputs  # 4.0+ socket names first, then Blender 3.x's
    inputs["Specular IOR Level" if "Specular IOR Level" in inputs else "Specular"].default_value = 0.0
    inputs["Emission Color" if "Emission Color" in inputs else "Emission"].default_value = (*emission, 1.0)
    inputs["Emission Strength"].default_value = strength
    return mat


def principled_material(m):
    """A Principled BSDF with the parameters of a manyl_core Material (its emission as
    Emission Color × Strength 1). Blender 3.x has no Specular IOR Level: its Specular input
    (F0 = 0.08 · Specular) gets the same F0, and its scalar Specular Tint is left alone."""
    if m.glass:  # a Glass BSDF (colour, roughness, IOR) in place of the Principled
        mat = diffuse_material(m.name, m.base_color)
        tree = mat.node_tree
        tree.nodes.remove(tree.nodes["Principled BSDF"])
        glass = tree.nodes.new("ShaderNodeBsdfGlass")
        glass.inputs["Color"].default_value = (*m.base_color, 1.0)
        glass.inputs["Roughness"].default_value = m.roughness
        glass.inputs["IOR"].default_value = m.ior
        tree.links.new(glass.outputs["BSDF"], tree.get_output_node("ALL").inputs["Surface"])
        return mat
    mat = diffuse_material(m.name, m.base_color, emission=m.emission, strength=1.0)
    node = mat.node_tree.nodes["Principled BSDF"]
    inputs = node.inputs
    inputs["Transmission Weight" if "Transmission Weight" in inputs else "Transmission"].default_value = m.transmission
    inputs["Metallic"].default_value = m.metallic
    inputs["Roughness"].default_value = m.roughness
    inputs["IOR"].default_value = m.ior
    if "Specular IOR Level" in inputs:  # Blender 4.0+
        inputs["Specular IOR Level"].default_value = m.specular_ior_level
        inputs["Specular Tint"].default_value = (*m.specular_tint, 1.0)
    else:
        inputs["Specular"].default_value = ((m.ior - 1) / (m.ior + 1)) ** 2 * 2 * m.specular_ior_level / 0.08
    node.distribution = "MULTI_GGX" if m.multiscatter else "GGX"
    return mat


def add_mesh(scene, name: str, vertices, triangles, material, tri_material=None):
    """A mesh object at the identity transform; `material` is one material or a list indexed
    by `tri_material`."""
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([tuple(map(float, v)) for v in vertices], [],
                     [tuple(map(int, t)) for t in triangles])
    mats = material if isinstance(material, (list, tuple)) else [material]
    for m in mats:
        mesh.materials.append(m)
    if tri_material is not None:
        mesh.polygons.foreach_set("material_index", np.asarray(tri_material, np.int32))
    mesh.update()
    ob = bpy.data.objects.new(name, mesh)
    scene.collection.objects.link(ob)
    return ob


def add_light(scene, light) -> bpy.types.Object:
    """A Blender light from a manyl_core.Light (same fields, same numbers)."""
    data = bpy.data.lights.new(light.name, light.type)
    data.color = tuple(light.color)
    data.use_shadow = True
    if light.type == "SUN":
        data.energy = light.power
        data.angle = light.angle
    else:
        data.energy = light.power
    if light.type in ("POINT", "SPOT"):
        data.shadow_soft_size = light.radius
        if hasattr(data, "use_soft_falloff"):  # 4.0+ (on by default there)
            data.use_soft_falloff = light.soft_falloff
    if light.type == "SPOT":
        data.spot_size = light.spot_size
        data.spot_blend = light.spot_blend
    if light.type == "AREA":
        data.shape = light.shape
        data.size = light.size
        data.size_y = light.size_y
        data.spread = light.spread
        if hasattr(data, "normalize"):  # 4.x; Blender 3.x area lights are always normalised
            data.normalize = light.normalize
    ob = bpy.data.objects.new(light.name, data)
    ob.matrix_world = Matrix(np.asarray(light.matrix_world).tolist())
    ob.visible_camera = False
    scene.collection.objects.link(ob)
    return ob


def set_camera(scene, camera) -> None:
    """A Blender camera and resolution from a manyl_core.Camera."""
    data = bpy.data.cameras.new("Camera")
    data.type = camera.type
    data.lens = camera.lens
    data.sensor_width = camera.sensor_width
    data.sensor_height = camera.sensor_height
    data.sensor_fit = camera.sensor_fit
    data.clip_start = camera.clip_start
    data.clip_end = camera.clip_end
    data.ortho_scale = camera.ortho_scale
    ob = bpy.data.objects.new("Camera", data)
    ob.matrix_world = Matrix(np.asarray(camera.matrix_world).tolist())
    scene.collection.objects.link(ob)
    scene.camera = ob
    scene.render.resolution_x = camera.width
    scene.render.resolution_y = camera.height
    scene.render.resolution_percentage = 100


def set_world(scene, color=(0.0, 0.0, 0.0), strength=1.0, image_path=None, rotation=None):
    """World Background = color × strength, or an Environment Texture of `image_path`
    (× strength) with an optional Mapping-node rotation (Euler XYZ, radians)."""
    world = bpy.data.worlds.new("World")
    if world.node_tree is None:
        world.use_nodes = True
    scene.world = world
    nodes, links = world.node_tree.nodes, world.node_tree.links
    bg = nodes["Background"]
    bg.inputs["Color"].default_value = (*color, 1.0)
    bg.inputs["Strength"].default_value = strength
    image = None
    if image_path is not None:
        env = nodes.new("ShaderNodeTexEnvironment")
        image = bpy.data.images.load(str(image_path))
        env.image = image
        links.new(env.outputs["Color"], bg.inputs["Color"])
        if rotation is not None:
            coords = nodes.new("ShaderNodeTexCoord")
            mapping = nodes.new("ShaderNodeMapping")
            mapping.inputs["Rotation"].default_value = tuple(rotation)
            links.new(coords.outputs["Generated"], mapping.inputs["Vector"])
            links.new(mapping.outputs["Vector"], env.inputs["Vector"])
    return image


def image_pixels(image) -> np.ndarray:
    """A Blender image's pixels as H×W×3 float32, row 0 at the bottom (Blender's order)."""
    w, h = image.size
    buf = np.empty(w * h * 4, np.float32)
    image.pixels.foreach_get(buf)
    return buf.reshape(h, w, 4)[..., :3].copy()


def build_spec(spec) -> bpy.types.Scene:
    """A fresh Blender file holding the scene of a blend_scenes/light_scenes.py Spec."""
    scene = new_file()
    materials = {}
    for m in spec.meshes:
        mat = m.material
        if mat.name not in materials:
            materials[mat.name] = principled_material(mat)
        add_mesh(scene, m.name, m.vertices, m.triangles, materials[mat.name])
    for light in spec.lights:
        add_light(scene, light)
    set_camera(scene, spec.camera)
    set_world(scene, spec.world_color, spec.world_strength, spec.envmap,
              spec.envmap_rotation if spec.envmap is not None else None)
    return scene


def build_glossy_cornell(width=40, height=40, scale=1.0) -> bpy.types.Scene:
    """The Cornell box of light_scenes.cornell_spec made glossy (issue 12): its walls Principled
    with Specular IOR Level 0.5 and roughness 0.5, the blocks replaced by a gold-coloured metal
    sphere (roughness 0.3) and a blue plastic one (roughness 0.2), smooth-shaded. `scale`
    scales everything, the light's power with its area, so the image stays the same."""
    scene = build_spec(ls.cornell_spec(width, height, scale=scale))
    for name in ("short_block", "tall_block"):
        bpy.data.objects.remove(bpy.data.objects[name])
    for mat in bpy.data.materials:
        bsdf = mat.node_tree.nodes["Principled BSDF"]
        bsdf.inputs["Specular IOR Level"].default_value = 0.5
        bsdf.inputs["Roughness"].default_value = 0.5
    spheres = (("Metal", (-0.38, 0.36, 0.13), 0.13, (0.9, 0.75, 0.5), 1.0, 0.3),
               ("Plastic", (-0.16, 0.2, 0.1), 0.1, (0.1, 0.3, 0.8), 0.0, 0.2))
    for name, location, radius, colour, metallic, roughness in spheres:
        bpy.ops.mesh.primitive_uv_sphere_add(radius=radius * scale, location=tuple(np.multiply(location, scale)),
                                             segments=48, ring_count=24)
        ob = bpy.context.active_object
        ob.name = name
        bpy.ops.object.shade_smooth()
        mat = bpy.data.materials.new(name)
        if mat.node_tree is None:
            mat.use_nodes = True
        bsdf = mat.node_tree.nodes["Principled BSDF"]
        bsdf.inputs["Base Color"].default_value = (*colour, 1.0)
        bsdf.inputs["Metallic"].default_value = metallic
        bsdf.inputs["Roughness"].default_value = roughness
        bsdf.inputs["Specular IOR Level"].default_value = 0.5
        ob.data.materials.append(mat)
    return scene
