"""Non-linear RF energy harvesting (thesis eqs 3.8, 3.9 and 3.14).

Boshkovska's logistic model, normalised so that no input gives no output:
P_h = (M / (1 + exp(-c (P_r - d))) - M Omega) / (1 - Omega), Omega = 1 / (1 + exp(c d)).
It rises from P_h(0) = 0 and saturates at the circuit's maximum output M.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def received_power_w(gain: ArrayLike, downlink_power_w: float) -> NDArray[np.float64]:
    """RF power at a device, P_r = P_d g (eq 3.8 with g a power gain)."""
    return downlink_power_w * np.asarray(gain, dtype=np.float64)


def harvested_power_w(
    received_w: ArrayLike, *, max_power_w: float, steepness_per_w: float, offset_w: float
) -> NDArray[np.float64]:
    """DC power harvested from ``received_w`` of RF power (eq 3.9).

    ``max_power_w`` is M, ``steepness_per_w`` is c and ``offset_w`` is d of the logistic curve.
    """
    p_r = np.asarray(received_w, dtype=np.float64)
    omega = 1.0 / (1.0 + np.exp(steepness_per_w * offset_w))
    logistic = max_power_w / (1.0 + np.exp(-steepness_per_w * (p_r - offset_w)))
    return (logistic - max_power_w * omega) / (1.0 - omega)
