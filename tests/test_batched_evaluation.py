"""Evaluations through the batched env: a learner acts on B missions at once as on each alone, the batched moves
shape each mission's actions as the moves do, and so an evaluation's figures are those of one episode after
another, to the last bit."""

import json

import numpy as np
import pytest
import torch

from marl_uav.algos import DDPGConfig, make_learner
from marl_uav.algos.networks import Actor, AsEachAlone, decode_action
from marl_uav.baselines import evaluate, evaluate_batched
from marl_uav.envs import BatchedMoves, BatchedUAVNetwork, Moves, MovesConfig, UAVNetworkEnv

STRAIGHT = MovesConfig(frame="target", heading_limit_deg=0.0, fit_slots=True, stay_in_area=True)
TURNING = MovesConfig(frame="target", heading_limit_deg=45.0, stay_in_area=True)
LEARNERS = {
    "moddpg, paper's actor": ("moddpg", {}, MovesConfig(), {}),
    "maddpg, straight at the target": ("maddpg", {"num_uavs": 3}, STRAIGHT, {}),
    "maddpg, candidates scored, vector yaw": ("maddpg", {"num_uavs": 3, "association": "learned"}, TURNING,
                                              {"yaw_encoding": "vector", "layer_norm": True}),
    "maddpg, one shared actor": ("maddpg", {"num_uavs": 3}, TURNING, {"share_parameters": True}),
}


@pytest.mark.parametrize("options", [{}, {"yaw_encoding": "vector", "extra": 8, "layer_norm": True},
                                     {"yaw_limit": 0.5}])
def test_as_each_alone_gives_every_row_of_a_batch_its_numbers_alone(options):
    # 200 rows: past torch's vector paths (32 elements), where a plain batched call differs in the last bit.
    torch.set_num_threads(1)
    actor = Actor(40, (400, 300), 300, torch.Generator().manual_seed(0), **options)
    x = torch.randn(200, 40, generator=torch.Generator().manual_seed(1)) * 2
    encoding = options.get("yaw_encoding", "angle")
    with torch.inference_mode():
        alone = torch.cat([decode_action(actor(x[i:i + 1].clone()), encoding) for i in range(len(x))])
        with AsEachAlone():
            together = decode_action(actor(x), encoding)
        plain = decode_action(actor(x), encoding)
    assert torch.equal(together, alone)
    assert not torch.equal(plain, alone)  # what the mode is for


@pytest.mark.parametrize("name", LEARNERS)
def test_a_learner_acts_on_batched_missions_as_on_each_alone(name):
    torch.set_num_threads(1)
    algo, env_options, moves, config = LEARNERS[name]
    env = Moves(UAVNetworkEnv(**env_options), moves)
    learner = make_learner(algo, env, DDPGConfig(**config), seed=0)
    obs = np.random.default_rng(0).uniform(-1, 1, (40, len(env.possible_agents), learner.spec.obs_dim)).astype(np.float32)
    alone = np.stack([np.stack(list(learner.act(dict(zip(env.possible_agents, o)), explore=False).values()))
                      for o in obs])
    np.testing.assert_array_equal(learner.act_batched(obs), alone)


@pytest.mark.parametrize("name", LEARNERS)
def test_batched_evaluation_of_a_learner_is_its_evaluation_episode_after_episode(name):
    torch.set_num_threads(1)
    algo, env_options, moves, config = LEARNERS[name]
    env = Moves(UAVNetworkEnv(mission_s=100.0, **env_options), moves)
    learner = make_learner(algo, env, DDPGConfig(**config), seed=0)
    expected = evaluate(env, lambda obs: learner.act(obs, explore=False), 3, seed=10_000)
    batched = BatchedMoves(BatchedUAVNetwork(env.config, 3), moves)
    assert json.dumps(evaluate_batched(batched, learner.act_batched, seed=10_000)) == json.dumps(expected)


def test_batched_moves_shape_each_mission_as_the_moves_shape_it():
    # Random commands in a target frame with scored candidates: the aim at this step's chosen candidate, the fit to
    # whole slots and the slide along the edge all act, mission by mission.
    config = MovesConfig(frame="target", heading_limit_deg=90.0, fit_slots=True, stay_in_area=True)
    envs = [Moves(UAVNetworkEnv(num_uavs=2, association="learned", mission_s=40.0), config) for _ in range(3)]
    batched = BatchedMoves(BatchedUAVNetwork(envs[0].config, 3), config)
    rng = np.random.default_rng(0)
    space = batched.single_action_space
    obs, _ = batched.reset(seed=[4, 5, 6])
    for env, o, seed in zip(envs, obs, [4, 5, 6]):
        alone, _ = env.reset(seed=seed)
        np.testing.assert_array_equal(np.stack(list(alone.values())), o)
    for _ in range(30):
        actions = rng.uniform(space.low, space.high, (3, 2) + space.shape)
        obs, rewards, _, _, infos = batched.step(actions)
        for b, env in enumerate(envs):
            alone, reward, _, _, info = env.step(dict(zip(env.possible_agents, actions[b])))
            np.testing.assert_array_equal(np.stack(list(alone.values())), obs[b])
            np.testing.assert_array_equal(np.stack([info[a]["move"] for a in env.possible_agents]), infos["move"][b])
            assert list(reward.values()) == rewards[b].tolist()


def test_batched_moves_name_a_wrongly_shaped_action():
    batched = BatchedMoves(BatchedUAVNetwork(UAVNetworkEnv().config, 2), STRAIGHT)
    batched.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(2, 1, 1\).*got \(2, 1, 2\)"):
        batched.step(np.zeros((2, 1, 2)))
