"""Issue 18, point 3: morl-baselines' CAPQL, a preference-conditioned peer, on the N = 1 system.

    python benchmarks/pareto_capql.py --seed 1 --out ~/sweeps/pareto_capql     # one seed, about an hour
    python benchmarks/pareto_capql.py --seeds 1 2 3 --out ~/sweeps/pareto_capql
    python benchmarks/pareto_capql.py --seeds 1 2 3 --moves target --out ~/sweeps/pareto_capql
    python benchmarks/pareto_capql.py --seeds 1 --moves target --weights simplex --out ~/sweeps/pareto_capql

CAPQL (Lu et al., ICLR 2023: SAC with actor and critics conditioned on the weight, a vector critic)
learns ``configs/paper_static.yaml`` through :class:`~marl_uav.envs.mo_gymnasium.MOUAVNetworkEnv`,
whose reward vector folds the shaping into each objective so that CAPQL's lambda . reward is our
``weights_of(lambda, w) . r`` (the objective our conditioned learner is scored on at lambda) times
0.001 (the tuned learner's reward_scale). It gets the conditioned learner's budget in env steps
(``--steps``: its 900 episodes of about 575 steps) and the same evaluation: its deterministic policy at
every preference of ``simplex_grid(6)`` on the 30 evaluation episodes (seeds 10000+), kept in
``benchmarks/results/pareto/capql/seed=S.json`` for ``benchmarks/pareto.py`` (one file a seed, so that seeds may
run side by side, one process each). CAPQL's hyperparameters are its
own defaults but for the discount, the tuned learner's 0.95 (a property of the problem more than of the
learner). CAPQL draws its weights per step, near the simplex's centre (within 22.5 deg of (1, 1, 1)),
from torch's and Python's global generators, which this script seeds from ``--seed``. CAPQL's trainer
has no resume: the script trains in chunks of 5 % of the steps and saves the agent (with its replay)
and every generator's state after each, and a run started again continues from the last save. Each
call of CAPQL's trainer starts a new episode, so 19 of its ~900 episodes end early. Its cost is counted in the
training process's CPU minutes (one torch thread: one core), so that a run niced beside others, filling
their gaps, is charged what it would take alone, as a sweep trial's wall-clock minutes on a core of its
own; the wall-clock minutes are kept beside. Needs the ``peers`` extra (morl-baselines).

``--moves``: what CAPQL's action is. ``env`` (default): the env's own, speed and yaw fractions, the yaw in the
world's frame. ``target``: the speed fraction alone, through the env's moves wrapper with issue 15's tuned
learner's moves (``configs/learners/tuned.yaml``'s ``moves``: ``frame: target``, ``heading_limit_deg: 0``,
``fit_slots``, ``stay_in_area``; :data:`TARGET_MOVES`): straight at the target, at the least speed that arrives on
the same slot, never out of the area. A peer scored against our learner without them has to learn navigation from
a raw yaw (on the env's own actions CAPQL's seed 1 serves no device at any preference). Its records go to
``benchmarks/results/pareto/capql_target/``, its runs to ``OUT/seed=S,moves=target``.

``--weights``: where CAPQL draws its training weights. ``cone`` (default): as published, within 22.5 deg of the
centre, where only 7 of the 28 evaluation preferences lie. ``simplex``: a check of whether that cone is why CAPQL
flies one policy at every preference: the symmetric Dirichlet(1), uniform on the whole simplex, as our conditioned
learner draws (:class:`SimplexWeights`, put in the place of CAPQL's sampler for the run). Its records go to
``capql_target_simplex/`` (``capql_simplex/`` on the env's actions), its runs to ``OUT/seed=S,moves=M,weights=simplex``.
"""

from __future__ import annotations

import argparse
import json
import random
import sys
import time
from contextlib import nullcontext
from pathlib import Path
from unittest import mock

import gymnasium
import numpy as np
import torch

from marl_uav.config import load_env_config
from marl_uav.envs.mo_gymnasium import MOUAVNetworkEnv
from marl_uav.experiment import load_experiment
from marl_uav.multi_objective.preference import sample_preferences
from study import CAPQL_STEPS, front  # benchmarks/study.py: the same evaluation at every preference as pareto.py's

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / "configs" / "paper_static.yaml"
RESULTS = ROOT / "benchmarks" / "results" / "pareto"
MOVES = {"env": "capql", "target": "capql_target"}  # --moves: its records' folder under RESULTS
WEIGHTS = ("cone", "simplex")  # --weights: CAPQL's own sampler, or SimplexWeights in its place
STEPS = CAPQL_STEPS  # the conditioned learner's budget: 900 episodes of about 575 steps
GAMMA = 0.95
SCALE = 0.001
CHUNKS = 20
CONCENTRATION = 1.0  # --weights simplex: the Dirichlet's, the conditioned learner's default preference_concentration


#: ``--moves target``: the moves of the tuned learner's preset, which CAPQL's speed-only action goes through.
TARGET_MOVES = load_experiment(ROOT / "configs" / "paper_static_tuned.yaml").moves


class SimplexWeights:
    """``--weights simplex``: CAPQL's weight sampler (the interface of its WeightSamplerAngle's ``sample``) drawing
    as our conditioned learner does (:func:`~marl_uav.multi_objective.preference.sample_preferences` at its default
    concentration, 1: uniform on the whole simplex), in place of the cone around the centre. ``rng`` outlives the
    sampler CAPQL builds at each call of its trainer, and its state is saved with the run's other generators."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def sample(self, n_sample: int) -> torch.Tensor:
        return torch.from_numpy(sample_preferences(self.rng, CONCENTRATION, size=n_sample)).float()


def records_folder(moves: str, weights: str) -> str:
    """The folder under RESULTS of a run's records: capql[_target][_simplex]."""
    return MOVES[moves] + ("_simplex" if weights == "simplex" else "")


def run_name(seed: int, moves: str, weights: str) -> str:
    """A run's folder under --out: seed=S, then the options that differ from the defaults."""
    return ",".join([f"seed={seed}", *([f"moves={moves}"] if moves != "env" else []),
                     *([f"weights={weights}"] if weights != "cone" else [])])


def make_env(moves: str) -> gymnasium.Env:
    """The env CAPQL trains on: the MO-Gymnasium adapter, with :data:`TARGET_MOVES` for ``--moves target``."""
    return MOUAVNetworkEnv(CONFIG, scale=SCALE, moves=TARGET_MOVES if moves == "target" else None)


def train_seed(seed: int, out: Path, steps: int, moves: str = "env", weights: str = "cone") -> tuple["object", dict]:
    """Train (or continue) CAPQL with ``seed`` in ``out`` on ``moves``' actions, its weights drawn as ``weights``
    says; the agent and its progress (steps, CPU and wall minutes)."""
    from morl_baselines.multi_policy.capql import capql as capql_module
    from morl_baselines.multi_policy.capql.capql import CAPQL

    torch.set_num_threads(1)
    random.seed(seed)
    torch.manual_seed(seed)
    env = make_env(moves)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    preferences = np.random.default_rng(seed)  # --weights simplex's draws
    agent = CAPQL(env, gamma=GAMMA, log=False, seed=seed, device="cpu")
    out.mkdir(parents=True, exist_ok=True)
    progress_path, saved, generators = out / "progress.json", out / "CAPQL.tar", out / "generators.pt"
    progress = (json.loads(progress_path.read_text()) if progress_path.is_file()
                else {"steps": 0, "minutes": 0.0, "wall_minutes": 0.0})
    if progress["steps"]:
        agent.load(str(saved))
        agent.global_step = progress["steps"]
        state = torch.load(generators, weights_only=False)
        torch.set_rng_state(state["torch"])
        random.setstate(state["random"])
        env.np_random.bit_generator.state = state["env"]
        env.action_space.np_random.bit_generator.state = state["action_space"]
        preferences.bit_generator.state = state.get("preferences", preferences.bit_generator.state)
        print(f"seed {seed}: continuing from step {progress['steps']} of {steps}", flush=True)
    chunk = -(-steps // CHUNKS)
    while progress["steps"] < steps:
        began, began_cpu = time.perf_counter(), time.process_time()
        todo = min(chunk, steps - progress["steps"])
        # CAPQL's trainer builds its sampler as WeightSamplerAngle(reward_dim, angle) at each call
        with (mock.patch.object(capql_module, "WeightSamplerAngle", lambda *_: SimplexWeights(preferences))
              if weights == "simplex" else nullcontext()):
            agent.train(total_timesteps=todo, eval_env=None, ref_point=np.zeros(3))
        progress = {"steps": progress["steps"] + todo,
                    "minutes": progress["minutes"] + (time.process_time() - began_cpu) / 60,
                    "wall_minutes": progress["wall_minutes"] + (time.perf_counter() - began) / 60}
        agent.save(str(out), filename="CAPQL")
        torch.save({"torch": torch.get_rng_state(), "random": random.getstate(), "env": env.np_random.bit_generator.state,
                    "action_space": env.action_space.np_random.bit_generator.state,
                    "preferences": preferences.bit_generator.state}, generators)
        progress_path.write_text(json.dumps(progress))
        print(f"seed {seed}: {progress['steps']}/{steps} steps, {progress['minutes']:.1f} CPU min "
              f"({progress['wall_minutes']:.1f} wall)", flush=True)
    return agent, progress


def capql_front(agent, episodes: int, moves: str = "env") -> list[dict]:
    """The agent's mean team metrics at each preference of the grid, on the evaluation episodes (pareto.front),
    its actions flown as in training (``moves``)."""
    config = load_env_config(CONFIG)

    def act_for(weights: tuple[float, ...], lam: np.ndarray):
        w = lam.astype(np.float32)
        return lambda obs: {a: agent.eval(o, w) for a, o in obs.items()}

    return front(config, act_for, episodes, TARGET_MOVES if moves == "target" else None)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3], help="training seeds (default 1 2 3)")
    parser.add_argument("--out", type=Path, default=Path.home() / "sweeps" / "pareto_capql",
                        help="folder of the runs (seed=S/ each)")
    parser.add_argument("--steps", type=int, default=STEPS, help=f"env steps of training (default {STEPS})")
    parser.add_argument("--episodes", type=int, default=30, help="evaluation episodes at each preference")
    parser.add_argument("--moves", choices=sorted(MOVES), default="env",
                        help="CAPQL's action: 'env' (speed and world yaw) or 'target' (speed alone, flown straight "
                        "at the target as the tuned learner flies it)")
    parser.add_argument("--weights", choices=WEIGHTS, default="cone",
                        help="CAPQL's training weights: 'cone' (as published, within 22.5 deg of the centre) or "
                        "'simplex' (Dirichlet(1) over the whole simplex)")
    parser.add_argument("--results", type=Path, default=RESULTS,
                        help="folder of the records: capql/seed=S.json each (capql_target/ with --moves target, "
                        "a suffix _simplex with --weights simplex)")
    args = parser.parse_args()
    if args.steps < 1 or args.episodes < 1 or min(args.seeds) < 0:
        print(f"error: --steps {args.steps}, --episodes {args.episodes}, --seeds {args.seeds}: need steps and "
              "episodes >= 1 and seeds >= 0", file=sys.stderr)
        return 2
    try:
        import morl_baselines  # noqa: F401
    except ImportError as exc:
        print(f"error: CAPQL needs morl-baselines (pip install -e '.[peers]'): {exc}", file=sys.stderr)
        return 2
    results = args.results / records_folder(args.moves, args.weights)
    for seed in args.seeds:
        name = f"seed={seed}"
        path = results / f"{name}.json"
        held = json.loads(path.read_text()) if path.is_file() else {}
        if held.get("steps") == args.steps and held.get("episodes") == args.episodes:
            print(f"{name}: recorded in {path}")
            continue
        run = args.out / run_name(seed, args.moves, args.weights)
        agent, progress = train_seed(seed, run, args.steps, args.moves, args.weights)
        minutes = progress["minutes"]
        began = time.perf_counter()
        points = capql_front(agent, args.episodes, args.moves)
        record = {"steps": args.steps, "episodes": args.episodes, "moves": args.moves, "weights": args.weights,
                  "minutes": minutes, "wall_minutes": progress["wall_minutes"],
                  "evaluation_minutes": (time.perf_counter() - began) / 60,
                  "gamma": GAMMA, "scale": SCALE, "front": points}
        results.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(record, indent=1) + "\n")
        print(f"{name}: {minutes:.1f} CPU min of training; front of {len(points)} preferences in {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
