"""Export: Blender's evaluated depsgraph → manyl_core.Scene (world space, Blender units).

Fast paths from docs/BLENDER_NOTES.md: float32/int32 `foreach_get`, loop triangles, corner normals,
one read per mesh datablock (instances reuse it). Unsupported features become warnings, which
the engine reports once each; nothing here raises for a scene it can render.
"""
from __future__ import annotations

import math

import numpy as np

import manyl_core
from manyl_core import Camera, Light, Material, Scene, World
from manyl_core.specular import SPECULAR_ROUGHNESS
from manyl_core.textures import SceneTextures, TextureImage, srgb_to_linear
from manyl_core.world import euler_xyz, mirror_ball_to_equirect, upsample_encoded

from .shader_nodes import TEXTURED_INPUTS, compile_material

GEOMETRY_TYPES = {"MESH", "CURVE", "SURFACE", "META", "FONT"}
# Object types that render in Cycles but not here (hair curves, point clouds, volumes).
UNSUPPORTED_TYPES = {"CURVES": "hair curves", "POINTCLOUD": "point clouds", "VOLUME": "volumes"}
# Principled inputs whose effect we do not render: 4.0+ names, then 3.x names.
UNSUPPORTED_PRINCIPLED = ("Coat Weight", "Sheen Weight", "Subsurface Weight",
                          "Anisotropic", "Thin Film Thickness", "Diffuse Roughness",
                          "Clearcoat", "Sheen", "Subsurface")


class Exporter:
    def __init__(self, depsgraph):
        self.depsgraph = depsgraph
        self.scene = depsgraph.scene
        self.warnings: list[str] = []
        self.materials: list[Material] = []
        self._material_index: dict[str, int] = {}
        self._mesh_cache: dict = {}
        # Textures (shader_nodes.py, manyl_core/textures.py): programs per material index, the
        # images they read (each exported once), the UV maps whose tangents they need.
        self.programs: dict = {}
        self.images: list[TextureImage] = []
        self._image_index: dict = {}
        self._tangent_maps: dict[int, set] = {}

    def warn(self, message: str) -> None:
        if message not in self.warnings:
            self.warnings.append(message)

    # Materials -----------------------------------------------------------------------------
    def material_index(self, mat) -> int:
        """Index of a Blender material in the exported list (-1: the default material)."""
        if mat is None:
            return -1
        key = mat.name_full
        if key not in self._material_index:
            self._material_index[key] = len(self.materials)
            self.materials.append(self.material_params(mat))
            self.material_textures(mat, self._material_index[key])
        return self._material_index[key]

    # Textures ------------------------------------------------------------------------------
    def material_textures(self, mat, index: int) -> None:
        """Compile the node graph behind `mat`'s shader (shader_nodes.py); one report per
        material lists what it could not evaluate and the fallback used."""
        shader = self.surface_shader(mat)
        if shader is None:
            return
        program, fallbacks, tangent_maps = compile_material(shader, self.image)
        if program is not None:
            self.programs[index] = program
            self._tangent_maps[index] = tangent_maps
        if fallbacks:
            self.warn(f"material '{mat.name_full}': " + "; ".join(fallbacks))

    @staticmethod
    def surface_shader(mat):
        if mat.node_tree is None:
            return None
        output = mat.node_tree.get_output_node("ALL") or mat.node_tree.get_output_node("CYCLES")
        if output is None or not output.inputs["Surface"].is_linked:
            return None
        return output.inputs["Surface"].links[0].from_node

    def image(self, image) -> int | None:
        """Index of `image` in the exported images (read once per render), None without pixels."""
        key = image.name_full
        if key not in self._image_index:
            pixels = image_texture_pixels(image, self.warn)
            self._image_index[key] = None if pixels is None else len(self.images)
            if pixels is not None:
                self.images.append(pixels)
        return self._image_index[key]

    def _input(self, node, *names, default=None, owner="material"):
        """A socket's value; a linked socket (a texture) falls back to its default value.
        The first of `names` that the node has is read (names differ between Blender versions)."""
        for name in names:
            socket = node.inputs.get(name)
            if socket is None:
                continue
            if socket.is_linked and name not in TEXTURED_INPUTS.get(node.type, ()):
                self.warn(f"{owner}: input '{name}' of node '{node.name}' is linked (a texture on it "
                          "is not supported): its default value is used")
            value = socket.default_value
            return tuple(value)[:3] if hasattr(value, "__len__") else float(value)
        return default

    def material_params(self, mat) -> Material:
        name = mat.name_full
        fallback = Material(name=name, base_color=tuple(mat.diffuse_color)[:3], roughness=mat.roughness,
                            metallic=mat.metallic)
        if mat.node_tree is None:
            return fallback
        output = mat.node_tree.get_output_node("ALL") or mat.node_tree.get_output_node("CYCLES")
        if output is not None:
            for socket in ("Volume", "Displacement"):
                if socket in output.inputs and output.inputs[socket].is_linked:
                    self.warn(f"material '{name}': its {socket.lower()} shader is not supported and is "
                              "ignored")
        if output is None or not output.inputs["Surface"].is_linked:
            # Cycles renders a node material without a surface shader black (it neither
            # reflects nor emits).
            self.warn(f"material '{name}': " + ("no Material Output node" if output is None else
                                                "nothing is linked to its output's Surface")
                      + ": rendered black, as Cycles does")
            return Material(name=name, base_color=(0.0, 0.0, 0.0), specular_ior_level=0.0)
        node = output.inputs["Surface"].links[0].from_node
        owner = f"material '{name}'"
        if node.type == "BSDF_PRINCIPLED":
            ior = self._input(node, "IOR", default=1.5, owner=owner)
            tint = (1.0, 1.0, 1.0)
            if "Specular IOR Level" in node.inputs:  # Blender 4.0+
                level = self._input(node, "Specular IOR Level", default=0.5, owner=owner)
                tint = self._input(node, "Specular Tint", default=(1.0, 1.0, 1.0), owner=owner)
            else:  # Blender 3.x: Specular 0.5 means F0 = 0.04, the F0 of IOR 1.5 at level 0.5
                ior, level = 1.5, self._input(node, "Specular", default=0.5, owner=owner)
            # 4.0+ "Emission Color"; 3.x "Emission"
            emission = self._input(node, "Emission Color", "Emission", default=(0.0, 0.0, 0.0), owner=owner)
            strength = self._input(node, "Emission Strength", default=1.0, owner=owner)
            for unsupported in UNSUPPORTED_PRINCIPLED:
                if unsupported in node.inputs and self._input(node, unsupported, owner=owner):
                    self.warn(f"{owner}: {unsupported} is not supported and is ignored")
            if self._input(node, "Alpha", default=1.0, owner=owner) < 1.0:
                self.warn(f"{owner}: transparency (Alpha below 1) is not supported; it renders opaque")
            # 4.0+ "Transmission Weight"; 3.x "Transmission" (glass: specular.py)
            transmission = self._input(node, "Transmission Weight", "Transmission", default=0.0, owner=owner)
            roughness = self._input(node, "Roughness", default=0.5, owner=owner)
            if transmission > 0 and roughness >= SPECULAR_ROUGHNESS:
                self.warn(f"{owner}: rough transmission (roughness {roughness:g}) is rendered as smooth glass")
            if transmission > 0 and self._input(node, "Thin Walled", default=False, owner=owner):
                self.warn(f"{owner}: Thin Walled is not supported; it renders as solid glass")
            return Material(name=name, base_color=self._input(node, "Base Color", default=(0.8, 0.8, 0.8), owner=owner),
                            metallic=self._input(node, "Metallic", default=0.0, owner=owner),
                            roughness=roughness, transmission=transmission,
                            ior=self._input(node, "IOR", default=1.5, owner=owner) if transmission > 0 and
                            "Specular IOR Level" not in node.inputs else ior,
                            specular_ior_level=level, specular_tint=tuple(tint),
                            emission=tuple(c * strength for c in emission),
                            multiscatter=getattr(node, "distribution", "MULTI_GGX") == "MULTI_GGX")
        if node.type == "BSDF_DIFFUSE":
            return Material(name=name, base_color=self._input(node, "Color", default=(0.8, 0.8, 0.8), owner=owner),
                            roughness=1.0, specular_ior_level=0.0)
        if node.type == "BSDF_GLASS":
            roughness = self._input(node, "Roughness", default=0.0, owner=owner)
            if roughness >= SPECULAR_ROUGHNESS:
                self.warn(f"{owner}: rough glass (roughness {roughness:g}) is rendered as smooth glass")
            return Material(name=name, base_color=self._input(node, "Color", default=(1.0, 1.0, 1.0), owner=owner),
                            roughness=roughness, ior=self._input(node, "IOR", default=1.5, owner=owner),
                            specular_ior_level=0.5, transmission=1.0, glass=True)
        if node.type == "EMISSION":
            color = self._input(node, "Color", default=(1.0, 1.0, 1.0), owner=owner)
            strength = self._input(node, "Strength", default=1.0, owner=owner)
            return Material(name=name, base_color=(0.0, 0.0, 0.0), specular_ior_level=0.0,
                            emission=tuple(c * strength for c in color))
        self.warn(f"material '{name}': shader '{node.bl_label}' (node '{node.name}') is not supported; its "
                  "viewport colour is used as a diffuse material")
        return fallback

    # Meshes --------------------------------------------------------------------------------
    def cached_mesh(self, ob, key, read, empty):
        """read(mesh) of an evaluated object's mesh (its own for a mesh object, else a
        temporary one, cleared after), cached under `key` (None: not cached); `empty` for an
        object without geometry (e.g. a curve without any)."""
        if key is not None and key in self._mesh_cache:
            return self._mesh_cache[key]
        mesh = ob.data if ob.type == "MESH" else ob.to_mesh()
        if mesh is None:
            return empty
        try:
            arrays = read(mesh)
        finally:
            if ob.type != "MESH":
                ob.to_mesh_clear()
        if key is not None:
            self._mesh_cache[key] = arrays
        return arrays

    def mesh_arrays(self, ob):
        """(positions V×3, triangles T×3, corner normals T×3×3, slot index T) of an evaluated
        object's mesh in object space; cached per mesh datablock."""
        key = ob.data.name_full if ob.type == "MESH" else None

        def read(mesh):
            co, tris, loops = triangle_corners(mesh)
            nt = len(tris)
            slots = np.empty(nt, np.int32)
            mesh.loop_triangles.foreach_get("material_index", slots)
            if hasattr(mesh, "corner_normals"):  # 4.1+
                cn = np.empty(len(mesh.corner_normals) * 3, np.float32)
                mesh.corner_normals.foreach_get("vector", cn)
            else:  # 3.x: split normals on the loops
                mesh.calc_normals_split()
                cn = np.empty(len(mesh.loops) * 3, np.float32)
                mesh.loops.foreach_get("normal", cn)
            corner = cn.reshape(-1, 3)[loops].reshape(nt, 3, 3)
            return co, tris, corner, slots

        empty = (np.zeros((0, 3), np.float32), np.zeros((0, 3), np.int32), None, np.zeros(0, np.int32))
        return self.cached_mesh(ob, key, read, empty)

    def texture_arrays(self, ob, tangent_maps: set):
        """Per-corner texture attributes of an evaluated object's triangles (object space, in
        mesh_arrays' triangle order): ({uv map name: T×3×2; '' the active render map},
        {uv map name: T×3×4 tangent xyz + bitangent sign from `calc_tangents`}, local positions
        T×3×3, (texture-space location, size)); cached per mesh datablock and tangent maps."""
        key = (ob.data.name_full, tuple(sorted(tangent_maps))) if ob.type == "MESH" else None

        def read(mesh):
            co, tris, loops = triangle_corners(mesh)
            nt, nl = len(tris), len(mesh.loops)
            local = co[tris]
            uvs = {}
            active = next((l.name for l in mesh.uv_layers if l.active_render), None)
            for layer in mesh.uv_layers:
                uv = np.empty(nl * 2, np.float32)
                layer.uv.foreach_get("vector", uv) if hasattr(layer, "uv") else layer.data.foreach_get("uv", uv)
                uvs[layer.name] = uv.reshape(-1, 2)[loops].reshape(nt, 3, 2)
            if active is not None:
                uvs[""] = uvs[active]
            tangents = {}
            for name in tangent_maps:
                layer = name or active
                if layer is None or layer not in mesh.uv_layers:
                    self.warn(f"object '{ob.name}': no UV map '{name}' for its normal map; the normal "
                              "is not perturbed there")
                    continue
                try:
                    mesh.calc_tangents(uvmap=layer)
                except RuntimeError as error:
                    self.warn(f"object '{ob.name}': tangents of UV map '{layer}' cannot be computed "
                              f"({error}); the normal is not perturbed there")
                    continue
                t = np.empty(nl * 3, np.float32)
                mesh.loops.foreach_get("tangent", t)
                sign = np.empty(nl, np.float32)
                mesh.loops.foreach_get("bitangent_sign", sign)
                both = np.column_stack([t.reshape(-1, 3), sign])
                tangents[name] = both[loops].reshape(nt, 3, 4)
                mesh.free_tangents()
            texspace = tuple(getattr(mesh, "texspace_location", (0, 0, 0))) + tuple(getattr(mesh, "texspace_size", (1, 1, 1)))
            return uvs, tangents, local, np.array(texspace, np.float64)

        return self.cached_mesh(ob, key, read, ({}, {}, np.zeros((0, 3, 3), np.float32), np.zeros(6)))

    def geometry(self):
        verts, tris, normals, mats, objs, names = [], [], [], [], [], []
        self._texture_parts = []   # (triangle count, texture_arrays in world space or None)
        base = 0
        for inst in self.depsgraph.object_instances:
            ob = inst.object
            if ob.type in UNSUPPORTED_TYPES:
                self.warn(f"object '{ob.name}': {UNSUPPORTED_TYPES[ob.type]} are not supported yet "
                          "and are not rendered")
            if ob.type not in GEOMETRY_TYPES:
                continue
            matrix = np.array(inst.matrix_world, np.float64)  # copied inside the loop
            co, tri, corner, slots = self.mesh_arrays(ob)
            if len(tri) == 0:
                continue
            slot_mats = [self.material_index(s.material) for s in ob.material_slots] or [-1]
            slot_mats = np.array(slot_mats, np.int64)
            mat = slot_mats[np.clip(slots, 0, len(slot_mats) - 1)]
            world = co.astype(np.float64) @ matrix[:3, :3].T + matrix[:3, 3]
            normal_matrix = np.linalg.inv(matrix[:3, :3]).T if abs(np.linalg.det(matrix[:3, :3])) > 0 else matrix[:3, :3]
            wn = corner.reshape(-1, 3).astype(np.float64) @ normal_matrix.T
            wn /= np.maximum(np.linalg.norm(wn, axis=1, keepdims=True), 1e-30)
            textured = [m for m in np.unique(mat) if m in self.programs]
            part = None
            if textured:
                uvs, tangents, local, texspace = self.texture_arrays(
                    ob, set().union(*(self._tangent_maps[m] for m in textured)))
                world_t = {}
                det_sign = 1.0 if np.linalg.det(matrix[:3, :3]) >= 0 else -1.0
                for name, t in tangents.items():  # Cycles transforms the tangent as a direction
                    wt = t[..., :3].reshape(-1, 3).astype(np.float64) @ matrix[:3, :3].T
                    wt /= np.maximum(np.linalg.norm(wt, axis=1, keepdims=True), 1e-30)
                    world_t[name] = np.concatenate([wt.reshape(-1, 3, 3), t[..., 3:] * det_sign], axis=-1)
                part = (uvs, world_t, local, texspace)
            self._texture_parts.append((len(tri), part))
            verts.append(world)
            tris.append(tri.astype(np.int64) + base)
            normals.append(wn.reshape(-1, 3, 3))
            mats.append(mat)
            objs.append(np.full(len(tri), len(names), np.int64))
            names.append(ob.name)
            base += len(world)
        if not verts:
            return np.zeros((0, 3)), np.zeros((0, 3), np.int64), None, np.zeros(0, np.int64), names, np.zeros(0, np.int64)
        mats = np.concatenate(mats)
        default = len(self.materials)  # Scene appends its default material at this index
        mats = np.where(mats < 0, default, mats)
        return (np.concatenate(verts), np.concatenate(tris), np.concatenate(normals), mats, names,
                np.concatenate(objs))

    # Lights, camera, world -----------------------------------------------------------------
    def lights(self) -> list[Light]:
        out = []
        for inst in self.depsgraph.object_instances:
            ob = inst.object
            if ob.type != "LIGHT":
                continue
            data = ob.data
            if getattr(data, "use_nodes", False) and data.node_tree is not None:
                self.warn(f"light '{ob.name}': light nodes are not supported; its colour and power "
                          "are used")
            # Light.exposure is 4.0+; 3.x lights have none (the same as exposure 0)
            color = np.array(data.color, np.float64) * 2.0 ** getattr(data, "exposure", 0.0)
            if getattr(data, "use_temperature", False):
                color *= np.array(data.temperature_color, np.float64)
            light = Light(name=ob.name, type=data.type, matrix_world=np.array(inst.matrix_world, np.float64),
                          color=tuple(color), power=float(data.energy))
            self.warn_light_transform(ob.name, data.type, light.matrix_world)
            if data.type in ("POINT", "SPOT"):
                light.radius = float(data.shadow_soft_size)
                # 4.0+, on by default; before 4.0 every Cycles point light was the soft disc
                light.soft_falloff = bool(getattr(data, "use_soft_falloff", True))
            if data.type == "SPOT":
                light.spot_size, light.spot_blend = float(data.spot_size), float(data.spot_blend)
            if data.type == "SUN":
                light.angle = float(data.angle)
            if data.type == "AREA":
                light.shape, light.size, light.size_y = data.shape, float(data.size), float(data.size_y)
                light.spread = float(getattr(data, "spread", math.pi))
                light.normalize = bool(getattr(data, "normalize", True))
            out.append(light)
        return out

    def warn_light_transform(self, name: str, kind: str, m: np.ndarray) -> None:
        """What a light's transform does in Cycles that the exported light does not: a spot's
        cone stretched by a non-uniform scale (Cycles tests the cone on the direction in the
        light's own scaled frame; ours stays round and keeps its angle), and an area light whose
        transform is sheared (a rotated light under a non-uniformly scaled parent), where Cycles
        emits along its −Z, not along the normal of its x–y plane as ours does."""
        x, y, z = m[:3, 0], m[:3, 1], m[:3, 2]
        scale = [float(np.linalg.norm(v)) for v in (x, y, z)]
        if kind == "SPOT" and max(scale) - min(scale) > 1e-3 * max(scale):
            self.warn(f"spot light '{name}': its non-uniform scale ({', '.join(f'{v:.3g}' for v in scale)}) is "
                      "not supported: its cone is rendered round and as wide as unscaled, where Cycles "
                      "stretches it")
        if kind == "AREA":
            cross, lz = np.cross(x, y), float(np.linalg.norm(z))
            if lz > 0 and np.linalg.norm(cross) > 0:
                cos = abs(float(np.dot(cross, z))) / (float(np.linalg.norm(cross)) * lz)
                angle = math.degrees(math.acos(min(cos, 1.0)))
                if angle > 0.5:
                    self.warn(f"area light '{name}': its transform is sheared (a rotated light under a "
                              f"non-uniformly scaled parent): its −Z is {angle:.0f}° from the normal of its plane; "
                              "rendered emitting along that normal, where Cycles emits along −Z")

    def camera(self) -> Camera:
        scene = self.scene
        ob = scene.camera
        if ob is None:
            raise manyl_core.SceneError("the scene has no active camera")
        ob = ob.evaluated_get(self.depsgraph)
        cam = ob.data
        r = scene.render
        scale = r.resolution_percentage / 100.0
        if cam.type not in ("PERSP", "ORTHO"):
            raise manyl_core.SceneError(f"camera '{ob.name}': type {cam.type} is not supported "
                                        "(perspective or orthographic)")
        if cam.dof.use_dof:
            self.warn(f"camera '{ob.name}': depth of field is not supported yet; rendered in focus")
        if r.use_motion_blur:
            self.warn("motion blur is not supported yet; rendered at the frame's instant")
        return Camera(matrix_world=np.array(ob.matrix_world, np.float64), type=cam.type, lens=cam.lens,
                      sensor_width=cam.sensor_width, sensor_height=cam.sensor_height,
                      sensor_fit=cam.sensor_fit, shift_x=cam.shift_x, shift_y=cam.shift_y,
                      ortho_scale=cam.ortho_scale, clip_start=cam.clip_start, clip_end=cam.clip_end,
                      width=int(r.resolution_x * scale), height=int(r.resolution_y * scale),
                      pixel_aspect_x=r.pixel_aspect_x, pixel_aspect_y=r.pixel_aspect_y)

    def world(self) -> World:
        world = self.scene.world
        if world is None:
            return World()
        if world.node_tree is None:
            return World(color=tuple(world.color), strength=1.0)
        output = world.node_tree.get_output_node("ALL") or world.node_tree.get_output_node("CYCLES")
        if output is not None and "Volume" in output.inputs and output.inputs["Volume"].is_linked:
            self.warn(f"world '{world.name}': its volume shader is not supported and is ignored")
        if output is None or not output.inputs["Surface"].is_linked:
            return World()
        node = output.inputs["Surface"].links[0].from_node
        if node.type != "BACKGROUND":
            self.warn(f"world '{world.name}': shader '{node.bl_label}' (node '{node.name}') is not supported; "
                      "the world is black")
            return World()
        if node.inputs["Strength"].is_linked:
            self.warn(f"world '{world.name}': the Background strength is linked to a node; its "
                      "default is used")
        strength = float(node.inputs["Strength"].default_value)
        color_in = node.inputs["Color"]
        if color_in.is_linked:
            source = color_in.links[0].from_node
            if source.type == "TEX_ENVIRONMENT" and source.image is not None:
                closest = source.interpolation == "Closest"
                pixels, srgb = self.image_pixels(source.image)
                if source.projection == "MIRROR_BALL":   # resampled in its stored values, as read
                    pixels = mirror_ball_to_equirect(pixels, closest)
                if srgb:   # an 8-bit sRGB image: interpolated encoded, then decoded (world.py)
                    pixels = srgb_to_linear(pixels if closest else upsample_encoded(pixels)).astype(np.float32)
                return World(color=(0.0, 0.0, 0.0), strength=strength, envmap=pixels * strength,
                             envmap_matrix=self.envmap_rotation(source), envmap_closest=closest)
            self.warn(f"world '{world.name}': the Background colour is driven by a '{source.bl_idname}' node, "
                      "which is not supported; its default colour is used")
        return World(color=tuple(color_in.default_value)[:3], strength=strength)

    def envmap_rotation(self, env_node):
        """World → map rotation of an Environment Texture's Mapping node (None: identity)."""
        vector = env_node.inputs["Vector"]
        if not vector.is_linked:
            return None
        mapping = vector.links[0].from_node
        if mapping.type != "MAPPING":
            self.warn(f"world: the environment's Vector comes from '{mapping.bl_idname}', which is "
                      "not supported; the map is used unrotated")
            return None
        if mapping.vector_type not in ("POINT", "TEXTURE", "VECTOR"):
            self.warn(f"world: Mapping type {mapping.vector_type} is not supported; unrotated map")
            return None
        scale = tuple(mapping.inputs["Scale"].default_value)
        if any(abs(c - scale[0]) > 1e-6 for c in scale) or scale[0] <= 0:
            self.warn("world: a non-uniform or negative Mapping scale is not supported; it is ignored")
        rotation = euler_xyz(tuple(mapping.inputs["Rotation"].default_value))
        return rotation.T if mapping.vector_type == "TEXTURE" else rotation

    def image_pixels(self, image) -> tuple[np.ndarray, bool]:
        """(an environment image's RGB, rows from the bottom, whether it is still sRGB-encoded),
        read in its colour space as surface textures are (image_texture_pixels): an 8-bit sRGB
        image encoded (the caller decodes it after interpolating), the others linear."""
        w, h = image.size
        if w == 0 or h == 0:
            self.warn(f"image '{image.name}' has no pixels (missing file?); the world is black")
            return np.zeros((1, 1, 3), np.float32), False
        texture = image_texture_pixels(image, self.warn)
        px = texture.pixels[..., :3]
        px = px.astype(np.float32) / np.float32(255.0) if px.dtype == np.uint8 else px.astype(np.float32)
        return px, texture.srgb

    def scene_textures(self) -> SceneTextures | None:
        """The programs and per-corner attributes of every triangle (zeros where an object has
        no textured material), or None when no material is textured."""
        parts = getattr(self, "_texture_parts", [])
        if not self.programs or not any(p is not None for _, p in parts):
            return None
        uv_names = sorted({n for _, p in parts if p is not None for n in p[0]})
        tangent_names = sorted({n for _, p in parts if p is not None for n in p[1]})

        def stack(pick, tail):
            return np.concatenate([pick(p) if p is not None and pick(p) is not None
                                   else np.zeros((n, 3, tail), np.float32) for n, p in parts])
        return SceneTextures(
            programs=self.programs, images=self.images,
            corner_uv={name: stack(lambda p: p[0].get(name), 2) for name in uv_names},
            corner_tangent={name: stack(lambda p: p[1].get(name), 4) for name in tangent_names},
            corner_local=stack(lambda p: p[2], 3),
            object_texspace=np.array([p[3] if p is not None else (0, 0, 0, 1, 1, 1) for _, p in parts], np.float64))

    def export(self, camera: Camera | None = None) -> Scene:
        verts, tris, normals, mats, names, objs = self.geometry()
        camera = camera if camera is not None else self.camera()
        scene = Scene(verts, tris, camera, materials=self.materials, tri_material=mats,
                      corner_normals=normals, lights=self.lights(), world=self.world(),
                      object_names=names, tri_object=objs, textures=self.scene_textures())
        scene.warnings[:0] = self.warnings
        return scene


# Linear colour spaces Blender converts with a matrix (mathutils.Color's from_*_to_scene_linear).
LINEAR_SPACES = {"ACEScg": "from_acescg_to_scene_linear", "ACES2065-1": "from_aces_to_scene_linear",
                 "Linear Rec.2020": "from_rec2020_linear_to_scene_linear",
                 "Linear CIE-XYZ D65": "from_xyz_d65_to_scene_linear"}
IDENTITY_SPACES = {"Non-Color", "Raw", "Linear Rec.709", "Linear", "Working Space", "scene_linear"}


def colour_space_matrix(name: str) -> np.ndarray:
    """3×3 M with scene linear = M · c for a linear colour space (columns: the basis colours)."""
    import mathutils
    convert = getattr(mathutils.Color, LINEAR_SPACES[name])
    return np.array([tuple(convert(mathutils.Color(e))) for e in np.eye(3)], np.float64).T


def image_texture_pixels(image, warn) -> TextureImage | None:
    """An image as the kernel reads it (textures.TextureImage). `Image.pixels` gives an 8-bit
    image's stored values /255, still in its colour space, and a float image's pixels in scene
    linear (Blender converts float buffers on load). So: sRGB 8-bit images stay encoded and are
    decoded after interpolation (as Cycles does), data and Linear Rec.709 ones are read as they
    are (8-bit ones kept 8-bit, as Cycles keeps them), other linear spaces are converted by Blender's matrix; display spaces (Filmic, AgX, …)
    are decoded as sRGB, with a warning."""
    w, h = image.size
    if w == 0 or h == 0:
        warn(f"image '{image.name}' has no pixels (missing file?); the inputs it feeds use their defaults")
        return None
    px = np.empty(w * h * image.channels, np.float32)
    image.pixels.foreach_get(px)
    px = px.reshape(h, w, image.channels)
    if image.channels != 4:
        full = np.ones((h, w, 4), np.float32)
        full[..., :min(3, image.channels)] = px[..., :3]
        if image.channels == 1:
            full[..., 1] = full[..., 2] = px[..., 0]
        px = full
    space = image.colorspace_settings.name
    if image.is_float:
        return TextureImage(image.name_full, px, srgb=False)
    if space in IDENTITY_SPACES:  # 8-bit data: kept as bytes (a quarter of the memory)
        return TextureImage(image.name_full, to_bytes(px), srgb=False)
    if space in LINEAR_SPACES:
        px[..., :3] = (px[..., :3].reshape(-1, 3) @ colour_space_matrix(space).T).reshape(h, w, 3)
        return TextureImage(image.name_full, px, srgb=False)
    if space != "sRGB":
        warn(f"image '{image.name}': colour space '{space}' is not supported for textures; it is decoded as sRGB")
    # 8-bit sRGB: kept as bytes, as Cycles keeps it (a quarter of the memory)
    return TextureImage(image.name_full, to_bytes(px), srgb=True)


def to_bytes(px: np.ndarray) -> np.ndarray:
    """Blender's v/255 floats of an 8-bit image back to its bytes, in place (a 4K image's
    float copy is 256 MiB; np.round would make two more)."""
    np.multiply(px, 255.0, out=px)
    np.add(px, 0.5, out=px)
    return px.astype(np.uint8)


def triangle_corners(mesh):
    """(vertex positions V×3, triangles T×3 as vertex indices, their corners T·3 as loop
    indices) of a mesh's loop triangles, in the order every exported per-triangle array uses."""
    mesh.calc_loop_triangles()
    nv, nt = len(mesh.vertices), len(mesh.loop_triangles)
    co = np.empty(nv * 3, np.float32)
    mesh.vertices.foreach_get("co", co)
    tris = np.empty(nt * 3, np.int32)
    mesh.loop_triangles.foreach_get("vertices", tris)
    loops = np.empty(nt * 3, np.int32)
    mesh.loop_triangles.foreach_get("loops", loops)
    return co.reshape(nv, 3), tris.reshape(nt, 3), loops


def cycles_diffuse_bounces(scene) -> int:
    """The diffuse bounces Cycles would render `scene` with (Light Paths: Diffuse, at most Total;
    4, Cycles' default, when the scene has no Cycles settings)."""
    cycles = getattr(scene, "cycles", None)
    if cycles is None or not hasattr(cycles, "diffuse_bounces"):
        return 4
    return int(min(cycles.diffuse_bounces, getattr(cycles, "max_bounces", cycles.diffuse_bounces)))


def cycles_pixel_filter(scene) -> tuple[str, float]:
    """(filter type, width in pixels) of the scene's Cycles film (Film ▸ Pixel Filter:
    `scene.cycles.pixel_filter_type`, `filter_width`); Cycles' defaults, Blackman-Harris of
    1.5 px, when the scene has no Cycles settings. The box filter is one pixel wide whatever
    the width says, as Blender's sync gives it to Cycles."""
    cycles = getattr(scene, "cycles", None)
    if cycles is None or not hasattr(cycles, "pixel_filter_type"):
        return "blackman_harris", 1.5
    kind = str(cycles.pixel_filter_type).lower()
    return kind, 1.0 if kind == "box" else float(cycles.filter_width)


def cycles_path_bounces(scene) -> dict:
    """Cycles' Light Paths (Total, Glossy, Transmission) as RenderSettings fields, for camera
    paths through mirrors and glass (Cycles' defaults 12, 4, 12 without Cycles settings)."""
    cycles = getattr(scene, "cycles", None)
    names = {"max_bounces": 12, "glossy_bounces": 4, "transmission_bounces": 12}
    return {k: int(getattr(cycles, k, default)) if cycles is not None else default for k, default in names.items()}


def export_scene(depsgraph, camera: Camera | None = None) -> Scene:
    """The evaluated scene as a manyl_core.Scene; `scene.warnings` lists what was ignored.
    `camera` replaces the scene's camera (the viewport's view, which needs none)."""
    return Exporter(depsgraph).export(camera)
