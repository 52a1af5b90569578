"""A trained run's evaluation one episode after another and through the batched env: same figures, and the wall-clock.

    python benchmarks/batched_evaluation.py RUN_DIR [RUN_DIR ...] --episodes 30

For each run (a ``python -m marl_uav.train`` run directory, its latest checkpoint), the evaluation of
``python -m marl_uav.evaluate RUN --episodes 30 --json`` (seeds 10000+) two ways, in one process on one torch
thread, each timed: on the PettingZoo env in the run's moves, one episode after another (``evaluate``), as the
CLI did before the batched env, and as the 30 missions of one :class:`~marl_uav.envs.BatchedUAVNetwork` in
:class:`~marl_uav.envs.BatchedMoves` with :meth:`~marl_uav.algos.base.Learner.act_batched`
(``evaluate_batched``), as the CLI does now. It prints whether the two results (every team and per-UAV mean and
std) are identical, and the times. ``--record FILE:TRIAL`` (once per run, in order) also holds the batched team
means against a sweep trial's recorded evaluation (``benchmarks/results/<sweep>/trials.json``, its ``latest``), for a
run trained again from that trial's config and seed:

    python -m marl_uav.train --config configs/paper_tuned.yaml --out ~/b51/report_n1c_s1 --seed 1 \
        --set 'device_layout="clustered"'
    python benchmarks/batched_evaluation.py ~/b51/report_n1c_s1 \
        --record "benchmarks/results/multi_uav_n1/trials.json:device_layout=clustered,seed=1"
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import torch

from marl_uav.baselines import evaluate, evaluate_batched
from marl_uav.envs import BatchedMoves, BatchedUAVNetwork
from marl_uav.experiment.checkpoint import load_trained
from marl_uav.experiment.evaluate import EVALUATION_SEED


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, help="run directories of marl_uav.train")
    parser.add_argument("--episodes", type=int, default=30, help="evaluation episodes (default 30)")
    parser.add_argument("--record", action="append", default=[], metavar="FILE:TRIAL",
                        help="a sweep trial's record to hold each run's batched figures against, in the runs' order")
    args = parser.parse_args()
    if args.record and len(args.record) != len(args.runs):
        parser.error(f"{len(args.record)} --record for {len(args.runs)} runs: give one per run, or none")
    torch.set_num_threads(1)
    print("| run | algorithm | N | episodes | one at a time (s) | batched (s) | speed-up | identical | as recorded |")
    print("|---|---|---|---|---|---|---|---|---|")
    all_same = True
    for k, run in enumerate(args.runs):
        experiment, learner, _ = load_trained(run, "latest")
        start = time.perf_counter()
        one = evaluate(experiment.make_env(), lambda obs: learner.act(obs, explore=False), args.episodes,
                       EVALUATION_SEED)
        middle = time.perf_counter()
        env = BatchedMoves(BatchedUAVNetwork(experiment.env, args.episodes), experiment.moves)
        many = evaluate_batched(env, learner.act_batched, EVALUATION_SEED)
        end = time.perf_counter()
        same = json.dumps(one) == json.dumps(many)
        all_same &= same
        recorded = "-"
        if args.record:
            path, trial = args.record[k].split(":", 1)
            figures = json.loads(Path(path).read_text())[trial]["results"]["latest"]
            equal = sum(many["team"][m][0] == v for m, v in figures.items() if m in many["team"])
            recorded = f"{equal} of {sum(m in many['team'] for m in figures)} metrics"
            all_same &= equal == sum(m in many["team"] for m in figures)
        print(f"| {run.name} | {experiment.algorithm} | {experiment.env.num_uavs} | {args.episodes} | "
              f"{middle - start:.1f} | {end - middle:.1f} | {(middle - start) / (end - middle):.1f}x | "
              f"{'yes' if same else 'NO'} | {recorded} |", flush=True)
    return 0 if all_same else 1


if __name__ == "__main__":
    sys.exit(main())
