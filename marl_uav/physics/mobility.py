"""Random walk of the mobile devices (thesis section 3.4).

Every ``interval_s`` each mobile device takes a uniform step in [-sx, sx] x [-sy, sy] metres and is
clipped to the area: the thesis' random-walk square cell with a continuum of target locations.
Steps are drawn ahead in blocks (:func:`draw_steps_m`) and applied with :func:`walk_m`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def draw_steps_m(
    rng: np.random.Generator, num_moves: int, num_devices: int, *, step_x_m: float, step_y_m: float
) -> NDArray[np.float64]:
    """Steps of shape (num_moves, num_devices, 2), uniform in [-sx, sx] x [-sy, sy]."""
    return rng.uniform(-1.0, 1.0, size=(num_moves, num_devices, 2)) * np.array([step_x_m, step_y_m])


def walk_m(positions_m: NDArray[np.float64], steps_m: NDArray[np.float64], area_m: NDArray[np.float64]) -> NDArray[np.float64]:
    """Positions after one step each, clipped to the area [0, X] x [0, Y] (``area_m`` = [X, Y])."""
    return np.minimum(np.maximum(positions_m + steps_m, 0.0), area_m)
