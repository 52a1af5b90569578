"""Evaluate a trained run or a baseline: SPEC section 4 metrics beside references and bounds.

    python -m marl_uav.evaluate runs/20261213-101500-moddpg-n1 --episodes 30
    python -m marl_uav.evaluate --baseline vmax --config configs/paper_static.yaml --json
    python -m marl_uav.evaluate --baseline vmr --config configs/multi_uav.yaml --rerun save vmr.rrd
    python -m marl_uav.evaluate runs/conditioned --weights 300,0,0,1     # a preference-conditioned run, data only

The episodes run at once, as the missions of one batched env (:class:`~marl_uav.envs.BatchedUAVNetwork`, through
the run's :class:`~marl_uav.envs.BatchedMoves`), with the figures of one episode after another to the last bit;
``--rerun``, ``--flight`` and the random baseline (whose one generator draws episode after episode) play them one
after another on the PettingZoo env.
A run is evaluated from ``checkpoints/latest.pt`` (or, with ``--checkpoint best``, the one that did
best in the trainer's validation episodes) with deterministic actions (no exploration).
Episodes use seeds ``--seed``, ``--seed + 1``, ... (default 10000, away from the training seeds'
streams). The table gives mean +- std over episodes, the reference figures of SPEC section 5 (Yu et al.'s
trained logs, the thesis' Table 5.3) and the physical bounds: no hover beats the rate straight overhead, no flight beats P(V_ME).
``--weights w_dc,w_eh,w_ec,w_aux`` scores the return with other weights; a run with ``algo.preference:
sampled`` also acts for them (the preference of :func:`marl_uav.multi_objective.preference_of`), where a
fixed-weight run or a baseline flies as it would for its own.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Callable

import numpy as np
import torch

from marl_uav.baselines import BASELINES, evaluate, evaluate_batched, make_baseline
from marl_uav.envs.choices import overhead_rate_bps
from marl_uav.config import ConfigError, EnvConfig, resolve_env_config
from marl_uav.envs import BatchedMoves, BatchedUAVNetwork, UAVNetworkEnv, target_offset_m
from marl_uav.envs.wrappers import Moves, aim_at
from marl_uav.experiment.checkpoint import load_trained
from marl_uav.experiment.lifeline import exit_with_parent
from marl_uav.physics import max_endurance_speed_mps, propulsion_power_w
from marl_uav.references import THESIS_TABLE_5_3, YU_TRAINED
from marl_uav.viz.cli import add_rerun_arguments, keep_serving, make_logger

#: Evaluation episodes use seeds EVALUATION_SEED, +1, ... (the trainer validates on 20000+).
EVALUATION_SEED = 10_000


class FlightRecorder:
    """A policy wrapper that keeps, for each UAV step begun more than ``FAR_M`` from the target, the speed flown,
    how far the heading flown is from the target's direction (the straight line's is 0) and whether that
    direction lies within ``SEAM_DEG`` of +-180 deg, where the paper's tanh yaw jumps from +1 to -1. ``env`` is
    the env the policy acts on: a :class:`~marl_uav.envs.wrappers.Moves` hands the env its actions as moves
    (:meth:`~marl_uav.envs.wrappers.Moves.env_actions`), and those are what is measured. The target is the one
    the env flies the step to (``env.chosen_targets``: under association 'learned' the candidate the action's
    scores choose on this step, not the observation's, which was chosen on the step before)."""

    FAR_M = 20.0  # nearer than this a policy may rightly slow down or turn to land on the target
    SEAM_DEG = 45.0

    def __init__(self, policy: Callable, env: UAVNetworkEnv | Moves) -> None:
        self._policy, self._env, self._config = policy, env, env.config
        self.speeds_mps: list[float] = []
        self.heading_errors_deg: list[float] = []
        self.near_seam: list[bool] = []

    def __call__(self, observations: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        actions = self._policy(observations)
        env, cfg = self._env, self._config
        flown = env.env_actions(actions) if isinstance(env, Moves) else actions
        agents = list(observations)
        obs = np.stack([observations[a] for a in agents])
        if cfg.association == "learned":
            obs = aim_at(obs, env.chosen_targets(actions), env.candidates, cfg)
        offsets = target_offset_m(obs.astype(np.float64), (cfg.area_width_m, cfg.area_height_m)).tolist()
        for agent, (dx, dy) in zip(agents, offsets):
            if math.hypot(dx, dy) > self.FAR_M:
                speed, yaw = flown[agent][:2]  # an option's parts (climb, scores) follow: env.action_layout
                bearing = math.atan2(dy, dx)
                error = (yaw * math.pi - bearing + math.pi) % (2 * math.pi) - math.pi
                self.speeds_mps.append(float(speed) * cfg.max_speed_mps)
                self.heading_errors_deg.append(abs(math.degrees(error)))
                self.near_seam.append(abs(math.degrees(bearing)) > 180.0 - self.SEAM_DEG)
        return actions

    def summary(self) -> dict[str, float]:
        """Mean commanded speed (m/s), mean and median heading error (deg) and the share of steps over 30 deg off."""
        errors = np.array(self.heading_errors_deg)
        if not len(errors):
            return {}
        return {"speed_mps": float(np.mean(self.speeds_mps)), "heading_error_deg": float(errors.mean()),
                "median_heading_error_deg": float(np.median(errors)), "off_30_deg": float(np.mean(errors > 30))}

    def row(self, name: str) -> str:
        """A Markdown row: :meth:`summary`, then the mean error on the steps whose target lies near the seam."""
        summary = self.summary()
        if not summary:
            return f"| {name} | - | - | - | - | - |"
        errors, seam = np.array(self.heading_errors_deg), np.array(self.near_seam, dtype=bool)
        at_seam = f"{errors[seam].mean():.1f} ({100 * seam.mean():.0f} % of steps)" if seam.any() else "-"
        return (f"| {name} | {summary['speed_mps']:.1f} | {summary['heading_error_deg']:.1f} | "
                f"{summary['median_heading_error_deg']:.1f} | {100 * summary['off_30_deg']:.0f} % | {at_seam} |")


def physical_bounds(config: EnvConfig) -> dict[str, float]:
    """The hover rate straight overhead (an upper bound) and min P(V) (a lower bound on flight power)."""
    v_me = max_endurance_speed_mps(config.max_speed_mps, **config.rotor_kwargs())
    return {
        "mean_hover_rate_mbps": overhead_rate_bps(config) / 1e6,
        "mean_flight_power_w": float(propulsion_power_w(v_me, **config.rotor_kwargs())),
    }


def format_report(result: dict, title: str, bounds: dict[str, float], num_uavs: int) -> str:
    """The metrics table; with one UAV the single-UAV reference figures stand beside it (they are no yardstick
    for a team of several)."""
    references = {"Yu et al.*": YU_TRAINED, **{f"{name}**": figures for name, figures in THESIS_TABLE_5_3.items()}}
    if num_uavs != 1:
        references = {}
    lines = [title, f"{'metric':<26}{'mean':>13}{'std':>11}" + "".join(f"{name:>12}" for name in references) + "  bound"]
    for key, (mean, std) in result["team"].items():
        refs = "".join(f"{'' if key not in figures else f'{figures[key]:.2f}':>12}" for figures in references.values())
        bound = {"mean_hover_rate_mbps": "<= ", "mean_flight_power_w": ">= "}.get(key, "")
        bound = f"{bound}{bounds[key]:.3f}" if key in bounds else ""
        figures = f"{mean:>13.3f}{std:>11.3f}" if not math.isnan(mean) else f"{'-':>13}{'-':>11}"  # undefined
        lines.append(f"{key:<26}{figures}{refs}  {bound}")
    if references:
        lines.append("* Yu et al.'s trained logs: static devices, w = [100, 100, 5, 1] (configs/paper_static.yaml)")
        lines.append("** thesis Table 5.3: mobile devices, SODR and SOEC weights (configs/sodr.yaml, configs/soec.yaml)")
    else:
        lines.append("Team metrics (marl_uav.metrics.TEAM_METRICS): sums over the UAVs, but powers and rates are "
                     "averages, near collisions count pairs, the return is the team reward's, and overflow and lost "
                     "packets are the devices'. The single-UAV references of Yu et al. and the thesis are shown for "
                     "N = 1 only.")
    return "\n".join(lines)


def parse_weights(text: str) -> tuple[float, float, float, float]:
    """``--weights``' value: 4 comma-separated, finite, non-negative numbers, not all 0."""
    usage = f"--weights {text!r}: need 4 comma-separated numbers w_dc,w_eh,w_ec,w_aux, e.g. 100,100,5,1"
    try:
        weights = tuple(float(part) for part in text.split(","))
    except ValueError:
        raise ConfigError(usage) from None
    if len(weights) != 4:
        raise ConfigError(f"{usage} (got {len(weights)})")
    if not all(map(math.isfinite, weights)) or min(weights) < 0:
        raise ConfigError(f"--weights {text!r}: every weight must be finite and >= 0")
    if not any(weights):
        raise ConfigError(f"--weights {text!r}: the weights are all 0, which scores nothing")
    return weights  # type: ignore[return-value]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m marl_uav.evaluate", description=__doc__.split("\n")[0])
    parser.add_argument("run_dir", nargs="?", type=Path, help="a run directory of marl_uav.train")
    parser.add_argument("--baseline", choices=BASELINES, help="evaluate a baseline instead of a run")
    parser.add_argument("--config", type=Path, help="env config of a baseline (default: paper defaults)")
    parser.add_argument("--uavs", type=int, help="override num_uavs of a baseline's config")
    parser.add_argument("--checkpoint", choices=["latest", "best"], default="latest",
                        help="a run's last checkpoint, or its best by validation return")
    parser.add_argument("--episodes", type=int, default=10, help="evaluation episodes (default 10)")
    parser.add_argument("--seed", type=int, default=EVALUATION_SEED,
                        help=f"seed of the first episode; the others follow it (default {EVALUATION_SEED})")
    parser.add_argument("--weights", metavar="W_DC,W_EH,W_EC,W_AUX",
                        help="score the return with these weights; a preference-conditioned run also acts for them")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument("--flight", action="store_true",
                        help=f"also how the policy flies on steps begun more than {FlightRecorder.FAR_M:g} m from its "
                             "target: commanded speed and heading error against the target's bearing")
    add_rerun_arguments(parser, training=False)
    args = parser.parse_args(argv)
    exit_with_parent()  # an evaluation of a sweep's trial ends when the sweep dies
    logger = None
    try:
        if args.episodes < 1:
            raise ConfigError(f"--episodes {args.episodes}: must be >= 1")
        if args.seed < 0:
            raise ConfigError(f"--seed {args.seed}: must be >= 0")
        if (args.run_dir is None) == (args.baseline is None):
            raise ConfigError("give either RUN_DIR or --baseline NAME")
        if args.baseline and args.checkpoint != "latest":
            raise ConfigError("--checkpoint picks a run's checkpoint; a baseline has none")
        weights = parse_weights(args.weights) if args.weights is not None else None
        batched = not (args.rerun or args.flight or args.baseline == "random")
        if args.baseline:
            overrides = {"num_uavs": args.uavs} if args.uavs is not None else {}
            config = resolve_env_config(args.config, **overrides)
            if weights is not None:
                config = config.with_reward_weights(weights)
            env = BatchedUAVNetwork(config, args.episodes) if batched else UAVNetworkEnv(config)
            policy = make_baseline(args.baseline, config, args.seed, env)  # 'assign' plans on the env's state
            batched_policy = getattr(policy, "act", None)
            title = f"baseline {args.baseline} on {args.config or 'paper defaults'}"
        else:
            if args.config or args.uavs is not None:
                raise ConfigError("a run is evaluated on its own config.yaml; drop --config and --uavs")
            experiment, learner, checkpoint = load_trained(args.run_dir, args.checkpoint)
            config = experiment.env
            if weights is not None:
                config = config.with_reward_weights(weights)
                if learner.conditioned:
                    learner.set_preference(weights)
                else:
                    print(f"note: {args.run_dir} learned the weights {list(experiment.env.weights)} (algo.preference "
                          "'fixed'); --weights scores its return, it does not change its policy", file=sys.stderr)
            torch.set_num_threads(experiment.train.torch_threads)  # as the run trained: no threads oversubscribed
            policy = lambda obs: learner.act(obs, explore=False)  # noqa: E731
            batched_policy = learner.act_batched
            title = (f"{experiment.algorithm} from {args.run_dir}, {args.checkpoint} checkpoint "
                     f"({checkpoint['episodes_done']} episodes trained)")
            env = (BatchedMoves(BatchedUAVNetwork(config, args.episodes), experiment.moves) if batched
                   else experiment.make_env(config))
            if learner.conditioned:
                title += f", acting for the preference {np.round(learner.preference, 4).tolist()}"
        if weights is not None:
            title += f", scored with w = {list(weights)}"
        if args.rerun:
            logger = make_logger(args.rerun, config, f"evaluate {args.run_dir or args.baseline}")
        recorder = FlightRecorder(policy, env) if args.flight else None
        if batched:
            result = evaluate_batched(env, batched_policy, args.seed)
        else:
            result = evaluate(env, recorder or policy, args.episodes, args.seed, observer=logger)
        _print_result(args, config, result, title, recorder)
        keep_serving(args.rerun, logger)  # --rerun serve: until Ctrl-C, so that the page can still be opened
    except (ConfigError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    finally:
        if logger is not None:
            logger.close()
    return 0


def _print_result(args: argparse.Namespace, config: EnvConfig, result: dict, title: str,
                  recorder: FlightRecorder | None) -> None:
    """The evaluation as a table, or as JSON with ``--json``."""
    bounds = physical_bounds(config)
    title += f", N = {config.num_uavs}, {args.episodes} episode(s) from seed {args.seed}"
    if args.json:
        payload = {"title": title, "team": {k: [m, s] for k, (m, s) in result["team"].items()},
                   "per_uav": {a: {k: [m, s] for k, (m, s) in r.items()} for a, r in result["per_uav"].items()},
                   "bounds": bounds}
        if config.num_uavs == 1:
            payload |= {"reference_yu_et_al": YU_TRAINED, "reference_thesis_table_5_3": THESIS_TABLE_5_3}
        if recorder is not None:
            payload["flight"] = recorder.summary()
        print(json.dumps(payload, indent=2))
    else:
        print(format_report(result, title, bounds, config.num_uavs))
        if recorder is not None:
            flight = recorder.summary()
            print(f"flight, steps begun more than {FlightRecorder.FAR_M:g} m from the target: "
                  + (", ".join(f"{k} {v:.3f}" for k, v in flight.items()) if flight else "none"))
