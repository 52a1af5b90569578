"""Random walk of the mobile devices (thesis section 3.4).

Every ``interval_s`` each mobile device takes a uniform step in [-sx, sx] x [-sy, sy] metres and is
clipped to the area: the thesis' random-walk square cell with a continuum of target locations.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def random_walk_step_m(
    positions_m: NDArray[np.float64],
    rng: np.random.Generator,
    *,
    step_x_m: float,
    step_y_m: float,
    width_m: float,
    height_m: float,
) -> NDArray[np.float64]:
    """New positions after one uniform step of each row of ``positions_m``, clipped to the area."""
    step = rng.uniform(-1.0, 1.0, size=positions_m.shape) * np.array([step_x_m, step_y_m])
    moved = positions_m + step
    np.clip(moved[:, 0], 0.0, width_m, out=moved[:, 0])
    np.clip(moved[:, 1], 0.0, height_m, out=moved[:, 1])
    return moved
