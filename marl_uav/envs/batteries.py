"""The ``battery_j`` option: each UAV's battery, the charging bases, landing, recharging and losing a UAV.

Without it (the paper's) energy is a price in the objective, never a limit. With it each mission of the array core
has a :class:`Batteries`, which holds, per UAV, its energy total when its battery was last full (in the core's array,
which the slot kernel reads too) and whether it is *grounded* (landed on a base, or lost); the core asks it:

- :meth:`Batteries.level_j`: the energy left, the capacity less what the UAV has drawn since (the flight, hover and
  climb energy the env's metrics count, :class:`~marl_uav.metrics.EpisodeStats`), or, while it charges, what the
  base has put back so far;
- :meth:`Batteries.landing`: a free UAV that ends a slot at speed 0 within ``base_radius_m`` of a base lands; it is
  busy (as in a hover) while it charges to full at ``charge_power_w`` or swaps in ``swap_s``, drawing nothing;
- :meth:`Batteries.emptied`: a UAV that is not on a base when its battery is empty at the end of a slot (or where a
  jump over hovers empties it, :meth:`Batteries.hover_left_s`) is lost for the rest of the mission (it stops where it
  is, holds no target, draws and collects nothing more, and its step's r[3] pays ``lost_uav_penalty``); what it
  collected stays collected, a hover in progress cut short where it stopped.

Grounded UAVs are on the ground, so they come close to no one (the near collisions leave them out). Bases are
``bases_m``, or ``num_bases`` at the centres of a grid of the area (:func:`~marl_uav.physics.grid_centres_m`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from marl_uav.config import EnvConfig
from marl_uav.metrics import EpisodeStats
from marl_uav.physics import flight_energy_j, grid_centres_m, max_range_speed_mps


def base_positions_m(config: EnvConfig) -> NDArray[np.float64]:
    """(B, 2) the charging bases: ``bases_m``, or ``num_bases`` on the area's grid."""
    if config.bases_m:
        return np.array(config.bases_m, dtype=np.float64)
    return grid_centres_m(config.num_bases, config.area_width_m, config.area_height_m)


def nearest_base_offset_m(uav_xy_m: NDArray[np.float64], bases_m: NDArray[np.float64]) -> NDArray[np.float64]:
    """(N, 2) the horizontal offset (base - UAV) from each UAV at ``uav_xy_m`` (N, 2) to its nearest base."""
    gap = bases_m[None, :, :] - uav_xy_m[:, None, :]
    nearest = (gap * gap).sum(axis=2).argmin(axis=1)
    return gap[np.arange(len(uav_xy_m)), nearest]


#: The way home's margin: the energy of this many seconds of hovering, on top of the flight. Between two looks at the
#: battery a UAV flies one slot (at most V_max, up to V_max dt further from home) or a whole hover (under two seconds
#: alone on its channel, longer under co-channel interference).
RETURN_MARGIN_S = 20.0


class WayHome:
    """The energy a UAV needs to land on a base ``distance_m`` away: the flight straight to it at V_MR (the least energy
    per metre, :func:`~marl_uav.physics.flight_energy_j`), the slot at speed 0 in which it lands, and ``margin_s``
    seconds of hover power. The heuristics' return rule and the choice learner's mask both use it."""

    def __init__(self, config: EnvConfig, margin_s: float = RETURN_MARGIN_S) -> None:
        self.speed_mps = max_range_speed_mps(config.max_speed_mps, **config.rotor_kwargs())
        self._j_per_m = float(flight_energy_j(1.0, self.speed_mps, **config.rotor_kwargs()))
        self._fixed_j = config.hover_power_w * (config.slot_s + margin_s)

    def energy_j(self, distance_m):
        """The energy (J) to land on a base ``distance_m`` (a float or an array) away."""
        return self._j_per_m * distance_m + self._fixed_j


#: A battery holding this little is empty (the rounding of a jump that stops where a battery empties).
_EMPTY_J = 1e-6


class Batteries:
    """Batteries and bases of one episode; the module docstring is the manual."""

    def __init__(self, config: EnvConfig) -> None:
        self.config = config
        self.capacity_j = float(config.battery_j)
        self.bases_m = base_positions_m(config)
        self._bases = self.bases_m.tolist()
        self._radius2 = config.base_radius_m ** 2

    def reset(self, num_uavs: int, drawn_at_takeoff_j: NDArray[np.float64]) -> None:
        """A new episode starts. ``drawn_at_takeoff_j`` (N,): where each UAV's energy total at its last full battery
        is kept (the array core's row, which its slot kernel reads to find an empty battery)."""
        n = num_uavs
        self.grounded = [False] * n
        self.any_grounded = False
        self.lost = [False] * n
        self.landed = [False] * n  # on a base, charging (or done charging and about to take off)
        self._landed_at_s = [0.0] * n
        self._level_at_landing_j = [0.0] * n
        self.drawn_at_takeoff_j = drawn_at_takeoff_j
        drawn_at_takeoff_j[:] = 0.0
        self.recharges = [0] * n
        self.base_energy_j = [0.0] * n  # put into the UAV's batteries by the bases

    # --- the energy left ----------------------------------------------------------------------------------------
    def level_j(self, i: int, stats: EpisodeStats, t_s: float) -> float:
        """UAV i's energy left at mission time ``t_s`` (J, >= 0)."""
        if self.landed[i]:
            charged = (self.config.charge_power_w * (t_s - self._landed_at_s[i])
                       if self.config.recharge == "charge" else 0.0)
            return min(self._level_at_landing_j[i] + charged, self.capacity_j)
        drawn = stats.per_uav["flight_energy_j"][i] + stats.per_uav["hover_energy_j"][i] - self.drawn_at_takeoff_j[i]
        return max(self.capacity_j - drawn, 0.0)

    def levels_j(self, stats: EpisodeStats, t_s: float) -> list[float]:
        """Every UAV's :meth:`level_j` (one pass over the UAVs: it runs on every step)."""
        totals = stats.per_uav
        capacity = self.capacity_j
        levels = [capacity - (f + h - at) for f, h, at in
                  zip(totals["flight_energy_j"], totals["hover_energy_j"], self.drawn_at_takeoff_j)]
        if self.any_grounded:
            for i, landed in enumerate(self.landed):
                if landed:
                    levels[i] = self.level_j(i, stats, t_s)
        return [level if level > 0.0 else 0.0 for level in levels]

    def columns(self, uav_xy_m: list[list[float]], area_m: tuple[float, float], stats: EpisodeStats,
                t_s: float) -> list[list[float]]:
        """Each UAV's ``[level / capacity, (base_x - x) / X, (base_y - y) / Y]`` to its nearest base (horizontally):
        the battery part of the observations and the state. Plain Python over the N UAVs and B bases, which are
        few, since it runs on every step."""
        width, height = area_m
        capacity = self.capacity_j
        rows = []
        for (x, y), level in zip(uav_xy_m, self.levels_j(stats, t_s)):
            best, bx, by = float("inf"), 0.0, 0.0
            for px, py in self._bases:
                d2 = (px - x) * (px - x) + (py - y) * (py - y)
                if d2 < best:
                    best, bx, by = d2, px - x, py - y
            rows.append([level / capacity, bx / width, by / height])
        return rows

    # --- landing, taking off, being lost -------------------------------------------------------------------------
    def on_base(self, xy_m: list[float]) -> bool:
        """Whether a UAV at ``xy_m`` is within ``base_radius_m`` of a base (horizontally)."""
        gap = self.bases_m - np.array(xy_m)
        return bool(((gap * gap).sum(axis=1) <= self._radius2).any())

    def landing(self, i: int, t_s: float, stats: EpisodeStats) -> float:
        """UAV i lands at ``t_s``; returns how long it stays busy on the base (s): its charge to full at
        ``charge_power_w``, or ``swap_s``."""
        level = self.level_j(i, stats, t_s)
        self.landed[i] = self.grounded[i] = self.any_grounded = True
        self._landed_at_s[i] = t_s
        self._level_at_landing_j[i] = level
        cfg = self.config
        return (self.capacity_j - level) / cfg.charge_power_w if cfg.recharge == "charge" else cfg.swap_s

    def takeoff(self, i: int, stats: EpisodeStats) -> None:
        """UAV i's charge (or swap) is done: it leaves the base with a full battery."""
        self.base_energy_j[i] += self.capacity_j - self._level_at_landing_j[i]
        self.recharges[i] += 1
        self.landed[i] = self.grounded[i] = False
        self.any_grounded = any(self.grounded)
        self.drawn_at_takeoff_j[i] = stats.per_uav["flight_energy_j"][i] + stats.per_uav["hover_energy_j"][i]

    def hover_left_s(self, stats: EpisodeStats, t_s: float, hover_power_w: float) -> float:
        """How long the UAVs not grounded can all go on hovering at ``hover_power_w``: the least of their levels' times;
        infinite when every UAV is grounded."""
        levels = [level for level, g in zip(self.levels_j(stats, t_s), self.grounded) if not g]
        return min(levels) / hover_power_w if levels else float("inf")

    def emptied(self, stats: EpisodeStats, t_s: float) -> list[int]:
        """The UAVs, not grounded, whose battery is empty at ``t_s`` (within a microjoule): each is lost from now on."""
        out = [i for i, (g, level) in enumerate(zip(self.grounded, self.levels_j(stats, t_s)))
               if not g and level <= _EMPTY_J]
        for i in out:
            self.lost[i] = self.grounded[i] = self.any_grounded = True
        return out

    # --- the metrics --------------------------------------------------------------------------------------------
    def summary(self, stats: EpisodeStats, t_s: float) -> tuple[list[dict[str, float]], dict[str, float]]:
        """Each UAV's battery metrics and the team's: whether it was lost, whether it ended the mission landed, its
        recharges, the energy the bases put into its batteries and what its battery held at the end."""
        per_uav = [{"lost": float(self.lost[i]), "landed_at_end": float(self.landed[i]),
                    "recharges": float(self.recharges[i]), "base_energy_j": self._base_energy_at(i, stats, t_s),
                    "battery_left_j": self.level_j(i, stats, t_s)} for i in range(len(self.lost))]
        team = {key: float(sum(row[key] for row in per_uav)) for key in per_uav[0]}
        team["uavs_lost"] = team.pop("lost")
        team["uavs_landed_at_end"] = team.pop("landed_at_end")
        return per_uav, team

    def _base_energy_at(self, i: int, stats: EpisodeStats, t_s: float) -> float:
        """The bases' energy into UAV i's batteries by ``t_s``: its finished recharges, and what a charge in progress
        has put in so far (a swap in progress counts once it is done)."""
        done = self.base_energy_j[i]
        if self.landed[i] and self.config.recharge == "charge":
            done += self.level_j(i, stats, t_s) - self._level_at_landing_j[i]
        return done

