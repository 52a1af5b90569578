"""Fronts of objective vectors and the two numbers that score them: hypervolume and expected utility.

Every objective is *maximised* (minus the flight energy is the third). Before a front is scored its
points are normalised by stated bounds, ``(v - low) / (high - low)``, so that one unit of each
objective weighs the same in the hypervolume; the reference point is the lower bounds (the
normalised origin), and a point scores only the part of its box above it in every objective.
The hypervolume is pymoo's indicator (``pymoo.indicators.hv.HV``, which minimises: it gets the
negated points and the negated reference).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def non_dominated(points: ArrayLike) -> NDArray[np.bool_]:
    """Mask (M,) of the points (M, K) that no other point dominates (>= in every objective, > in one);
    of several equal points the first is kept."""
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2:
        raise ValueError(f"points of shape {p.shape}: need (M, K)")
    geq = np.all(p[:, None, :] >= p[None, :, :], axis=-1)  # geq[i, j]: i is at least j everywhere
    gt = np.any(p[:, None, :] > p[None, :, :], axis=-1)
    dominated = np.any(geq & gt, axis=0)
    equal = geq & geq.T
    earlier_twin = np.any(np.tril(equal, k=-1), axis=1)  # an equal point comes before it
    return ~dominated & ~earlier_twin


def normalise(points: ArrayLike, low: ArrayLike, high: ArrayLike) -> NDArray[np.float64]:
    """``(points - low) / (high - low)`` per objective; ``high`` must exceed ``low`` everywhere."""
    lo, hi = np.asarray(low, dtype=np.float64), np.asarray(high, dtype=np.float64)
    if lo.shape != hi.shape or np.any(hi <= lo):
        raise ValueError(f"bounds low {lo.tolist()}, high {hi.tolist()}: need the same shape and high > low")
    return (np.asarray(points, dtype=np.float64) - lo) / (hi - lo)


def hypervolume(points: ArrayLike, low: ArrayLike, high: ArrayLike) -> float:
    """The hypervolume of ``points`` (M, K), maximised, normalised by the bounds, above the reference point
    ``low`` (the normalised origin): at most 1 for points within the bounds."""
    from pymoo.indicators.hv import HV

    p = normalise(points, low, high)
    if p.ndim != 2 or not len(p):
        raise ValueError(f"points of shape {p.shape}: need (M, K) with M >= 1")
    above = p[np.all(p > 0, axis=1)]
    if not len(above):
        return 0.0
    return float(HV(ref_point=np.zeros(p.shape[1]))(-above))


def expected_utility(points: ArrayLike, preferences: ArrayLike, low: ArrayLike, high: ArrayLike) -> float:
    """The mean over ``preferences`` (P, K) of the best linear utility lambda . v among the normalised
    ``points`` (M, K): what a user who picks a point for their own preference gets, on average."""
    p = normalise(points, low, high)
    lam = np.asarray(preferences, dtype=np.float64)
    return float(np.mean(np.max(lam @ p.T, axis=1)))
