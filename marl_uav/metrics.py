"""Episode metrics of SPEC section 4, accumulated per UAV while an episode runs.

The env owns one :class:`EpisodeStats` per episode and adds to it as things happen; the summary
is a plain dict of floats (``per_uav`` and ``team``), which is what ``env.episode_summary()``
returns and what the evaluation functions average.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

#: Totals kept for each UAV, each a list of N floats (plain floats: they are updated one UAV at
#: a time in the env's hot loop, where a list is several times cheaper than a numpy array).
PER_UAV_FIELDS = (
    "served", "sum_rate", "rate_sum_bps", "data_bits", "flight_time_s", "hover_time_s",
    "flight_energy_j", "hover_energy_j", "harvested_energy_uj", "charged_devices",
    "rejected_moves", "near_collisions", "return", "packets_lost",
)


@dataclass
class EpisodeStats:
    """Running totals of one episode: per UAV, plus the device-side team totals."""

    num_uavs: int
    num_devices: int
    per_uav: dict[str, list[float]] = field(init=False)
    device_bits: np.ndarray = field(init=False)  # (J,) data collected from each device, for fairness
    overflow: float = 0.0  # sum over slots of mission time of N_d, the devices with a full buffer
    near_collision_pairs: float = 0.0  # pairs of UAVs within the safety distance, summed over slots
    team_return: float = 0.0  # sum over steps of the team's w . r, in which the shared -5 N_d counts once

    def __post_init__(self) -> None:
        self.per_uav = {name: [0.0] * self.num_uavs for name in PER_UAV_FIELDS}
        self.device_bits = np.zeros(self.num_devices)

    # --- what the env reports as it happens (one UAV i at a time; seconds and watts) ----------------------
    def flew(self, i: int, seconds: float, power_w: float) -> None:
        """UAV i flew (or, a rejected move, hovered in place) for ``seconds`` at ``power_w``."""
        self.per_uav["flight_time_s"][i] += seconds
        self.per_uav["flight_energy_j"][i] += power_w * seconds

    def hovered(self, i: int, seconds: float, power_w: float) -> None:
        """UAV i hovered for ``seconds`` (negative: time it was counted hovering but flew) at ``power_w``."""
        self.per_uav["hover_time_s"][i] += seconds
        self.per_uav["hover_energy_j"][i] += power_w * seconds

    def rejected(self, i: int) -> None:
        """UAV i's move would have left the area."""
        self.per_uav["rejected_moves"][i] += 1

    def came_close(self, counts: list[int]) -> None:
        """Each UAV's count of others within the safety distance at the end of a slot; the team counts pairs."""
        self.near_collision_pairs += sum(counts) // 2
        for i, count in enumerate(counts):
            if count:
                self.per_uav["near_collisions"][i] += count

    def served_device(self, i: int, rate_bps: float, bandwidth_hz: float, bits: float, harvested_uj: float,
                      charged: int, packets_lost: float) -> None:
        """UAV i's hover started: its upload's rate and bits, the energy it charges and to how many devices, and
        the packets its device lost before."""
        per_uav = self.per_uav
        per_uav["served"][i] += 1
        per_uav["sum_rate"][i] += rate_bps / bandwidth_hz
        per_uav["rate_sum_bps"][i] += rate_bps
        per_uav["data_bits"][i] += bits
        per_uav["harvested_energy_uj"][i] += harvested_uj
        per_uav["charged_devices"][i] += charged
        per_uav["packets_lost"][i] += packets_lost

    def cut_short(self, i: int, device: int, bits: float, harvested_uj: float) -> None:
        """UAV i's hover over ``device`` stopped before it sent ``bits`` and charged ``harvested_uj`` of what its start
        booked (the UAV was lost)."""
        self.per_uav["data_bits"][i] -= bits
        self.device_bits[device] -= bits
        self.per_uav["harvested_energy_uj"][i] -= harvested_uj

    def hover_revised(self, i: int, harvested_uj: float, rate_change_bps: float | None, bandwidth_hz: float) -> None:
        """Co-channel: UAV i's hover lasts longer or shorter, charging ``harvested_uj`` more (or less), and its
        mean rate changed by ``rate_change_bps`` (None: an empty buffer's hover, which has no rate)."""
        self.per_uav["harvested_energy_uj"][i] += harvested_uj
        if rate_change_bps is not None:
            self.per_uav["rate_sum_bps"][i] += rate_change_bps
            self.per_uav["sum_rate"][i] += rate_change_bps / bandwidth_hz

    def rewarded(self, returns: list[float], team_return: float) -> None:
        """A step's w . r for each UAV and for the team."""
        totals = self.per_uav["return"]
        for i, value in enumerate(returns):
            totals[i] += value
        self.team_return += team_return

    def summary(self, agents: list[str], mission_time_s: float, packets_still_lost: float) -> dict[str, dict]:
        """``{"per_uav": {agent: {UAV_METRICS}}, "team": {TEAM_METRICS, mission_time_s}}`` at mission time
        ``mission_time_s``. A UAV's ``packets_lost`` are those lost in the buffers it emptied; the team's add
        ``packets_still_lost``, the loss in the buffers nobody has emptied yet."""
        per_uav = {
            agent: _derive({k: v[i] for k, v in self.per_uav.items()}, mission_time_s)
            for i, agent in enumerate(agents)
        }
        team = _derive({k: float(sum(v)) for k, v in self.per_uav.items()}, mission_time_s * self.num_uavs)
        team["near_collisions"] = self.near_collision_pairs
        team["return"] = self.team_return
        team["overflow"] = self.overflow
        team["packets_lost"] += packets_still_lost
        team["fairness"] = jain_index(self.device_bits)
        team["mission_time_s"] = mission_time_s
        return {"per_uav": per_uav, "team": team}


def _derive(t: dict[str, float], uav_time_s: float) -> dict[str, float]:
    """Turn the raw totals of one UAV (or of all UAVs together) into the reported metrics."""
    served = t["served"]
    flight_s = t["flight_time_s"]
    return {
        "served": served,
        "sum_rate": t["sum_rate"],
        "mean_hover_rate_mbps": t["rate_sum_bps"] / served / 1e6 if served else 0.0,
        "data_collected_mbit": t["data_bits"] / 1e6,
        "flight_time_s": flight_s,
        "hover_time_s": t["hover_time_s"],
        "flight_energy_j": t["flight_energy_j"],
        "hover_energy_j": t["hover_energy_j"],
        "mean_flight_power_w": t["flight_energy_j"] / flight_s if flight_s else 0.0,
        "mean_power_w": (t["flight_energy_j"] + t["hover_energy_j"]) / uav_time_s if uav_time_s else 0.0,
        "harvested_energy_uj": t["harvested_energy_uj"],
        "harvested_per_hover_uj": t["harvested_energy_uj"] / served if served else 0.0,
        "charged_devices": t["charged_devices"],
        "rejected_moves": t["rejected_moves"],
        "near_collisions": t["near_collisions"],
        "return": t["return"],
        "packets_lost": t["packets_lost"],
        # Undefined (NaN) when nothing was collected: a 0 would read as the best figure of all.
        "energy_per_mbit_j": (t["flight_energy_j"] + t["hover_energy_j"]) / (t["data_bits"] / 1e6) if t["data_bits"] else math.nan,
    }


def jain_index(amounts: np.ndarray) -> float:
    """Jain's fairness index (sum x)^2 / (n sum x^2) in [1/n, 1]: 1 when every device gave the same amount,
    1/n when one gave everything (Jain, Chiu and Hawe 1984). 0 when nothing was collected at all."""
    x = np.asarray(amounts, dtype=np.float64)
    square_sum = float(np.dot(x, x))
    return float(x.sum() ** 2 / (len(x) * square_sum)) if square_sum > 0 else 0.0


#: What each UAV's summary reports (SPEC section 4, and the return: the sum of its own w . r; its near
#: collisions count every other UAV it came too close to; its packets lost are those lost in the buffers it
#: emptied; energy per collected Mbit is its flight and hover energy over its data).
UAV_METRICS = tuple(_derive(dict.fromkeys(PER_UAV_FIELDS, 0.0), 0.0))
#: What the team's summary reports: every UAV's metric summed over UAVs, except that near collisions count
#: pairs, the return is the team reward's (the shared -5 N_d once a step), packets lost add those still in
#: the buffers and energy per Mbit is the team's energy over the team's data; and the devices' overflow and
#: Jain's fairness index of the data collected from each device.
TEAM_METRICS = (*UAV_METRICS, "overflow", "fairness")


def defined(values: Sequence[float]) -> np.ndarray:
    """``values`` without the undefined (NaN) ones: an average over episodes or seeds is over those where a metric
    is defined, and undefined itself where none is."""
    x = np.asarray(values, dtype=np.float64)
    return x[~np.isnan(x)]


def mean_std(episodes: list[dict[str, float]]) -> dict[str, tuple[float, float]]:
    """Mean and standard deviation of each metric over a list of flat metric dicts, over the episodes where it is
    defined (:func:`defined`); (NaN, NaN) where it is defined in none."""
    result = {}
    for key in episodes[0]:
        x = defined([e[key] for e in episodes])
        result[key] = (float(x.mean()), float(x.std())) if len(x) else (math.nan, math.nan)
    return result
