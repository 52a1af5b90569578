"""How long one MODDPG learning step takes, and how much of it the matrix products alone need.

    python benchmarks/learning_step.py                       # paper networks, replay of random flights
    python benchmarks/learning_step.py --run runs/paper-static --blocks 7

A learning step is one critic update, one actor update and the soft target update of the paper's
networks (batch 64). The script times, in alternating blocks of ``--steps`` steps so that a busy
or throttled machine slows every variant alike:

- the learner's update with 1 and with 2 torch threads;
- the matrix products of one update alone, on 1 and 2 threads: their shapes are recorded once with
  the profiler and replayed as bare ``torch.mm``/``torch.addmm`` calls on preallocated contiguous
  tensors. An fp32 implementation of these networks can hardly take less, so this is the floor of
  any optimisation that leaves what is learned unchanged;
- the two Adam steps and the soft target update of one step alone, on 1 and 2 threads, on a copy of
  the learner's networks and optimiser state: PyTorch's fused kernels, bound by memory traffic over
  the 0.43 million parameters, their moments and targets. With the matrix products this is most of
  the arithmetic of a step, whatever is done to the Python around it;
- the update of the same learner with 8 units in every layer: its arithmetic is negligible, so it
  measures what a step costs in Python, dispatch, autograd and optimiser bookkeeping.

Run it on an otherwise idle machine: with another process on the second core, two torch threads
spin-wait on each other and the 2-thread figures mean nothing.

It prints the median ms per step of each variant, the FLOP count of one step, and what each
figure implies for the paper run's 891,142 learning steps (1600 episodes, ``--learning-steps``).
``--run DIR`` times a trained run's checkpoint (its replay and optimiser state) instead of a fresh
learner whose replay is filled by random flights.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import statistics
import time
from pathlib import Path
from typing import Callable

import numpy as np
import torch
from torch.profiler import ProfilerActivity, profile

from marl_uav.algos import Learner, Transition, make_learner
from marl_uav.algos.ddpg import adam_step
from marl_uav.experiment import load_experiment
from marl_uav.experiment.checkpoint import load_trained

ROOT = Path(__file__).resolve().parent.parent
PAPER_RUN_LEARNING_STEPS = 891_142  # learning steps of the 1600-episode run on paper_static.yaml


def fresh_learner(config: Path, seed: int, width: int | None = None) -> Learner:
    """MODDPG on ``config`` (one UAV) with its replay filled by uniformly random flights; with
    ``width``, every layer of its networks has that many units instead of the paper's."""
    from marl_uav.envs import UAVNetworkEnv

    experiment = load_experiment(config)
    algo = experiment.algo
    if width is not None:
        algo = dataclasses.replace(algo, actor_hidden=(width, width), actor_head=width, critic_hidden=(width, width))
    env = UAVNetworkEnv(experiment.env)
    learner = make_learner("moddpg", env, algo, seed)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    while not learner.ready():
        action = rng.uniform([0.0, -1.0], [1.0, 1.0])
        next_obs, _, _, truncated, infos = env.step({"uav_0": action})
        learner.store(0, Transition(obs["uav_0"], action, infos["uav_0"]["reward_vector"], next_obs["uav_0"],
                                    experiment.algo.gamma, None, None, None, None))
        obs = env.reset(seed=int(rng.integers(1 << 31)))[0] if truncated["uav_0"] else next_obs
    return learner


def matmul_replay(learner: Learner) -> tuple[Callable[[], None], float]:
    """A function that issues the matrix products of one learning step, and their FLOP count."""
    with profile(activities=[ProfilerActivity.CPU], record_shapes=True) as prof:
        learner.update()
    calls, flops = [], 0.0
    rng = torch.Generator().manual_seed(0)  # the operands' values do not matter, only their shapes
    for event in prof.events():
        shapes = event.input_shapes
        if event.name == "aten::mm":
            (m, k), (_, n) = shapes[0], shapes[1]
            a, b = torch.randn(m, k, generator=rng), torch.randn(k, n, generator=rng)
            calls.append(lambda a=a, b=b: torch.mm(a, b))
        elif event.name == "aten::addmm":
            (m, k), (_, n) = shapes[1], shapes[2]
            bias, a, b = (torch.randn(n, generator=rng), torch.randn(m, k, generator=rng),
                          torch.randn(k, n, generator=rng))
            calls.append(lambda bias=bias, a=a, b=b: torch.addmm(bias, a, b))
        else:
            continue
        flops += 2.0 * m * k * n

    def run() -> None:
        for call in calls:
            call()

    return run, flops


def optimiser_replay(learner: Learner) -> Callable[[], None]:
    """A function that makes the two Adam steps and the soft target update of one learning step, on a copy of
    the learner's first core (networks, targets and optimiser state) with fixed small gradients."""
    core = copy.deepcopy(learner.cores[0])
    generator = torch.Generator().manual_seed(0)
    for p in [*core.actor.parameters(), *core.critics.parameters()]:
        p.grad = torch.randn(p.shape, generator=generator) * 1e-3

    def run() -> None:
        adam_step(core.actor_optimizer)
        adam_step(core.critic_optimizer)
        core.update_targets()

    return run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, default=ROOT / "configs" / "paper_static.yaml")
    parser.add_argument("--run", type=Path, default=None, help="time this run's checkpoint instead")
    parser.add_argument("--steps", type=int, default=200, help="learning steps per timed block")
    parser.add_argument("--blocks", type=int, default=5, help="blocks per variant, alternating")
    parser.add_argument("--learning-steps", type=int, default=PAPER_RUN_LEARNING_STEPS,
                        help="learning steps of the run whose duration is projected")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    if args.steps < 1 or args.blocks < 1:
        parser.error(f"--steps {args.steps} and --blocks {args.blocks}: both must be >= 1")

    torch.set_flush_denormal(True)
    torch.set_num_threads(1)
    learner = load_trained(args.run)[1] if args.run else fresh_learner(args.config, args.seed)
    for _ in range(20):
        learner.update()
    replay, flops = matmul_replay(learner)
    optimiser = optimiser_replay(learner)
    small = fresh_learner(args.config, args.seed, width=8)
    for _ in range(20):
        small.update()

    def on_threads(threads: int, work: Callable[[], object]) -> Callable[[], None]:
        def step() -> None:
            torch.set_num_threads(threads)
            work()
        return step

    variants = {
        "update, 1 thread": on_threads(1, learner.update),
        "update, 2 threads": on_threads(2, learner.update),
        "matrix products alone, 1 thread": on_threads(1, replay),
        "matrix products alone, 2 threads": on_threads(2, replay),
        "Adam and soft update alone, 1 thread": on_threads(1, optimiser),
        "Adam and soft update alone, 2 threads": on_threads(2, optimiser),
        "8-unit networks, 1 thread": on_threads(1, small.update),
    }
    times: dict[str, list[float]] = {name: [] for name in variants}
    for block in range(args.blocks):
        for name, step in variants.items():
            began = time.perf_counter()
            for _ in range(args.steps):
                step()
            times[name].append(1e3 * (time.perf_counter() - began) / args.steps)
        print(f"block {block + 1}/{args.blocks}: " + ", ".join(f"{n} {t[-1]:.2f} ms" for n, t in times.items()))

    base = statistics.median(times["update, 1 thread"])
    source = f"checkpoint of {args.run}" if args.run else f"fresh learner on {args.config.name}"
    print(f"\n{source}; {flops / 1e6:.0f} MFLOP of matrix products per learning step; "
          f"medians of {args.blocks} blocks of {args.steps} steps")
    print(f"{'variant':<39}{'ms/step':>9}{'vs update, 1 thread':>21}{'GFLOP/s':>9}{'run (min)':>11}")
    for name, values in times.items():
        ms = statistics.median(values)
        gflops = f"{flops / ms / 1e6:.1f}" if name.startswith(("update", "matrix")) else "-"  # the paper's products
        print(f"{name:<39}{ms:>9.2f}{ms / base:>21.2f}{gflops:>9}{ms * args.learning_steps / 6e4:>11.1f}")
    print(f"(run: {args.learning_steps:,} learning steps at that pace, env and acting not counted; "
          f"30 min would need {30 * 6e4 / args.learning_steps:.2f} ms/step)")


if __name__ == "__main__":
    main()
