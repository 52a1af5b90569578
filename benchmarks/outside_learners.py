"""An off-the-shelf multi-agent learner (BenchMARL) trained on the 3-UAV env through its moves wrapper, beside the line.

What it does
    Builds ``Moves(UAVNetworkEnv("configs/multi_uav_static.yaml"), MovesConfig(frame="target",
    heading_limit_deg=0.0, fit_slots=True, stay_in_area=True))`` (N = 3 UAVs, static devices; each UAV's action
    is Box([0], [1]): its speed as a fraction of V_max = 20 m/s, flown straight at its target), wraps it in
    TorchRL's ``PettingZooWrapper`` as a BenchMARL task (:class:`UAVMovesTask`), trains BenchMARL's ``--algo``
    (MASAC by default) for ``--minutes`` of wall clock, then plays its deterministic policy (the actor's mode, no
    noise) on 10 evaluation episodes (seeds 10000..10009, ``--eval-seed``) and on 10 validation episodes (seeds
    20000..20009) and prints, per set, beside the straight line (``marl_uav.baselines.StraightLinePolicy`` on the
    raw env) at 10 m/s (the action box's centre) and at its best speed of 12, 12.5, 13, 13.5, 14 m/s (chosen by
    team return on the validation episodes, never on the evaluation ones):

    - ``speed``: the mean speed (m/s) of the moves flown on steps on which the UAV was free (``infos[a]["move"][0]
      * 20``: under ``fit_slots`` the middle of the speeds that fly the same whole-slot leg; the line's is its
      commanded speed, capped to stop on the target), and ``speed_far``: the same on steps begun more than 20 m
      from the target (``marl_uav.experiment.evaluate.FlightRecorder``: the speed the env is handed, which under
      ``fit_slots`` is the lower edge of that range);
    - ``still``: the share of free UAV-steps flown at under 0.5 m/s (hovering in place);
    - the team's ``return``, ``served`` devices and ``mean_flight_power_w`` (``env.episode_summary()["team"]``).

    It appends one JSON record per run (config, settings, budget, frames, figures) to
    ``benchmarks/results/outside_learners/runs.json`` and leaves BenchMARL's own files and ``policy.pt`` (the
    actor's state dict) in ``--out``.

How to run it (BenchMARL 1.5.2 pins torchrl < 0.12, so it has its own venv; torch first, from PyPI, the CPU build)
    python3 -m venv ~/venvs/benchmarl
    echo "torch==2.13.0" > ~/venvs/constraints-benchmarl.txt   # else torchvision pulls a CUDA torch 2.14
    ~/venvs/benchmarl/bin/pip install -c ~/venvs/constraints-benchmarl.txt torch==2.13.0
    ~/venvs/benchmarl/bin/pip install -c ~/venvs/constraints-benchmarl.txt benchmarl==1.5.2
    ~/venvs/benchmarl/bin/pip install -c ~/venvs/constraints-benchmarl.txt -e .
    nice -n 5 ~/venvs/benchmarl/bin/python benchmarks/outside_learners.py --algo masac --minutes 13 --seed 0 \\
        --out ~/outside_runs/masac_s0

The settings (changed from BenchMARL's yaml defaults) and why
    - task: the speed-only moves above (the setting our own tuned learner uses). With the raw action (speed and
      world-frame yaw) BenchMARL's defaults hovered in place or barely moved.
    - ``RewardScaling(loc=0, scale=1e-3)`` on ("uav", "reward"): the env's rewards are about -650 per UAV-step
      (flight power x 5); scaled, a step is about -0.65 and the Q-values about -65 at gamma 0.99, which a critic
      at lr 3e-4 can fit.
    - ``lr = 3e-4`` (default 5e-5): the usual SAC/DDPG rate; at 5e-5 a 13-minute budget is too short.
    - exploration sigma 0.1 -> 0.01 for MADDPG/IDDPG (``exploration_eps_init``; default 0.8, huge on a [0, 1] box).
    - ``max_n_frames`` large and a wall-clock stop (``--minutes``) after the iteration that crosses it;
      600 steps an episode (the env truncates at T = 600 s), 10 serial envs, 6000 frames a batch (one episode
      per env), 1000 optimizer steps of 128 a batch (the defaults).
    - evaluation, loggers, checkpoints and rendering off (we evaluate on our own seeds); torch threads 1.
    The action box stays [0, 1]: BenchMARL's TanhNormal / TanhDelta take the box's bounds from the spec.

What it reached (MASAC, these settings, 12 min each on a shared 2-core CPU, seeds 0-4; runs.json, tag
"final: masac A"; ``--summarize "final: masac A"`` prints the table and bootstrap intervals)
    Evaluation episodes 10000..10009: mean speed flown 17.1 m/s [16.3, 18.0] (95 % bootstrap over seeds), never
    still, 124 served [117, 132], team return -1.005e6 [-1.030e6, -0.982e6]; the line at 10 m/s: -1.025e6, 78.9
    served; at 13.5 m/s (best on validation): -0.983e6, 104.9 served. Its speed keeps rising with training:
    the runs that got 54k frames (the CPU was shared) fly 15.9-16.5 m/s and tie the 13.5 m/s line
    (-0.979e6 to -0.986e6), the two that got 96k fly 18.2-18.5 m/s and fall below the 10 m/s line (-1.03e6 to
    -1.05e6: 151-154 W of flight power against the line's 132 W).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
ENV_CONFIG = REPO / "configs" / "multi_uav_static.yaml"
MOVES = {"frame": "target", "heading_limit_deg": 0.0, "fit_slots": True, "stay_in_area": True}
EVAL_SEED = 10_000  # marl_uav.experiment.evaluate.EVALUATION_SEED
VALIDATION_SEED = 20_000  # marl_uav.experiment.train.VALIDATION_SEED
EPISODES = 10
LINE_SPEEDS = (12.0, 12.5, 13.0, 13.5, 14.0)
CENTRE_MPS = 10.0
STILL_MPS = 0.5
RESULTS = REPO / "benchmarks" / "results" / "outside_learners" / "runs.json"
GROUP = "uav"


def make_env(raw: bool = False):
    """The wrapped env (or with ``raw`` the env itself, which the straight line flies)."""
    from marl_uav.config import load_env_config
    from marl_uav.envs import Moves, MovesConfig, UAVNetworkEnv

    env = UAVNetworkEnv(load_env_config(str(ENV_CONFIG)))
    return env if raw else Moves(env, MovesConfig(**MOVES))


# ------------------------------------------------------------------ measuring a policy on fixed episodes
def measure(env, policy, seed: int, episodes: int = EPISODES, speed_of=None) -> dict:
    """Play ``policy`` (observations -> actions) on episodes seed, seed+1, ...; the team's metrics and the speeds.

    ``speed_of(info, action)`` is the speed fraction a free UAV flew on a step (default: the wrapper's move)."""
    from marl_uav.experiment.evaluate import FlightRecorder

    speed_of = speed_of or (lambda info, action: float(info["move"][0]))
    vmax = env.unwrapped.config.max_speed_mps
    recorder = FlightRecorder(policy, env)
    speeds, commanded, returns, served, power = [], [], [], [], []
    for k in range(episodes):
        obs, infos = env.reset(seed=seed + k)
        busy = {a: bool(infos[a]["busy"]) for a in env.agents}
        while env.agents:
            actions = recorder(obs)
            obs, _, _, _, infos = env.step(actions)
            for a, info in infos.items():
                if not busy.get(a, False):
                    speeds.append(speed_of(info, actions[a]) * vmax)
                    commanded.append(float(actions[a][0]) * vmax)
                busy[a] = bool(info["busy"])
        team = env.unwrapped.episode_summary()["team"]
        returns.append(team["return"])
        served.append(team["served"])
        power.append(team["mean_flight_power_w"])
    speeds = np.asarray(speeds)
    far = np.asarray(recorder.speeds_mps)
    return {"episodes": episodes, "first_seed": seed, "speed_mps": float(speeds.mean()),
            "action_speed_mps": float(np.mean(commanded)),
            "speed_far_mps": float(far.mean()) if len(far) else float("nan"),
            "still_share": float((speeds < STILL_MPS).mean()), "return": float(np.mean(returns)),
            "return_std": float(np.std(returns)), "served": float(np.mean(served)),
            "mean_flight_power_w": float(np.mean(power))}


def line_figures(seed: int) -> dict:
    """The straight line at 10 m/s and at its best listed speed (chosen on the validation seeds) on ``seed``+."""
    from marl_uav.baselines import StraightLinePolicy

    env = make_env(raw=True)
    cfg = env.config
    commanded = lambda info, action: float(action[0])  # the raw env's action: speed fraction, capped at the target
    validation = {v: measure(env, StraightLinePolicy(v, cfg), VALIDATION_SEED, speed_of=commanded)["return"]
                  for v in LINE_SPEEDS}
    best = max(validation, key=validation.get)
    return {"best_speed_mps": best, "validation_returns": {str(v): r for v, r in validation.items()},
            f"line_{CENTRE_MPS:g}": measure(env, StraightLinePolicy(CENTRE_MPS, cfg), seed, speed_of=commanded),
            f"line_{best:g}": measure(env, StraightLinePolicy(best, cfg), seed, speed_of=commanded)}


# ------------------------------------------------------------------ BenchMARL
try:  # the module's measuring half runs without BenchMARL
    from benchmarl.environments.pettingzoo.common import PettingZooClass
    from benchmarl.experiment.callback import Callback
except ImportError:  # pragma: no cover
    PettingZooClass = Callback = object


class UAVMovesTask(PettingZooClass):
    """configs/multi_uav_static.yaml through the speed-only moves, as a BenchMARL task; PettingZooClass's specs
    (each group's "observation" only, the env's global state as "state", no action mask), no infos, and the
    reward scaled (config ``reward_loc``, ``reward_scale``)."""

    def get_env_fun(self, num_envs, continuous_actions, seed, device):
        from torchrl.envs import PettingZooWrapper

        return lambda: PettingZooWrapper(make_env(), return_state=True, use_mask=False, seed=seed, device=device)

    def supports_continuous_actions(self):
        return True

    def supports_discrete_actions(self):
        return False

    def has_state(self):
        return True

    def has_render(self, env):
        return False

    def max_steps(self, env):
        return 700  # the env truncates itself at T = 600 s (at most 600 steps)

    def info_spec(self, env):
        return None

    def get_env_transforms(self, env):
        from torchrl.envs import RewardScaling

        return [RewardScaling(loc=self.config["reward_loc"], scale=self.config["reward_scale"],
                              in_keys=[(GROUP, "reward")])]

    @staticmethod
    def env_name():
        return "marl_uav"


class StopTraining(Exception):
    """Raised by :class:`Progress` once the wall-clock budget is spent (after a whole iteration)."""


class Progress(Callback):
    """Prints each iteration's frames, mean episode return (scaled), action speeds and losses; stops on time."""

    def __init__(self, budget_s: float, log_path: Path):
        super().__init__()
        self.budget_s, self.log_path = budget_s, log_path
        self.start = time.time()
        self.rows = []
        self._batch = {}

    def __getstate__(self):  # BenchMARL pickles its callbacks; the experiment is not needed there
        return {k: v for k, v in self.__dict__.items() if k != "experiment"}

    def on_batch_collected(self, batch):
        action = batch.get((GROUP, "action")).float()
        done = batch.get(("next", "done")).squeeze(-1)
        ep = batch.get(("next", GROUP, "episode_reward")).mean(-2).squeeze(-1)[done]
        self._batch = {"action_speed_mps": 20.0 * action.mean().item(),
                       "action_speed_sd_mps": 20.0 * action.std().item(),
                       "still_share": (action * 20.0 < STILL_MPS).float().mean().item(),
                       "episode_return_scaled": ep.mean().item() if ep.numel() else float("nan")}

    def on_train_end(self, training_td, group):
        exp = self.experiment
        losses = {k: training_td.get(k).mean().item() for k in training_td.keys() if k.startswith("loss")}
        if "alpha" in training_td.keys():
            losses["alpha"] = training_td.get("alpha").mean().item()
        row = {"iter": exp.n_iters_performed + 1, "frames": exp.total_frames,
               "elapsed_s": round(time.time() - self.start, 1), **self._batch, **losses}
        self.rows.append(row)
        print(json.dumps({k: (round(v, 4) if isinstance(v, float) else v) for k, v in row.items()}), flush=True)
        with open(self.log_path, "a") as f:
            f.write(json.dumps(row) + "\n")
        if time.time() - self.start > self.budget_s:
            raise StopTraining


def build_experiment(args, out: Path, progress):
    from benchmarl.algorithms import IddpgConfig, MaddpgConfig, MappoConfig, MasacConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig

    algorithm = {"masac": MasacConfig, "maddpg": MaddpgConfig, "iddpg": IddpgConfig,
                 "mappo": MappoConfig}[args.algo].get_from_yaml()
    for key, value in args.algo_set:
        setattr(algorithm, key, type(getattr(algorithm, key))(value) if getattr(algorithm, key) is not None
                else float(value))
    config = ExperimentConfig.get_from_yaml()
    config.sampling_device = config.train_device = config.buffer_device = "cpu"
    config.lr = args.lr
    config.gamma = args.gamma
    config.max_n_frames = 100_000_000  # the wall clock stops it (Progress)
    config.off_policy_collected_frames_per_batch = args.frames_per_batch
    config.off_policy_n_envs_per_worker = args.n_envs
    config.off_policy_n_optimizer_steps = args.optimizer_steps
    config.off_policy_train_batch_size = args.batch_size
    config.off_policy_init_random_frames = args.init_random_frames
    config.on_policy_collected_frames_per_batch = args.frames_per_batch
    config.on_policy_n_envs_per_worker = args.n_envs
    config.exploration_eps_init = args.sigma_init
    config.exploration_eps_end = args.sigma_end
    config.exploration_anneal_frames = args.anneal_frames
    config.evaluation = False
    config.render = False
    config.loggers = []
    config.create_json = False
    config.checkpoint_interval = 0
    config.checkpoint_at_end = False
    config.save_folder = str(out)
    task = UAVMovesTask("multi_uav_static_moves", {"reward_scale": args.reward_scale, "reward_loc": args.reward_loc})
    experiment = Experiment(task=task, algorithm_config=algorithm, model_config=MlpConfig.get_from_yaml(),
                            seed=args.seed, config=config, callbacks=[progress])
    settings = {"algorithm": {k: v for k, v in vars(algorithm).items()},
                "experiment": {k: getattr(config, k) for k in (
                    "lr", "gamma", "off_policy_collected_frames_per_batch", "off_policy_n_envs_per_worker",
                    "off_policy_n_optimizer_steps", "off_policy_train_batch_size", "off_policy_memory_size",
                    "off_policy_init_random_frames", "on_policy_collected_frames_per_batch",
                    "on_policy_n_minibatch_iters", "on_policy_minibatch_size", "exploration_eps_init",
                    "exploration_eps_end", "exploration_anneal_frames", "share_policy_params", "polyak_tau",
                    "clip_grad_val")},
                "model": vars(MlpConfig.get_from_yaml()) | {"layer_class": "Linear", "activation_class": "Tanh"},
                "task": {"env_config": str(ENV_CONFIG.relative_to(REPO)), "moves": MOVES,
                         "reward_scaling": {"loc": args.reward_loc, "scale": args.reward_scale}}}
    return experiment, json.loads(json.dumps(settings, default=str))


def policy_fn(experiment):
    """The experiment's policy, deterministic (no noise; the TanhNormal's mode), as observations -> actions."""
    import torch
    from tensordict import TensorDict
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    policy = experiment.policy
    agents = experiment.group_map[GROUP]

    def act(observations):
        obs = torch.as_tensor(np.stack([observations[a] for a in agents]), dtype=torch.float32)
        td = TensorDict({GROUP: TensorDict({"observation": obs}, batch_size=[len(agents)])}, batch_size=[])
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            action = policy(td).get((GROUP, "action")).numpy()
        return {a: action[i].astype(np.float32) for i, a in enumerate(agents) if a in observations}

    return act


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algo", choices=["masac", "maddpg", "iddpg", "mappo"], default="masac")
    parser.add_argument("--minutes", type=float, default=13.0, help="wall-clock budget of the training")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None, help="run folder (default ~/outside_runs/ALGO_sSEED)")
    parser.add_argument("--lr", type=float, default=3e-4)
    parser.add_argument("--gamma", type=float, default=0.99)
    parser.add_argument("--reward-scale", type=float, default=1e-3)
    parser.add_argument("--reward-loc", type=float, default=0.0)
    parser.add_argument("--frames-per-batch", type=int, default=6000)
    parser.add_argument("--n-envs", type=int, default=10)
    parser.add_argument("--optimizer-steps", type=int, default=1000)
    parser.add_argument("--batch-size", type=int, default=128)
    parser.add_argument("--init-random-frames", type=int, default=0)
    parser.add_argument("--sigma-init", type=float, default=0.1, help="DDPG exploration noise (BenchMARL: 0.8)")
    parser.add_argument("--sigma-end", type=float, default=0.01)
    parser.add_argument("--anneal-frames", type=int, default=200_000)
    parser.add_argument("--algo-set", nargs=2, action="append", default=[], metavar=("FIELD", "VALUE"),
                        help="set a field of the algorithm's config, e.g. --algo-set alpha_init 0.1")
    parser.add_argument("--eval-seed", type=int, default=EVAL_SEED, help="first evaluation episode's seed")
    parser.add_argument("--no-eval-set", action="store_true",
                        help="measure on the validation episodes only (choosing settings: never look at 10000+)")
    parser.add_argument("--tag", default="", help="a label for the record (e.g. 'variant A', 'final')")
    parser.add_argument("--no-record", action="store_true")
    parser.add_argument("--summarize", metavar="TAG", help="print the records tagged TAG, their mean and IQM over "
                        "seeds with 95 %% bootstrap intervals, beside the lines; train nothing")
    args = parser.parse_args()
    if args.summarize:
        for set_name in ("validation", "evaluation"):
            summarize(args.summarize, set_name)
        return

    import torch

    torch.set_num_threads(1)
    out = (args.out or Path.home() / "outside_runs" / f"{args.algo}_s{args.seed}").expanduser()
    out.mkdir(parents=True, exist_ok=True)
    progress = Progress(args.minutes * 60.0, out / "progress.jsonl")
    env_source = source_hash()
    t0 = time.time()
    experiment, settings = build_experiment(args, out, progress)
    from benchmarl.utils import seed_everything

    seed_everything(args.seed)
    try:
        experiment._collection_loop()  # Experiment.run() without its "failed" message on our stop
    except StopTraining:
        pass
    finally:
        experiment.close()
    train_s = time.time() - t0
    torch.save(experiment.policy.state_dict(), out / "policy.pt")
    print(f"trained {experiment.total_frames} frames in {train_s / 60:.1f} min ({len(progress.rows)} "
          "iterations); measuring", flush=True)

    act = policy_fn(experiment)
    sets = {"validation": VALIDATION_SEED} if args.no_eval_set else {"validation": VALIDATION_SEED,
                                                                      "evaluation": args.eval_seed}
    figures = {}
    for name, seed in sets.items():
        figures[name] = {"learner": measure(make_env(), act, seed), **line_figures(seed)}
    keys = ("speed_mps", "action_speed_mps", "speed_far_mps", "still_share", "return", "served", "mean_flight_power_w")
    for name, fig in figures.items():
        print(f"\n{name} episodes (seeds {sets[name]}..{sets[name] + EPISODES - 1}); line's best speed "
              f"{fig['best_speed_mps']:g} m/s (chosen on validation seeds)")
        cols = [c for c in fig if c not in ("best_speed_mps", "validation_returns")]
        print(f"{'':<22}" + "".join(f"{c:>16}" for c in cols))
        for key in keys:
            print(f"{key:<22}" + "".join(f"{fig[c][key]:>16.3f}" for c in cols))
    record = {"time": datetime.now(timezone.utc).isoformat(timespec="seconds"), "tag": args.tag,
              "learner": f"benchmarl {args.algo}", "seed": args.seed, "budget_minutes": args.minutes,
              "train_wall_s": round(train_s, 1), "frames": int(experiment.total_frames),
              "iterations": len(progress.rows), "run_dir": str(out), "settings": settings,
              "figures": figures, "last_progress": progress.rows[-1] if progress.rows else None,
              "versions": versions(), "marl_uav_sha256": env_source, "argv": sys.argv[1:]}
    if not args.no_record:
        import fcntl

        RESULTS.parent.mkdir(parents=True, exist_ok=True)
        with open(Path(tempfile.gettempdir()) / "outside_learners_runs.lock", "w") as lock:  # two runs may end together
            fcntl.flock(lock, fcntl.LOCK_EX)
            runs = json.loads(RESULTS.read_text()) if RESULTS.exists() else []
            runs.append(record)
            RESULTS.write_text(json.dumps(runs, indent=1) + "\n")
        print(f"\nrecorded in {RESULTS}")
    (out / "record.json").write_text(json.dumps(record, indent=1) + "\n")


def summarize(tag: str, set_name: str = "evaluation") -> None:
    """Per-seed figures of the records tagged ``tag`` and their mean and IQM with 95 % bootstrap intervals over
    seeds (10,000 resamples of the seeds, percentile), beside the lines' figures on the same episodes."""
    from scipy.stats import trim_mean

    runs = [r for r in json.loads(RESULTS.read_text()) if r["tag"] == tag and set_name in r["figures"]]
    if not runs:
        raise SystemExit(f"no records tagged {tag!r} with {set_name} figures in {RESULTS}")
    keys = ("speed_mps", "action_speed_mps", "speed_far_mps", "still_share", "return", "served",
            "mean_flight_power_w")
    print(f"{tag}: {len(runs)} seeds, {set_name} episodes")
    print(f"{'seed':<6}{'frames':>9}{'min':>6}" + "".join(f"{k:>20}" for k in keys))
    for r in runs:
        f = r["figures"][set_name]["learner"]
        print(f"{r['seed']:<6}{r['frames']:>9}{r['train_wall_s'] / 60:>6.1f}" + "".join(f"{f[k]:>20.3f}" for k in keys))
    rng = np.random.default_rng(0)
    summary = {}
    for k in keys:
        x = np.array([r["figures"][set_name]["learner"][k] for r in runs])
        boot = x[rng.integers(0, len(x), size=(10_000, len(x)))]
        means, iqms = boot.mean(axis=1), trim_mean(boot, 0.25, axis=1)
        summary[k] = {"mean": float(x.mean()), "mean_ci95": np.percentile(means, [2.5, 97.5]).tolist(),
                      "iqm": float(trim_mean(x, 0.25)), "iqm_ci95": np.percentile(iqms, [2.5, 97.5]).tolist()}
        s = summary[k]
        print(f"{k:<22} mean {s['mean']:.3f} [{s['mean_ci95'][0]:.3f}, {s['mean_ci95'][1]:.3f}]   "
              f"IQM {s['iqm']:.3f} [{s['iqm_ci95'][0]:.3f}, {s['iqm_ci95'][1]:.3f}]")
    lines = {c: v for c, v in runs[0]["figures"][set_name].items() if c.startswith("line_")}
    for c, v in lines.items():
        print(f"{c:<22}" + "  ".join(f"{k} {v[k]:.3f}" for k in keys))
    out = RESULTS.parent / f"summary_{tag.replace(' ', '_').replace(':', '')}_{set_name}.json"
    out.write_text(json.dumps({"tag": tag, "set": set_name, "seeds": [r["seed"] for r in runs],
                               "frames": [r["frames"] for r in runs], "learner": summary, "lines": lines},
                              indent=1) + "\n")
    print(f"written {out}")


def versions() -> dict:
    from importlib.metadata import version

    return {p: version(p) for p in ("torch", "torchrl", "tensordict", "benchmarl", "pettingzoo")}


def source_hash() -> str:
    """sha256 of marl_uav's .py files (sorted by path, concatenated), as this run imported them: the env's code."""
    import hashlib

    files = sorted((REPO / "marl_uav").rglob("*.py"), key=lambda p: str(p.relative_to(REPO)))
    return hashlib.sha256(b"".join(p.read_bytes() for p in files)).hexdigest()


if __name__ == "__main__":
    main()
