"""Device data buffers (thesis eqs 3.1-3.3).

Each device accumulates Poisson(lambda_j dt) packets in a time dt; its buffer holds at most L_max
packets and what does not fit is lost. A full buffer of L_max packets is Q bits of data. The env
keeps each device's unclipped *backlog* and reads the buffer as min(backlog, L_max).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray


def buffer_packets(backlog_packets: NDArray[np.float64], capacity_packets: float) -> NDArray[np.float64]:
    """Buffer content L_j = min(backlog, L_max) (eq 3.1).

    The backlog is every packet generated since the last upload, unclipped. Clipping at L_max is
    absorbing and arrivals are non-negative, so min(min(L + a1, C) + a2, C) = min(L + a1 + a2, C):
    adding each slot's arrivals to the backlog and clipping when the buffer is read is exactly
    eq 3.1 applied slot by slot, and it costs one array operation a slot instead of two.
    """
    return np.minimum(backlog_packets, capacity_packets)


def lost_packets(backlog_packets: NDArray[np.float64], capacity_packets: float) -> NDArray[np.float64]:
    """Packets that did not fit in the buffer since the last upload, max(backlog - L_max, 0)."""
    return np.maximum(backlog_packets - capacity_packets, 0.0)


def data_bits(buffer_packets: NDArray[np.float64], capacity_packets: float, full_buffer_bits: float) -> NDArray[np.float64]:
    """Data waiting to be uploaded, Q_j = Q L_j / L_max in bits (eq 3.2)."""
    return full_buffer_bits * buffer_packets / capacity_packets


def offered_bits(initial_packets: NDArray[np.float64], arrival_rate_pps: NDArray[np.float64], mission_s: float,
                 capacity_packets: float, full_buffer_bits: float) -> float:
    """Data the devices offer over a mission of ``mission_s``: their initial buffers plus the expectation of their
    Poisson arrivals, sum_j (L_j(0) + lambda_j T) Q / L_max bits (eqs 3.1-3.2 before the buffers clip). No number of
    UAVs collects more; what overflows a buffer before a UAV comes is lost on the way."""
    packets = np.sum(initial_packets) + np.sum(arrival_rate_pps) * mission_s
    return float(full_buffer_bits * packets / capacity_packets)


def upload_priority(
    buffer_packets: NDArray[np.float64], arrival_rate_pps: NDArray[np.float64], capacity_packets: float
) -> NDArray[np.float64]:
    """Upload priority q_j = lambda_j L_j / L_max (eq 3.3): full, busy devices come first."""
    return arrival_rate_pps * buffer_packets / capacity_packets


class SlotArrivals:
    """Exact Poisson(lambda_j dt) sampler for every device at once, by inverse CDF with a guide table.

    ``numpy``'s Poisson draw costs about 80 ns a value here, which made traffic the largest cost
    of a slot. Inverting each device's CDF with a guide table (Chen and Asau 1974; Devroye 1986,
    section III.2.4) costs a uniform draw, a table lookup and on average about one comparison.
    The support is cut where the tail mass is below 1e-15, so the draws follow Poisson exactly
    up to that mass.
    """

    def __init__(self, mean_packets: NDArray[np.float64]) -> None:
        mean = np.asarray(mean_packets, dtype=np.float64)
        top = float(mean.max(initial=0.0))
        self._support = support = int(np.ceil(top + 12.0 * np.sqrt(top) + 40.0))
        k = np.arange(support)
        log_factorial = np.concatenate([[0.0], np.cumsum(np.log(np.arange(1, support)))])
        with np.errstate(divide="ignore"):
            log_mean = np.log(mean)[:, None]
        log_pmf = np.where(k == 0, 0.0, k * np.where(np.isinf(log_mean), 0.0, log_mean)) - mean[:, None] - log_factorial
        log_pmf[(mean == 0.0)[:, None] & (k > 0)] = -np.inf
        cdf = np.cumsum(np.exp(log_pmf), axis=1)
        cdf[:, -1] = np.inf  # every uniform in [0, 1) stops here at the latest
        self._cdf = cdf.ravel()
        self._base = np.arange(len(mean)) * support  # row j of the flat tables starts here
        # guide[j, b] = flat index of the first k with cdf[j, k] > b / support: the search for a
        # uniform u in [b / support, (b + 1) / support) starts there and moves up at most a few k.
        rows = np.arange(len(mean))[:, None] * 2.0
        flat = (np.minimum(cdf, 1.5) + rows).ravel()
        self._guide = np.searchsorted(flat, (k[None, :] / support + rows).ravel(), side="right")

    def draw(self, rng: np.random.Generator, num_slots: int, out: NDArray | None = None) -> NDArray:
        """Arrivals of shape (num_slots, J), each row one slot's Poisson counts: float64, or written into ``out``
        (any numeric dtype that holds the counts) and returned."""
        u = rng.random((num_slots, len(self._base)))
        if out is None:
            out = np.empty(u.shape)
        _invert(u, self._guide, self._cdf, self._base, self._support, out)
        return out


@numba.njit(cache=True, nogil=True)
def _invert(u, guide, cdf, base, support, out):
    """The guide-table search of each uniform ``u[s, j]`` in device j's CDF: the first k with u < cdf[j, k]."""
    for s in range(u.shape[0]):
        for j in range(u.shape[1]):
            x = u[s, j]
            index = guide[int(x * support) + base[j]]
            while x >= cdf[index]:
                index += 1
            out[s, j] = index - base[j]
