"""Preferences over the three objectives and the reward weights they stand for.

The reward vector is r = [r_dc, r_eh, r_ec, r_aux] (SPEC section 2); the first three are the
objectives (sum rate, harvested power, minus flight power) and r_aux is shaping, not an objective.
A *preference* lambda is a point of the 2-simplex over the three objectives. Its weights are the
env's weights w (the *anchor*, [100, 100, 5, 1] in the paper) with each objective weight scaled by
3 lambda_i, and w_aux unchanged:

    weights_of(lambda, w) = [3 lambda_dc w_dc, 3 lambda_eh w_eh, 3 lambda_ec w_ec, w_aux]

so the simplex's centre (1/3, 1/3, 1/3) is the anchor itself, each corner puts all of the three
objectives' weight (3 times the anchor's) on one of them, and the shaping term keeps the weight it
has in the paper. The anchor's objective weights set the units: the paper's w_ec = 5 against
w_dc = 100 is what makes a joule comparable with a bit/s/Hz, and a preference only moves away from
that exchange rate. :func:`preference_of` is the inverse up to scale: any weights with a positive
objective weight map to the preference whose weights are parallel to theirs in the objective part.
"""

from __future__ import annotations

import itertools
import math
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: The objectives, in the reward vector's order (its fourth part, r_aux, is shaping).
OBJECTIVES = ("sum_rate", "harvest", "flight_energy")
NUM_OBJECTIVES = len(OBJECTIVES)


def _anchor(anchor: Sequence[float]) -> NDArray[np.float64]:
    w = np.asarray(anchor, dtype=np.float64)
    if w.shape != (NUM_OBJECTIVES + 1,) or not np.all(np.isfinite(w)) or np.any(w[:NUM_OBJECTIVES] <= 0):
        raise ValueError(f"anchor weights {list(anchor)}: need 4 finite weights whose first three (the objectives' "
                         "w_dc, w_eh, w_ec) are > 0, the units a preference is measured in")
    return w


def weights_of(preference: ArrayLike, anchor: Sequence[float]) -> NDArray[np.float64]:
    """The 4 reward weights (..., 4) of preferences (..., 3) on the simplex, around the ``anchor`` weights."""
    lam = np.asarray(preference, dtype=np.float64)
    w = _anchor(anchor)
    objective = NUM_OBJECTIVES * lam * w[:NUM_OBJECTIVES]
    return np.concatenate([objective, np.broadcast_to(w[NUM_OBJECTIVES:], (*lam.shape[:-1], 1))], axis=-1)


def preference_of(weights: Sequence[float], anchor: Sequence[float]) -> NDArray[np.float64]:
    """The preference (3,) whose weights' objective part is parallel to that of ``weights``: lambda_i is
    proportional to w_i / anchor_i. ``weights`` need 4 finite, non-negative values with a positive objective
    weight; their w_aux and their overall scale do not change the preference."""
    w = np.asarray(weights, dtype=np.float64)
    if w.shape != (NUM_OBJECTIVES + 1,) or not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ValueError(f"weights {list(weights)}: need 4 finite, non-negative values [w_dc, w_eh, w_ec, w_aux]")
    ratio = w[:NUM_OBJECTIVES] / _anchor(anchor)[:NUM_OBJECTIVES]
    if ratio.sum() == 0:
        raise ValueError(f"weights {list(weights)}: w_dc, w_eh and w_ec are all 0, which is no preference between "
                         "the objectives")
    return ratio / ratio.sum()


def simplex_grid(divisions: int) -> NDArray[np.float64]:
    """Every preference whose parts are multiples of 1 / ``divisions`` ((d + 1)(d + 2) / 2 of them, rows
    (M, 3)), the corners first: 3 divisions give the 10 points of corners, edge thirds and the centre."""
    if divisions < 1:
        raise ValueError(f"divisions = {divisions}: must be >= 1")
    points = [(i, j, divisions - i - j) for i, j in itertools.product(range(divisions + 1), repeat=2)
              if i + j <= divisions]
    points.sort(key=lambda p: (-max(p), p[::-1]))
    return np.array(points, dtype=np.float64) / divisions


def sample_preferences(rng: np.random.Generator, concentration: float, size: int | None = None) -> NDArray[np.float64]:
    """Preferences drawn from the symmetric Dirichlet(``concentration``) on the simplex: 1 is uniform, larger
    values crowd round the centre (the anchor's weights), smaller ones round the corners."""
    if not (concentration > 0 and math.isfinite(concentration)):
        raise ValueError(f"concentration = {concentration}: must be a finite value > 0")
    return rng.dirichlet(np.full(NUM_OBJECTIVES, concentration), size=size)
