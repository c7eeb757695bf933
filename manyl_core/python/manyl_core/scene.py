"""The Scene: the contract between the add-on (or a test, or a benchmark) and the core.

Plain numpy arrays in world space, Blender units and Blender's light conventions
(docs/BLENDER_NOTES.md). Validated on construction. The scene is re-centred: `origin` (float64) is
subtracted from every position before it is stored as float32, so a scene 1e5 units from the
world origin keeps the precision of one at the origin.
"""
from __future__ import annotations

import copy
import warnings
from dataclasses import dataclass, field, replace

import numpy as np


class SceneError(ValueError):
    """A scene the core cannot render; the message names the object and the problem."""


@dataclass
class Material:
    """Principled-BSDF parameters (see shading.h for the model)."""
    name: str = "default"
    base_color: tuple = (0.8, 0.8, 0.8)
    metallic: float = 0.0
    roughness: float = 0.5
    ior: float = 1.5              # IOR of the specular layer (Principled default)
    specular_ior_level: float = 0.5  # 0.5: the layer's F0 is the IOR's; 0: no layer; 1: twice it
    specular_tint: tuple = (1.0, 1.0, 1.0)  # tints the layer's F0, and the metal's F82 edge
    emission: tuple = (0.0, 0.0, 0.0)  # radiance W/(m² sr): Emission Color × Strength
    multiscatter: bool = True     # distribution Multiscatter GGX (Blender's default), else GGX
    transmission: float = 0.0     # Principled Transmission Weight (1 for a Glass BSDF): glass,
                                  # traced by camera paths (specular.py)
    glass: bool = False           # a Glass BSDF: reflection and refraction tinted by base_color


@dataclass
class Light:
    """A Blender light in world space. `color` already includes 2^exposure."""
    name: str
    type: str                      # 'POINT' | 'SPOT' | 'SUN' | 'AREA'
    matrix_world: np.ndarray       # 4×4
    color: tuple = (1.0, 1.0, 1.0)
    power: float = 10.0            # W (POINT, SPOT, AREA) or W/m² (SUN strength)
    radius: float = 0.0            # shadow_soft_size of POINT / SPOT
    soft_falloff: bool = False     # POINT / SPOT: Blender's Soft Falloff (a disc facing the receiver; lights.py)
    spot_size: float = np.pi / 4   # full cone angle
    spot_blend: float = 0.15
    angle: float = 0.0             # SUN angular diameter
    shape: str = "SQUARE"          # AREA: SQUARE | RECTANGLE | DISK | ELLIPSE
    size: float = 1.0
    size_y: float = 1.0
    spread: float = np.pi
    normalize: bool = True


@dataclass
class World:
    """Background radiance: a constant colour × strength, or an equirectangular map."""
    color: tuple = (0.0, 0.0, 0.0)
    strength: float = 1.0
    envmap: np.ndarray | None = None         # H×W×3 float32 radiance (× strength applied)
    envmap_matrix: np.ndarray | None = None  # 3×3 world → map rotation (mapping node)
    envmap_closest: bool = False             # the node's interpolation is Closest (else bilinear)


@dataclass
class Camera:
    """A Blender camera, with the render resolution (docs/BLENDER_NOTES.md, "Camera ray")."""
    matrix_world: np.ndarray = field(default_factory=lambda: np.eye(4))
    type: str = "PERSP"           # 'PERSP' | 'ORTHO'
    lens: float = 50.0            # mm
    sensor_width: float = 36.0
    sensor_height: float = 24.0
    sensor_fit: str = "AUTO"      # 'AUTO' | 'HORIZONTAL' | 'VERTICAL'
    shift_x: float = 0.0
    shift_y: float = 0.0
    ortho_scale: float = 7.0
    clip_start: float = 0.1
    clip_end: float = 1000.0
    width: int = 64
    height: int = 64
    pixel_aspect_x: float = 1.0
    pixel_aspect_y: float = 1.0


def _finite_array(value, dtype, shape_tail, what: str) -> np.ndarray:
    a = np.asarray(value, dtype=dtype)
    if a.ndim != 1 + len(shape_tail) or a.shape[1:] != tuple(shape_tail):
        raise SceneError(f"{what}: expected shape (N, {', '.join(map(str, shape_tail))}), got {a.shape}")
    return a


class Scene:
    """Triangles, materials, lights, camera and world, re-centred and validated.

    vertices: V×3, triangles: T×3 vertex indices, tri_material: T material indices,
    corner_normals: T×3×3 shading normals (None: flat), tri_object: T object index (names in
    `object_names`, for messages and the instanced-object tests), textures: a
    textures.SceneTextures (the materials' node programs, per-corner UVs and tangents, images).
    """

    def __init__(self, vertices, triangles, camera: Camera, materials: list[Material] | None = None,
                 tri_material=None, corner_normals=None, lights: list[Light] | None = None,
                 world: World | None = None, object_names: list[str] | None = None, tri_object=None,
                 textures=None):
        vertices = _finite_array(vertices, np.float64, (3,), "Scene.vertices") if len(vertices) else np.zeros((0, 3))
        triangles = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
        if triangles.size and (triangles.min() < 0 or triangles.max() >= len(vertices)):
            raise SceneError(f"Scene.triangles: vertex index out of range 0..{len(vertices) - 1}")
        self.materials = list(materials) if materials else []
        self.default_material = len(self.materials)
        self.materials.append(Material(name="default"))
        self.warnings: list[str] = []
        t = len(triangles)
        if tri_material is None:  # the first material, or the default when there is none
            tri_material = np.zeros(t, np.int64)
        tri_material = np.asarray(tri_material, np.int64)
        if tri_material.shape != (t,):
            raise SceneError(f"Scene.tri_material: expected {t} entries, got {tri_material.shape}")
        bad_mat = (tri_material < 0) | (tri_material > self.default_material)
        if bad_mat.any():
            self._warn(f"{int(bad_mat.sum())} triangles have a material index out of range; "
                       "they use the default material")
            tri_material = np.where(bad_mat, self.default_material, tri_material)
        self.materials = [self._checked_material(m) for m in self.materials]

        # Drop triangles with non-finite or degenerate vertices (counted in a warning).
        tri_v = vertices[triangles] if t else np.zeros((0, 3, 3))
        # Beyond 1e38 a coordinate does not survive float32 (Embree, the core) once re-centred.
        finite = np.all(np.abs(tri_v) < 1e38, axis=(1, 2))
        area2 = np.linalg.norm(np.cross(tri_v[:, 1] - tri_v[:, 0], tri_v[:, 2] - tri_v[:, 0]), axis=1) if t else np.zeros(0)
        keep = finite & (area2 > 0)
        if (~finite).any():
            self._warn(f"{int((~finite).sum())} triangles with NaN/Inf vertices (or beyond 1e38) were dropped")
        if (finite & ~(area2 > 0)).any():
            self._warn(f"{int((finite & ~(area2 > 0)).sum())} degenerate (zero-area) triangles were dropped")

        self.camera = camera
        self.object_names = list(object_names) if object_names else []
        tri_object = np.zeros(t, np.int64) if tri_object is None else np.asarray(tri_object, np.int64)

        # Re-centre on the per-axis median of the kept vertices (or the camera): where most of
        # the geometry is, so that one stray vertex far away (issue 15: at 1e19) does not move
        # the origin away from the rest and take its float32 precision with it.
        used = np.unique(triangles[keep]) if keep.any() else np.zeros(0, np.int64)
        kept = vertices[used]
        if len(kept):
            lo, hi = kept.min(axis=0), kept.max(axis=0)
            self.origin = np.median(kept, axis=0)
        else:
            lo = hi = self.origin = np.asarray(camera.matrix_world, np.float64)[:3, 3].copy()
        self.extent = float(np.max(hi - lo)) if len(kept) else 1.0
        if not (self.extent > 0 and np.isfinite(self.extent)):
            self.extent = 1.0

        remap = np.full(len(vertices), -1, np.int64)
        remap[used] = np.arange(len(used))
        self.vertices = (vertices[used] - self.origin).astype(np.float32)
        self.triangles = remap[triangles[keep]].astype(np.int32)
        self.tri_material = tri_material[keep].astype(np.int32)
        self.tri_object = tri_object[keep].astype(np.int32)
        if corner_normals is not None:
            cn = np.asarray(corner_normals, np.float32).reshape(t, 3, 3)[keep]
            bad = ~np.all(np.isfinite(cn), axis=(1, 2))
            cn[bad] = 0.0  # fall back to the flat normal below
            self.corner_normals = cn
        else:
            self.corner_normals = None

        # Texture programs and their per-corner attributes (textures.py), for the kept triangles.
        self.textures = textures.select(keep) if textures is not None and textures.programs else None

        self.camera = self._recentred_camera(camera)
        self.lights = [self._recentred_light(l) for l in (lights or [])]
        self.world = world or World()
        if not np.all(np.isfinite(self.world.color)) or not np.isfinite(self.world.strength):
            raise SceneError("world: colour or strength is not finite")

    def _checked_material(self, m: Material) -> Material:
        """Refuse non-finite parameters; clamp out-of-range ones into the model's domain."""
        for name in ("base_color", "emission", "specular_tint"):
            if np.shape(getattr(m, name)) != (3,) or not np.all(np.isfinite(getattr(m, name))):
                raise SceneError(f"material '{m.name}': {name} must be 3 finite numbers")
        if not all(np.isfinite([m.metallic, m.roughness, m.ior, m.specular_ior_level, m.transmission])):
            raise SceneError(f"material '{m.name}': metallic/roughness/ior/specular_ior_level/transmission "
                             "is not finite")
        clamped = replace(
            # A base colour above 1 is kept, as Cycles keeps it for the diffuse base (the
            # core clamps the metal's F0 and the transmission tints to 1).
            m, base_color=tuple(float(max(c, 0.0)) for c in m.base_color),
            metallic=float(np.clip(m.metallic, 0, 1)), roughness=float(np.clip(m.roughness, 0, 1)),
            ior=float(max(m.ior, 1e-5)), specular_ior_level=float(max(m.specular_ior_level, 0.0)),
            specular_tint=tuple(float(max(c, 0.0)) for c in m.specular_tint),
            transmission=float(np.clip(m.transmission, 0, 1)),
            emission=tuple(float(c) for c in m.emission))  # negative: refused by lights
        if clamped != m:
            self._warn(f"material '{m.name}': parameters outside their ranges were clamped")
        return clamped

    def _warn(self, message: str) -> None:
        self.warnings.append(message)
        warnings.warn(message, stacklevel=3)

    def _recentred_matrix(self, m, what: str) -> np.ndarray:
        m = np.array(m, dtype=np.float64)
        if m.shape != (4, 4) or not np.all(np.isfinite(m)):
            raise SceneError(f"{what}: matrix_world must be a finite 4×4 matrix")
        m[:3, 3] -= self.origin
        if not np.all(np.abs(m[:3, 3]) < 1e38):
            raise SceneError(f"{what}: position {tuple(m[:3, 3] + self.origin)} is beyond float32's range")
        return m

    def with_camera(self, camera: Camera) -> "Scene":
        """The same scene (arrays shared) seen by another camera, given in world space."""
        other = copy.copy(self)
        other.camera = self._recentred_camera(camera)
        return other

    def _recentred_camera(self, camera: Camera) -> Camera:
        c = Camera(**{k: getattr(camera, k) for k in camera.__dataclass_fields__})
        c.matrix_world = self._recentred_matrix(camera.matrix_world, "camera")
        if c.width <= 0 or c.height <= 0:
            raise SceneError(f"camera: resolution {c.width}×{c.height} is empty")
        if c.type == "PERSP" and not c.lens > 0:
            raise SceneError(f"camera: focal length {c.lens} must be positive")
        if c.type not in ("PERSP", "ORTHO"):
            raise SceneError(f"camera: type {c.type!r} is not supported (PERSP or ORTHO)")
        return c

    def _recentred_light(self, light: Light) -> Light:
        l = Light(**{k: getattr(light, k) for k in light.__dataclass_fields__})
        l.matrix_world = self._recentred_matrix(light.matrix_world, f"light '{light.name}'")
        values = [l.power, l.radius, l.spot_size, l.spot_blend, l.angle, l.size, l.size_y, l.spread, *l.color]
        if not all(np.isfinite(values)):
            raise SceneError(f"light '{light.name}': a parameter is not finite")
        if l.type not in ("POINT", "SPOT", "SUN", "AREA"):
            raise SceneError(f"light '{light.name}': type {l.type!r} is not supported")
        if l.power < 0 or min(l.color) < 0:
            raise SceneError(f"light '{light.name}': negative light (power {l.power}, colour "
                             f"{tuple(l.color)}) is not supported")
        return l

    def surface_points(self, tri: np.ndarray, u: np.ndarray, v: np.ndarray):
        """Positions (float64, from Embree's barycentrics: p = (1-u-v)·v0 + u·v1 + v·v2) and
        unit geometric normals (winding order) of points on triangles `tri`."""
        u = np.asarray(u, np.float64)[:, None]
        v = np.asarray(v, np.float64)[:, None]
        corners = self.vertices[self.triangles[tri]].astype(np.float64)
        p = (1 - u - v) * corners[:, 0] + u * corners[:, 1] + v * corners[:, 2]
        ng = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
        ng /= np.linalg.norm(ng, axis=1, keepdims=True)
        return p, ng

    def surface_error(self, tri: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Rounding-error magnitude (float32) of the points surface_points() gives: the largest
        component of Σ_i |b_i|·|v_i| over the triangle's vertices (pbrt-v4's bound on a point
        interpolated from a triangle, up to its γ(7) factor, applied in rays.h)."""
        u = np.asarray(u, np.float64)[:, None]
        v = np.asarray(v, np.float64)[:, None]
        corners = np.abs(self.vertices[self.triangles[tri]].astype(np.float64))
        err = np.abs(1 - u - v) * corners[:, 0] + np.abs(u) * corners[:, 1] + np.abs(v) * corners[:, 2]
        return err.max(axis=1).astype(np.float32)
