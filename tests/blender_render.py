"""Helpers for the tests that drive Blender through the bpy module: a fresh file, the add-on
registered once, quick scene building blocks, and a render (any engine) read back as an
array. Scenes shared with the Cycles references are Specs (blend_scenes/light_scenes.py)."""
from __future__ import annotations

import math


import bpy
import numpy as np
import addon
from blend_scenes.make_light_scenes import diffuse_material
from cycles_reference import render_still_rgb


def ensure_registered() -> None:
    if not hasattr(bpy.types.Scene, "manyl"):
        addon.register()


def fresh_file():
    """An empty file (factory settings), the add-on registered, a black world."""
    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    ensure_registered()
    scene = bpy.context.scene
    scene.world = bpy.data.worlds.new("World")
    scene.world.use_nodes = True
    scene.world.node_tree.nodes["Background"].inputs["Color"].default_value = (0, 0, 0, 1)
    return scene


def add_mesh(name, verts, faces, material=None, location=(0, 0, 0)):
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(verts, [], faces)
    mesh.update()
    ob = bpy.data.objects.new(name, mesh)
    ob.location = location
    if material is not None:
        ob.data.materials.append(material)
    bpy.context.scene.collection.objects.link(ob)
    return ob


def add_box(name, half_x, half_y, height, material=None, location=(0, 0, 0)):
    """A box x ∈ ±half_x, y ∈ ±half_y, z ∈ [0, height] about `location` (its base's centre)."""
    x, y, z = half_x, half_y, height
    return add_mesh(name, [(-x, -y, 0), (x, -y, 0), (x, y, 0), (-x, y, 0), (-x, -y, z), (x, -y, z), (x, y, z), (-x, y, z)],
                    [(0, 1, 2, 3), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)],
                    material, location)


def add_room(half_x, half_y, height, material=None):
    """A closed room x ∈ ±half_x, y ∈ ±half_y, z ∈ [0, height]: six quads (floor, ceiling, back,
    front, left, right) of `material`."""
    x, y, z = half_x, half_y, height
    quads = {"floor": [(-x, -y, 0), (x, -y, 0), (x, y, 0), (-x, y, 0)],
             "ceiling": [(-x, -y, z), (x, -y, z), (x, y, z), (-x, y, z)],
             "back": [(-x, y, 0), (x, y, 0), (x, y, z), (-x, y, z)],
             "front": [(-x, -y, 0), (x, -y, 0), (x, -y, z), (-x, -y, z)],
             "left": [(-x, -y, 0), (-x, y, 0), (-x, y, z), (-x, -y, z)],
             "right": [(x, -y, 0), (x, y, 0), (x, y, z), (x, -y, z)]}
    return [add_mesh(name, verts, [(0, 1, 2, 3)], material) for name, verts in quads.items()]


def add_plane(name="Plane", size=4.0, z=0.0, material=None):
    s = size / 2
    return add_mesh(name, [(-s, -s, z), (s, -s, z), (s, s, z), (-s, s, z)], [(0, 1, 2, 3)], material)


def add_camera(location, rotation, width, height, **props):
    scene = bpy.context.scene
    cam = bpy.data.cameras.new("Camera")
    for key, value in props.items():
        setattr(cam, key, value)
    ob = bpy.data.objects.new("Camera", cam)
    ob.location, ob.rotation_euler = location, rotation
    scene.collection.objects.link(ob)
    scene.camera = ob
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    return ob


def add_light(name, kind, location, rotation=(0, 0, 0), energy=10.0, color=(1, 1, 1), **props):
    data = bpy.data.lights.new(name, kind)
    data.energy, data.color = energy, color
    for key, value in props.items():
        setattr(data, key, value)
    ob = bpy.data.objects.new(name, data)
    ob.location, ob.rotation_euler = location, rotation
    bpy.context.scene.collection.objects.link(ob)
    return ob


def set_multilayer_output(scene, path) -> None:
    """Write renders to a 32-bit multilayer EXR at `path`, as `build.py render` does."""
    from addon.headless import set_multilayer_exr
    set_multilayer_exr(scene)
    scene.render.filepath = str(path)
    scene.render.use_file_extension = False


def render_array(scene, engine: str | None = None) -> np.ndarray:
    """Render the scene's Combined pass to a linear float array, H×W×3, row 0 at the bottom
    (like our passes)."""
    if engine is not None:
        scene.render.engine = engine
    return render_still_rgb(scene)


def read_multilayer(path) -> dict:
    """{pass name: H×W×C array} from a Blender 5.0 multipart EXR (one part per pass), rows
    from the top as stored."""
    import OpenEXR

    out = {}
    with OpenEXR.File(str(path)) as f:
        for part in f.parts:
            for name, channel in part.channels.items():
                out[f"{part.name()}.{name}"] = np.asarray(channel.pixels)
    return out


def ground_box_point(scene, box: str = "Box") -> None:
    """A grey ground, a red unit box and a point light seen by a 40×30 camera, rendered
    exhaustively by the engine: the small scene of the region and viewport tests."""
    add_plane("Ground", size=6.0, material=diffuse_material("g", (0.5, 0.5, 0.5)))
    add_mesh(box, [(-0.5, -0.5, 0), (0.5, -0.5, 0), (0.5, 0.5, 0), (-0.5, 0.5, 0),
                   (-0.5, -0.5, 1), (0.5, -0.5, 1), (0.5, 0.5, 1), (-0.5, 0.5, 1)],
             [(0, 1, 2, 3), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)],
             material=diffuse_material("b", (0.7, 0.3, 0.2)))
    add_camera((0, -4, 3), (math.radians(55), 0, 0), 40, 30)
    add_light("Point", "POINT", (1, -1, 3), energy=300.0)
    scene.render.engine = "MANYLIGHTS"
    scene.manyl.method = "EXHAUSTIVE"
