"""The ``flight`` option: level flight at one altitude (the paper's) or 3-D flight with a climb in the action.

Each is one object chosen at construction (:func:`make_flight`); the env asks it for what the altitude changes: the
climb and its power, the heights in the channel's distance, the points that near collisions are measured between,
and the height parts of observations and the state. Altitudes are a list of N floats (the env's UAV-level state).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from marl_uav.config import EnvConfig
from marl_uav.physics import climb_power_w


class LevelFlight:
    """``flight: 2d``: every UAV at ``altitude_m`` all mission (thesis section 3.1)."""

    #: Entries of another UAV's relative position in an observation: (dx, dy).
    other_dim = 2

    def __init__(self, config: EnvConfig) -> None:
        self._altitude_m = config.altitude_m

    def climb_power_w(self, altitudes_m: list[float], i: int, action: Any, flown_s: float) -> float:
        """The climb's power on top of the horizontal flight's: none at one altitude."""
        return 0.0

    def heights(self, altitudes_m: list[float], uavs: list[int]) -> tuple[Any, Any]:
        """Squared heights of ``uavs`` and their altitudes in the channel's distance: the config's constant (the
        paper's arithmetic)."""
        return self._altitude_m ** 2, self._altitude_m

    def per_link(self, heights: tuple[Any, Any], links: NDArray[np.int64]) -> tuple[Any, Any]:
        """:meth:`heights` for each of ``links`` (indices into the UAVs it was taken for): the same constant."""
        return heights

    def per_row(self, heights: tuple[Any, Any]) -> tuple[Any, Any]:
        """:meth:`heights` broadcast over a (UAVs, devices) matrix: the same constant."""
        return heights

    def points(self, positions_m: list[list[float]], altitudes_m: list[float]) -> NDArray[np.float64]:
        """(N, 2) the UAVs' positions, between which near collisions are measured."""
        return np.array(positions_m)

    def scale(self, area_m: NDArray[np.float64]) -> NDArray[np.float64]:
        """What an observation divides another UAV's relative :meth:`points` by: the area's (X, Y)."""
        return area_m

    def height_columns(self, altitudes_m: list[float]) -> list[NDArray[np.float64]]:
        """The observation's and the state's height column (h / altitude_max_m): none."""
        return []

    def pinned(self, altitudes_m: NDArray[np.float64]) -> list[float]:
        """``reset(options={"uav_altitudes_m": ...})``: refused, as every UAV flies at ``altitude_m``."""
        raise ValueError("reset option uav_altitudes_m needs flight '3d' (in 2-D every UAV flies at altitude_m)")


class ClimbingFlight(LevelFlight):
    """``flight: 3d``: each UAV climbs at ``action[2] * max_climb_mps`` within [altitude_min_m, altitude_max_m],
    paying ``weight_n * V_z`` for a climb (Zeng et al. 2019); its own altitude sets its channel distance."""

    other_dim = 3

    def __init__(self, config: EnvConfig) -> None:
        super().__init__(config)
        self._climb_mps, self._weight_n = config.max_climb_mps, config.weight_n
        self._low_m, self._high_m = config.altitude_min_m, config.altitude_max_m

    def climb_power_w(self, altitudes_m: list[float], i: int, action: Any, flown_s: float) -> float:
        """UAV i climbs by its action's climb part over ``flown_s``, clipped to the bounds; its power."""
        h0 = altitudes_m[i]
        altitudes_m[i] = h = min(max(h0 + action[2] * self._climb_mps * flown_s, self._low_m), self._high_m)
        return float(climb_power_w((h - h0) / flown_s, weight_n=self._weight_n))

    def heights(self, altitudes_m: list[float], uavs: list[int]) -> tuple[Any, Any]:
        """Squared altitudes of ``uavs`` and the altitudes, (k,) arrays."""
        h = np.array([altitudes_m[i] for i in uavs])
        return h * h, h

    def per_link(self, heights: tuple[Any, Any], links: NDArray[np.int64]) -> tuple[Any, Any]:
        h2, h = heights
        return h2[links], h[links]

    def per_row(self, heights: tuple[Any, Any]) -> tuple[Any, Any]:
        h2, h = heights
        return h2[:, None], h[:, None]

    def points(self, positions_m: list[list[float]], altitudes_m: list[float]) -> NDArray[np.float64]:
        """(N, 3) the UAVs' positions with their altitudes."""
        return np.column_stack([positions_m, altitudes_m])

    def scale(self, area_m: NDArray[np.float64]) -> NDArray[np.float64]:
        """(X, Y, altitude_max_m)."""
        return np.append(area_m, self._high_m)

    def height_columns(self, altitudes_m: list[float]) -> list[NDArray[np.float64]]:
        """h / altitude_max_m, as one (N, 1) column."""
        return [np.array(altitudes_m)[:, None] / self._high_m]

    def pinned(self, altitudes_m: NDArray[np.float64]) -> list[float]:
        """The altitudes a reset option pins, which must lie within the bounds."""
        if (altitudes_m < self._low_m).any() or (altitudes_m > self._high_m).any():
            raise ValueError(f"reset option uav_altitudes_m: {altitudes_m.tolist()!r} must lie in "
                             f"[{self._low_m}, {self._high_m}] m")
        return altitudes_m.tolist()


def make_flight(config: EnvConfig) -> LevelFlight:
    """The object of ``config.flight``."""
    return ClimbingFlight(config) if config.flight == "3d" else LevelFlight(config)
