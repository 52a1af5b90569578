"""The transitions the trainer hands a learner: busy UAVs' folded slots, n-step chains, the episode's end."""

import numpy as np
import pytest

from marl_uav.algos import DDPGConfig, Transition, make_learner
from marl_uav.envs import Moves, UAVNetworkEnv
from marl_uav.experiment.train import run_episode
from helpers import TINY


def test_hovering_uavs_store_no_transitions_and_folded_slots_are_discounted():
    env = Moves(UAVNetworkEnv(num_uavs=2, num_devices=20, mobile_devices=0, area_width_m=60.0, area_height_m=60.0,
                              start_box_m=(10.0, 50.0), mission_s=120.0))
    config = DDPGConfig(buffer_size=5000, learning_starts=5000, actor_hidden=(8,), actor_head=8, critic_hidden=(8,),
                        noise_sigma=0.5)
    learner = make_learner("maddpg", env, config, seed=0)
    acted = np.zeros(2)
    original = env.step

    def counting_step(actions):
        acted[:] += ~env.busy
        return original(actions)

    env.step = counting_step
    timing = {"env_s": 0.0, "update_s": 0.0, "updates": 0, "env_steps": 0}
    result = run_episode(env, learner, seed=0, timing=timing)
    assert result["served"] > 0
    sizes = [b.size for b in learner.buffers]
    assert sizes == acted.tolist()  # one transition per decision, none for ignored actions
    discounts = np.concatenate([b.data["discount"][: b.size] for b in learner.buffers])
    assert np.all(discounts <= 0.9 + 1e-6) and np.any(discounts < 0.9 - 1e-6)  # folded hovers: gamma^k


def test_n_step_chains_a_uavs_decisions_and_flushes_the_rest_at_the_episode_end():
    # Decisions of one step, of a two-step hover and of one step (discounts 0.9, 0.81, 0.9), rewards 1, 2, 4:
    # the 3-step chain is 1 + 0.9 * 2 + 0.9 * 0.81 * 4 = 5.716 with discount 0.9 * 0.81 * 0.9 = 0.6561; at the
    # episode's end the chains left are 2 + 0.81 * 4 = 5.24 (discount 0.729) and 4 (0.9).
    env = UAVNetworkEnv()
    learner = make_learner("moddpg", env, DDPGConfig(n_step=3, actor_hidden=(16,), actor_head=8, critic_hidden=(16,)),
                           seed=0)
    dim = learner.spec.obs_dim
    steps = [(float(k), np.full(dim, k, np.float32), r, d) for k, r, d in ((1, 1.0, 0.9), (2, 2.0, 0.81), (3, 4.0, 0.9))]
    for k, obs, r, d in steps:
        learner.store(0, Transition(obs, np.array([0.5, 0.1 * k]), np.array([r, 0, 0, 0]), obs + 1, d, None, None,
                                    None, None))
    data = learner.buffers[0].data
    assert learner.buffers[0].size == 1
    assert data["reward"][0, 0] == pytest.approx(5.716) and data["discount"][0] == pytest.approx(0.6561)
    assert data["obs"][0, 0] == 1.0 and data["next_obs"][0, 0] == 4.0  # the first's start, the last's end
    assert data["action"][0, 1] == pytest.approx(0.1)
    learner.end_episode()
    assert learner.buffers[0].size == 3
    np.testing.assert_allclose(data["reward"][1:3, 0], [5.24, 4.0], rtol=1e-6)
    np.testing.assert_allclose(data["discount"][1:3], [0.729, 0.9], rtol=1e-6)
    np.testing.assert_allclose(data["obs"][1:3, 0], [2.0, 3.0])
    learner.end_episode()  # nothing left
    assert learner.buffers[0].size == 3


def test_the_last_transition_of_an_episode_bootstraps_through_the_truncation():
    env = Moves(UAVNetworkEnv(num_devices=5, mobile_devices=0, area_width_m=60.0, area_height_m=60.0,
                              start_box_m=(10.0, 50.0), mission_s=30.0))
    learner = make_learner("moddpg", env, DDPGConfig(**{**TINY, "buffer_size": 5000}), seed=0)
    timing = {"env_s": 0.0, "update_s": 0.0, "updates": 0, "env_steps": 0}
    result = run_episode(env, learner, seed=0, timing=timing)
    buffer = learner.buffers[0]
    assert buffer.size == result["steps"]  # N = 1: one transition per step, the truncated one included
    assert buffer.data["discount"][buffer.size - 1] == pytest.approx(0.9)  # gamma, not 0: no terminal mask
