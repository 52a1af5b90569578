"""Device data buffers (thesis eqs 3.1-3.3).

Each device accumulates Poisson(lambda_j dt) packets in a time dt; its buffer holds at most L_max
packets and what does not fit is lost. A full buffer of L_max packets is Q bits of data.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def add_arrivals(
    buffer_packets: NDArray[np.float64], arrivals_packets: NDArray[np.float64], capacity_packets: float
) -> float:
    """Add ``arrivals_packets`` to the buffers in place, clip at capacity (eq 3.1); return packets lost."""
    buffer_packets += arrivals_packets
    lost = float(np.maximum(buffer_packets - capacity_packets, 0.0).sum())
    np.minimum(buffer_packets, capacity_packets, out=buffer_packets)
    return lost


def data_bits(buffer_packets: NDArray[np.float64], capacity_packets: float, full_buffer_bits: float) -> NDArray[np.float64]:
    """Data waiting to be uploaded, Q_j = Q L_j / L_max in bits (eq 3.2)."""
    return full_buffer_bits * buffer_packets / capacity_packets


def upload_priority(
    buffer_packets: NDArray[np.float64], arrival_rate_pps: NDArray[np.float64], capacity_packets: float
) -> NDArray[np.float64]:
    """Upload priority q_j = lambda_j L_j / L_max (eq 3.3): full, busy devices come first."""
    return arrival_rate_pps * buffer_packets / capacity_packets
