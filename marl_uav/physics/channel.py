"""Air-to-ground channel and uplink rate (thesis eqs 3.5-3.7 and 3.12).

The gain mixes a line-of-sight and a non-line-of-sight path weighted by the LoS probability
of the elevation angle. Uplink and downlink gains are taken equal (thesis, below eq 3.6), and the
gain is already a *power* gain: the squared magnitudes printed in eqs 3.8 and 3.12 are typos.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def elevation_deg(distance_m: ArrayLike, altitude_m: ArrayLike) -> NDArray[np.float64]:
    """Elevation angle UAV-device in degrees, theta = (180/pi) asin(H/d) (below eq 3.6); ``altitude_m``
    broadcasts against ``distance_m`` (one altitude per UAV in 3-D flight)."""
    ratio = np.minimum(altitude_m / np.asarray(distance_m, dtype=np.float64), 1.0)
    return np.degrees(np.arcsin(ratio))


def los_probability(elevation: ArrayLike, los_a: float, los_b: float) -> NDArray[np.float64]:
    """LoS probability 1 / (1 + a exp(-b (theta - a))) of an elevation in degrees (eq 3.6)."""
    return 1.0 / (1.0 + los_a * np.exp(-los_b * (np.asarray(elevation, dtype=np.float64) - los_a)))


def channel_gain(
    distance_m: ArrayLike,
    *,
    altitude_m: ArrayLike,
    ref_gain: float,
    path_loss_exponent: float,
    nlos_attenuation: float,
    los_a: float,
    los_b: float,
) -> NDArray[np.float64]:
    """Average power gain g = (P_LoS + mu (1 - P_LoS)) gamma0 d^-alpha over a 3-D distance (eq 3.7).

    ``ref_gain`` is gamma0, the gain at 1 m (dimensionless); ``nlos_attenuation`` is mu. ``altitude_m``
    (the UAV's height above the device) broadcasts against ``distance_m``. Raising a UAV raises the
    elevation and so P_LoS, but lengthens d: the trade-off of 3-D flight.
    """
    d = np.asarray(distance_m, dtype=np.float64)
    p_los = los_probability(elevation_deg(d, altitude_m), los_a, los_b)
    return (p_los + nlos_attenuation * (1.0 - p_los)) * ref_gain * d ** (-path_loss_exponent)


def uplink_rate_bps(
    gain: ArrayLike,
    *,
    bandwidth_hz: float,
    tx_power_w: float,
    noise_power_w: float,
    interference_w: ArrayLike = 0.0,
) -> NDArray[np.float64]:
    """Shannon rate W log2(1 + P_u g / (sigma^2 + I)) in bit/s (eq 3.12; I = 0 in the thesis).

    ``interference_w`` is the received power of other uplinks on the same channel, used by the
    N-UAV ``co_channel`` option (SPEC section 3).
    """
    sinr = tx_power_w * np.asarray(gain, dtype=np.float64) / (noise_power_w + np.asarray(interference_w))
    return bandwidth_hz * np.log2(1.0 + sinr)
