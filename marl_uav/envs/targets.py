"""How each UAV gets its target device: one rule per ``association`` (docs/model.md), chosen once at construction.

Every rule gives each UAV of a list an untargeted device (:meth:`TargetRule.assign`: at reset, and to UAVs whose
hovers end). 'priority' is the paper's (SPEC section 2): the device of highest upload priority. 'nearest' is a
nearest-neighbour tour that serves every device once a round (:meth:`TargetRule.hovers_started` keeps the round).
'learned' shows each UAV its K nearest devices (:meth:`LearnedTargets.features`) and takes its target from the
action's scores over them on every step until it hovers (:meth:`LearnedTargets.choose`). A rule writes the env's
list of targets in place and reads the positions, buffers and rates the env hands it (:class:`Where`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from marl_uav.config import EnvConfig
from marl_uav.physics import buffer_packets, upload_priority


class Where(NamedTuple):
    """What a rule reads of the env when it assigns: each UAV's (x, y) and the devices' positions, buffers and
    rates (the env's own arrays, read only)."""

    uav_xy_m: list[list[float]]
    device_xy_m: NDArray[np.float64]
    backlog_packets: NDArray[np.float64]
    rates_pps: NDArray[np.float64]


def nearest_free(uav_xy_m: list[float], device_xy_m: NDArray[np.float64], taken: list[int],
                 served: NDArray[np.bool_] | None = None) -> int:
    """The device nearest to the UAV at ``uav_xy_m`` (horizontally) that is not in ``taken`` and, given ``served``,
    not served in the round; the nearest untargeted one when every untargeted device is served."""
    gap = device_xy_m - np.array(uav_xy_m)
    d2 = (gap * gap).sum(axis=1)
    d2[taken] = np.inf
    if served is not None and not np.all(served | np.isinf(d2)):
        d2[served] = np.inf
    return int(np.argmin(d2))


def _first(pair: tuple[float, int]) -> float:
    return pair[0]


class TargetRule:
    """Gives free UAVs their targets; the base of the three rules."""

    #: Whether the action scores candidates (the env then calls :meth:`LearnedTargets.choose` on every step).
    learned = False

    def __init__(self, config: EnvConfig) -> None:
        self.config = config

    def reset(self, num_uavs: int, rates_pps: NDArray[np.float64]) -> None:
        """A new episode starts (after its devices are laid out)."""

    def assign(self, targets: list[int], uavs: list[int], where: Where) -> None:
        """Give each UAV of ``uavs`` an untargeted device, in agent order, writing ``targets`` in place."""
        uavs = self._needing(targets, uavs)
        if not uavs:
            return
        for i in uavs:
            targets[i] = -1
        taken = [t for t in targets if t >= 0]
        self._pick(targets, sorted(uavs), taken, where)

    def hovers_started(self, devices: list[int], targets: list[int]) -> None:
        """The hovers over ``devices`` start now."""

    def _needing(self, targets: list[int], uavs: list[int]) -> list[int]:
        return uavs

    def _pick(self, targets: list[int], uavs: list[int], taken: list[int], where: Where) -> None:
        raise NotImplementedError


class PriorityTargets(TargetRule):
    """'priority' (the paper's rule): the untargeted device of highest upload priority (SPEC section 2)."""

    def _pick(self, targets: list[int], uavs: list[int], taken: list[int], where: Where) -> None:
        cap = self.config.buffer_capacity_packets
        priority = upload_priority(buffer_packets(where.backlog_packets, cap), where.rates_pps, cap)
        priority[taken] = -np.inf
        for i in uavs:
            targets[i] = choice = int(np.argmax(priority))
            priority[choice] = -np.inf


class NearestTour(TargetRule):
    """'nearest': the nearest device not yet served in the round, so that the UAVs' tours serve every device once
    a round."""

    def reset(self, num_uavs: int, rates_pps: NDArray[np.float64]) -> None:
        self.served = np.zeros(self.config.num_devices, dtype=bool)  # the devices served in the round

    def _pick(self, targets: list[int], uavs: list[int], taken: list[int], where: Where) -> None:
        for i in uavs:
            targets[i] = choice = nearest_free(where.uav_xy_m[i], where.device_xy_m, taken, self.served)
            taken.append(choice)

    def hovers_started(self, devices: list[int], targets: list[int]) -> None:
        """The devices whose hovers start now are served in the round. A round ends once every device is served;
        the next one starts with the devices a UAV targets (being, or about to be, served)."""
        self.served[devices] = True
        if self.served.all():
            self.served[:] = False
            self.served[[t for t in targets if t >= 0]] = True


class LearnedTargets(TargetRule):
    """'learned': each free UAV takes, on every step, the highest-scoring of its K nearest devices that no other
    UAV targets (the action's ``targets`` part scores them). At reset, before any action has scored, the nearest
    untargeted device; a UAV released from a hover keeps its served device until its next action chooses."""

    learned = True

    def __init__(self, config: EnvConfig, scores: slice) -> None:
        super().__init__(config)
        self._scores_part = scores
        self._k = config.candidates_k
        self._max_rate_pps = max(max(config.arrival_rates_pps), 1e-12)

    def reset(self, num_uavs: int, rates_pps: NDArray[np.float64]) -> None:
        # The devices' candidate features, filled on every step but the rate.
        self._device_table = np.zeros((self.config.num_devices, 5))
        self._device_table[:, 3] = rates_pps / self._max_rate_pps
        self.scores = [[0.0] * self._k for _ in range(num_uavs)]  # each UAV's last candidate scores

    def _needing(self, targets: list[int], uavs: list[int]) -> list[int]:
        return [i for i in uavs if targets[i] < 0]

    def _pick(self, targets: list[int], uavs: list[int], taken: list[int], where: Where) -> None:
        for i in uavs:
            targets[i] = choice = nearest_free(where.uav_xy_m[i], where.device_xy_m, taken)
            taken.append(choice)

    def features(self, targets: list[int], uav_xy_m: list[list[float]], device_xy_m: NDArray[np.float64],
                 device_z: NDArray[np.complex128], backlog_packets: NDArray[np.float64],
                 area_m: NDArray[np.float64]) -> NDArray[np.float64]:
        """Each UAV's K nearest devices (horizontally, nearest first), kept for the next step's choice, as (N, 5 K)
        features [dx/X, dy/Y, L/L_max, lambda/lambda_max, targeted by another UAV]; ``device_z`` holds the devices'
        positions as x + iy.

        It runs on every step, so it is written for few numpy calls (each costs more than its arithmetic on
        these small arrays): the distances as one complex subtraction and its modulus, the devices' features
        in a (J, 5) table from which each UAV's K rows are gathered in one ``take``."""
        cfg, k = self.config, self._k
        cap = cfg.buffer_capacity_packets
        xy = np.array(uav_xy_m)
        distance_m = np.abs(device_z - xy.view(np.complex128))  # (N, J): x + iy of each device minus each UAV's
        if cfg.num_devices <= 512:
            near = distance_m.argsort(axis=1)[:, :k]
        else:  # a partial sort, then the K in order
            near = np.argpartition(distance_m, k - 1, axis=1)[:, :k]
            near = np.take_along_axis(near, np.take_along_axis(distance_m, near, 1).argsort(axis=1), 1)
        self.candidates = near
        self._candidate_lists = near.tolist()
        table = self._device_table  # [x, y, fill, lambda/lambda_max (set at reset), targeted by a UAV]
        table[:, :2] = device_xy_m
        fill = table[:, 2]
        np.minimum(backlog_packets, cap, out=fill)
        fill /= cap
        targeted = table[:, 4]
        targeted.fill(0.0)
        targeted[[t for t in targets if t >= 0]] = 1.0  # a grounded UAV holds none (-1)
        features = table.take(near, axis=0)
        relative = features[:, :, :2]
        relative -= xy[:, None, :]
        relative /= area_m
        for i, (target, row) in enumerate(zip(targets, self._candidate_lists)):
            if target in row:  # a UAV's own target is not "targeted by another UAV"
                features[i, row.index(target), 4] = 0.0
        return features.reshape(len(xy), 5 * k)

    def choice(self, targets: list[int], actions: list[list[float]], busy: list[bool], where: Where) -> list[int]:
        """The targets the actions' scores choose (:meth:`choose`), without choosing them: each free UAV, in agent
        order, takes the highest-scoring of the candidates it observed that no other UAV targets (a hovering
        UAV's, or one taken earlier on this step); if all are taken, the nearest untargeted device. A tie goes
        to the nearer candidate. Busy UAVs keep theirs."""
        scores = self._scores_part
        chosen = list(targets)
        taken = [t for t, b in zip(targets, busy) if b and t >= 0]  # a grounded UAV holds none (-1)
        for i, action in enumerate(actions):
            if busy[i]:
                continue
            mine = action[scores]
            candidates = self._candidate_lists[i]
            choice = candidates[mine.index(max(mine))]  # the first of the highest: the nearer on a tie
            if choice in taken:  # rarely: rank them all (sorted() is stable, so ties stay nearer first)
                ranked = sorted(zip(mine, candidates), key=_first, reverse=True)
                choice = next((device for _, device in ranked if device not in taken), None)
                if choice is None:
                    choice = nearest_free(where.uav_xy_m[i], where.device_xy_m, taken)
            chosen[i] = choice
            taken.append(choice)
        return chosen

    def choose(self, targets: list[int], target_xy_m: list[list[float]], actions: list[list[float]],
               busy: list[bool], where: Where) -> None:
        """Each free UAV takes the target its action's scores choose (:meth:`choice`), on every step, so a target
        is only committed to when the UAV arrives and hovers. Writes ``targets``, ``target_xy_m`` and the scores
        each free UAV last gave."""
        scores = self._scores_part
        for i, choice in enumerate(self.choice(targets, actions, busy, where)):
            if busy[i]:
                continue
            self.scores[i] = actions[i][scores]
            if choice != targets[i]:
                targets[i] = choice
                target_xy_m[i] = where.device_xy_m[choice].tolist()


def make_target_rule(config: EnvConfig, scores: slice | None) -> TargetRule:
    """The rule of ``config.association``; ``scores``: where the action's candidate scores sit ('learned')."""
    if config.association == "priority":
        return PriorityTargets(config)
    if config.association == "nearest":
        return NearestTour(config)
    return LearnedTargets(config, scores)
