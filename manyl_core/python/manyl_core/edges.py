"""Edge sampling: anti-aliasing where the image needs it (RenderSettings.edge_spp).

A render at one sample per pixel point-samples the image at pixel centres: silhouettes, hard
shadows, texture detail and bright emitters come out as stair-steps. Filtering every pixel over
several camera samples (spp > 1, Cycles' way) costs spp times the shading. Most pixels of an
image are smooth, and there the filtered value and the centre value agree to second order (the
filter is symmetric, so the first-order terms cancel). So a render with edge_spp = N first
shades every pixel's centre sample, then gives filter samples (the pixel filter's, as a uniform
render draws them) to every pixel whose centre value differs from one of its eight neighbours'
by more than `edge_contrast` c in some channel, |a − b| / (a + b) > c (Mitchell 1987,
"Generating Antialiased Images at Low Sampling Densities": a contrast test on a first sampling
decides where to sample more, and how much): N samples above 2.5c, 2×2 within it (samples_for).
The test reads the shaded values (direct + indirect + emission), so it finds shadow edges and
texture detail as well as geometry. It is scale-free, and at the default c = 0.2 (a ratio of
1.5 between neighbours) neither lightcuts' own error nor VPL noise sets it off.

A flagged pixel's value is the mean of its filter samples (its centre sample is dropped); any
other pixel keeps its centre sample. A pixel's count depends on its 3×3 neighbourhood's centre
values alone, so a tile shades a one-pixel ring around itself for the test (the ring's values
serve the test only): the image does not depend on the tiles or a render region wherever the
method's centre values do not (lightcuts, exhaustive; mdlc's gather trees are the tile's)."""
from __future__ import annotations

import numpy as np

#: Filter samples of a pixel whose contrast is above the threshold but within WEAK_EDGE × it
#: (2×2). A centre sample's error at an edge grows with the contrast c and stratified filter
#: samples' falls about as N^-3/4, so equal error asks N ∝ c^4/3: about 4 at 0.5 against 9 at 1.
WEAK_EDGE_SPP = 4
WEAK_EDGE = 2.5

#: The 3×3 neighbourhood without its centre, as (dx, dy).
NEIGHBOURS = tuple((dx, dy) for dy in (-1, 0, 1) for dx in (-1, 0, 1) if (dx, dy) != (0, 0))


def with_ring(pixels: np.ndarray, width: int, height: int) -> np.ndarray:
    """`pixels` and every image pixel in their 8-neighbourhood, sorted (row-major from the
    bottom, as gather points' pixel indices)."""
    pixels = np.asarray(pixels, np.int64)
    py, px = np.divmod(pixels, width)
    parts = [pixels]
    for dx, dy in NEIGHBOURS:
        x, y = px + dx, py + dy
        inside = (x >= 0) & (x < width) & (y >= 0) & (y < height)
        parts.append(y[inside] * width + x[inside])
    return np.unique(np.concatenate(parts))


def pixel_values(pixels: np.ndarray, entry_pixel: np.ndarray, weight: np.ndarray, emission: np.ndarray,
                 shaded_pixel: np.ndarray, shaded_rgb: np.ndarray) -> np.ndarray:
    """RGB of each of the sorted `pixels`: Σ weight × emission over its entries plus Σ of the
    shaded entries' values (weighted by the caller: the method's result × throughput × weight)."""
    out = np.zeros((len(pixels), 3))
    np.add.at(out, np.searchsorted(pixels, entry_pixel), np.asarray(emission, np.float64) * weight[:, None])
    if len(shaded_pixel):
        np.add.at(out, np.searchsorted(pixels, shaded_pixel), np.asarray(shaded_rgb, np.float64))
    return out


def neighbour_contrast(pixels: np.ndarray, known: np.ndarray, values: np.ndarray, width: int,
                       height: int) -> np.ndarray:
    """For each of `pixels`, the largest contrast |a − b| / (a + b) (0 where both are 0) between
    its value and an 8-neighbour's, over the neighbours inside the image and the channels.
    `known`: sorted pixels holding every such neighbour, `values` their RGB."""
    pixels = np.asarray(pixels, np.int64)
    mine = values[np.searchsorted(known, pixels)]
    py, px = np.divmod(pixels, width)
    largest = np.zeros(len(pixels))
    for dx, dy in NEIGHBOURS:
        x, y = px + dx, py + dy
        inside = np.flatnonzero((x >= 0) & (x < width) & (y >= 0) & (y < height))
        a, b = mine[inside], values[np.searchsorted(known, y[inside] * width + x[inside])]
        total = a + b
        with np.errstate(invalid="ignore", divide="ignore"):
            c = np.where(total > 0.0, np.abs(a - b) / total, 0.0)
        largest[inside] = np.maximum(largest[inside], c.max(axis=1))
    return largest


def samples_for(contrast: np.ndarray, threshold: float, edge_spp: int) -> np.ndarray:
    """Camera samples of pixels of neighbour contrast `contrast`: 1 (the centre) up to
    `threshold`, WEAK_EDGE_SPP filter samples up to WEAK_EDGE × threshold, edge_spp above. The centre
    value's error at an edge grows with the edge's contrast, so a weak edge (a soft shadow's rim,
    a dim silhouette) needs fewer samples than a strong one for the same error."""
    n = np.ones(len(contrast), np.int64)
    n[contrast > threshold] = min(WEAK_EDGE_SPP, edge_spp)
    n[contrast > WEAK_EDGE * threshold] = edge_spp
    return n
