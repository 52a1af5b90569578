"""What the learner and run tests share: the configs, a run's CSV rows, greedy and random returns, tiny learners."""

import csv
from pathlib import Path

import numpy as np

from marl_uav.algos import DDPGConfig, Learner, Transition, make_learner
from marl_uav.baselines import evaluate, make_baseline
from marl_uav.envs import UAVNetworkEnv
from marl_uav.experiment import load_experiment
from marl_uav.experiment.checkpoint import load_trained

CONFIGS = Path(__file__).resolve().parent.parent / "configs"


def rows(run_dir: Path, name: str = "metrics.csv") -> list[dict]:
    with (run_dir / name).open() as fh:
        return [{k: v for k, v in r.items() if k != "wall_s"} for r in csv.DictReader(fh)]


def greedy_return(run_dir: Path, episodes: int = 5) -> float:
    experiment, learner, _ = load_trained(run_dir)
    env = experiment.make_env()
    return evaluate(env, lambda obs: learner.act(obs, explore=False), episodes, seed=10_000)["team"]["return"][0]


def random_return(config_path: Path, sets=(), episodes: int = 5) -> float:
    env = UAVNetworkEnv(load_experiment(config_path, list(sets)).env)
    return evaluate(env, make_baseline("random", env.config), episodes, seed=10_000)["team"]["return"][0]


TINY = dict(actor_hidden=(16,), actor_head=8, critic_hidden=(16,), buffer_size=64, batch_size=8)


def filled_learner(**options) -> Learner:
    """A MODDPG learner on the paper's env whose replay is full of random transitions."""
    env = UAVNetworkEnv()
    learner = make_learner("moddpg", env, DDPGConfig(**TINY, **options), seed=0)
    rng = np.random.default_rng(1)
    dim = learner.spec.obs_dim
    for _ in range(64):
        learner.store(0, Transition(rng.normal(size=dim), rng.uniform(0, 1, 2), rng.normal(size=4),
                                    rng.normal(size=dim), 0.9, None, None, None, None))
    return learner
