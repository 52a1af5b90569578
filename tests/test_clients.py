"""The clients users drive the env with, unchanged: PettingZoo's own tests, TorchRL, SuperSuit, MOMAland.

Each test checks what the client hands back (shapes, the state, episode ends, the same numbers as
the env stepped by hand), not only that nothing raised.
"""

import warnings

import numpy as np
import pytest
import supersuit
import torch
from momaland.test.api_test import api_test as momaland_api_test
from momaland.utils.conversions import mo_parallel_to_aec
from pettingzoo.test import api_test, max_cycles_test, parallel_api_test, parallel_seed_test, seed_test
from pettingzoo.test.state_test import state_test
from torchrl.envs.libs.pettingzoo import PettingZooWrapper
from torchrl.envs.utils import check_env_specs

import marl_uav.envs
from marl_uav.envs import Moves, MovesConfig, UAVNetworkEnv, env as aec_env, parallel_env

SIZES = [1, 3, 8]
SHORT = dict(mission_s=60.0)  # PettingZoo's tests run many cycles; a short mission ends episodes within them


@pytest.fixture(autouse=True)
def _quiet_client_warnings():
    """TorchRL warns that it was tested with another PettingZoo version; that is not what is tested here."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="PettingZoo in TorchRL")
        yield


# ---------------------------------------------------------------------------------------------- PettingZoo
@pytest.mark.filterwarnings("ignore:reset ignores unknown option")  # the test passes options={"options": 1}
@pytest.mark.parametrize("num_uavs", SIZES)
def test_pettingzoo_parallel_api(num_uavs):
    parallel_api_test(parallel_env(num_uavs=num_uavs, **SHORT), num_cycles=200)


@pytest.mark.filterwarnings("ignore:reset ignores unknown option")
@pytest.mark.parametrize("num_uavs", SIZES)
def test_pettingzoo_aec_api(num_uavs):
    api_test(aec_env(num_uavs=num_uavs, **SHORT), num_cycles=200)


@pytest.mark.parametrize("num_uavs", SIZES)
def test_pettingzoo_seed_tests(num_uavs):
    seed_test(lambda: aec_env(num_uavs=num_uavs), num_cycles=100)
    parallel_seed_test(lambda: parallel_env(num_uavs=num_uavs), num_cycles=100)


@pytest.mark.parametrize("num_uavs", SIZES)
def test_pettingzoo_state(num_uavs):
    state_test(aec_env(num_uavs=num_uavs), parallel_env(num_uavs=num_uavs), num_cycles=50)


def test_pettingzoo_max_cycles():
    max_cycles_test(marl_uav.envs)  # the module's parallel_env(max_cycles=4) and env(max_cycles=4)


# ---------------------------------------------------------------------------------------------- TorchRL
@pytest.mark.parametrize("num_uavs", SIZES)
def test_torchrl_specs_check(num_uavs):
    check_env_specs(PettingZooWrapper(env=UAVNetworkEnv(num_uavs=num_uavs), return_state=True, use_mask=False))


@pytest.mark.parametrize("num_uavs", SIZES)
def test_torchrl_rollout_through_two_episode_ends_is_the_env_stepped_by_hand(num_uavs):
    seed, steps = 5, 1300
    wrapped = PettingZooWrapper(env=UAVNetworkEnv(num_uavs=num_uavs), return_state=True, use_mask=False, seed=seed)
    torch.manual_seed(0)  # TorchRL samples the random actions with torch's generator
    td = wrapped.rollout(steps, break_when_any_done=False)
    env = UAVNetworkEnv(num_uavs=num_uavs)
    obs_dim = 6 + 2 * (num_uavs - 1)
    assert td["uav", "observation"].shape == (steps, num_uavs, obs_dim)
    assert td["uav", "action"].shape == (steps, num_uavs, 2)
    assert td["next", "uav", "reward"].shape == (steps, num_uavs, 1)
    assert td["state"].shape == td["next", "state"].shape == (steps, *env.state_space.shape)
    assert td["next", "uav", "info", "reward_vector"].shape == (steps, num_uavs, 4)
    ends = torch.nonzero(td["next", "done"].squeeze(-1)).flatten().tolist()
    assert len(ends) >= 2  # two episodes ended and TorchRL reset the env in between

    # Replay the rollout's actions on an env of our own: TorchRL seeds the env once, then resets it without a seed.
    env.reset(seed=seed)
    obs, _ = env.reset()
    agents = env.possible_agents
    for t in range(steps):
        np.testing.assert_array_equal(td["uav", "observation"][t].numpy(), np.stack([obs[a] for a in agents]))
        np.testing.assert_array_equal(td["state"][t].numpy(), env.state())
        actions = dict(zip(agents, td["uav", "action"][t].numpy()))
        obs, rewards, _, truncations, infos = env.step(actions)
        np.testing.assert_allclose(td["next", "uav", "reward"][t, :, 0].numpy(), [rewards[a] for a in agents],
                                   rtol=1e-6)
        np.testing.assert_array_equal(td["next", "state"][t].numpy(), env.state())
        assert td["next", "uav", "info", "target"][t].tolist() == [float(infos[a]["target"]) for a in agents]
        assert bool(td["next", "done"][t]) == all(truncations.values())
        if all(truncations.values()):
            obs, _ = env.reset()


#: The tuned learner's moves (configs/learners/tuned.yaml): the action is the speed alone, flown at the target.
SPEED_ONLY = MovesConfig(frame="target", heading_limit_deg=0.0, fit_slots=True, stay_in_area=True)


def test_torchrl_drives_the_moves_wrapper_and_gets_its_moves():
    moved = Moves(UAVNetworkEnv(num_uavs=3, mobile_devices=0), SPEED_ONLY)
    check_env_specs(PettingZooWrapper(env=moved, return_state=True, use_mask=False))
    wrapped = PettingZooWrapper(env=Moves(UAVNetworkEnv(num_uavs=3, mobile_devices=0), SPEED_ONLY),
                                return_state=True, use_mask=False, seed=2)
    torch.manual_seed(0)
    td = wrapped.rollout(400, break_when_any_done=False)
    assert td["uav", "action"].shape == (400, 3, 1)  # the speed alone
    assert td["next", "uav", "info", "move"].shape == (400, 3, 2)  # the move flown: speed, yaw off the bearing
    flown = td["next", "uav", "info", "move"][..., 1].abs()
    assert (flown < 1e-5).float().mean() > 0.9  # straight at the target but where the area's edge turned it
    assert td["next", "uav", "info", "reward_vector"][..., 0].gt(0).any()  # random speeds at the targets serve some
    assert list(wrapped._env.stats.per_uav["rejected_moves"]) == [0, 0, 0]  # stay_in_area: none rejected


def test_supersuit_vectorises_the_moves_wrapper():
    num_uavs, copies = 3, 2
    vector = supersuit.pettingzoo_env_to_vec_env_v1(Moves(UAVNetworkEnv(num_uavs=num_uavs, mission_s=40.0),
                                                          SPEED_ONLY))
    vector = supersuit.concat_vec_envs_v1(vector, copies, num_cpus=0, base_class="gymnasium")
    assert vector.action_space.shape == (1,)
    vector.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(45):
        obs, rewards, _, truncations, infos = vector.step(rng.uniform(0, 1, (copies * num_uavs, 1)))
        assert obs.shape == (copies * num_uavs, 6 + 2 * (num_uavs - 1)) and all(i["move"].shape == (2,) for i in infos)
    assert truncations.sum() == 0  # reset after the first mission's end, running the second


# ---------------------------------------------------------------------------------------------- SuperSuit
def test_supersuit_vector_env_runs_across_episode_ends_and_carries_the_summary():
    num_uavs, copies, mission_s = 3, 2, 50.0
    vector = supersuit.pettingzoo_env_to_vec_env_v1(UAVNetworkEnv(num_uavs=num_uavs, mission_s=mission_s,
                                                                  episode_info=True))
    vector = supersuit.concat_vec_envs_v1(vector, copies, num_cpus=0, base_class="gymnasium")
    obs, infos = vector.reset(seed=0)
    assert obs.shape == (copies * num_uavs, 6 + 2 * (num_uavs - 1)) and len(infos) == copies * num_uavs
    rng = np.random.default_rng(0)
    ends = []
    for t in range(2 * int(mission_s) + 5):
        obs, rewards, terminations, truncations, infos = vector.step(rng.uniform([0, -1], [1, 1], (copies * num_uavs, 2)))
        assert obs.shape == (copies * num_uavs, 6 + 2 * (num_uavs - 1)) and rewards.shape == (copies * num_uavs,)
        assert not terminations.any()
        if truncations.any():
            assert truncations.all()  # every UAV of every copy: the missions are the same length
            assert all(info["episode"]["team"]["mission_time_s"] >= mission_s for info in infos)
            ends.append(t)
        else:
            assert all("episode" not in info for info in infos)
    assert len(ends) == 2 and ends[0] + 1 == ends[1] - ends[0]  # the env was reset and ran a whole mission again


# ---------------------------------------------------------------------------------------------- MOMAland
@pytest.mark.filterwarnings("ignore:reset ignores unknown option")
def test_momaland_api_through_mo_parallel_to_aec():
    momaland_api_test(mo_parallel_to_aec(UAVNetworkEnv(num_uavs=3, vector_reward=True, **SHORT)), num_cycles=200)
