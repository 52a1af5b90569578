"""Where the devices are: the paper's uniform map and a clustered one (SPEC section 1, docs/model.md).

Both draw from the generator they are given, positions first and then the rate classes, so a map is
fixed by its seed. The uniform map is the paper's (devices i.i.d. uniform in [m, X-m) x [m, Y-m)).
The clustered map puts ``clusters`` hotspots uniformly in the same box and each device at a hotspot
chosen uniformly, offset by an isotropic Gaussian of standard deviation ``spread_m`` and clipped to
the box: a few dense groups where several UAVs must share the work (Thomas cluster process, as used
for hotspot users in UAV placement studies).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def uniform_positions_m(rng: np.random.Generator, num_devices: int, low_m: NDArray[np.float64],
                        high_m: NDArray[np.float64]) -> NDArray[np.float64]:
    """(J, 2) positions uniform in [low, high) per axis."""
    return rng.uniform(low_m, high_m, size=(num_devices, 2))


def clustered_positions_m(rng: np.random.Generator, num_devices: int, low_m: NDArray[np.float64],
                          high_m: NDArray[np.float64], *, clusters: int, spread_m: float) -> NDArray[np.float64]:
    """(J, 2) positions around ``clusters`` hotspots uniform in [low, high), clipped to that box."""
    centres = rng.uniform(low_m, high_m, size=(clusters, 2))
    members = rng.integers(0, clusters, size=num_devices)
    offsets = rng.normal(0.0, spread_m, size=(num_devices, 2))
    return np.clip(centres[members] + offsets, low_m, high_m)


def grid_centres_m(count: int, width_m: float, height_m: float) -> NDArray[np.float64]:
    """(count, 2) the centres of the first ``count`` cells, row by row, of a near-square grid over the area: ceil(sqrt
    count) columns and as many rows as the count needs, each cell 1 / columns of the width and 1 / rows of the
    height. One point is the area's centre; four are the centres of its quarters. The charging bases' layout rule."""
    columns = int(np.ceil(np.sqrt(count)))
    rows = int(np.ceil(count / columns))
    cell = np.arange(count)
    return np.column_stack([(cell % columns + 0.5) * width_m / columns, (cell // columns + 0.5) * height_m / rows])
