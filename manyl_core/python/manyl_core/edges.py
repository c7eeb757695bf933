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
other pixel keeps its centre sample. The render shades every tile's centres first, then decides
from the whole image of centres (render.py; a render region also shades a one-pixel ring of
centres around itself), so a pixel's count depends on its 3×3 neighbourhood alone — unless the
edge samples would cost more than `edge_budget` × the centres (a frame of small objects on
black, mostly edges): then the pixels of highest contrast keep theirs, the rest get fewer or
none (choose_samples), so the shading stays within about 1 + edge_budget times the centres'."""
from __future__ import annotations

import numpy as np

#: Filter samples of a pixel whose contrast is above the threshold but within WEAK_EDGE × it
#: (2×2). A centre sample's error at an edge grows with the contrast c and stratified filter
#: samples' falls about as N^-3/4, so equal error asks N ∝ c^4/3: about 4 at 0.5 against 9 at 1.
WEAK_EDGE_SPP = 4
WEAK_EDGE = 2.5

#: The 3×3 neighbourhood without its centre, as (dx, dy).
NEIGHBOURS = tuple((dx, dy) for dy in (-1, 0, 1) for dx in (-1, 0, 1) if (dx, dy) != (0, 0))


def image_contrast(image: np.ndarray) -> np.ndarray:
    """H×W: each pixel's largest contrast |a − b| / (a + b) (0 where both are 0) between its
    value and an 8-neighbour's in the H×W×3 `image`, over the neighbours inside it and the
    channels."""
    v = np.asarray(image, np.float64)[..., :3]
    h, w = v.shape[:2]
    pad = np.pad(v, ((1, 1), (1, 1), (0, 0)), mode="edge")   # outside: the pixel itself, contrast 0
    largest = np.zeros((h, w))
    for dx, dy in NEIGHBOURS:
        q = pad[1 + dy:1 + dy + h, 1 + dx:1 + dx + w]
        total = v + q
        with np.errstate(invalid="ignore", divide="ignore"):
            c = np.where(total > 0.0, np.abs(v - q) / total, 0.0)
        largest = np.maximum(largest, c.max(axis=2))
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


def choose_samples(contrast: np.ndarray, threshold: float, edge_spp: int, budget: float,
                   cost: np.ndarray | None = None) -> np.ndarray:
    """Camera samples of pixels of neighbour contrast `contrast` (samples_for), within a budget:
    Σ samples × `cost` over the edge pixels at most `budget` × Σ `cost` over all (0: no
    budget). `cost`: each pixel's shading cost per sample (e.g. its centre's cut size; None: 1
    each), so the budget bounds the time and not only the count. Over the budget, every edge
    pixel first drops to WEAK_EDGE_SPP; if that still does not fit, only the highest-contrast
    ones keep samples, else the strongest edges get edge_spp again while the budget lasts. Ties go
    by position, so the choice is a function of the image alone."""
    contrast = np.asarray(contrast, np.float64)
    cost = np.ones(len(contrast)) if cost is None else np.asarray(cost, np.float64)
    n = samples_for(contrast, threshold, edge_spp)
    if budget <= 0.0:
        return n
    allowed = budget * cost.sum()
    flagged = np.flatnonzero(n > 1)
    if np.sum(n[flagged] * cost[flagged]) <= allowed:
        return n
    order = flagged[np.lexsort((flagged, -contrast[flagged]))]   # highest contrast first
    weak = min(WEAK_EDGE_SPP, edge_spp)
    spent = np.cumsum(weak * cost[order])
    n[order] = weak
    if spent[-1] > allowed:      # not even WEAK_EDGE_SPP each: the strongest keep it
        n[order[spent > allowed]] = 1
        return n
    # WEAK_EDGE_SPP each fits: the strongest edges get edge_spp while the budget lasts.
    strong = order[contrast[order] > WEAK_EDGE * threshold]
    more = spent[-1] + np.cumsum((edge_spp - weak) * cost[strong])
    n[strong[more <= allowed]] = edge_spp
    return n
