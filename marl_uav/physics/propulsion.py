"""Rotary-wing propulsion power (thesis eq 3.4, as corrected from Zeng et al. 2019), and climbing.

P(V) = P0 (1 + 3V^2/U_tip^2) + Pi (sqrt(1 + V^4/(4 v0^4)) - V^2/(2 v0^2))^(1/2) + 1/2 d0 rho s A V^3

The thesis prints v0^2 for v0^4 and V^2 for V^3; Zeng et al.'s form is used. The three terms are
blade profile, induced and parasite power. P(0) = P0 + Pi is the hover power.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def propulsion_power_w(
    speed_mps: ArrayLike,
    *,
    blade_power_w: float,
    induced_power_w: float,
    tip_speed_mps: float,
    induced_velocity_mps: float,
    fuselage_drag_ratio: float,
    air_density_kgpm3: float,
    rotor_solidity: float,
    rotor_area_m2: float,
) -> NDArray[np.float64]:
    """Propulsion power in W of level flight at ``speed_mps`` (eq 3.4)."""
    v2 = np.square(np.asarray(speed_mps, dtype=np.float64))
    v0_2 = induced_velocity_mps * induced_velocity_mps
    blade = blade_power_w * (1.0 + 3.0 * v2 / (tip_speed_mps * tip_speed_mps))
    induced = induced_power_w * np.sqrt(np.sqrt(1.0 + v2 * v2 / (4.0 * v0_2 * v0_2)) - v2 / (2.0 * v0_2))
    parasite = 0.5 * fuselage_drag_ratio * air_density_kgpm3 * rotor_solidity * rotor_area_m2 * v2 * np.sqrt(v2)
    return blade + induced + parasite


def climb_power_w(climb_rate_mps: ArrayLike, *, weight_n: float) -> NDArray[np.float64]:
    """Extra power in W of climbing at ``climb_rate_mps`` (negative: descending): W max(V_z, 0).

    Zeng, Wu and Zhang (2019, "Accessing from the sky", Proc. IEEE 107(12), section on the UAV energy
    model) approximate the energy of a 3-D flight by the level-flight energy plus the change of
    potential energy W (h(T) - h(0)) (plus that of kinetic energy, which slot-constant speeds keep at 0).
    Their signed term credits a descent with the energy a climb spent; a rotorcraft cannot put that
    energy back in its battery, so here a descent costs the level-flight power alone (no credit) and
    only climbing costs more. This makes the model conservative: an up-and-down trip costs
    W * (height climbed), not 0.
    """
    return weight_n * np.maximum(np.asarray(climb_rate_mps, dtype=np.float64), 0.0)


class PowerCurve:
    """P(V) of eq 3.4 tabulated on [0, max_speed_mps] for lookups in the env's hot path.

    Linear interpolation on ``points`` uniform samples; with the default 20,001 samples over
    20 m/s the error is below 1e-6 W, while a lookup costs a few float operations instead of the
    formula's dozen.
    """

    def __init__(self, max_speed_mps: float, points: int = 20_001, **rotor: float) -> None:
        self._intervals = points - 1
        self._table_w = propulsion_power_w(np.linspace(0.0, max_speed_mps, points), **rotor).tolist()

    def at_fraction(self, speed_fraction: float) -> float:
        """Power in W at the speed ``speed_fraction * max_speed_mps``, fraction in [0, 1].

        Plain-float arithmetic on purpose: the env calls this once per flying UAV per slot, where
        a numpy call would cost ten times more than the lookup itself.
        """
        pos = speed_fraction * self._intervals
        i = min(int(pos), self._intervals - 1)
        lo = self._table_w[i]
        return lo + (pos - i) * (self._table_w[i + 1] - lo)


def _speed_grid(max_speed_mps: float) -> NDArray[np.float64]:
    return np.linspace(0.0, max_speed_mps, 200_001)


def max_endurance_speed_mps(max_speed_mps: float, **rotor: float) -> float:
    """Speed in [0, max_speed_mps] that minimises power: the longest flight on a battery (V_ME)."""
    v = _speed_grid(max_speed_mps)
    return float(v[np.argmin(propulsion_power_w(v, **rotor))])


def max_range_speed_mps(max_speed_mps: float, **rotor: float) -> float:
    """Speed in (0, max_speed_mps] that minimises energy per metre P(V)/V: the longest range (V_MR)."""
    v = _speed_grid(max_speed_mps)[1:]
    return float(v[np.argmin(propulsion_power_w(v, **rotor) / v)])


def flight_energy_j(distance_m: ArrayLike, speed_mps: float, **rotor: float) -> NDArray[np.float64]:
    """Energy of flying ``distance_m`` straight at a constant ``speed_mps`` > 0: P(V) d / V (eq 3.4). At V_MR it is
    the least energy that covers the distance (the way home of a UAV on a battery)."""
    return propulsion_power_w(speed_mps, **rotor) * np.asarray(distance_m, dtype=np.float64) / speed_mps
