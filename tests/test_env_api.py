"""The env's contract: spaces, state, infos, determinism, vector rewards, bad input (PettingZoo's own tests
of it are in test_clients.py)."""

import math

import numpy as np
import pytest

from marl_uav.envs import UAVNetworkEnv
from marl_uav.metrics import TEAM_METRICS, UAV_METRICS


def random_actions(env, rng):
    return {a: rng.uniform([0.0, -1.0], [1.0, 1.0]) for a in env.agents}


def run_episode(env, seed, action_seed=0):
    """All (obs, rewards, truncations, infos) of one episode with seeded random actions."""
    rng = np.random.default_rng(action_seed)
    trace = [env.reset(seed=seed)]
    while env.agents:
        obs, rew, term, trunc, info = env.step(random_actions(env, rng))
        trace.append((obs, rew, trunc, info))
    return trace


def assert_same(a, b):
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            assert_same(a[k], b[k])
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            assert_same(x, y)
    elif isinstance(a, np.ndarray):
        np.testing.assert_array_equal(a, b)
    else:
        assert a == b


def test_metadata_and_spaces():
    env = UAVNetworkEnv(num_uavs=4, num_devices=50)
    assert env.metadata["name"] == "uav_network_v0"
    assert env.metadata["is_parallelizable"] is True
    assert "render_modes" in env.metadata
    assert env.possible_agents == ["uav_0", "uav_1", "uav_2", "uav_3"]
    assert env.observation_space("uav_1").shape == (6 + 2 * 3,)
    assert env.action_space("uav_2").low.tolist() == [0.0, -1.0]
    assert env.state_space.shape == (6 * 4 + 50 + 2,)
    assert env.observation_space("uav_0") is env.observation_space("uav_0")
    with pytest.raises(ValueError, match="uav_9"):
        env.action_space("uav_9")


def test_observation_follows_the_spec_formula():
    env = UAVNetworkEnv(num_uavs=2)
    obs, info = env.reset(seed=3)
    pos, dev = env.uav_positions_m, env.device_positions_m
    for i, agent in enumerate(env.agents):
        target = dev[info[agent]["target"]]
        full = np.count_nonzero(env.buffers_packets >= 5000)
        expected = [*(target - pos[i]) / 400, *pos[i] / 400, 0.0, full / 100, *(pos[1 - i] - pos[i]) / 400]
        np.testing.assert_allclose(obs[agent], expected, rtol=1e-6, atol=1e-7)


def test_state_holds_uavs_targets_buffers_and_time():
    env = UAVNetworkEnv(num_uavs=2)
    env.reset(seed=5)
    state = env.state()
    pos, targets = env.uav_positions_m, env.device_positions_m[env.targets]
    np.testing.assert_allclose(state[0:2], pos[0] / 400, rtol=1e-6)
    np.testing.assert_allclose(state[2:4], targets[0] / 400, rtol=1e-6)
    np.testing.assert_allclose(state[6:8], pos[1] / 400, rtol=1e-6)
    np.testing.assert_allclose(state[13:113], env.buffers_packets / 5000, rtol=1e-6)
    assert state[-1] == 0.0 and env.state_space.contains(state)


def test_a_seed_determines_the_whole_episode():
    a = run_episode(UAVNetworkEnv(num_uavs=2), seed=11)
    b = run_episode(UAVNetworkEnv(num_uavs=2), seed=11)
    assert len(a) > 500
    assert_same(a, b)


def test_resetting_with_the_same_seed_replays_the_episode():
    env = UAVNetworkEnv(layout="per_episode")
    assert_same(run_episode(env, seed=4), run_episode(env, seed=4))


def test_different_seeds_give_different_episodes():
    a = run_episode(UAVNetworkEnv(), seed=1)
    b = run_episode(UAVNetworkEnv(), seed=2)
    assert not np.array_equal(a[0][0]["uav_0"], b[0][0]["uav_0"])


def test_fixed_layout_keeps_the_device_map_and_per_episode_redraws_it():
    fixed = UAVNetworkEnv(mobile_devices=0)
    fixed.reset(seed=1)
    first = fixed.device_positions_m
    fixed.reset(seed=2)
    np.testing.assert_array_equal(first, fixed.device_positions_m)
    fresh = UAVNetworkEnv(layout="per_episode")
    fresh.reset(seed=1)
    first = fresh.device_positions_m
    fresh.reset(seed=2)
    assert not np.array_equal(first, fresh.device_positions_m)


def test_vector_reward_contract():
    scalar_env, vector_env = UAVNetworkEnv(num_uavs=2), UAVNetworkEnv(num_uavs=2, vector_reward=True)
    weights = np.array(scalar_env.config.weights)
    rng_a, rng_b = np.random.default_rng(0), np.random.default_rng(0)
    scalar_env.reset(seed=0)
    vector_env.reset(seed=0)
    assert vector_env.reward_space("uav_0").shape == (4,)
    assert set(vector_env.reward_spaces) == set(vector_env.possible_agents)
    for _ in range(50):
        _, r_scalar, _, _, info_s = scalar_env.step(random_actions(scalar_env, rng_a))
        _, r_vector, _, _, info_v = vector_env.step(random_actions(vector_env, rng_b))
        for agent in scalar_env.possible_agents:
            vec = r_vector[agent]
            assert vec.dtype == np.float32 and vec.shape == (4,)
            assert vector_env.reward_space(agent).contains(vec)
            np.testing.assert_array_equal(vec, info_v[agent]["reward_vector"])
            np.testing.assert_array_equal(vec, info_s[agent]["reward_vector"])
            assert r_scalar[agent] == pytest.approx(float(vec.astype(np.float64) @ weights), rel=1e-5, abs=1e-3)


def test_the_episode_summary_is_a_method_and_every_info_has_the_same_keys():
    env = UAVNetworkEnv(num_uavs=2, mission_s=30.0)
    trace = run_episode(env, seed=0)
    _, _, trunc, info = trace[-1]
    assert all(trunc.values()) and env.agents == []
    episode = env.episode_summary()
    assert set(episode["per_uav"]) == {"uav_0", "uav_1"}
    assert episode["team"]["mission_time_s"] >= 30.0
    assert tuple(episode["team"]) == (*TEAM_METRICS, "mission_time_s")
    assert all(tuple(metrics) == UAV_METRICS for metrics in episode["per_uav"].values())
    keys = ["reward_vector", "target", "busy", "hover_device", "hover_rate_bps", "hover_duration_s",
            "hover_charged_devices"]
    assert all(list(step[-1][agent]) == keys for step in trace for agent in ("uav_0", "uav_1"))


def test_the_summary_grows_during_the_episode_and_stays_until_the_next_reset():
    env = UAVNetworkEnv(mission_s=40.0)
    env.reset(seed=0)
    assert env.episode_summary()["team"]["flight_time_s"] == 0.0
    env.step({"uav_0": [0.5, 0.0]})
    assert env.episode_summary()["team"]["flight_time_s"] == 1.0
    while env.agents:
        env.step({"uav_0": [0.5, 0.0]})
    final = env.episode_summary()
    assert final == env.episode_summary() and final["team"]["mission_time_s"] >= 40.0
    env.reset(seed=1)
    assert env.episode_summary()["team"]["mission_time_s"] == 0.0
    with pytest.raises(ValueError, match="before reset"):
        UAVNetworkEnv().episode_summary()


def test_episode_info_puts_the_summary_in_the_last_steps_infos():
    env = UAVNetworkEnv(num_uavs=2, mission_s=30.0, episode_info=True)
    trace = run_episode(env, seed=0)
    assert all(step[-1]["uav_1"]["episode"] == env.episode_summary() for step in trace[-1:])
    assert all("episode" not in step[-1]["uav_0"] for step in trace[:-1])


def test_the_info_reward_vector_is_a_copy_of_the_reward():
    env = UAVNetworkEnv(num_uavs=2, vector_reward=True)
    env.reset(seed=0)
    _, rewards, _, _, infos = env.step({"uav_0": [0.5, 0.0], "uav_1": [0.5, 1.0]})
    before = infos["uav_0"]["reward_vector"].copy()
    rewards["uav_0"] *= 0.0  # what MOMAland's NormalizeReward does in place
    np.testing.assert_array_equal(infos["uav_0"]["reward_vector"], before)
    assert before.any()


def test_max_cycles_truncates_after_that_many_steps():
    env = UAVNetworkEnv(num_uavs=2, max_cycles=7)
    trace = run_episode(env, seed=0)
    assert len(trace) == 1 + 7 and all(trace[-1][2].values())
    assert not any(any(step[2].values()) for step in trace[1:-1])
    assert len(run_episode(UAVNetworkEnv(num_uavs=2, max_cycles=10_000, mission_s=20.0), seed=0)) == 1 + 20


def test_clipped_actions_act_like_the_box_edges():
    a, b = UAVNetworkEnv(), UAVNetworkEnv()
    a.reset(seed=0)
    b.reset(seed=0)
    obs_a = a.step({"uav_0": np.array([3.0, -7.0])})[0]
    obs_b = b.step({"uav_0": np.array([1.0, -1.0])})[0]
    np.testing.assert_array_equal(obs_a["uav_0"], obs_b["uav_0"])


@pytest.mark.parametrize(
    "actions, message",
    [
        ({"uav_0": [np.nan, 0.0], "uav_1": [0.5, 0.0]}, "uav_0.*not finite"),
        ({"uav_0": [0.5, 0.0], "uav_1": [math.inf, 0.0]}, "uav_1.*not finite"),
        ({"uav_0": [0.5, 0.0, 1.0], "uav_1": [0.5, 0.0]}, "uav_0.*shape"),
        ({"uav_0": [[0.5], [0.0]], "uav_1": [0.5, 0.0]}, "uav_0.*shape"),
        ({"uav_0": "fast", "uav_1": [0.5, 0.0]}, "uav_0"),
        ({"uav_0": [0.5, 0.0]}, r"missing \['uav_1'\]"),
        ({"uav_0": [0.5, 0.0], "uav_1": [0.5, 0.0], "uav_7": [0.5, 0.0]}, r"unknown \['uav_7'\]"),
    ],
)
def test_bad_actions_raise_naming_the_agent(actions, message):
    env = UAVNetworkEnv(num_uavs=2)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.step(actions)


def test_stepping_after_the_end_is_an_error():
    env = UAVNetworkEnv(mission_s=3.0)
    run_episode(env, seed=0)
    with pytest.raises(ValueError, match="after the episode ended"):
        env.step({"uav_0": [0.5, 0.0]})


def test_stepping_before_reset_says_so_also_after_a_reset_that_failed():
    with pytest.raises(ValueError, match=r"before reset\(\)"):
        UAVNetworkEnv().step({"uav_0": [0.5, 0.0]})
    env = UAVNetworkEnv(num_devices=3, mobile_devices=0)
    with pytest.raises(ValueError, match="buffers_packets"):
        env.reset(seed=0, options={"buffers_packets": [1.0]})
    with pytest.raises(ValueError, match=r"before reset\(\) \(or after a reset that failed\)"):
        env.step({"uav_0": [0.5, 0.0]})


@pytest.mark.parametrize("actions", [None, [[0.5, 0.0], [0.5, 0.0]], np.zeros((2, 2))])
def test_actions_that_are_not_a_dict_are_a_value_error(actions):
    env = UAVNetworkEnv(num_uavs=2)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="dict of agent name -> action"):
        env.step(actions)


def test_bad_reset_options_are_named():
    env = UAVNetworkEnv(num_devices=3, mobile_devices=0)
    with pytest.raises(ValueError, match="buffers_packets"):
        env.reset(seed=0, options={"buffers_packets": [1.0, 2.0]})
    with pytest.warns(UserWarning, match="teleport"):
        env.reset(seed=0, options={"teleport": True})


def test_an_unsupported_render_mode_is_named():
    with pytest.raises(ValueError, match="'ansi'.*'human', 'rgb_array'"):
        UAVNetworkEnv(render_mode="ansi")


@pytest.mark.parametrize("seed, error", [(-1, ValueError), ("abc", TypeError), (1.5, TypeError), (True, TypeError)])
def test_a_bad_reset_seed_gets_the_envs_message_naming_it(seed, error):
    with pytest.raises(error, match=rf"reset\(seed={seed!r}\): the seed must be an integer >= 0 or None"):
        UAVNetworkEnv().reset(seed=seed)
    UAVNetworkEnv().reset(seed=np.int64(3))  # numpy's integers are integers
