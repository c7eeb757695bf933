"""Surface emitters as oriented point lights: Blender area lights and emissive meshes.

A surface of Lambertian radiance L and area A split into n stratified samples gives n cosine
emitters of radiant intensity L·A/n along the surface normal (Keller 1997, sec. 3; Walter 2005,
sec. 5 "area lights"), so the power π·L·A is kept exactly. Each sample carries its footprint,
the area A/n it stands for: the kernel evaluates it as a Lambertian disc of that area
(footprint.h), so a surface closer than the samples' spacing sees a patch, not n points.

Conventions, each checked against Cycles (tests/core/test_lights.py):
- AREA lights emit one-sided along the light's local −Z, L = P·c/(π·A) with `normalize`, else
  L = P·c/π. `size`/`size_y` are the full side lengths (SQUARE, RECTANGLE) or diameters (DISK,
  ELLIPSE), scaled by the object's transform.
- `spread` < π: Cycles narrows the emission to half-angle a = spread/2 with the soft-box
  profile cosθ·(tan a − tanθ)/(tan a − a) and keeps the power (measured: the irradiance
  integral over a receiving plane is unchanged within 0.1 % at spread 90°, 60°, 20°). Every
  sample carries that exact profile (`spread` = tan a; the kernel's spread_attenuation, Cycles'
  area_light_spread_attenuation), so the samples of one light differ only in position.
- Emissive meshes emit on both sides (a Principled emission on a plane lights a receiver on
  either side equally in Cycles, measured to 1e-6): every sample is a pair of oriented lights
  facing +n and −n, each L·A/n.
"""
from __future__ import annotations

import numpy as np

from . import _core
from .light_arrays import NO_CONE, ORIENTED, LightArrays, luminance
from .sampling import concentric_disk, stratified_2d, stratified_choice
from .scene import Light, Scene, SceneError
from .textures import emission_at, emits_texture, triangle_mean_emission

FULL_SPREAD = np.pi - 1e-6   # Blender stores π as a float32 (3.1415927 > np.pi)


def area_light_frame(light: Light):
    """(position, x axis, y axis, unit emission direction, local shape area, world area scale).
    The x and y axes carry the object's scale; the emission direction is −(x × y) normalised."""
    m = np.asarray(light.matrix_world, np.float64)
    x, y, z = m[:3, 0], m[:3, 1], m[:3, 2]
    cross = np.cross(x, y)
    scale = float(np.linalg.norm(cross))
    if not scale > 0:
        raise SceneError(f"area light '{light.name}': its transform has zero scale in x or y")
    normal = cross / scale
    if np.dot(normal, z) < 0:   # a mirrored transform: −Z still names the emitting side
        normal = -normal
    sx = light.size
    sy = light.size if light.shape in ("SQUARE", "DISK") else light.size_y
    if light.shape in ("SQUARE", "RECTANGLE"):
        local_area = sx * sy
    elif light.shape in ("DISK", "ELLIPSE"):
        local_area = np.pi / 4 * sx * sy
    else:
        raise SceneError(f"area light '{light.name}': shape {light.shape!r} is not one of "
                         "SQUARE, RECTANGLE, DISK, ELLIPSE")
    if sx < 0 or sy < 0:
        raise SceneError(f"area light '{light.name}': negative size ({sx}, {sy})")
    return m[:3, 3], x * sx, y * sy, -normal, local_area, scale


def area_light_radiance(light: Light) -> tuple[np.ndarray, float]:
    """(RGB radiance L, world area A); with `normalize` and A = 0 the light is the limit of a
    shrinking area of power P: L·A = P·c/π stays finite, so L is returned as P·c/π with A = 1."""
    _, _, _, _, local_area, scale = area_light_frame(light)
    area = local_area * scale
    c = np.asarray(light.color, np.float64) * light.power
    if light.normalize:
        if area > 0:
            return c / (np.pi * area), area
        return c / np.pi, 1.0
    return c / np.pi, area


def area_light_power(light: Light) -> np.ndarray:
    """Radiant power (RGB, W) of an area light: π·L·A (spread keeps it, see the module doc)."""
    radiance, area = area_light_radiance(light)
    return np.pi * radiance * area


# Narrowest spread rendered: below it (down to Blender's 0, a collimated beam in Cycles) an
# area light renders as this; the statistics name the light.
MIN_SPREAD = np.radians(1.0)


def spread_tangent(spread: float) -> float:
    """tan a of Blender's `spread` (a = spread/2; 0: no spread profile, the cosine emitter)."""
    if spread >= FULL_SPREAD:
        return 0.0
    spread = max(spread, MIN_SPREAD)  # 0 (Blender allows it, Cycles renders it): the narrowest spread
    return float(np.tan(0.5 * spread))


def area_light(light: Light, count: int, rng: np.random.Generator) -> LightArrays:
    """`count` stratified samples over an area light, each an oriented light L·A/count (with
    a spread: Cycles' profile on each, which keeps the power)."""
    origin, ax, ay, direction, _, _ = area_light_frame(light)
    radiance, area = area_light_radiance(light)
    uv = stratified_2d(count, rng)
    if light.shape in ("SQUARE", "RECTANGLE"):
        local = uv - 0.5
    else:
        local = 0.5 * concentric_disk(uv)
    position = origin + local[:, :1] * ax + local[:, 1:] * ay
    intensity = np.outer(np.full(count, 1.0 / count), radiance * area)
    return LightArrays.make(position, direction, intensity, ORIENTED, NO_CONE, 0.0, footprint=area / count,
                            spread=spread_tangent(light.spread))


#: Points over which textured emitters' triangles are averaged, in all (emissive_triangles):
#: about 10 µs a point (a program's evaluation), so 1.3 s; a mesh of more than 8,192 textured
#: triangles takes 16 a triangle, as before (11k triangles: 1.6 s).
TEXTURED_MEAN_POINTS = 1 << 17


def emissive_triangles(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """(indices of the emissive triangles, their RGB radiance). Refuses negative emission."""
    emission = np.array([m.emission for m in scene.materials], np.float64).reshape(-1, 3)
    for m, e in zip(scene.materials, emission):
        if (e < 0).any():
            raise SceneError(f"material '{m.name}': negative emission {tuple(e)} is not supported")
    if not len(scene.tri_material):
        return np.zeros(0, np.int64), np.zeros((0, 3))
    radiance = emission[scene.tri_material]
    # Textured emitters (textures.py): each triangle by its average over a grid of points, as
    # fine as TEXTURED_MEAN_POINTS allows (16–65,536 a triangle): the samples' total power is
    # scaled to it (emissive_mesh), so a coarse mean is the emitter's power error — 16 points
    # read a quad under a 7× checker at 0.765 of its power (a sweep of scenes the project did
    # not build).
    textured = np.flatnonzero(emits_texture(scene)[scene.tri_material])
    if len(textured):
        per_triangle = int(np.clip(TEXTURED_MEAN_POINTS // len(textured), 16, 65536))
        radiance[textured] = triangle_mean_emission(scene, textured, per_triangle)
    index = np.flatnonzero(luminance(radiance) > 0)
    return index, radiance[index]


def triangle_geometry(scene: Scene, tris: np.ndarray):
    """(corners T×3×3 float64, areas T, unit normals T×3) of the given triangles."""
    corners = scene.vertices[scene.triangles[tris]].astype(np.float64)
    cross = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    length = np.linalg.norm(cross, axis=1)
    return corners, 0.5 * length, cross / np.maximum(length, 1e-300)[:, None]


def emissive_power(scene: Scene, tris: np.ndarray, radiance: np.ndarray) -> np.ndarray:
    """RGB power of two-sided emissive triangles: 2π·Σ L·A."""
    _, area, _ = triangle_geometry(scene, tris)
    return 2 * np.pi * (radiance * area[:, None]).sum(axis=0)


def boundary_edges(scene: Scene, tris: np.ndarray) -> np.ndarray:
    """T×3 mask: edge k of triangle t (from corner k to corner k+1) is on the border of the
    emissive surface (no other emissive triangle shares it)."""
    v = scene.triangles[tris]
    edges = np.sort(np.stack([v, np.roll(v, -1, axis=1)], axis=-1), axis=-1).reshape(-1, 2)
    _, inverse, counts = np.unique(edges, axis=0, return_inverse=True, return_counts=True)
    return (counts[inverse.ravel()] == 1).reshape(-1, 3)


def keep_footprints_inside(position, corners, border, radius) -> np.ndarray:
    """Positions moved away from the emitter's border edges until their footprint disc (of
    `radius`) lies inside it: a disc reaching past the border would light a receiver beside
    the emitter as if the emitter went on (footprint.h). A triangle too narrow for its disc
    keeps its samples where they were."""
    moved = position.copy()
    for k in range(3):
        a, b, c = corners[:, k], corners[:, (k + 1) % 3], corners[:, (k + 2) % 3]
        edge = b - a
        inward = (c - a) - edge * (np.sum((c - a) * edge, axis=1) / np.sum(edge * edge, axis=1))[:, None]
        inward /= np.maximum(np.linalg.norm(inward, axis=1), 1e-300)[:, None]
        gap = np.sum((position - a) * inward, axis=1)
        moved += np.where(border[:, k], np.maximum(radius - gap, 0.0), 0.0)[:, None] * inward
    # Inside the triangle still (barycentric coordinates ≥ 0)? Otherwise keep the sample.
    e0, e1, d = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0], moved - corners[:, 0]
    d00, d01, d11 = (e0 * e0).sum(1), (e0 * e1).sum(1), (e1 * e1).sum(1)
    d20, d21 = (d * e0).sum(1), (d * e1).sum(1)
    den = d00 * d11 - d01 * d01
    bv, bw = (d11 * d20 - d01 * d21) / den, (d00 * d21 - d01 * d20) / den
    inside = (bv >= 0) & (bw >= 0) & (bv + bw <= 1)
    return np.where(inside[:, None], moved, position)


TEXTURE_CANDIDATES = 8  # candidate points per textured-emitter sample (resampled by luminance)


def textured_emission_samples(scene: Scene, tris: np.ndarray, bary: np.ndarray, rng: np.random.Generator):
    """(barycentrics, radiance) of samples on textured emitters, placed by the texture's
    power inside their triangle: of TEXTURE_CANDIDATES uniform points (the stratified one
    first), one is chosen ∝ its luminance — sampling importance resampling (Talbot et al.
    2005, "Importance Resampling for Global Illumination") — and given the radiance
    L(x)·mean_j lum(L_j)/lum(L(x)): unbiased for the triangle's mean radiance."""
    n, k = len(tris), TEXTURE_CANDIDATES
    r = rng.random((n, k - 1, 2))
    s = np.sqrt(r[..., 0])
    cand = np.concatenate([bary[:, None, :], np.stack([1 - s, s * (1 - r[..., 1]), s * r[..., 1]], axis=-1)], axis=1)
    flat = cand.reshape(-1, 3)
    radiance = emission_at(scene, np.repeat(tris, k), flat[:, 1], flat[:, 2]).reshape(n, k, 3)
    lum = np.maximum(luminance(radiance.reshape(-1, 3)).reshape(n, k), 0.0)
    total = lum.sum(axis=1)
    cdf = np.cumsum(lum, axis=1)
    choice = np.minimum((cdf < (rng.random(n) * total)[:, None]).sum(axis=1), k - 1)
    chosen = radiance[np.arange(n), choice]
    chosen_lum = lum[np.arange(n), choice]
    scale = np.where(chosen_lum > 0, (total / k) / np.where(chosen_lum > 0, chosen_lum, 1.0), 0.0)
    return cand[np.arange(n), choice], chosen * scale[:, None]


def emissive_mesh(scene: Scene, tris: np.ndarray, radiance: np.ndarray, count: int,
                  rng: np.random.Generator) -> LightArrays:
    """`count` lights (count // 2 two-sided samples, at least one) over emissive triangles,
    chosen by power (area × luminance), stratified over the CDF and inside each triangle.
    Each sample's RGB intensity L_t·A_t/(n·p_t) is rescaled per channel so that the samples'
    total is exactly Σ L·A (a ratio estimator: exact power, consistent)."""
    samples = max(1, count // 2)
    corners, area, normal = triangle_geometry(scene, tris)
    weight = area * luminance(radiance)
    pick, rest = stratified_choice(weight, samples, rng)
    v = stratified_2d(samples, rng)[:, 1]
    s = np.sqrt(rest)
    bary = np.stack([1 - s, s * (1 - v), s * v], axis=1)
    # A sample of triangle t stands for the area A_t/(n·p_t) (its footprint), p_t ∝ A_t·lum(L_t).
    footprint = weight.sum() / (samples * luminance(radiance[pick]))
    sample_radiance = radiance[pick]
    textured = emits_texture(scene)[scene.tri_material[tris[pick]]]
    if textured.any():
        bary[textured], sample_radiance[textured] = textured_emission_samples(
            scene, tris[pick][textured], bary[textured], rng)
    position = np.einsum("nk,nkj->nj", bary, corners[pick])
    position = keep_footprints_inside(position, corners[pick], boundary_edges(scene, tris)[pick],
                                      np.sqrt(footprint / np.pi))
    intensity = sample_radiance * footprint[:, None]
    exact = (radiance * area[:, None]).sum(axis=0)
    got = intensity.sum(axis=0)
    intensity *= np.where(got > 0, exact / np.where(got > 0, got, 1.0), 0.0)
    # Each side's light sits just off the surface on its own side (the kernel's ray offset,
    # rays.h), so that its shadow rays cannot hit its own triangle at grazing angles.
    n = normal[pick].astype(np.float32)
    p32 = position.astype(np.float32)
    error = np.einsum("nk,nkj->nj", bary, np.abs(corners[pick])).max(axis=1).astype(np.float32)
    front = _core.offset_origins(p32, n, error)
    back = _core.offset_origins(p32, -n, error)
    return LightArrays.make(np.concatenate([front, back]), np.concatenate([n, -n]),
                            np.concatenate([intensity, intensity]), ORIENTED,
                            footprint=np.concatenate([footprint, footprint]))
