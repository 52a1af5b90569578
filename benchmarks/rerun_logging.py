"""What Rerun logging costs: one 600-s episode with N = 4 UAVs and J = 100 devices.

    python benchmarks/rerun_logging.py [--repeats 7]

Runs V_MR on configs/multi_uav.yaml (with num_uavs = 4) three ways in the same process and
prints the best of ``--repeats``:

- ``bare``: the loop of ``baselines.run_episode`` without its observer hooks;
- ``off``: ``baselines.run_episode`` with no observer (what training and evaluation do when
  ``--rerun`` is not given), as a ratio to bare;
- ``on``: the same with a :class:`RerunLogger` saving to a temporary ``.rrd``; the logging time
  is the episode's time minus bare (the goal: under 2 s), and the file size.
"""

from __future__ import annotations

import argparse
import gc
import tempfile
import time
from pathlib import Path

from marl_uav.baselines import make_baseline, run_episode
from marl_uav.envs import UAVNetworkEnv
from marl_uav.viz.cli import RerunSink
from marl_uav.viz.rerun_logger import RerunLogger, open_recording

CONFIG = Path(__file__).resolve().parent.parent / "configs" / "multi_uav.yaml"


def bare(env: UAVNetworkEnv, policy, seed: int) -> None:
    """run_episode's loop without the observer hooks: the time that logging off is compared to."""
    obs, _ = env.reset(seed=seed)
    while env.agents:
        obs = env.step(policy(obs))[0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--uavs", type=int, default=4)
    args = parser.parse_args()
    env = UAVNetworkEnv(CONFIG, num_uavs=args.uavs)
    policy = make_baseline("vmr", env.config)
    steps = 0
    obs, _ = env.reset(seed=0)
    while env.agents:
        obs = env.step(policy(obs))[0]
        steps += 1
    times: dict[str, list[float]] = {"bare": [], "off": [], "on": []}
    sizes = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeats):
            for name in ("bare", "off", "off", "bare"):  # ABBA: neither goes first every time
                gc.collect()  # the logged episode leaves garbage that would be collected in a later timing
                began = time.perf_counter()
                if name == "bare":
                    bare(env, policy, 0)
                else:
                    run_episode(env, policy, 0)
                times[name].append(time.perf_counter() - began)
            gc.collect()
            path = Path(tmp) / f"episode{k}.rrd"
            logger = RerunLogger(open_recording(RerunSink("save", str(path)), env.config, "benchmark"), env.config)
            began = time.perf_counter()
            run_episode(env, policy, 0, observer=logger)
            logger.close()
            times["on"].append(time.perf_counter() - began)
            sizes.append(path.stat().st_size)
    best = {k: min(v) for k, v in times.items()}
    print(f"episode: {env.config.mission_s:.0f} s mission, {steps} steps, N = {env.config.num_uavs}, "
          f"J = {env.config.num_devices} (best of {args.repeats})")
    print(f"  bare env loop        {best['bare']:7.3f} s")
    print(f"  logging off          {best['off']:7.3f} s   x{best['off'] / best['bare']:.3f} of bare")
    print(f"  logging on (.rrd)    {best['on']:7.3f} s   x{best['on'] / best['bare']:.2f} of bare; "
          f"logging itself {best['on'] - best['bare']:.3f} s (goal < 2 s); file {sizes[-1] / 1e6:.1f} MB")


if __name__ == "__main__":
    main()
