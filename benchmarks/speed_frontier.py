"""Which operating points the reward favours: straight-line flight at every cruise speed.

    python benchmarks/speed_frontier.py                      # configs/paper_static.yaml, 30 episodes a speed
    python benchmarks/speed_frontier.py --episodes 5 --report /tmp/frontier.md

The UAV's only choices are its speed and heading, and the env picks the targets, so flying straight
at the target at a constant speed v is the natural family of policies: P_V_ME and V_MR are two of
its members. For v = 0.5, 1, ... m/s up to V_max (and V_ME, V_MR) this script runs the straight-line policy on
the same evaluation seeds as ``reproduce_paper.py`` and records each episode's *summed reward
vector*. Any weights w then give each speed's return w . R without running it again, which answers
two questions about the paper run's goal (at least 40 served at no more than 156 W):

- at the config's weights, which speed maximises the return, and does any speed with the same or a
  better return meet the goal?
- as w_ec (the weight of flight power) varies with the others fixed, where does the return-maximising
  speed first meet the goal?

The learners maximise a *discounted* return (gamma of the config's ``algo`` section, 0.9 in the paper),
whose optimum could lie elsewhere; so each speed also gets the discounted return-to-go
sum_k gamma^k w . r_{t+k} averaged over the steps t of its episodes, the value a critic learns. The
trainer bootstraps through the time limit, so a critic's value has no end of episode in it; the
average therefore leaves out the last steps of each episode, where the discount weight of the
steps cut off by the time limit is still 1 % or more. (For N = 1: with more UAVs each UAV's value
would need its own transitions, so the script refuses them.)

It writes a markdown report (default ``docs/results/speed-frontier.md``) and a PNG in ``docs/img/``.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from marl_uav.baselines import RewardTotals, StraightLinePolicy, baseline_speed_mps, evaluate, sweep_speeds_mps
from marl_uav.envs import UAVNetworkEnv
from marl_uav.experiment import load_experiment
from marl_uav.experiment.evaluate import EVALUATION_SEED
from marl_uav.references import GOAL_FLIGHT_POWER_W, GOAL_SERVED, meets_goal
from study import IMAGES, image_link

ROOT = Path(__file__).resolve().parent.parent


class StepRewards(RewardTotals):
    """:class:`~marl_uav.baselines.RewardTotals` that also keeps every step's team reward vector."""

    def __init__(self) -> None:
        super().__init__()
        self.steps: list[list[np.ndarray]] = []

    def reset(self, env: UAVNetworkEnv, infos: dict, episode: int) -> None:
        super().reset(env, infos, episode)
        self.steps.append([])

    def step(self, env: UAVNetworkEnv, infos: dict) -> None:
        super().step(env, infos)
        self.steps[-1].append(sum(info["reward_vector"] for info in infos.values()))

    def discounted(self, gamma: float) -> np.ndarray:
        """The mean return-to-go vector sum_k gamma^k r_{t+k}, (4,), over the steps t at least
        log(0.01) / log(gamma) steps before their episode's end (the time limit cuts off < 1 %)."""
        cut = math.ceil(math.log(0.01) / math.log(gamma))
        to_go = []
        for steps in self.steps:
            g = np.zeros(4)
            for k, r in enumerate(reversed(steps)):
                g = r + gamma * g
                if k >= cut:
                    to_go.append(g)
        return np.mean(to_go, axis=0)


def sweep(env: UAVNetworkEnv, speeds_mps: list[float], episodes: int, gamma: float) -> dict[str, np.ndarray]:
    """Per speed: mean served, mean flight power, the mean summed reward vector (4,) and the mean
    discounted return-to-go vector (4,)."""
    points = []
    for speed in speeds_mps:
        rewards = StepRewards()
        team = evaluate(env, StraightLinePolicy(speed, env.config), episodes, EVALUATION_SEED, rewards)["team"]
        served, power = team["served"][0], team["mean_flight_power_w"][0]
        print(f"  {speed:5.2f} m/s: {served:5.1f} served at {power:6.1f} W")
        points.append((served, power, np.mean(rewards.episodes, axis=0), rewards.discounted(gamma)))
    return {"speed": np.array(speeds_mps), **{key: np.array([p[i] for p in points]) for i, key in
                                              enumerate(("served", "power", "rewards", "discounted"))}}


def best_speed_by_w_ec(rewards: np.ndarray, weights: np.ndarray, w_ec_values: np.ndarray) -> list[int]:
    """For each w_ec (other weights as given), the index of the speed whose reward vector (a row of
    ``rewards``) scores highest."""
    best = []
    for w_ec in w_ec_values:
        w = weights.copy()
        w[2] = w_ec
        best.append(int(np.argmax(rewards @ w)))
    return best


def runs_of(values: np.ndarray, labels: list) -> list[tuple[float, float, object]]:
    """Consecutive values with the same label merged: (first value, last value, label)."""
    merged: list[tuple[float, float, object]] = []
    for value, label in zip(values.tolist(), labels):
        if merged and merged[-1][2] == label:
            merged[-1] = (merged[-1][0], value, label)
        else:
            merged.append((value, value, label))
    return merged


def plot(points: dict[str, np.ndarray], returns: np.ndarray, marked: dict[str, float], path: Path) -> None:
    """Return against speed (goal speeds shaded) and served against flight power (goal box marked)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    goal = meets_goal(points["served"], points["power"])
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2))
    left.plot(points["speed"], returns, "o-", ms=4, color="tab:blue")
    best = int(np.argmax(returns))
    left.plot(points["speed"][best], returns[best], "*", ms=14, color="tab:orange", label="highest return")
    for i in np.flatnonzero(goal):
        left.axvspan(points["speed"][i] - 0.25, points["speed"][i] + 0.25, color="red", alpha=0.12, lw=0)
    left.axvspan(np.nan, np.nan, color="red", alpha=0.12, label="meets the goal")
    for name, speed in marked.items():
        left.axvline(speed, color="grey", ls=":", lw=1)
        left.annotate(name, (speed, 0.02), xycoords=("data", "axes fraction"), rotation=90, fontsize=8, color="grey")
    left.set(xlabel="cruise speed (m/s)", ylabel="mean return w . r", title="Return of straight-line flight")
    left.legend(loc="upper left", fontsize=8)
    sc = right.scatter(points["power"], points["served"], c=points["speed"], cmap="viridis", s=28,
                       edgecolors=np.where(goal, "red", "none"), linewidths=1.5)
    right.plot(points["power"][best], points["served"][best], "*", ms=14, color="tab:orange")
    right.axhline(GOAL_SERVED, color="red", ls="--", lw=1)
    right.axvline(GOAL_FLIGHT_POWER_W, color="red", ls="--", lw=1)
    right.annotate(f"goal: >= {GOAL_SERVED:.0f} served at <= {GOAL_FLIGHT_POWER_W:.0f} W", (0.02, 0.97),
                   xycoords="axes fraction", color="red", fontsize=8, va="top")
    right.set(xlabel="mean flight power (W)", ylabel="served devices", title="Served against flight power")
    fig.colorbar(sc, ax=right, label="cruise speed (m/s)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, default=ROOT / "configs" / "paper_static.yaml")
    parser.add_argument("--episodes", type=int, default=30, help="evaluation episodes per speed")
    parser.add_argument("--report", type=Path, default=ROOT / "docs" / "results" / "speed-frontier.md")
    args = parser.parse_args()
    if args.episodes < 1:
        parser.error(f"--episodes {args.episodes}: must be >= 1")

    experiment = load_experiment(args.config)
    config, gamma = experiment.env, experiment.algo.gamma
    if config.num_uavs != 1:
        parser.error(f"{args.config} has num_uavs = {config.num_uavs}: the discounted values are for one UAV")
    env = UAVNetworkEnv(config)
    marked = {name.upper(): baseline_speed_mps(name, config) for name in ("vme", "vmr")}
    speeds = sweep_speeds_mps(config)
    print(f"{len(speeds)} speeds x {args.episodes} episodes on {args.config}")
    points = sweep(env, speeds, args.episodes, gamma)

    weights = np.array(config.weights, dtype=float)
    returns = points["rewards"] @ weights
    goal = meets_goal(points["served"], points["power"])
    best = int(np.argmax(returns))
    values = points["discounted"] @ weights
    best_value = int(np.argmax(values))
    w_ec_values = np.round(np.arange(0.0, 10.01, 0.25), 2)
    best_by_w_ec = best_speed_by_w_ec(points["rewards"], weights, w_ec_values)
    best_value_by_w_ec = best_speed_by_w_ec(points["discounted"], weights, w_ec_values)

    IMAGES.mkdir(parents=True, exist_ok=True)
    picture = IMAGES / f"{args.report.stem}.png"
    plot(points, returns, marked, picture)

    shown = args.config.relative_to(ROOT) if args.config.is_relative_to(ROOT) else args.config
    names = {v: k for k, v in marked.items()}
    lines = [
        f"# Which operating point the reward favours (`{shown}`)",
        "",
        "Written by `benchmarks/speed_frontier.py`: the straight-line policy (fly at the target, stop on it) at",
        f"each cruise speed, {args.episodes} episodes each on the evaluation seeds {EVALUATION_SEED}+ of",
        f"`reproduce_paper.py`. Weights w = {weights.tolist()}. Rows that meet the paper run's goal (at least",
        f"{GOAL_SERVED:.0f} served at no more than {GOAL_FLIGHT_POWER_W:.0f} W) are marked.",
        "",
        f"The last two columns are the discounted return-to-go (gamma = {gamma:g}, the learner's objective)",
        "averaged over the steps of the episodes (all but the last few, which the time limit cuts short),",
        "and its gap to the best speed's.",
        "",
        "| speed (m/s) | served | flight power (W) | return (w . r) | vs best | goal | discounted value | vs best |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for i, speed in enumerate(points["speed"]):
        label = f"{speed:.1f}" + (f" ({names[speed]})" if speed in names else "")
        gap = 100 * (returns[i] - returns[best]) / abs(returns[best])
        value_gap = 100 * (values[i] - values[best_value]) / abs(values[best_value])
        lines.append(f"| {label} | {points['served'][i]:.1f} | {points['power'][i]:.1f} | {returns[i]:.0f} | "
                     f"{gap:+.1f} % | {'yes' if goal[i] else ''} | {values[i]:.1f} | {value_gap:+.1f} % |")
    lines += ["", f"![speed frontier]({image_link(picture, args.report)})", ""]

    best_goal = int(np.flatnonzero(goal)[np.argmax(returns[goal])]) if goal.any() else None
    lines.append(
        f"At w = {weights.tolist()} the return is highest at **{points['speed'][best]:.1f} m/s**: "
        f"{points['served'][best]:.1f} served at {points['power'][best]:.1f} W."
    )
    near_best = points["speed"][values >= values[best_value] - 0.02 * abs(values[best_value])]
    lines.append(
        f"The discounted value (gamma = {gamma:g}) is highest at {points['speed'][best_value]:.1f} m/s; the speeds "
        f"within 2 % of that are {', '.join(f'{v:.1f}' for v in near_best)} m/s."
    )
    if best_goal is None:
        lines.append("No straight-line speed meets the goal.")
    else:
        gap = 100 * (returns[best_goal] - returns[best]) / abs(returns[best])
        lines.append(
            f"The best speed that meets the goal, {points['speed'][best_goal]:.1f} m/s "
            f"({points['served'][best_goal]:.1f} served at {points['power'][best_goal]:.1f} W), returns "
            f"{gap:+.1f} % against it: "
            + ("a learner that maximises this return has no reason to go there." if gap < 0 else
               "the return-maximiser meets the goal.")
        )
    lines += ["", "As w_ec varies (w_dc, w_eh and w_aux as above), the return-maximising speed:", "",
              "| w_ec | best speed (m/s) | served | flight power (W) | goal | best speed by discounted value (m/s) |",
              "|---|---|---|---|---|---|"]
    for low, high, (i, j) in runs_of(w_ec_values, list(zip(best_by_w_ec, best_value_by_w_ec))):
        span = f"{low:g}" if low == high else f"{low:g} to {high:g}"
        lines.append(f"| {span} | {points['speed'][i]:.1f} | {points['served'][i]:.1f} | {points['power'][i]:.1f} | "
                     f"{'yes' if goal[i] else ''} | {points['speed'][j]:.1f} |")
    args.report.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.report} and {picture}")


if __name__ == "__main__":
    main()
