"""The world seen by camera rays that miss: Blender's Background radiance (Color × Strength),
or an equirectangular environment map (a mirror-ball image is resampled into one)."""
from __future__ import annotations

import numpy as np

from .scene import World


def euler_xyz(rotation) -> np.ndarray:
    """Blender's Euler XYZ rotation matrix (X applied first): Rz·Ry·Rx (Cycles
    euler_to_transform); N×3 angles give N×3×3 matrices (the Mapping node, textures.py). A
    Mapping node of type POINT with this rotation gives World.envmap_matrix (d_map = M·d_world)."""
    r = np.asarray(rotation, np.float64)
    cx, cy, cz = np.cos(r[..., 0]), np.cos(r[..., 1]), np.cos(r[..., 2])
    sx, sy, sz = np.sin(r[..., 0]), np.sin(r[..., 1]), np.sin(r[..., 2])
    m = np.empty(r.shape[:-1] + (3, 3))
    m[..., 0, 0], m[..., 0, 1], m[..., 0, 2] = cy * cz, sy * sx * cz - cx * sz, sy * cx * cz + sx * sz
    m[..., 1, 0], m[..., 1, 1], m[..., 1, 2] = cy * sz, sy * sx * sz + cx * cz, sy * cx * sz - sx * cz
    m[..., 2, 0], m[..., 2, 1], m[..., 2, 2] = -sy, cy * sx, cy * cx
    return m


def read_image(img: np.ndarray, u: np.ndarray, v: np.ndarray, closest: bool, wrap_u: bool) -> np.ndarray:
    """An image (H×W×C, rows from the bottom) at coordinates (u, v) in [0, 1]: the nearest
    texel, or bilinear between texel centres as Blender's Linear interpolation; v clamps at the
    border, u wraps around (an equirectangular map) or clamps (`wrap_u` False)."""
    h, w = img.shape[:2]
    if closest:
        x = np.clip((u * w).astype(np.int64), 0, w - 1)
        y = np.clip((v * h).astype(np.int64), 0, h - 1)
        return img[y, x].astype(np.float32)
    fx, fy = u * w - 0.5, v * h - 0.5
    x0, y0 = np.floor(fx).astype(np.int64), np.floor(fy).astype(np.int64)
    tx, ty = (fx - x0)[:, None], (fy - y0)[:, None]
    xa, xb = (x0 % w, (x0 + 1) % w) if wrap_u else (np.clip(x0, 0, w - 1), np.clip(x0 + 1, 0, w - 1))
    ya, yb = np.clip(y0, 0, h - 1), np.clip(y0 + 1, 0, h - 1)
    top = img[yb, xa] * (1 - tx) + img[yb, xb] * tx
    bottom = img[ya, xa] * (1 - tx) + img[ya, xb] * tx
    return (bottom * (1 - ty) + top * ty).astype(np.float32)


def envmap_lookup(world: World, directions: np.ndarray) -> np.ndarray:
    """Radiance of the environment map along world directions (Cycles' equirectangular
    convention: u = 0.5 - atan2(dy, dx) / 2π, v = 0.5 + asin(dz) / π; image rows from the
    bottom, as Blender stores pixels)."""
    d = np.asarray(directions, np.float64)
    if world.envmap_matrix is not None:
        d = d @ np.asarray(world.envmap_matrix, np.float64).T
    u = 0.5 - np.arctan2(d[:, 1], d[:, 0]) / (2 * np.pi)
    v = 0.5 + np.arctan2(d[:, 2], np.hypot(d[:, 0], d[:, 1])) / np.pi
    return read_image(world.envmap, u, v, world.envmap_closest, wrap_u=True)


def mirror_ball_to_equirect(ball: np.ndarray, closest: bool = False) -> np.ndarray:
    """An Environment Texture's Mirror Ball image (H×W×C, rows from the bottom) resampled into
    the equirectangular map envmap_lookup reads, 2R wide and R = min(4H, 2048) high (finer than
    the ball's texels but at its rim, which holds the back hemisphere; a 4K ball gives 8M
    texels): each map pixel's direction d goes to the ball by Cycles' direction_to_mirrorball
    (src/kernel/camera/projection.h: d.y −= 1, divided by 2√(−d.y / 2), u = (d.x + 1)/2,
    v = (d.z + 1)/2), read bilinearly (or the nearest texel), clamped at the ball's border."""
    ball = np.asarray(ball, np.float32)
    rows = int(np.clip(4 * ball.shape[0], 2, 2048))
    cols = 2 * rows
    v = (np.arange(rows) + 0.5) / rows
    u = (np.arange(cols) + 0.5) / cols
    elevation = np.pi * (v - 0.5)[:, None]
    azimuth = 2 * np.pi * (0.5 - u)[None, :]   # envmap_lookup's u = 0.5 − atan2(dy, dx)/2π
    d = np.stack(np.broadcast_arrays(np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth),
                                     np.sin(elevation)), axis=-1).reshape(-1, 3)
    d[:, 1] -= 1.0
    div = 2.0 * np.sqrt(np.maximum(-0.5 * d[:, 1], 0.0))
    d = np.where((div > 0)[:, None], d / np.where(div > 0, div, 1.0)[:, None], d)
    return read_image(ball, 0.5 * (d[:, 0] + 1.0), 0.5 * (d[:, 2] + 1.0), closest, wrap_u=False).reshape(rows, cols, -1)


#: An 8-bit sRGB map is interpolated in its encoded values and decoded after (Cycles:
#: NODE_IMAGE_COMPRESS_AS_SRGB), a curve the decoded texels' interpolation does not follow
#: around a bright texel (a 64 × 32 map with a sun spot read 1.17× Cycles' light decoded texel
#: by texel, 0.997 with Closest). So such a map is upsampled in its encoded values by the same
#: bilinear rule before it is decoded, to at most this many texels and 4× per axis.
SRGB_UPSAMPLED_TEXELS = 4_000_000


def upsample_encoded(img: np.ndarray) -> np.ndarray:
    """An equirectangular map (H×W×C, rows from the bottom) upsampled k× per axis by
    envmap_lookup's bilinear rule (read_image: u wrapping, v clamped), k the largest of 1…4 that
    keeps it within SRGB_UPSAMPLED_TEXELS."""
    h, w = img.shape[:2]
    k = int(max(1, min(4, np.floor(np.sqrt(SRGB_UPSAMPLED_TEXELS / max(h * w, 1))))))
    if k == 1:
        return img
    v, u = np.meshgrid((np.arange(h * k) + 0.5) / (h * k), (np.arange(w * k) + 0.5) / (w * k), indexing="ij")
    return read_image(img, u.ravel(), v.ravel(), closest=False, wrap_u=True).reshape(h * k, w * k, -1)


def background_radiance(world: World, directions: np.ndarray) -> np.ndarray:
    """Radiance arriving along `directions` from the world, N×3 float32."""
    if world.envmap is not None:
        return envmap_lookup(world, directions)
    c = np.asarray(world.color, np.float32) * np.float32(world.strength)
    return np.broadcast_to(c, (len(directions), 3)).astype(np.float32)
