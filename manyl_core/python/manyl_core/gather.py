"""Gather points: where camera rays hit the scene, with what the methods need there
(position, shading and geometric normals facing the viewer, view direction, material), plus
what the passes need for every pixel (depth, normal, background and directly seen emission).

A camera ray that hits a mirror or glass continues (specular.py) until a surface that gathers:
a camera sample then has several entries (one per path vertex and branch), each with the RGB
throughput of the path that reached it."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _core
from .camera import camera_rays, pixel_grid, view_axis
from .scene import Scene
from .settings import PIXEL_FILTERS
from .specular import PathLimits, SpecularTable, reflect, refract
from .tracer import Tracer
from .textures import shade_points
from .world import background_radiance


@dataclass
class GatherBuffer:
    """One entry per camera sample and path vertex (one per sample without mirrors or glass);
    `pixel` says which pixel (row-major from the bottom). The pixel adds weight × throughput ×
    the method's result where `hit` (the entry gathers) and weight × emission everywhere."""
    pixel: np.ndarray        # S int64
    weight: np.ndarray       # S float32: the sample's share of its pixel
    hit: np.ndarray          # S bool
    position: np.ndarray     # S×3 float32 (valid where hit)
    normal: np.ndarray       # S×3 shading normal, viewer's side
    geo_normal: np.ndarray   # S×3 geometric normal, viewer's side
    wo: np.ndarray           # S×3 towards the viewer
    material: np.ndarray     # S int32
    depth: np.ndarray        # S float32: the camera ray's first hit along the view axis (1e10
                             # for a miss, and on every entry but a sample's first)
    emission: np.ndarray     # S×3: emission or background seen here, × the path's throughput
    error: np.ndarray        # S float32: rounding-error magnitude of position (rays.h)
    throughput: np.ndarray = None  # S×3 float32: the path's RGB weight to this gather point
    path: np.ndarray = None        # S int64: -1 on a camera ray's own hit of throughput 1, else
                                   # an id of the specular path, unique in the image
    pass_normal: np.ndarray = None  # S×3: the Normal pass (the first hit's; 0 on other entries)

    textured: np.ndarray = None  # S bool: the material's textures were evaluated here
    texel: np.ndarray = None     # S×8 float32: the point's own material values (textures.TEXEL_COLUMNS)
    smooth_normal: np.ndarray = None  # S×3: the shading normal before bump/normal mapping (= normal elsewhere)

    def __post_init__(self):
        n = len(self.pixel)
        if self.throughput is None:
            self.throughput = np.ones((n, 3), np.float32)
        if self.path is None:
            self.path = np.full(n, -1, np.int64)
        if self.pass_normal is None:
            self.pass_normal = self.normal
        if self.textured is None:
            self.textured = np.zeros(n, bool)
        if self.texel is None:
            self.texel = np.zeros((n, 8), np.float32)
        if self.smooth_normal is None:
            self.smooth_normal = self.normal

    def __len__(self) -> int:
        return len(self.pixel)

    def subset(self, index: np.ndarray) -> "GatherBuffer":
        return GatherBuffer(**{k: getattr(self, k)[index] for k in self.__dataclass_fields__})

    @staticmethod
    def concat(parts: list["GatherBuffer"]) -> "GatherBuffer":
        """The entries of `parts`, one after another."""
        return GatherBuffer(**{k: np.concatenate([getattr(p, k) for p in parts])
                               for k in GatherBuffer.__dataclass_fields__})

    def groups(self, pixel_count: int) -> np.ndarray:
        """A key per entry that groups the entries one pixel estimate may share (mdlc's gather
        tree): the pixel for a camera ray's own hits, a key of its own for each path entry
        (its throughput differs from its pixel's other entries)."""
        return np.where(self.path < 0, self.pixel, pixel_count + self.path)


def hashed_uniform(seed: int, keys: np.ndarray) -> np.ndarray:
    """A uniform number in [0, 1) for each integer key, a pure function of (seed, key): the
    SplitMix64 finaliser (Steele et al. 2014, "Fast Splittable Pseudorandom Number Generators")
    of seed·φ + key. A pixel's samples are then the same whatever else is rendered with it
    (a tile, a region, a whole image)."""
    with np.errstate(over="ignore"):
        z = np.asarray(keys, np.uint64) + np.uint64((int(seed) * 0x9E3779B97F4A7C15 + 0x9E3779B97F4A7C15)
                                                    & 0xFFFFFFFFFFFFFFFF)
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        z = z ^ (z >> np.uint64(31))
    return (z >> np.uint64(11)).astype(np.float64) * (1.0 / (1 << 53))


# Cycles' pixel filter (src/scene/film.cpp, filter_table; src/util/math_cdf.{h,cpp};
# src/kernel/camera/camera.h, camera_sample): each camera sample's offset along x and along y
# is drawn independently from the inverted CDF of a 1D filter, tabulated at FILTER_TABLE_SIZE
# entries and read with linear interpolation (src/kernel/util/lookup_table.h), so every sample
# weighs the same (filter importance sampling). Blender's sync gives the box filter width 1
# whatever the width setting says.
FILTER_TABLE_SIZE = 1024            # Cycles' src/kernel/types.h


def _filter_function(kind: str, width: float):
    """The filter of `kind` as Cycles tabulates it, and the width it tabulates it over."""
    if kind == "box":
        return (lambda v: np.ones_like(v)), width
    if kind == "gaussian":
        width *= 3.0
        return (lambda v: np.exp(-2.0 * (v * 6.0 / width) ** 2)), width
    if kind == "blackman_harris":
        width *= 2.0

        def blackman_harris(v):
            v = 2.0 * np.pi * (v / width + 0.5)
            return 0.35875 - 0.48829 * np.cos(v) + 0.14128 * np.cos(2 * v) - 0.01168 * np.cos(3 * v)
        return blackman_harris, width
    raise ValueError(f"pixel filter {kind!r} is not one of {', '.join(PIXEL_FILTERS)}")


def filter_table(kind: str, width: float) -> np.ndarray:
    """Cycles' importance-sampling table of a pixel filter: entry i is the offset from the
    pixel's corner (0.5 = its centre) at filter sample u = i / (size − 1). Step for step
    film.cpp's filter_table → util_cdf_inverted(make_symmetric) (float32 CDF), including that the
    symmetric inversion fills entries 0…size−2 only (the last stays 0, as in Cycles)."""
    if kind == "box":
        width = 1.0                      # Blender's sync: the box filter is always one pixel
    if not (np.isfinite(width) and width > 0):
        raise ValueError(f"pixel filter width must be a finite number > 0, got {width!r}")
    f, width = _filter_function(kind, float(width))
    size = FILTER_TABLE_SIZE
    span = np.float32(width * 0.5)
    # util_cdf_evaluate(resolution = size − 1, from 0 to width / 2).
    resolution = size - 1
    x = span * np.arange(resolution, dtype=np.float32) / np.float32(resolution - 1)
    cdf = np.zeros(resolution + 1, np.float32)
    cdf[1:] = np.cumsum(np.abs(f(x.astype(np.float64))).astype(np.float32), dtype=np.float32)
    cdf = (cdf * (np.float32(1.0) / cdf[-1])).astype(np.float32) if cdf[-1] != 0 else np.zeros_like(cdf)
    cdf[-1] = 1.0
    # util_cdf_invert(resolution = size, make_symmetric).
    table = np.zeros(size, np.float32)
    half = (size - 1) // 2
    u = np.arange(half + 1, dtype=np.float32) / np.float32(half)
    index = np.searchsorted(cdf, u, side="right")          # std::upper_bound
    inside = index < len(cdf) - 1
    i = np.minimum(index, len(cdf) - 2)
    t = np.where(inside, (u - cdf[i]) / np.where(inside, cdf[i + 1] - cdf[i], 1), 0).astype(np.float32)
    index = np.where(inside, index, len(cdf) - 1)
    y = ((index + t) / np.float32(size - 1)) * (np.float32(2.0) * span)
    table[half:2 * half + 1] = 0.5 * (1.0 + y)
    table[half::-1] = 0.5 * (1.0 - y)
    return table


def filter_offsets(table: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Offsets for filter samples u ∈ [0, 1): Cycles' lookup_table_read (linear interpolation)."""
    x = np.clip(u, 0.0, 1.0) * (len(table) - 1)
    index = np.minimum(x.astype(np.int64), len(table) - 1)
    t = x - index
    return (1.0 - t) * table[index] + t * table[np.minimum(index + 1, len(table) - 1)]


def sample_keys(pixels: np.ndarray, spp: int, stride: int | None = None) -> np.ndarray:
    """The image-wide key of each camera sample of `pixels`, pixel·stride + sample (in
    pixel_samples' order; stride: spp unless given): what its hash streams and path ids derive
    from. An edge-sampled render (edges.py) gives its one-sample pixels the stride of its
    filtered ones, so no two samples of the image share a key."""
    stride = spp if stride is None else stride
    if stride < spp:
        raise ValueError(f"sample key stride {stride} is below the {spp} samples per pixel")
    return np.repeat(pixels, spp) * stride + np.tile(np.arange(spp), len(pixels))


def pixel_samples(pixels: np.ndarray, spp: int, seed: int, pixel_filter: str = "box",
                  filter_width: float = 1.0, key_stride: int | None = None):
    """(pixel of each sample, offset_x, offset_y from the pixel's corner): one sample at the
    centre for spp = 1, else stratified filter samples u (a k×k grid when spp is a square, else
    jittered strata along x; the jitter a hash of (seed, pixel, sample)) mapped through the
    pixel filter's table (filter_table), as Cycles samples its pixel filter. `key_stride`: the
    samples' keys' stride (sample_keys), which the jitter hashes."""
    pixels = np.asarray(pixels, np.int64)
    if spp == 1:
        return pixels, np.full(len(pixels), 0.5), np.full(len(pixels), 0.5)
    k = int(round(np.sqrt(spp)))
    if k * k == spp:
        sx, sy = np.meshgrid(np.arange(k), np.arange(k))
        sx, sy, nx, ny = sx.ravel(), sy.ravel(), k, k
    else:
        sx, sy, nx, ny = np.arange(spp), np.zeros(spp, np.int64), spp, 1
    n = len(pixels)
    key = sample_keys(pixels, spp, key_stride) * 2
    ux = (np.tile(sx, n) + hashed_uniform(seed, key)) / nx
    uy = (np.tile(sy, n) + hashed_uniform(seed, key + 1)) / ny
    if pixel_filter == "box":
        # Cycles' box table is the identity up to its tabulation (its last entry aside): u itself.
        return np.repeat(pixels, spp), ux, uy
    table = filter_table(pixel_filter, filter_width)
    return np.repeat(pixels, spp), filter_offsets(table, ux), filter_offsets(table, uy)


def gather_points(scene: Scene, tracer: Tracer, pixels: np.ndarray | None = None, spp: int = 1,
                  seed: int = 0, pixel_filter: str = "box", filter_width: float = 1.0,
                  limits: PathLimits | None = None, key_stride: int | None = None) -> GatherBuffer:
    """Trace `spp` camera rays per pixel (one through the centre for spp = 1, else placed by
    the pixel filter, pixel_samples) and shade-prepare the hits. Each sample weighs 1/spp of
    its pixel. Rays that hit mirrors or glass continue within `limits` (Cycles' defaults when
    None; specular.py). `key_stride`: the samples' keys' stride (sample_keys)."""
    cam = scene.camera
    limits = limits or PathLimits()
    all_px, all_py = pixel_grid(cam)
    pixels = np.arange(cam.width * cam.height) if pixels is None else np.asarray(pixels, np.int64)
    pixel, ox, oy = pixel_samples(pixels, spp, seed, pixel_filter, filter_width, key_stride)
    px = np.floor(all_px[pixel]) + ox
    py = np.floor(all_py[pixel]) + oy
    origins, directions, tmax = camera_rays(cam, px, py)
    n = len(pixel)
    key = sample_keys(pixels, spp, key_stride)
    table = SpecularTable(scene.materials)
    emit = np.array([m.emission for m in scene.materials], np.float32)
    # The state of the rays in flight (the camera rays, then each generation of continuations).
    ray = dict(sample=np.arange(n), origin=origins, direction=directions, tmax=tmax,
               throughput=np.ones((n, 3)), code=np.ones(n, np.int64), first=np.ones(n, bool),
               bounce=np.zeros(n, np.int64), glossy=np.zeros(n, np.int64),
               transmission=np.zeros(n, np.int64), over=np.zeros(n, bool))
    entries = []
    level = 0
    while len(ray["sample"]):
        entry, ray = _trace_generation(scene, tracer, cam, table, emit, limits, ray, key, seed, level,
                                       (px, py) if level == 0 else None)
        entries.append(entry)
        level += 1
    out = {k: np.concatenate([e[k] for e in entries]) for k in entries[0]}
    sample = out.pop("sample")
    out["pixel"] = pixel[sample]
    out["weight"] = np.full(len(sample), 1.0 / spp, np.float32)
    return GatherBuffer(**out)


def _trace_generation(scene, tracer, cam, table, emit, limits, ray, key, seed, level, pixel_xy=None):
    """Trace one generation of rays: an entry per ray, and the rays that continue."""
    m = len(ray["sample"])
    hits = tracer.intersect(ray["origin"], ray["direction"], ray["tmax"])
    prim = np.asarray(hits["primID"])
    hit = prim >= 0
    thr = ray["throughput"]
    directions = np.asarray(ray["direction"], np.float64)
    position = np.zeros((m, 3), np.float32)
    normal = np.zeros((m, 3), np.float32)
    geo_normal = np.zeros((m, 3), np.float32)
    material = np.zeros(m, np.int32)
    depth = np.full(m, 1e10, np.float32)
    wo = (-directions).astype(np.float32)
    emission = np.zeros((m, 3), np.float64)
    error = np.zeros(m, np.float32)
    gathers = np.zeros(m, bool)
    weight = np.ones(m)   # the gather point's share of the path's throughput
    backfacing = np.zeros(m, bool)
    textured = np.zeros(m, bool)
    texel = np.zeros((m, 8), np.float32)
    smooth_normal = np.zeros((m, 3), np.float32)
    if not hit.all():
        emission[~hit] = background_radiance(scene.world, directions[~hit]) * thr[~hit]
    if hit.any():
        tri = prim[hit]
        u = np.asarray(hits["u"], np.float64)[hit][:, None]
        v = np.asarray(hits["v"], np.float64)[hit][:, None]
        p, ng = scene.surface_points(tri, u[:, 0], v[:, 0])
        if scene.corner_normals is not None:
            cn = scene.corner_normals[tri].astype(np.float64)
            ns = (1 - u - v) * cn[:, 0] + u * cn[:, 1] + v * cn[:, 2]
            length = np.linalg.norm(ns, axis=1, keepdims=True)
            ns = np.where(length > 1e-12, ns / np.maximum(length, 1e-12), ng)
            # A shading normal on the other side of the surface from ng is flipped onto ng's side.
            ns = np.where((np.sum(ns * ng, axis=1) < 0)[:, None], -ns, ns)
        else:
            ns = ng.copy()
        # Textures (textures.py): per-point material values and the normal-mapped/bumped normal.
        if scene.textures is not None:
            dpdx = dpdy = None
            if any(op.name == "bump" for prog in scene.textures.programs.values() for op in prog.ops):
                if pixel_xy is not None:  # the camera's own hits; later path vertices: unperturbed
                    px, py = pixel_xy
                    dpdx, dpdy = footprint_differentials(cam, px[ray["sample"]][hit], py[ray["sample"]][hit], p, ng)
            textured[hit], texel[hit], ns_tex, _ = shade_points(scene, tri, u[:, 0], v[:, 0], ns, dpdx, dpdy)
            smooth = ns.copy()
            ns = np.where(textured[hit][:, None], ns_tex, ns)
        else:
            smooth = ns.copy()
        # Two-sided surfaces: both normals face the viewer.
        flip = np.sum(ng * wo[hit], axis=1) < 0
        ng[flip] *= -1
        ns[flip] *= -1
        backfacing[hit] = flip
        smooth = np.where(flip[:, None], -smooth, smooth)
        position[hit] = p
        error[hit] = scene.surface_error(tri, u[:, 0], v[:, 0])
        normal[hit] = ns
        smooth_normal[hit] = smooth
        geo_normal[hit] = ng
        material[hit] = scene.tri_material[tri]
        first = hit & ray["first"]
        depth[first] = (position[first] - cam.matrix_world[:3, 3]) @ view_axis(cam)
        emission[hit] = emit[material[hit]]
        emission[textured] = texel[textured, 5:8]
        emission[hit] *= thr[hit]
        # Past a bounce limit a surface shows only its emission (specular.PathLimits).
        gathers = hit & ~ray["over"]
    specular = gathers & table.specular[material]
    nxt = None
    if specular.any():
        idx = np.flatnonzero(specular)
        mat = material[idx]
        n_s = normal[idx].astype(np.float64)
        w_o = wo[idx].astype(np.float64)
        R, T, share, eta = table.scatter(mat, np.sum(n_s * w_o, axis=1), backfacing[idx])
        weight[idx] = share
        gathers[idx] &= share > 0
        nxt = _continue(ray, idx, R, T, eta, n_s, w_o, position, geo_normal, error, limits, key, seed, level)
    throughput = thr * weight[:, None]
    # A camera ray's own hit keeps path −1 (its pixel's group), any other entry an id of its own.
    own = (level == 0) & np.all(throughput == 1.0, axis=1)
    # (sample key, branch code < 2^9, level < 2^11: Cycles' bounces go to 1024) in 58 bits.
    path = np.where(own, -1, ((key[ray["sample"]] << 10) + ray["code"]) * 2048 + level)
    entry = dict(sample=ray["sample"], hit=gathers, position=position, normal=normal,
                 geo_normal=geo_normal, wo=wo, material=material, depth=depth,
                 emission=emission.astype(np.float32), error=error,
                 throughput=throughput.astype(np.float32), path=path.astype(np.int64),
                 pass_normal=np.where(ray["first"][:, None], normal, 0.0).astype(np.float32),
                 textured=textured, texel=texel, smooth_normal=smooth_normal)
    if nxt is None:
        nxt = {k: v[:0] for k, v in ray.items()}
    return entry, nxt


def _continue(ray, idx, R, T, eta, n_s, w_o, position, geo_normal, error, limits, key, seed, level):
    """The rays leaving specular hits `idx`: the mirror reflection with weight R and the
    refraction with weight T, both when the path may still split, else one chosen with
    probability ∝ its mean weight and divided by it (unbiased)."""
    wt, ok = refract(w_o, n_s, eta)
    T = np.where(ok[:, None], T, 0.0)   # total internal reflection: F = 1 already, T = 0
    r_mean, t_mean = R.mean(axis=1), T.mean(axis=1)
    both = (r_mean > 0) & (t_mean > 0)
    split = both & (np.log2(ray["code"][idx]).astype(np.int64) < limits.splits)
    p_r = np.where(both, r_mean / np.maximum(r_mean + t_mean, 1e-300), (r_mean > 0).astype(np.float64))
    u = hashed_uniform(seed ^ 0x5BEC, (key[ray["sample"][idx]].astype(np.uint64) << np.uint64(21))
                       + (ray["code"][idx].astype(np.uint64) << np.uint64(11)) + np.uint64(level))
    take_r = (r_mean > 0) & (split | (u < p_r))
    take_t = (t_mean > 0) & (split | ~(u < p_r))
    scale_r = np.where(split, 1.0, 1.0 / np.maximum(p_r, 1e-300))
    scale_t = np.where(split, 1.0, 1.0 / np.maximum(1.0 - p_r, 1e-300))
    thr = ray["throughput"][idx]
    code = ray["code"][idx]
    ng = geo_normal[idx]
    p = position[idx]
    parts = []
    for take, direction, weight, side, child, reflected in (
            (take_r, reflect(w_o, n_s), R * scale_r[:, None], 1.0, 0, True),
            (take_t, wt, T * scale_t[:, None], -1.0, 1, False)):
        j = np.flatnonzero(take)
        if not len(j):
            continue
        origin = _core.offset_origins(p[j], (side * ng[j]).astype(np.float32), error[idx][j])
        bounce = ray["bounce"][idx][j] + 1
        glossy = ray["glossy"][idx][j] + (1 if reflected else 0)
        transmission = ray["transmission"][idx][j] + (0 if reflected else 1)
        parts.append(dict(
            sample=ray["sample"][idx][j], origin=origin, direction=direction[j].astype(np.float32),
            tmax=np.full(len(j), 1e30, np.float32), throughput=thr[j] * weight[j],
            code=np.where(split[j], code[j] * 2 + child, code[j]), first=np.zeros(len(j), bool),
            bounce=bounce, glossy=glossy, transmission=transmission,
            over=(bounce > limits.max_bounces) | (glossy > limits.glossy_bounces)
            | (transmission > limits.transmission_bounces)))
    if not parts:
        return None
    return {k: np.concatenate([q[k] for q in parts]) for k in parts[0]}


def footprint_differentials(cam, px: np.ndarray, py: np.ndarray, p: np.ndarray, ng: np.ndarray):
    """(dP/dx, dP/dy): where the rays through the next pixel in x and in y meet the plane of
    each hit, minus the hit (the ray differentials Cycles' Bump evaluates its height across)."""
    out = []
    for dx, dy in ((1.0, 0.0), (0.0, 1.0)):
        o, d, _ = camera_rays(cam, px + dx, py + dy)
        o, d = np.asarray(o, np.float64), np.asarray(d, np.float64)
        denom = (d * ng).sum(1)
        t = ((p - o) * ng).sum(1) / np.where(np.abs(denom) > 1e-12, denom, 1e-12)
        out.append(o + t[:, None] * d - p)
    return out[0], out[1]
