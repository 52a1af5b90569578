"""The paper run: MODDPG on Yu et al.'s setting, beside their trained logs and the baselines.

    python benchmarks/reproduce_paper.py --frontier docs/results/speed-frontier.md   # 1600 episodes on paper_static.yaml
    python benchmarks/reproduce_paper.py --config configs/paper.yaml --out runs/paper-mobile
    python benchmarks/reproduce_paper.py --episodes 400 --out runs/short --report runs/short/results.md

Trains (or resumes, if ``--out`` holds a run of the same config and seed) with ``marl_uav.train``,
then writes ``docs/results/paper-run.md`` (or ``--report``): last-100-episode means of the training episodes, the final
policy without exploration, P_Vmax, P_V_ME, V_MR and the best constant speed of a 0.5-m/s sweep of
the straight-line policy on the same config, Yu et al.'s figures, where the goal (at least 40 served
at no more than 156 W) lies on that sweep, the physical bounds, the training-curve PNGs and the
speed of the run (ms per learning step, env steps/s, wall-clock time).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import time
from pathlib import Path

from marl_uav.baselines import baseline_speed_mps, evaluate, speed_sweep, sweep_speeds_mps
from marl_uav.config import ConfigError
from marl_uav.envs import UAVNetworkEnv
from marl_uav.experiment import load_experiment
from marl_uav.experiment.checkpoint import BEST_CHECKPOINT, CHECKPOINT, load_trained
from marl_uav.experiment.evaluate import EVALUATION_SEED, FlightRecorder, physical_bounds
from marl_uav.experiment.plot import plot_run
from marl_uav.references import GOAL_FLIGHT_POWER_W, GOAL_SERVED, YU_TRAINED, meets_goal
from study import IMAGES, image_link
from marl_uav.experiment.train import VALIDATION_SEED, train

ROOT = Path(__file__).resolve().parent.parent
COLUMNS = [
    ("served", "served", 1), ("sum_rate", "sum rate (bit/s/Hz)", 1), ("mean_hover_rate_mbps", "hover rate (Mbit/s)", 3),
    ("mean_flight_power_w", "flight power (W)", 1), ("hover_time_s", "hover time (s)", 1),
    ("harvested_energy_uj", "harvested (uJ)", 1), ("charged_devices", "charged", 1), ("rejected_moves", "rejected moves", 1),
    ("return", "return (w . r)", 0),
]


def exploration_note(policy: dict[str, tuple[float, float]], training: dict[str, float]) -> list[str]:
    """A paragraph when the final policy without noise does worse than the noisy training episodes."""
    if policy["return"][0] >= training["return"]:
        return []
    (served, served_sd), (rejected, rejected_sd) = policy["served"], policy["rejected_moves"]
    lines = [
        f"Without exploration noise the final policy does worse than the noisy policy of the last 100 training "
        f"episodes (return {policy['return'][0]:.0f} against {training['return']:.0f}; {served:.1f} +- {served_sd:.1f} "
        f"served against {training['served']:.1f})."
    ]
    if rejected > 2 * training["rejected_moves"] + 1:
        lines[0] += (f" Its rejected moves, {rejected:.1f} +- {rejected_sd:.1f} per episode against "
                     f"{training['rejected_moves']:.1f} in training, say where: in some episodes the deterministic "
                     "actor keeps asking for moves out of the area, where the training noise gave it other moves.")
    return [*lines, ""]


def standing(means: dict[str, dict[str, float]], sweep: dict[float, dict], best_speed: float, algo_name: str,
             frontier: str) -> list[str]:
    """Where the learner stands against the best straight line, and where the goal lies on the speed sweep;
    ``frontier`` says where every speed of the sweep is tabulated."""
    line = means["best_line"]

    def gap(ret: float) -> str:
        return f"{100 * (ret - line['return']) / abs(line['return']):+.1f} %"

    def goal(values: dict[str, float], verbs: tuple[str, str]) -> str:
        return verbs[0] if meets_goal(values["served"], values["mean_flight_power_w"]) else verbs[1]

    policy, training = means["policy"], means["training"]
    lines = [
        f"At these weights the best straight line flies at **{best_speed:.1f} m/s** and returns {line['return']:.0f} "
        f"({line['served']:.1f} served at {line['mean_flight_power_w']:.1f} W; {frontier}). "
        f"The final {algo_name} policy returns {policy['return']:.0f} ({gap(policy['return'])}), serving "
        f"{policy['served']:.1f} devices at {policy['mean_flight_power_w']:.1f} W; the noisy policy of the last 100 "
        f"training episodes returned {training['return']:.0f} ({gap(training['return'])}). "
        f"Yu et al.'s trained learner served {YU_TRAINED['served']} at {YU_TRAINED['mean_flight_power_w']:.0f} W.",
    ]
    chosen = means.get("best_checkpoint")
    if chosen is not None:
        lines[0] += (f" The checkpoint that did best in the trainer's validation episodes (seeds {VALIDATION_SEED}+) returns "
                     f"{chosen['return']:.0f} here ({gap(chosen['return'])}), serving {chosen['served']:.1f} at "
                     f"{chosen['mean_flight_power_w']:.1f} W, and {goal(chosen, ('meets', 'misses'))} the goal.")
    lines += [
        "",
        f"Goal (at least {GOAL_SERVED:.0f} served at no more than {GOAL_FLIGHT_POWER_W:.0f} W): the final policy "
        f"{goal(policy, ('meets', 'misses'))} it and the last 100 training episodes {goal(training, ('meet', 'miss'))} it.",
    ]
    reach = [v for v, p in sweep.items() if meets_goal(p["team"]["served"][0], p["team"]["mean_flight_power_w"][0])]
    if not reach:
        lines[-1] += " No straight-line speed meets it."
    elif best_speed in reach:
        lines[-1] += " The best straight line meets it: a return-maximiser is pulled into the goal."
    else:
        returns = [sweep[v]["team"]["return"][0] for v in reach]
        lines[-1] += (f" Straight lines at {', '.join(f'{v:g}' for v in reach)} m/s meet it but return "
                      f"{gap(max(returns))} to {gap(min(returns))} against the best one: a learner that maximises "
                      "this return is pulled away from the goal.")
    return lines


def row(name: str, values: dict[str, float]) -> str:
    cells = [f"{values[k]:.{d}f}" if values.get(k) is not None else "-" for k, _, d in COLUMNS]
    return f"| {name} | " + " | ".join(cells) + " |"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, default=ROOT / "configs" / "paper_static.yaml",
                        help="experiment YAML (default: Yu et al.'s setting, configs/paper_static.yaml)")
    parser.add_argument("--episodes", type=int, default=1600, help="training episodes (default: the paper's 1600)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the training run (default: 0)")
    parser.add_argument("--out", type=Path, default=ROOT / "runs" / "paper-static",
                        help="run directory; a run already there with the same config and seed is resumed")
    parser.add_argument("--report", type=Path, default=ROOT / "docs" / "results" / "paper-run.md",
                        help="Markdown report to write; the PNGs go to docs/img/")
    parser.add_argument("--eval-episodes", type=int, default=30,
                        help="evaluation episodes (seeds 10000+) of each policy and baseline speed")
    parser.add_argument("--frontier", type=Path,
                        help="the speed_frontier.py report of the same config, to link from the report")
    parser.add_argument("--note", default="", help="conditions of the run, printed under Speed (e.g. a shared machine)")
    args = parser.parse_args()

    resume = (args.out / CHECKPOINT).is_file()
    experiment = load_experiment(args.config, episodes=args.episodes, seed=args.seed)
    began = time.perf_counter()
    try:  # a resume refuses a run of another config or seed, and more episodes than asked for
        summary = train(experiment, args.out, resume=resume)
    except ConfigError as exc:
        raise SystemExit(f"error: {exc}") from None
    print(f"trained in {time.perf_counter() - began:.0f} s")

    env, moved = UAVNetworkEnv(experiment.env), experiment.make_env()
    results, trained_episodes, flights = {}, {}, {}
    for which, key in (("latest", "policy"), ("best", "best_checkpoint")):
        if which == "best" and not (args.out / BEST_CHECKPOINT).is_file():
            continue  # a run trained without validation
        _, learner, checkpoint = load_trained(args.out, which)
        flights[key] = FlightRecorder(lambda obs, learner=learner: learner.act(obs, explore=False), moved)
        results[key] = evaluate(moved, flights[key], args.eval_episodes, seed=EVALUATION_SEED)
        trained_episodes[key] = checkpoint["episodes_done"]
    sweep = {p["speed_mps"]: p for p in speed_sweep(env.config, sweep_speeds_mps(env.config), args.eval_episodes, EVALUATION_SEED)}
    for name in ("vmax", "vme", "vmr"):
        results[name] = sweep[baseline_speed_mps(name, env.config)]
    best_speed = max(sweep, key=lambda v: sweep[v]["team"]["return"][0])
    results["best_line"] = sweep[best_speed]
    means = {name: {k: m for k, (m, _) in r["team"].items()} for name, r in results.items()}
    train_means, done = summary["last_episodes_mean"], summary["episodes"]  # the trainer's own last-100 means
    means["training"] = train_means

    IMAGES.mkdir(parents=True, exist_ok=True)
    tag = args.out.name
    pictures = []
    for path in plot_run(args.out, args.out / "plots"):
        target = IMAGES / f"{tag}-{path.name}"
        shutil.copy(path, target)
        pictures.append(target)

    bounds = physical_bounds(experiment.env)
    algo_name = experiment.algorithm.upper()
    config_name = args.config.relative_to(ROOT) if args.config.is_relative_to(ROOT) else args.config
    if args.frontier is not None:
        where = Path(os.path.relpath(args.frontier, args.report.parent)).as_posix()
        frontier = f"[{args.frontier.name}]({where}) tabulates every speed"
    else:
        frontier = f"`python benchmarks/speed_frontier.py --config {config_name}` tabulates every speed"
    lines = [
        f"# Results: {algo_name} on `{config_name}`",
        "",
        f"Written by `benchmarks/reproduce_paper.py` after {done} training episodes"
        + ("" if done >= 1600 else " (**a shortened run: the paper trains 1600**)") + ".",
        f"Weights w = {list(experiment.env.weights)}; {args.eval_episodes} evaluation episodes (seeds {EVALUATION_SEED}+) for the",
        "final policy (no exploration) and the straight-line baselines.",
        "",
        "| | " + " | ".join(label for _, label, _ in COLUMNS) + " |",
        "|---|" + "---|" * len(COLUMNS),
        row(f"{algo_name}, last 100 training episodes", train_means),
        row(f"{algo_name}, final policy", means["policy"]),
        *([row(f"{algo_name}, best validated checkpoint (after {trained_episodes['best_checkpoint']} episodes)",
               means["best_checkpoint"])] if "best_checkpoint" in means else []),
        row(f"P_Vmax ({baseline_speed_mps('vmax', env.config):.1f} m/s)", means["vmax"]),
        row(f"P_V_ME ({baseline_speed_mps('vme', env.config):.1f} m/s)", means["vme"]),
        row(f"V_MR ({baseline_speed_mps('vmr', env.config):.1f} m/s)", means["vmr"]),
        row(f"best straight line ({best_speed:.1f} m/s, of a 0.5-m/s sweep)", means["best_line"]),
        row("Yu et al., trained logs (static devices)", {**YU_TRAINED, "return": None}),
        "",
        f"Bounds: no hover beats {bounds['mean_hover_rate_mbps']:.3f} Mbit/s (straight overhead) and no flight "
        f"averages under {bounds['mean_flight_power_w']:.1f} W (P(V_ME)).",
        "",
        *standing(means, sweep, best_speed, algo_name, frontier),
        "",
        f"How the learner flies, on the steps it begins more than {FlightRecorder.FAR_M:.0f} m from its target "
        f"(the straight line flies at its speed with no heading error; the best one at {best_speed:.1f} m/s):",
        "",
        "| | commanded speed (m/s) | heading error, mean (deg) | median (deg) | steps more than 30 deg off "
        f"| mean error, target within {FlightRecorder.SEAM_DEG:.0f} deg of 180 deg |",
        "|---|---|---|---|---|---|",
        flights["policy"].row(f"{algo_name}, final policy"),
        *([flights["best_checkpoint"].row(f"{algo_name}, best validated checkpoint")] if "best_checkpoint" in flights else []),
        "",
        *exploration_note(results["policy"]["team"], train_means),
        "## Speed",
        "",
        *([args.note, ""] if args.note else []),
        f"- wall-clock time of the training: {summary['wall_s'] / 60:.1f} min",
        f"- {summary['ms_per_update'] or float('nan'):.2f} ms per learning step (critic and actor update, batch "
        f"{experiment.algo.batch_size}, {experiment.train.torch_threads} torch thread(s))",
        f"- {summary['env_steps_per_s']:,.0f} env steps/s inside training; {summary['train_steps_per_s']:,.0f} "
        "training steps/s overall",
        "",
        "## Training curves",
        "",
        *[f"![{p.stem}]({image_link(p, args.report)})" for p in pictures],
        "",
        "```json",
        json.dumps({"summary": summary}, indent=2),
        "```",
    ]
    args.report.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.report}")


if __name__ == "__main__":
    main()
