"""Statistics helpers shared by the tests and the benchmarks (docs/DESIGN.md, "Measuring").

Images are H×W×3 (or ×4: alpha ignored) float arrays; `reference` is the exhaustive render
(the methods' own error) or a converged Cycles render (the physical answer).
"""
from __future__ import annotations

import numpy as np

from manyl_core.light_arrays import luminance as rgb_luminance


def _rgb(a):
    a = np.asarray(a, np.float64)
    return a[..., :3] if a.shape[-1] == 4 else a


def luminance(a) -> np.ndarray:
    return rgb_luminance(_rgb(a))


def relative_rmse(image, reference) -> float:
    """‖image − reference‖₂ / ‖reference‖₂ over all pixels and channels."""
    a, b = _rgb(image), _rgb(reference)
    return float(np.sqrt(np.sum((a - b) ** 2) / max(np.sum(b ** 2), 1e-300)))


def pixel_relative_error(image, reference, floor_fraction: float = 1e-3) -> np.ndarray:
    """Per-pixel |Δ luminance| / luminance of the reference; pixels darker than
    floor_fraction × the mean are measured against that floor (no division by ~0)."""
    la, lb = luminance(image), luminance(reference)
    floor = floor_fraction * max(float(lb.mean()), 1e-300)
    return np.abs(la - lb) / np.maximum(lb, floor)


def mean_relative_error(image, reference, floor_fraction: float = 1e-3) -> float:
    return float(pixel_relative_error(image, reference, floor_fraction).mean())


def fraction_above(image, reference, threshold: float = 0.02, floor_fraction: float = 1e-3) -> float:
    """Fraction of pixels whose relative error exceeds `threshold`."""
    return float((pixel_relative_error(image, reference, floor_fraction) > threshold).mean())


def mean_relative_difference(image, reference) -> float:
    """|mean(image) − mean(reference)| / mean(reference) per channel, the worst channel:
    the units check against Cycles, insensitive to per-pixel Monte Carlo noise."""
    a, b = _rgb(image).reshape(-1, 3).mean(0), _rgb(reference).reshape(-1, 3).mean(0)
    valid = b > 1e-12
    return float(np.max(np.abs(a[valid] - b[valid]) / b[valid]))


def z_scores(samples: np.ndarray, expected: np.ndarray) -> np.ndarray:
    """z = (mean − expected) / (std / √n) per entry, for n independent seeded estimates
    stacked along axis 0. Entries with zero spread and zero error get z = 0; zero spread with
    an error gets z = inf (a deterministic bias)."""
    samples = np.asarray(samples, np.float64)
    n = samples.shape[0]
    mean = samples.mean(axis=0)
    se = samples.std(axis=0, ddof=1) / np.sqrt(n)
    diff = mean - np.asarray(expected, np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(se > 0, diff / np.where(se > 0, se, 1.0), np.where(np.abs(diff) < 1e-12, 0.0, np.inf))
    return z


def t_quantile(p: float, dof: int) -> float:
    """Quantile of Student's t with `dof` degrees of freedom, by the Cornish–Fisher expansion
    around the normal quantile (Abramowitz & Stegun 26.7.5; relative error < 1e-3 for dof ≥ 10
    at the tail probabilities used here, which is all a test threshold needs)."""
    from statistics import NormalDist
    z = NormalDist().inv_cdf(p)
    g1 = (z ** 3 + z) / 4
    g2 = (5 * z ** 5 + 16 * z ** 3 + 3 * z) / 96
    g3 = (3 * z ** 7 + 19 * z ** 5 + 17 * z ** 3 - 15 * z) / 384
    g4 = (79 * z ** 9 + 776 * z ** 7 + 1482 * z ** 5 - 1920 * z ** 3 - 945 * z) / 92160
    return z + g1 / dof + g2 / dof ** 2 + g3 / dof ** 3 + g4 / dof ** 4


def z_test(samples: np.ndarray, expected: np.ndarray, alpha: float = 1e-3) -> dict:
    """Test that n independent seeded estimates (stacked along axis 0) have mean `expected`,
    entry by entry, with family-wise false-alarm probability ≤ alpha.

    Each entry's z = (mean − expected)/(s/√n) is t-distributed with n − 1 degrees of freedom
    when the estimator is unbiased; the threshold is the two-sided t quantile at alpha/K for K
    entries (Bonferroni), valid however the entries are correlated (pixels sharing one
    clustering are). Use a few aggregate entries (region sums) rather than every pixel: a
    bias spread over a region is seen with fewer samples. Returns {"passed", "z", "threshold",
    "worst"}; a zero-spread entry that misses the expectation has z = inf and fails."""
    samples = np.asarray(samples, np.float64)
    n = samples.shape[0]
    if n < 3:
        raise ValueError(f"z_test needs at least 3 estimates, got {n}")
    z = z_scores(samples, expected).ravel()
    threshold = t_quantile(1.0 - alpha / (2 * z.size), n - 1)
    worst = float(np.max(np.abs(z))) if z.size else 0.0
    return {"passed": bool(worst <= threshold), "z": z, "threshold": threshold, "worst": worst}


def sharp_edges(reference) -> tuple[np.ndarray, np.ndarray]:
    """(edge, flat) masks of an H×W×3 reference image: a pixel is on a sharp edge when its 3×3
    neighbourhood's luminance spans more than 1.5× (dark pixels floored at 1e-3 of the mean);
    flat pixels are the others brighter than 5 % of the mean."""
    lr = luminance(reference)
    h, w = lr.shape
    pad = np.pad(lr, 1, mode="edge")
    windows = np.stack([pad[i:i + h, j:j + w] for i in range(3) for j in range(3)])
    edges = windows.max(axis=0) > 1.5 * np.maximum(windows.min(axis=0), 1e-3 * lr.mean())
    return edges, ~edges & (lr > 0.05 * lr.mean())


def edge_error(image, reference, pixels) -> float:
    """Mean absolute luminance difference from `reference` over `pixels`, relative to the
    reference's mean there (edge pixels include black ones, whose own relative error is noise)."""
    lo, lr = luminance(image)[pixels], luminance(reference)[pixels]
    return float(np.mean(np.abs(lo - lr)) / lr.mean())
