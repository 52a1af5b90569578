"""Which speed does a trained critic value most? Q(s, [v, yaw at the target]) over v, beside the actor's speed.

    python benchmarks/critic_speed.py RUN_DIR [--episodes 3]

For a run of one UAV with ``moves.frame: target`` (the critic sees the yaw measured from the target's
bearing, so yaw 0 flies straight at it), this plays the final policy without noise on the trainer's
validation episodes (seeds 20000+), and on every step begun more than ``FAR_M`` from the target asks the
first critic for Q at each speed of a 0.5-m/s grid. It prints the mean and median of the speeds that
maximise Q, the actor's mean speed on the same steps, and the mean of Q(v) - max Q by speed: whether the
learner flies where its own critic puts the best speed.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import torch


from marl_uav.experiment.checkpoint import load_trained
from marl_uav.experiment.train import VALIDATION_SEED

FAR_M = 40.0  # nearer than this the best speed depends on the landing, not on the cruise
SPEEDS_MPS = np.arange(6.0, 18.01, 0.5)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a run directory of one UAV trained with moves.frame: target")
    parser.add_argument("--episodes", type=int, default=3, help="validation episodes (seeds 20000+)")
    args = parser.parse_args()
    experiment, learner, _ = load_trained(args.run)
    if experiment.env.num_uavs != 1 or experiment.moves.frame != "target":
        raise SystemExit(f"error: {args.run}: needs one UAV and moves.frame 'target' (it has "
                         f"{experiment.env.num_uavs} and {experiment.moves.frame!r})")
    env = experiment.make_env()
    cfg, core = env.config, learner.cores[0]
    grid = torch.tensor(np.stack([SPEEDS_MPS / cfg.max_speed_mps, np.zeros_like(SPEEDS_MPS)], 1), dtype=torch.float32)
    best, flown, gaps = [], [], []
    for k in range(args.episodes):
        obs, _ = env.reset(seed=VALIDATION_SEED + k)
        while env.agents:
            actions = learner.act(obs, explore=False)
            o = obs["uav_0"]
            if math.hypot(o[0] * cfg.area_width_m, o[1] * cfg.area_height_m) > FAR_M:
                states = torch.from_numpy(np.repeat(o[None], len(SPEEDS_MPS), 0))
                with torch.no_grad():
                    q = core.critics[0](torch.cat([states, core.critic_action(grid)], 1)).reshape(-1).numpy()
                best.append(SPEEDS_MPS[q.argmax()])
                flown.append(actions["uav_0"][0] * cfg.max_speed_mps)
                gaps.append(q - q.max())
            obs, *_ = env.step(actions)
    print(f"{len(best)} steps more than {FAR_M:.0f} m from the target, {args.episodes} validation episode(s)")
    print(f"critic's best speed: mean {np.mean(best):.2f} m/s, median {np.median(best):.1f} m/s; "
          f"the actor flies {np.mean(flown):.2f} m/s there")
    print("mean Q(v) - max Q, by v (m/s): " + " ".join(f"{v:g}:{g:+.4f}" for v, g in zip(SPEEDS_MPS, np.mean(gaps, 0))))


if __name__ == "__main__":
    main()
