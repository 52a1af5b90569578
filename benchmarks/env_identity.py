"""Fingerprints of seeded episodes and short learner runs, to show that a refactoring moved no number.

    python benchmarks/env_identity.py --record ~/identity/before.json     # before the change
    python benchmarks/env_identity.py --check ~/identity/before.json      # after it: every digest the same

The env's spaces (bounds and dtypes) are fingerprinted for every option mix and N. An episode's fingerprint is the
SHA-256 of everything the env hands out, byte for byte, in order: each step's
observations, rewards, terminations, truncations, infos and global state, the reset's observations and infos, and
the episode summary at its end. Episodes are played for every option mix of :data:`MIXES` at N = 1, 3 and 8 with
seeded random actions and with a baseline (the straight line at V_MR; the assignment planner under 'learned'
association). A learner run's fingerprint is that of its metrics.csv (wall-clock column aside), its eval.csv and
its final learner state (every tensor and number of ``checkpoints/latest.pt``'s learner), for each preset of
:data:`LEARNER_RUNS`, a few short episodes each. ``--check`` prints each digest that differs and exits 1 if any
does. The digests hold on one machine and one install (numpy's and torch's builds): record and check there.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from marl_uav.baselines import make_baseline  # noqa: E402
from marl_uav.envs import UAVNetworkEnv  # noqa: E402

#: The option mixes the tests use, each a set of EnvConfig overrides on the paper's system (mobile devices).
MIXES: dict[str, dict[str, Any]] = {
    "paper": {},
    "static": {"mobile_devices": 0},
    "3d": {"flight": "3d"},
    "nearest": {"association": "nearest"},
    "learned": {"association": "learned", "candidates_k": 4},
    "co_channel": {"interference": "co_channel"},
    "channels_learned": {"interference": "co_channel", "num_channels": 2, "channel_choice": "learned"},
    "clustered": {"device_layout": "clustered"},
    "exact_release": {"hover_release": "exact"},
    "segment": {"arrival_check": "segment"},
    "team_reward": {"team_reward": True, "include_hover_energy": True},
    "per_episode_layout": {"layout": "per_episode"},
    "max_cycles": {"max_cycles": 150},
    "future_work": {"flight": "3d", "association": "learned", "interference": "co_channel", "num_channels": 2,
                    "channel_choice": "learned", "device_layout": "clustered", "hover_release": "exact"},
    "data": {"objective": "data"},
    "batteries": {"battery_j": 20_000.0, "num_bases": 2, "base_radius_m": 60.0},
    "batteries_ages_price": {"battery_j": 12_000.0, "recharge": "swap", "ages": True, "age_price": 1e-3,
                             "objective": "data", "interference": "co_channel"},
}
SIZES = (1, 3, 8)
#: Presets trained for a few episodes (config, --set items): the paper learner, the tuned ones at N = 1 and N = 3,
#: the conditioned one, and MADDPG with shared parameters over learned association.
SHORT = ["env.mission_s=120", "algo.learning_starts=200", "train.eval_every=2", "train.eval_episodes=1"]
LEARNER_RUNS: dict[str, tuple[str, list[str]]] = {
    "paper_static": ("configs/paper_static.yaml", SHORT),
    "paper_static_tuned": ("configs/paper_static_tuned.yaml", SHORT),
    "paper_static_vector": ("configs/paper_static_vector.yaml", SHORT),
    "paper_static_conditioned": ("configs/paper_static_conditioned.yaml", SHORT),
    "multi_uav_tuned": ("configs/multi_uav_tuned.yaml", SHORT),
    "multi_uav_conditioned": ("configs/multi_uav_conditioned.yaml", SHORT),
    "multi_uav_tuned_moddpg": ("configs/multi_uav_tuned.yaml", [*SHORT, "train.algo=moddpg"]),
    "future_work_shared": ("configs/future_work.yaml", [*SHORT, "algo.share_parameters=true", "train.algo=maddpg"]),
}
LEARNER_EPISODES = 4


class Digest:
    """A SHA-256 fed with values in order: arrays by dtype, shape and bytes; mappings by sorted key."""

    def __init__(self) -> None:
        self._hash = hashlib.sha256()

    def add(self, value: Any) -> None:
        h = self._hash
        if isinstance(value, dict):
            h.update(b"{")
            for key in sorted(value, key=str):
                h.update(str(key).encode())
                self.add(value[key])
            h.update(b"}")
        elif isinstance(value, (list, tuple)):
            h.update(b"[")
            for item in value:
                self.add(item)
            h.update(b"]")
        elif isinstance(value, np.ndarray):
            h.update(f"{value.dtype}{value.shape}".encode())
            h.update(np.ascontiguousarray(value).tobytes())
        elif isinstance(value, (bool, int, float, str, np.generic)) or value is None:
            h.update(f"{type(value).__name__}:{value!r}".encode())
        else:
            raise TypeError(f"cannot fingerprint a {type(value).__name__}")

    def hexdigest(self) -> str:
        return self._hash.hexdigest()


def episode_digest(mix: dict[str, Any], num_uavs: int, policy_name: str, seed: int = 7) -> str:
    """The fingerprint of one seeded episode."""
    env = UAVNetworkEnv(num_uavs=num_uavs, **mix)
    digest = Digest()
    obs, infos = env.reset(seed=seed)
    digest.add([obs, infos, env.state()])
    if policy_name == "random":
        rng = np.random.default_rng(seed)
        box = env.action_space(env.possible_agents[0])

        def policy(observations):
            return {a: rng.uniform(box.low, box.high) for a in observations}
    else:
        policy = make_baseline("assign" if mix.get("association") == "learned" else "vmr", env.config, seed, env)
    while env.agents:
        obs, rewards, terminations, truncations, infos = env.step(policy(obs))
        digest.add([obs, rewards, terminations, truncations, infos, env.state()])
    digest.add(env.episode_summary())
    return digest.hexdigest()


def spaces_digest(mix: dict[str, Any], num_uavs: int) -> str:
    """The fingerprint of the env's observation, action and state spaces (their bounds and dtypes)."""
    env = UAVNetworkEnv(num_uavs=num_uavs, **mix)
    digest = Digest()
    for space in (env.observation_space(env.possible_agents[0]), env.action_space(env.possible_agents[0]),
                  env.state_space):
        digest.add([space.low, space.high, str(space.dtype)])
    return digest.hexdigest()


def learner_digest(config: str, sets: list[str]) -> str:
    """The fingerprint of a short learner run: metrics.csv without wall_s, eval.csv, and the final learner state."""
    import csv

    import torch

    from marl_uav.experiment import load_experiment
    from marl_uav.experiment.train import train

    digest = Digest()
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run"
        train(load_experiment(ROOT / config, sets, episodes=LEARNER_EPISODES), run, progress=False)
        for name in ("metrics.csv", "eval.csv"):
            with (run / name).open() as fh:
                digest.add([{k: v for k, v in row.items() if k != "wall_s"} for row in csv.DictReader(fh)])
        learner = torch.load(run / "checkpoints" / "latest.pt", weights_only=True)["learner"]
        digest.add(_plain(learner))
    return digest.hexdigest()


def _plain(value: Any) -> Any:
    """Tensors as numpy arrays, so that :class:`Digest` takes a learner's state."""
    import torch

    if isinstance(value, torch.Tensor):
        return value.detach().cpu().numpy()
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def fingerprints(learners: bool) -> dict[str, str]:
    """Every fingerprint, by name (``episode/<mix>/n<N>/<policy>``, ``learner/<preset>``), with progress on stderr."""
    out: dict[str, str] = {}
    began = time.perf_counter()
    for name, mix in MIXES.items():
        for n in SIZES:
            out[f"spaces/{name}/n{n}"] = spaces_digest(mix, n)
            for policy in ("random", "baseline"):
                out[f"episode/{name}/n{n}/{policy}"] = episode_digest(mix, n, policy)
        print(f"{time.perf_counter() - began:6.1f} s  episodes of {name}", file=sys.stderr, flush=True)
    if learners:
        for name, (config, sets) in LEARNER_RUNS.items():
            out[f"learner/{name}"] = learner_digest(config, sets)
            print(f"{time.perf_counter() - began:6.1f} s  learner run {name}", file=sys.stderr, flush=True)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    what = parser.add_mutually_exclusive_group(required=True)
    what.add_argument("--record", type=Path, metavar="FILE", help="write the fingerprints to FILE (JSON)")
    what.add_argument("--check", type=Path, metavar="FILE", help="compare the fingerprints with FILE's")
    parser.add_argument("--no-learners", action="store_true", help="the episodes only (seconds, not minutes)")
    args = parser.parse_args(argv)
    import torch

    versions = {"numpy": np.__version__, "torch": torch.__version__}
    current = fingerprints(learners=not args.no_learners)
    if args.record:
        args.record.parent.mkdir(parents=True, exist_ok=True)
        args.record.write_text(json.dumps({"versions": versions, "fingerprints": current}, indent=1) + "\n")
        print(f"recorded {len(current)} fingerprints in {args.record}")
        return 0
    recorded = json.loads(args.check.read_text())
    if recorded["versions"] != versions:
        print(f"note: recorded with {recorded['versions']}, checked with {versions}", file=sys.stderr)
    differ = [k for k in current if k in recorded["fingerprints"] and recorded["fingerprints"][k] != current[k]]
    missing = sorted(set(recorded["fingerprints"]) - set(current))
    for key in differ:
        print(f"DIFFERS  {key}")
    same = len(current) - len(differ)
    print(f"{same} of {len(current)} fingerprints identical" + (f"; {len(missing)} recorded, not checked" if missing
                                                                else ""))
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
