"""The published figures this project is measured against (SPEC section 5), each written once.

The evaluation CLI prints them beside a single-UAV run's metrics; the studies of benchmarks/ compare with them.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

#: Yu et al.'s published code, trained logs (last 100 of 1601 episodes; SPEC section 5).
YU_TRAINED = {"served": 40.9, "sum_rate": 209.6, "mean_flight_power_w": 156.0, "hover_time_s": 64.0, "charged_devices": 75.0}
#: Thesis Table 5.3 (mobile devices, SODR and SOEC weights; SPEC section 5). Their rates exceed the
#: hover-rate bound and the SOEC power lies below the least flight power: compare with the bounds.
THESIS_TABLE_5_3 = {
    "SODR": {"mean_hover_rate_mbps": 10.7, "mean_flight_power_w": 165.7},
    "SOEC": {"mean_hover_rate_mbps": 6.48, "mean_flight_power_w": 120.76},
}
#: The paper run's goal, Yu et al.'s operating point rounded: at least 40 served at no more than 156 W.
GOAL_SERVED, GOAL_FLIGHT_POWER_W = 40.0, 156.0


def meets_goal(served: ArrayLike, flight_power_w: ArrayLike) -> np.ndarray:
    """Whether (mean) served devices and flight power reach the paper run's goal, elementwise."""
    return (np.asarray(served) >= GOAL_SERVED) & (np.asarray(flight_power_w) <= GOAL_FLIGHT_POWER_W)
