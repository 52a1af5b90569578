"""MODDPG (thesis Algorithm 1): each UAV's own actor and critic on its own observation and action.

The replay stores reward *vectors*; a batch is scalarised with the weights w = [w_dc, w_eh, w_ec,
w_aux] when it is used, so the same experience serves any preference. With N = 1 and the default
:class:`~marl_uav.algos.ddpg.DDPGConfig` this is the paper's learner.
"""

from __future__ import annotations

import torch

from marl_uav.algos.base import Learner, Transition


class MODDPG(Learner):
    name = "moddpg"
    centralised = False

    def _critic_dim(self) -> int:
        return self.obs_dim + self.action_dim

    def _buffer_fields(self) -> dict[str, tuple[int, ...]]:
        obs = (self.obs_dim,)
        return {"obs": obs, "action": (self.spec.action_dim,), "reward": (4,), "next_obs": obs, "discount": ()}

    def _row(self, agent: int, t: Transition) -> dict:
        return {"obs": t.obs, "action": t.action, "reward": t.reward, "next_obs": t.next_obs, "discount": t.discount}

    def _update_unit(self, unit: int, batch: dict[str, torch.Tensor]) -> tuple[float, float | None]:
        core = self.cores[unit]
        obs, next_obs = batch["obs"], batch["next_obs"]
        next_action = core.target_action(next_obs, self.generator)
        critic_loss = core.update_critic(
            torch.cat([obs, core.critic_action(batch["action"])], dim=1),
            torch.cat([next_obs, next_action], dim=1),
            self.scalarise(batch["reward"], batch["obs"]),
            batch["discount"],
        )
        if not core.actor_due():
            return critic_loss, None
        actor_loss = core.update_actor(torch.cat([obs, core.actor(obs)], dim=1))
        core.update_targets()
        return critic_loss, actor_loss
