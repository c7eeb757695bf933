"""Textures: a material's node graph as a flat program of operations on registers, evaluated
per shading point (gather points, VPL hits, emissive samples) into per-point material
parameters — base colour, metallic, roughness, emission and the shading normal.

The add-on compiles Blender's nodes (`addon/shader_nodes.py`); the definitions follow Cycles'
SVM kernel (blender/cycles, src/kernel/svm/*.h, cited per operation) so the exhaustive render
of a textured scene matches Cycles. A program is evaluated with numpy over every point of a
material at once: one vectorised pass per operation (no per-point interpretation), so the cost
is a few array operations per node and tile.

Registers hold N×1 (float) or N×3 (vector, colour) float64 arrays. An operation is
`Op(name, out, args, params)`: `out` the registers it writes, `args` the registers it reads.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .light_arrays import LUMINANCE
from .world import euler_xyz

# The per-point parameters a program may produce; `texel` rows of GatherBuffer hold them.
TEXEL_COLUMNS = ("base_r", "base_g", "base_b", "metallic", "roughness", "emit_r", "emit_g", "emit_b")


@dataclass
class Op:
    name: str
    out: tuple
    args: tuple = ()
    params: dict = field(default_factory=dict)


@dataclass
class TextureProgram:
    """A material's compiled node graph. `outputs` maps a material parameter ('base_color',
    'metallic', 'roughness', 'emission_color', 'emission_strength', 'normal') to the register
    holding it; a parameter without an entry keeps the material's constant."""
    ops: list
    outputs: dict
    registers: int

    def uses_normal(self) -> bool:
        return "normal" in self.outputs


@dataclass
class TextureImage:
    """An image as the kernel reads it: H×W×4 RGBA, row 0 at the bottom (Blender's
    `Image.pixels` order), float32 linear or uint8 (an 8-bit image kept 8-bit, as Cycles keeps it). `srgb`: the values are still sRGB-encoded and are converted after
    interpolation, as Cycles does for 8-bit sRGB images (svm/image.h, NODE_IMAGE_COMPRESS_AS_SRGB)."""
    name: str
    pixels: np.ndarray
    srgb: bool = False


@dataclass
class SceneTextures:
    """What texture evaluation needs besides the programs: per-corner attributes of every
    triangle (T×3×k, in the Scene's triangle order) and the images.
      corner_uv[name]: UV maps (name '' = each mesh's active render map);
      corner_tangent[name]: world-space tangent xyz and bitangent sign (Blender's
        `calc_tangents`, the sign multiplied by the sign of the object's determinant);
      corner_local: object-space positions (Object coordinates);
      object_texspace: O×6 per object (texture-space location xyz, size xyz) for Generated."""
    programs: dict                    # material index → TextureProgram
    images: list = field(default_factory=list)
    corner_uv: dict = field(default_factory=dict)
    corner_tangent: dict = field(default_factory=dict)
    corner_local: np.ndarray | None = None
    object_texspace: np.ndarray | None = None

    def select(self, keep: np.ndarray) -> "SceneTextures":
        """The same textures for the triangles `keep` selects (the Scene drops degenerate ones)."""
        return SceneTextures(
            programs=self.programs, images=self.images,
            corner_uv={k: np.asarray(v, np.float32)[keep] for k, v in self.corner_uv.items()},
            corner_tangent={k: np.asarray(v, np.float32)[keep] for k, v in self.corner_tangent.items()},
            corner_local=None if self.corner_local is None else np.asarray(self.corner_local, np.float32)[keep],
            object_texspace=self.object_texspace)


def srgb_to_linear(x: np.ndarray) -> np.ndarray:
    """The sRGB EOTF (IEC 61966-2-1), Cycles' color_srgb_to_linear."""
    x = np.asarray(x, np.float64)
    return np.where(x < 0.04045, np.where(x < 0.0, 0.0, x / 12.92), ((x + 0.055) / 1.055) ** 2.4)


# Image sampling (Cycles src/kernel/device/cpu/image.h, ImageInterpolator) ---------------------

def _wrap(i: np.ndarray, n: int, extension: str) -> np.ndarray:
    if extension == "REPEAT":
        return np.mod(i, n)
    if extension == "MIRROR":
        m = np.abs(i + (i < 0)) % (2 * n)
        return np.where(m >= n, 2 * n - m - 1, m)
    return np.clip(i, 0, n - 1)  # EXTEND (CLIP reads through _fetch with a mask)


def _fetch(img: np.ndarray, ix: np.ndarray, iy: np.ndarray, extension: str) -> np.ndarray:
    h, w = img.shape[:2]
    if extension == "CLIP":  # read_clip: zero outside the image
        inside = (ix >= 0) & (ix < w) & (iy >= 0) & (iy < h)
        out = img[np.clip(iy, 0, h - 1), np.clip(ix, 0, w - 1)].astype(np.float64)
        return out * inside[:, None]
    return img[_wrap(iy, h, extension), _wrap(ix, w, extension)].astype(np.float64)


def _bspline_weights(t: np.ndarray) -> list:
    """Cycles' SET_CUBIC_SPLINE_WEIGHTS: the uniform cubic B-spline."""
    return [(((-1.0 / 6.0) * t + 0.5) * t - 0.5) * t + 1.0 / 6.0,
            ((0.5 * t - 1.0) * t) * t + 2.0 / 3.0,
            ((-0.5 * t + 0.5) * t + 0.5) * t + 1.0 / 6.0,
            (1.0 / 6.0) * t * t * t]


def sample_image(image: TextureImage, uv: np.ndarray, interpolation: str = "Linear",
                 extension: str = "REPEAT") -> np.ndarray:
    """RGBA (N×4, linear) of `image` at texture coordinates uv (N×2; (0, 0) the bottom-left
    corner, 1 the image's width/height). Interpolation 'Closest', 'Linear', 'Cubic' and 'Smart'
    (which Cycles' CPU kernel interpolates as Cubic: ImageInterpolator::interp's default
    case); extension 'REPEAT', 'EXTEND', 'CLIP', 'MIRROR'."""
    img = image.pixels
    h, w = img.shape[:2]
    scale = 1.0 / 255.0 if img.dtype == np.uint8 else 1.0  # 8-bit images stay 8-bit, as in Cycles
    x = np.asarray(uv[:, 0], np.float64) * w
    y = np.asarray(uv[:, 1], np.float64) * h
    if interpolation == "Closest":
        out = _fetch(img, np.floor(x).astype(np.int64), np.floor(y).astype(np.int64), extension)
    elif interpolation in ("Cubic", "Smart"):
        fx, fy = np.floor(x - 0.5), np.floor(y - 0.5)
        ix, iy = fx.astype(np.int64), fy.astype(np.int64)
        wx, wy = _bspline_weights(x - 0.5 - fx), _bspline_weights(y - 0.5 - fy)
        out = np.zeros((len(x), 4))
        for j in range(4):
            for i in range(4):
                out += (wx[i] * wy[j])[:, None] * _fetch(img, ix + i - 1, iy + j - 1, extension)
    else:  # Linear
        fx, fy = np.floor(x - 0.5), np.floor(y - 0.5)
        ix, iy = fx.astype(np.int64), fy.astype(np.int64)
        tx, ty = (x - 0.5 - fx)[:, None], (y - 0.5 - fy)[:, None]
        out = ((1 - ty) * ((1 - tx) * _fetch(img, ix, iy, extension) + tx * _fetch(img, ix + 1, iy, extension))
               + ty * ((1 - tx) * _fetch(img, ix, iy + 1, extension) + tx * _fetch(img, ix + 1, iy + 1, extension)))
    if scale != 1.0:
        out *= scale
    if image.srgb:
        out[:, :3] = srgb_to_linear(out[:, :3])
    return out


# Shading points ---------------------------------------------------------------------------------

class ShadingPoints:
    """The points a program is evaluated at: triangles `tri` and Embree barycentrics (u, v), the
    world shading normal `normal` (oriented as the corner normals, before any flip to the
    viewer) and optional position differentials dpdx, dpdy (N×3: the pixel's footprint, for Bump)."""

    def __init__(self, textures: SceneTextures, scene, tri, u, v, normal, dpdx=None, dpdy=None):
        self.textures, self.scene = textures, scene
        self.tri = np.asarray(tri, np.int64)
        self.u = np.asarray(u, np.float64)
        self.v = np.asarray(v, np.float64)
        self.normal = np.asarray(normal, np.float64)
        self.dpdx, self.dpdy = dpdx, dpdy

    def __len__(self) -> int:
        return len(self.tri)

    def _interpolate(self, corners: np.ndarray) -> np.ndarray:
        c = corners[self.tri].astype(np.float64)
        return (1 - self.u - self.v)[:, None] * c[:, 0] + self.u[:, None] * c[:, 1] + self.v[:, None] * c[:, 2]

    def uv(self, name: str) -> np.ndarray:
        """N×3 (u, v, 0), Cycles' UV attribute; a map the mesh lacks reads 0."""
        table = self.textures.corner_uv.get(name)
        if table is None:
            table = self.textures.corner_uv.get("")
        if table is None:
            return np.zeros((len(self), 3))
        uv = self._interpolate(table)
        return np.column_stack([uv, np.zeros(len(self))])

    def object(self) -> np.ndarray:
        if self.textures.corner_local is None:
            return np.zeros((len(self), 3))
        return self._interpolate(self.textures.corner_local)

    def generated(self) -> np.ndarray:
        """Object coordinates in the mesh's texture space mapped to [0, 1]³ (Cycles' Generated:
        the undeformed mesh's texture space; here the evaluated mesh's)."""
        local = self.object()
        ts = self.textures.object_texspace
        if ts is None:
            return local
        obj = self.scene.tri_object[self.tri]
        loc, size = ts[obj, :3], ts[obj, 3:]
        size = np.where(np.abs(size) > 1e-30, size, 1.0)
        return (local - (loc - size)) / (2.0 * size)

    def tangent(self, name: str):
        """(N×3 interpolated world tangent, N bitangent sign) or None when the map has none."""
        table = self.textures.corner_tangent.get(name)
        if table is None:
            table = self.textures.corner_tangent.get("")
        if table is None:
            return None
        t = self._interpolate(table)
        return t[:, :3], np.where(t[:, 3] < 0, -1.0, 1.0)

    def shifted(self, dp: np.ndarray) -> "ShadingPoints":
        """The same triangles' planes at positions p + dp (barycentrics extrapolated: Cycles
        evaluates Bump's height at P + dPdx and P + dPdy with the attributes' derivatives)."""
        corners = self.scene.vertices[self.scene.triangles[self.tri]].astype(np.float64)
        e1, e2 = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
        # Solve dp ≈ du·e1 + dv·e2 in the least-squares sense (dp projected onto the plane).
        a11, a12, a22 = (e1 * e1).sum(1), (e1 * e2).sum(1), (e2 * e2).sum(1)
        b1, b2 = (dp * e1).sum(1), (dp * e2).sum(1)
        det = np.where(np.abs(a11 * a22 - a12 * a12) > 1e-300, a11 * a22 - a12 * a12, 1e-300)
        du, dv = (a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det
        return ShadingPoints(self.textures, self.scene, self.tri, self.u + du, self.v + dv, self.normal)


# Operations ---------------------------------------------------------------------------------------

def _col(x: np.ndarray) -> np.ndarray:
    return x if x.ndim == 2 else x[:, None]


def _as3(x: np.ndarray) -> np.ndarray:
    x = _col(x)
    return np.repeat(x, 3, axis=1) if x.shape[1] == 1 else x


def _normalize(v: np.ndarray) -> np.ndarray:
    """Rows of v scaled to unit length (zero rows stay zero)."""
    return v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-30)


def _as1(x: np.ndarray) -> np.ndarray:
    """A colour or vector read by a float socket: its luminance (Cycles svm/convert.h, color to
    float; a vector becomes the average of its components)."""
    x = _col(x)
    # Cycles' colour → float is linear_rgb_to_gray with the scene's rgb_to_y: for Blender's
    # Linear Rec.709 scene space, the Rec.709 luminance.
    return x if x.shape[1] == 1 else (x @ LUMINANCE)[:, None]


def mapping(vector_type: str, v, location, rotation, scale) -> np.ndarray:
    """Cycles svm_mapping (svm/mapping_util.h): POINT T·R·S·v, TEXTURE (R·S)⁻¹·(v − T),
    VECTOR R·S·v, NORMAL normalize(R·S⁻¹·v)."""
    v, t, r, s = _as3(v), _as3(location), _as3(rotation), _as3(scale)
    rot = euler_xyz(r)
    if vector_type == "POINT":
        return np.einsum("nij,nj->ni", rot, v * s) + t
    if vector_type == "TEXTURE":
        safe = np.where(s != 0, s, 1.0)
        return np.where(s != 0, np.einsum("nji,nj->ni", rot, v - t) / safe, 0.0)
    if vector_type == "VECTOR":
        return np.einsum("nij,nj->ni", rot, v * s)
    safe = np.where(s != 0, s, 1.0)
    n = np.einsum("nij,nj->ni", rot, np.where(s != 0, v / safe, 0.0))
    return _normalize(n)


def checker(co, color1, color2, scale):
    """Cycles svm_checker (svm/checker.h): (color, fac)."""
    p = _as3(co) * _as1(scale)
    p = (p + 0.000001) * 0.999999
    i = np.abs(np.floor(p).astype(np.int64)) % 2
    f = ((i[:, 0] == i[:, 1]) == (i[:, 2] == 1)).astype(np.float64)[:, None]
    return np.where(f == 1.0, _as3(color1), _as3(color2)), f


def mix_color(blend: str, fac, a, b, clamp_factor: bool = True, clamp_result: bool = False):
    """Cycles svm_mix (svm/color_util.h svm_mix_*) for colours A, B and factor t."""
    t = _as1(fac)
    if clamp_factor:
        t = np.clip(t, 0.0, 1.0)
    a, b = _as3(a), _as3(b)
    tm = 1.0 - t
    if blend == "MIX":
        out = tm * a + t * b
    elif blend == "ADD":
        out = a + t * b
    elif blend == "MULTIPLY":
        out = a * (tm + t * b)
    elif blend == "SUBTRACT":
        out = a - t * b
    elif blend == "SCREEN":
        out = 1.0 - (tm + t * (1.0 - b)) * (1.0 - a)
    elif blend == "DIVIDE":
        out = np.where(b != 0.0, tm * a + t * a / np.where(b != 0.0, b, 1.0), a)
    elif blend == "DIFFERENCE":
        out = tm * a + t * np.abs(a - b)
    elif blend == "EXCLUSION":
        out = np.maximum(tm * a + t * (a + b - 2.0 * a * b), 0.0)
    elif blend == "DARKEN":
        out = tm * a + t * np.minimum(a, b)
    elif blend == "LIGHTEN":
        out = tm * a + t * np.maximum(a, b)
    elif blend == "OVERLAY":
        out = np.where(a < 0.5, a * (tm + 2.0 * t * b), 1.0 - (tm + 2.0 * t * (1.0 - b)) * (1.0 - a))
    else:
        raise ValueError(f"Mix blend type {blend} is not supported")
    return np.clip(out, 0.0, 1.0) if clamp_result else out


def ramp_lookup(table: np.ndarray, fac, interpolate: bool) -> np.ndarray:
    """Cycles rgb_ramp_lookup (svm/ramp_util.h) in a table of RAMP_TABLE_SIZE RGBA entries baked
    from the ramp (Blender's ColorRamp.evaluate at i/(size − 1)): RGBA N×4."""
    f = np.nan_to_num(_as1(fac)[:, 0], nan=0.0)
    size = len(table)
    f = np.clip(f, 0.0, 1.0) * (size - 1)
    i = np.clip(f.astype(np.int64), 0, size - 1)
    t = f - i
    out = table[i].astype(np.float64)
    if interpolate:
        nxt = table[np.minimum(i + 1, size - 1)]
        out = (1.0 - t)[:, None] * out + t[:, None] * nxt
    return out


def invert(fac, color):
    """Cycles svm_node_invert: lerp(color, 1 − color, fac)."""
    c, t = _as3(color), _as1(fac)
    return (1.0 - t) * c + t * (1.0 - c)


def _safe_div(a, b):
    return np.where(b != 0.0, a / np.where(b != 0.0, b, 1.0), 0.0)


def _safe_pow(a, b):
    """Cycles safe_powf: a negative base with a non-integer exponent gives 0."""
    bad = (a < 0.0) & (b != np.floor(b))
    with np.errstate(all="ignore"):
        r = np.power(np.where(bad, 1.0, a), b)
    return np.where(bad, 0.0, np.nan_to_num(r, nan=0.0, posinf=0.0, neginf=0.0))


def _safe_mod(a, b):
    """Cycles safe_modulo (fmodf: the sign of a)."""
    return np.where(b != 0.0, np.fmod(a, np.where(b != 0.0, b, 1.0)), 0.0)


MATH = {  # Cycles svm_math (svm/math_util.h)
    "ADD": lambda a, b, c: a + b, "SUBTRACT": lambda a, b, c: a - b,
    "MULTIPLY": lambda a, b, c: a * b, "DIVIDE": lambda a, b, c: _safe_div(a, b),
    "MULTIPLY_ADD": lambda a, b, c: a * b + c, "POWER": lambda a, b, c: _safe_pow(a, b),
    "MINIMUM": lambda a, b, c: np.minimum(a, b), "MAXIMUM": lambda a, b, c: np.maximum(a, b),
    "LESS_THAN": lambda a, b, c: (a < b).astype(np.float64),
    "GREATER_THAN": lambda a, b, c: (a > b).astype(np.float64),
    "ABSOLUTE": lambda a, b, c: np.abs(a), "SQRT": lambda a, b, c: np.sqrt(np.maximum(a, 0.0)),
    "FLOOR": lambda a, b, c: np.floor(a), "CEIL": lambda a, b, c: np.ceil(a),
    "FRACT": lambda a, b, c: a - np.floor(a), "MODULO": lambda a, b, c: _safe_mod(a, b),
    "SINE": lambda a, b, c: np.sin(a), "COSINE": lambda a, b, c: np.cos(a),
    "ROUND": lambda a, b, c: np.floor(a + 0.5), "SIGN": lambda a, b, c: np.sign(a),
}


def math_node(operation: str, a, b, c, use_clamp: bool):
    out = MATH[operation](_as1(a), _as1(b), _as1(c))
    return np.clip(out, 0.0, 1.0) if use_clamp else out


def normal_map(points: ShadingPoints, uv_map: str, strength, color) -> np.ndarray:
    """Cycles svm_node_normal_map, tangent space (svm/tex_coord.h): c = 2(color − ½),
    c.xy ×= strength, c.z = lerp(1, c.z, saturate(strength)), N = normalize(c.x·T + c.y·B + c.z·N)
    with B = sign·(N × T), from the interpolated (unnormalised) normal and tangent. Without
    tangents the normal is unperturbed, as in Cycles."""
    frame = points.tangent(uv_map)
    n = points.normal
    if frame is None:
        return n.copy()
    t, sign = frame
    c = 2.0 * (_as3(color) - 0.5)
    s = _as1(strength)[:, 0]
    c[:, 0] *= s
    c[:, 1] *= s
    c[:, 2] = 1.0 + (c[:, 2] - 1.0) * np.clip(s, 0.0, 1.0)
    b = sign[:, None] * np.cross(n, t)
    out = c[:, :1] * t + c[:, 1:2] * b + c[:, 2:] * n
    length = np.linalg.norm(out, axis=1, keepdims=True)
    return np.where(length > 1e-30, out / np.maximum(length, 1e-30), n)


def bump(points: ShadingPoints, strength, distance, height_center, height_dx, height_dy,
         normal_in, invert_: bool, filter_width=0.1) -> np.ndarray:
    """Cycles svm_node_set_bump (svm/displace.h, after Mikkelsen 2010, "Bump Mapping
    Unparametrized Surfaces on the GPU"): the heights h at P, h_x and h_y at P + w·dPdx and
    P + w·dPdy (w the filter width), R1 = dPdy × N, R2 = N × dPdx, det = dPdx·R1,
    surfgrad = (h_x − h)·R1 + (h_y − h)·R2, N' = normalize(w·|det|·N − distance·sign(det)·surfgrad),
    then normalize(strength·N' + (1 − strength)·N)."""
    n = _as3(normal_in)
    n = _normalize(n)
    dpdx, dpdy = points.dpdx, points.dpdy
    r1, r2 = np.cross(dpdy, n), np.cross(n, dpdx)
    det = (dpdx * r1).sum(1, keepdims=True)
    h = _as1(height_center)
    surfgrad = (_as1(height_dx) - h) * r1 + (_as1(height_dy) - h) * r2
    dist = _as1(distance) * (-1.0 if invert_ else 1.0)
    out = filter_width * np.abs(det) * n - dist * np.sign(det) * surfgrad
    out = _normalize(out)
    s = np.clip(_as1(strength), 0.0, 1.0)
    out = s * out + (1.0 - s) * n
    return _normalize(out)


# The interpreter ----------------------------------------------------------------------------------

def run(program_ops: list, registers: list, points: ShadingPoints, images: list) -> list:
    """Execute `program_ops` over `points`, writing into `registers` (a list of arrays)."""
    n = len(points)
    for op in program_ops:
        a = [registers[i] for i in op.args]
        p = op.params
        if op.name == "const":
            value = np.atleast_1d(np.asarray(p["value"], np.float64))
            out = [np.broadcast_to(value, (n, len(value))).copy()]
        elif op.name == "uv":
            out = [points.uv(p.get("map", ""))]
        elif op.name == "generated":
            out = [points.generated()]
        elif op.name == "object":
            out = [points.object()]
        elif op.name == "normal":
            out = [points.normal.copy()]
        elif op.name == "image":
            rgba = sample_image(images[p["image"]], _as3(a[0])[:, :2], p["interpolation"], p["extension"])
            out = [rgba[:, :3], rgba[:, 3:]]
        elif op.name == "to_float":
            x = _col(a[0])
            out = [x.mean(axis=1, keepdims=True) if p["average"] else _as1(x)]
        elif op.name == "mapping":
            out = [mapping(p["type"], *a)]
        elif op.name == "checker":
            out = list(checker(*a))
        elif op.name == "mix_color":
            out = [mix_color(p["blend"], *a, clamp_factor=p.get("clamp_factor", True),
                             clamp_result=p.get("clamp_result", False))]
        elif op.name == "mix_float":  # Mix node, Float / Vector data: a lerp
            t = _as1(a[0])
            if p.get("clamp_factor", True):
                t = np.clip(t, 0.0, 1.0)
            x, y = (_as1(a[1]), _as1(a[2])) if p.get("float") else (_as3(a[1]), _as3(a[2]))
            out = [(1.0 - t) * x + t * y]
        elif op.name == "ramp":
            rgba = ramp_lookup(p["table"], a[0], p["interpolate"])
            out = [rgba[:, :3], rgba[:, 3:]]
        elif op.name == "invert":
            out = [invert(*a)]
        elif op.name == "math":
            out = [math_node(p["operation"], *a, p.get("use_clamp", False))]
        elif op.name == "normal_map":
            out = [normal_map(points, p.get("map", ""), *a)]
        elif op.name == "bump":  # args: strength, distance, normal, filter width
            strength, distance, normal_in, width = a
            if points.dpdx is None:  # no footprint (a VPL or emitter sample): unperturbed
                out = [_as3(normal_in).copy()]
            else:
                heights = []
                for dp in (None, points.dpdx, points.dpdy):
                    regs = list(registers)
                    run(p["height_ops"], regs, points if dp is None else points.shifted(dp * _as1(width)), images)
                    heights.append(regs[p["height"]])
                out = [bump(points, strength, distance, *heights, normal_in, p.get("invert", False), _as1(width))]
        else:
            raise ValueError(f"texture program: unknown operation {op.name!r}")
        for reg, value in zip(op.out, out):
            registers[reg] = np.asarray(value, np.float64)
    return registers


def evaluate(program: TextureProgram, points: ShadingPoints, images: list) -> dict:
    """The program's outputs at `points`: {'base_color': N×3, 'metallic': N, ..., 'normal': N×3}
    for the parameters it drives (non-finite values become 0, the normal the unperturbed one)."""
    registers = run(program.ops, [None] * program.registers, points, images)
    out = {}
    for name, reg in program.outputs.items():
        value = registers[reg]
        if name in ("base_color", "emission_color", "normal"):
            value = _as3(value)
        else:
            value = _as1(value)[:, 0]
        value = np.nan_to_num(value, nan=0.0, posinf=0.0, neginf=0.0)
        if name == "normal":
            length = np.linalg.norm(value, axis=1, keepdims=True)
            value = np.where(length > 1e-12, value / np.maximum(length, 1e-12), points.normal)
        out[name] = value
    return out


def texel_rows(scene, material: np.ndarray, values: dict) -> np.ndarray:
    """N×8 TEXEL_COLUMNS for points of one material: the program's values where it has them,
    the material's constants elsewhere, clamped into the model's domain as Scene clamps
    materials (base colour to ≥ 0 — above 1 it stays, as Cycles keeps it for the diffuse base —,
    metallic and roughness to [0, 1], emission to ≥ 0)."""
    m = scene.materials[int(material)]
    n = len(next(iter(values.values()))) if values else 0
    rows = np.empty((n, 8))
    rows[:, 0:3] = values.get("base_color", np.broadcast_to(m.base_color, (n, 3)))
    rows[:, 3] = values.get("metallic", m.metallic)
    rows[:, 4] = values.get("roughness", m.roughness)
    if "emission_color" in values:  # the compiler emits colour and strength together
        rows[:, 5:8] = values["emission_color"] * values["emission_strength"][:, None]
    else:
        rows[:, 5:8] = m.emission
    rows[:, 0:3] = np.maximum(rows[:, 0:3], 0.0)
    rows[:, 3:5] = np.clip(rows[:, 3:5], 0.0, 1.0)
    rows[:, 5:8] = np.maximum(rows[:, 5:8], 0.0)
    return rows


def shade_points(scene, tri: np.ndarray, u: np.ndarray, v: np.ndarray, normal: np.ndarray,
                 dpdx=None, dpdy=None):
    """(textured mask N, texel rows N×8, normals N×3, perturbed mask N) for points on triangles
    `tri`: rows and normals are filled where the triangle's material has a program (the normal
    the program's Normal where it drives one — `perturbed` — else `normal` unchanged)."""
    n = len(tri)
    textured = np.zeros(n, bool)
    perturbed = np.zeros(n, bool)
    rows = np.zeros((n, 8), np.float32)
    normal_out = np.asarray(normal, np.float64).copy()
    textures = getattr(scene, "textures", None)
    if textures is None or not textures.programs or n == 0:
        return textured, rows, normal_out, perturbed
    material = scene.tri_material[tri]
    for m, program in textures.programs.items():
        idx = np.flatnonzero(material == m)
        if len(idx) == 0:
            continue
        pts = ShadingPoints(textures, scene, tri[idx], u[idx], v[idx], normal_out[idx],
                            None if dpdx is None else dpdx[idx], None if dpdy is None else dpdy[idx])
        values = evaluate(program, pts, textures.images)
        textured[idx] = True
        rows[idx] = texel_rows(scene, m, values)
        if "normal" in values:
            normal_out[idx] = values["normal"]
            perturbed[idx] = True
    return textured, rows, normal_out, perturbed



def emits_texture(scene) -> np.ndarray:
    """Per material: its emission is driven by a program (textured emitter)."""
    textures = getattr(scene, "textures", None)
    out = np.zeros(len(scene.materials), bool)
    if textures is not None:
        for m, program in textures.programs.items():
            out[m] = "emission_color" in program.outputs
    return out


def emission_at(scene, tri: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """RGB emitted radiance N×3 at points (Embree barycentrics u, v) of triangles `tri`: the
    program's Emission Color × Strength where the material's emission is textured, else the
    material's constant emission."""
    tri = np.asarray(tri, np.int64)
    radiance = np.array([m.emission for m in scene.materials], np.float64).reshape(-1, 3)[scene.tri_material[tri]]
    if len(tri) == 0:
        return radiance
    corners = scene.vertices[scene.triangles[tri]].astype(np.float64)
    normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
    textured, rows, _, _ = shade_points(scene, tri, u, v, normal)
    sel = textured & emits_texture(scene)[scene.tri_material[tri]]
    radiance[sel] = rows[sel, 5:8]
    return radiance


def triangle_mean_emission(scene, tris: np.ndarray, per_triangle: int = 16) -> np.ndarray:
    """Each triangle's average radiance T×3 over a fixed stratified set of `per_triangle`
    points (the barycentric grid's centroids): what an emitter's triangles are chosen by."""
    k = int(np.ceil(np.sqrt(per_triangle)))
    # Centroids of the k² sub-triangles of a k×k barycentric subdivision.
    points = []
    for i in range(k):
        for j in range(k - i):
            points.append(((i + 1 / 3) / k, (j + 1 / 3) / k))
            if i + j < k - 1:
                points.append(((i + 2 / 3) / k, (j + 2 / 3) / k))
    points = np.array(points)
    t = np.repeat(np.asarray(tris, np.int64), len(points))
    uv = np.tile(points, (len(tris), 1))
    return emission_at(scene, t, uv[:, 0], uv[:, 1]).reshape(len(tris), len(points), 3).mean(axis=1)
