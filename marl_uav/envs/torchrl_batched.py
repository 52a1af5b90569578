"""The batched env as a TorchRL ``EnvBase`` of batch size [B] (needs the ``clients`` extra: torchrl).

``BatchedTorchRLEnv(config, num_envs=B, **overrides)`` wraps :class:`~marl_uav.envs.BatchedUAVNetwork` in TorchRL's
multi-agent layout (the one its PettingZoo wrapper and BenchMARL use): the UAVs are the group ``"agents"``, with
``("agents", "observation")`` (B, N, D), ``("agents", "action")`` (B, N, A), ``("agents", "reward")`` (B, N, 1) and
``("agents", "done" | "terminated" | "truncated")`` (B, N, 1); the root ``done``, ``terminated`` and ``truncated``
(B, 1) say whether each mission ended. Missions are reset by TorchRL's ``"_reset"`` mask (a collector's partial
reset), each to its next episode; ``set_seed(s)`` makes the next full reset start mission b from seed s + b. The
episode summaries stay on the core: ``env.core.episode_summary(b)``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from marl_uav.envs.batched import BatchedUAVNetwork


class BatchedTorchRLEnv(EnvBase):
    """B missions as one TorchRL env of batch size [B]; the module docstring is the manual."""

    def __init__(self, config: Any = None, num_envs: int = 1, *, device: str | torch.device = "cpu",
                 **overrides: Any) -> None:
        self.core = core = BatchedUAVNetwork(config, num_envs, **overrides)
        super().__init__(batch_size=torch.Size([num_envs]), device=device)
        b, n = num_envs, core.config.num_uavs
        obs, act = core.single_observation_space, core.single_action_space

        def bounded(space: Any) -> Bounded:
            low = torch.as_tensor(np.broadcast_to(space.low, (b, n) + space.shape).copy())
            high = torch.as_tensor(np.broadcast_to(space.high, (b, n) + space.shape).copy())
            return Bounded(low, high, shape=(b, n) + space.shape, dtype=torch.float32, device=self.device)

        def flags(*shape: int) -> Composite:
            return Composite({key: Categorical(2, shape=shape + (1,), dtype=torch.bool, device=self.device)
                              for key in ("done", "terminated", "truncated")}, shape=shape, device=self.device)

        self.full_observation_spec = Composite(
            agents=Composite(observation=bounded(obs), shape=(b, n), device=self.device), shape=(b,), device=self.device)
        self.full_action_spec = Composite(
            agents=Composite(action=bounded(act), shape=(b, n), device=self.device), shape=(b,), device=self.device)
        self.full_reward_spec = Composite(
            agents=Composite(reward=Unbounded(shape=(b, n, 1), device=self.device), shape=(b, n), device=self.device),
            shape=(b,), device=self.device)
        done = flags(b)
        done["agents"] = flags(b, n)
        self.full_done_spec = done
        self._next_seed: int | None = None

    def _set_seed(self, seed: int | None) -> None:
        self._next_seed = seed

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDictBase:
        mask = None if tensordict is None else tensordict.get("_reset", None)
        if mask is None or not self.core._has_reset:
            obs, _ = self.core.reset(seed=self._next_seed)
            self._next_seed = None
        else:
            obs, _ = self.core.reset(options={"reset_mask": mask.reshape(-1).cpu().numpy().astype(bool)})
        return self._pack(obs, None, np.zeros((self.batch_size[0], self.core.config.num_uavs), dtype=bool))

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        actions = tensordict.get(("agents", "action")).detach().cpu().numpy()
        obs, rewards, terminations, truncations, _ = self.core.step(actions)
        return self._pack(obs, rewards, terminations | truncations, terminations, truncations)

    def _pack(self, obs: np.ndarray, rewards: np.ndarray | None, done: np.ndarray,
              terminated: np.ndarray | None = None, truncated: np.ndarray | None = None) -> TensorDictBase:
        b, n = done.shape
        terminated = done if terminated is None else terminated
        truncated = done if truncated is None else truncated
        agents = {
            "observation": torch.from_numpy(obs),
            "done": torch.from_numpy(done.copy())[..., None],
            "terminated": torch.from_numpy(terminated.copy())[..., None],
            "truncated": torch.from_numpy(truncated.copy())[..., None],
        }
        if rewards is not None:
            agents["reward"] = torch.from_numpy(np.asarray(rewards, dtype=np.float32))[..., None]
        out = {
            "agents": TensorDict(agents, batch_size=(b, n)),
            "done": torch.from_numpy(done.all(axis=1))[:, None],
            "terminated": torch.from_numpy(terminated.all(axis=1))[:, None],
            "truncated": torch.from_numpy(truncated.all(axis=1))[:, None],
        }
        return TensorDict(out, batch_size=(b,), device=self.device)
