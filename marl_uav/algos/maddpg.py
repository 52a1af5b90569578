"""MADDPG (Lowe et al. 2017): decentralised actors, one centralised critic per UAV.

Each actor sees only its UAV's observation. UAV i's critic sees the env's global state, UAV i's
own observation and the joint action, and learns Q_i(s, o_i, a_1..a_N) of UAV i's (scalarised)
reward; its target uses every UAV's target actor on its next observation. Adding o_i to the state
is MAPPO's "agent-specific global state" (Yu et al. 2022): the state holds positions, o_i holds
the offsets to the target that the shaping reward is made of, and with it the critic learns
several times faster here (with N = 1 it then matches MODDPG's learning curve on a small map).
With ``share_parameters`` the UAVs are treated as homogeneous: one actor and one critic, each fed
the UAV's one-hot id, learn from all UAVs' data.
"""

from __future__ import annotations

import torch

from marl_uav.algos.base import Learner, Transition


class MADDPG(Learner):
    name = "maddpg"

    def _shares_parameters(self) -> bool:
        return self.config.share_parameters

    def _critic_dim(self) -> int:
        return self.spec.state_dim + self.obs_dim + self.action_dim * self.num_agents + (self.num_agents if self.shared else 0)

    def _buffer_fields(self) -> dict[str, tuple[int, ...]]:
        n, obs, state = self.num_agents, self.obs_dim, self.spec.state_dim
        return {
            "obs": (obs,), "next_obs": (obs,), "reward": (4,), "discount": (), "state": (state,), "next_state": (state,),
            "joint_action": (n, self.spec.action_dim), "next_obs_all": (n, obs), "agent": (),
        }

    def _row(self, agent: int, t: Transition) -> dict:
        return {
            "obs": t.obs, "next_obs": t.next_obs, "reward": t.reward, "discount": t.discount, "state": t.state,
            "next_state": t.next_state,
            "joint_action": t.joint_action, "next_obs_all": t.next_obs_all, "agent": agent,
        }

    def _critic_input(self, state: torch.Tensor, obs: torch.Tensor, joint: torch.Tensor, agent: torch.Tensor) -> torch.Tensor:
        parts = [state, obs, joint.flatten(1)]
        if self.shared:
            parts.append(torch.nn.functional.one_hot(agent, self.num_agents).float())
        return torch.cat(parts, dim=1)

    def _next_joint_action(self, next_obs_all: torch.Tensor) -> torch.Tensor:
        """(B, N, A) every UAV's target action on its next observation: one actor pass when shared."""
        batch, n = next_obs_all.shape[:2]
        if self.shared:
            ids = torch.arange(n).repeat(batch)
            flat = self.policy_input(next_obs_all.reshape(batch * n, -1), ids)
            return self.cores[0].target_action(flat, self.generator).reshape(batch, n, self.action_dim)
        return torch.stack([core.target_action(next_obs_all[:, j], self.generator) for j, core in enumerate(self.cores)],
                           dim=1)

    def _update_unit(self, unit: int, batch: dict[str, torch.Tensor]) -> tuple[float, float | None]:
        core = self.cores[unit]
        agent = batch["agent"].long()
        next_joint = self._next_joint_action(batch["next_obs_all"])
        joint = core.critic_action(batch["joint_action"])
        critic_loss = core.update_critic(
            self._critic_input(batch["state"], batch["obs"], joint, agent),
            self._critic_input(batch["next_state"], batch["next_obs"], next_joint, agent),
            self.scalarise(batch["reward"], batch["obs"]),
            batch["discount"],
        )
        if not core.actor_due():
            return critic_loss, None
        joint = joint.clone()
        joint[torch.arange(len(agent)), agent] = core.actor(self.policy_input(batch["obs"], agent))
        actor_loss = core.update_actor(self._critic_input(batch["state"], batch["obs"], joint, agent))
        core.update_targets()
        return critic_loss, actor_loss
