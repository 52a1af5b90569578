"""The batched env runs B missions as B PettingZoo envs would, bit for bit: same seeds and actions, same
observations, rewards, truncations, infos and episode summaries, across auto-resets, for every option it covers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from marl_uav.envs import UAVNetworkEnv
from marl_uav.envs.batched import BatchedUAVNetwork

INFO_KEYS = ("target", "busy", "hover_device", "hover_rate_bps", "hover_duration_s", "hover_charged_devices")
BATTERY_KEYS = ("battery_fraction", "landed", "lost")


def heading_actions(obs: np.ndarray, rng: np.random.Generator, noise: float, dim: int) -> np.ndarray:
    """(B, N, dim): towards each UAV's target at a random speed (0 now and then, which lands a UAV on a base), with
    some random moves, so that missions hover, jump, release, land and reject moves at the area's edge; the
    options' parts (climb, scores) at random."""
    yaw = np.arctan2(obs[..., 1], obs[..., 0]) / math.pi
    speed = np.where(rng.random(yaw.shape) < 0.1, 0.0, rng.uniform(0.2, 1.0, size=yaw.shape))  # 0: may land
    wild = rng.random(yaw.shape) < noise
    yaw = np.where(wild, rng.uniform(-1, 1, size=yaw.shape), yaw)
    rest = rng.uniform(-1, 1, size=yaw.shape + (dim - 2,))
    return np.concatenate((speed[..., None], yaw[..., None], rest), axis=-1)


def run_both(fields: dict, num_envs: int, steps: int, seed: int = 7, noise: float = 0.3) -> int:
    """Step ``num_envs`` PettingZoo envs and one batched env side by side for ``steps`` steps with the same actions,
    asserting that every output agrees exactly; returns the episodes completed."""
    batched = BatchedUAVNetwork(num_envs=num_envs, **fields)
    envs = [UAVNetworkEnv(**fields) for _ in range(num_envs)]
    agents = envs[0].possible_agents
    obs_b, infos_b = batched.reset(seed=[seed + k for k in range(num_envs)])
    singles = [env.reset(seed=seed + k) for k, env in enumerate(envs)]
    for k, (obs, infos) in enumerate(singles):
        assert np.array_equal(obs_b[k], np.stack([obs[a] for a in agents]))
        assert np.array_equal(infos_b["target"][k], [infos[a]["target"] for a in agents])
    rng = np.random.default_rng(seed)
    ended = [False] * num_envs
    episodes = 0
    for _ in range(steps):
        actions = heading_actions(obs_b, rng, noise, batched.single_action_space.shape[0]).astype(np.float32)
        obs_b, rew_b, term_b, trunc_b, infos_b = batched.step(actions)
        for k, env in enumerate(envs):
            if ended[k]:  # next-step auto-reset: this step restarts the mission
                obs, infos = env.reset()
                ended[k] = False
                assert np.array_equal(obs_b[k], np.stack([obs[a] for a in agents]))
                assert not rew_b[k].any() and not trunc_b[k].any()
                assert np.array_equal(infos_b["target"][k], [infos[a]["target"] for a in agents])
                continue
            obs, rew, term, trunc, infos = env.step(dict(zip(agents, actions[k])))
            assert np.array_equal(obs_b[k], np.stack([obs[a] for a in agents])), (k, env.mission_time_s)
            assert rew_b[k].tolist() == [rew[a] for a in agents], (k, env.mission_time_s)
            assert trunc_b[k].tolist() == [trunc[a] for a in agents]
            assert term_b[k].tolist() == [term[a] for a in agents]
            assert np.array_equal(infos_b["reward_vector"][k], np.stack([infos[a]["reward_vector"] for a in agents]))
            for key in INFO_KEYS + (BATTERY_KEYS if "battery_fraction" in infos[agents[0]] else ()):
                assert infos_b[key][k].tolist() == [infos[a][key] for a in agents], (key, k, env.mission_time_s)
            if not env.agents:
                ended[k] = True
                episodes += 1
                assert infos_b["episode"][k] == env.episode_summary()
            else:
                assert k not in infos_b["episode"]
                assert batched.episode_summary(k) == env.episode_summary()
    return episodes


def test_batched_missions_are_the_pettingzoo_missions_at_n1():
    assert run_both({"mission_s": 120.0}, num_envs=3, steps=260) >= 3


@pytest.mark.parametrize("fields", [
    {"num_uavs": 3},
    {"num_uavs": 3, "association": "nearest", "team_reward": True},
    {"num_uavs": 2, "arrival_check": "segment", "device_layout": "clustered", "include_hover_energy": True},
    {"num_uavs": 4, "layout": "per_episode", "num_channels": 2, "mobile_devices": 0, "num_devices": 30},
    {"num_uavs": 2, "max_cycles": 40, "mobility_interval_s": 0.5},
    {"num_uavs": 3, "flight": "3d", "safety_distance_m": 30.0},
    {"num_uavs": 1, "flight": "3d"},
    {"num_uavs": 3, "hover_release": "exact", "objective": "data"},
    {"num_uavs": 2, "objective": "data", "team_reward": True, "safety_distance_m": 40.0},
    {"num_uavs": 3, "num_channels": 2, "channel_choice": "learned"},
    {"num_uavs": 4, "interference": "co_channel", "dc_radius_m": 25.0},
    {"num_uavs": 4, "interference": "co_channel", "num_channels": 2, "channel_choice": "learned", "objective": "data",
     "flight": "3d", "dc_radius_m": 25.0},
    {"num_uavs": 3, "association": "learned", "candidates_k": 4},
    {"num_uavs": 4, "association": "learned", "candidates_k": 3, "num_devices": 600, "objective": "data",
     "dc_radius_m": 25.0},
    {"num_uavs": 1, "association": "learned", "device_layout": "clustered"},
    {"num_uavs": 3, "battery_j": 8_000.0, "num_bases": 2, "base_radius_m": 60.0, "ages": True, "age_price": 1e-3,
     "objective": "data"},
    {"num_uavs": 2, "battery_j": 9_000.0, "recharge": "swap", "swap_s": 5.0, "base_radius_m": 150.0,
     "hover_release": "exact", "interference": "co_channel", "dc_radius_m": 25.0},
    {"num_uavs": 1, "battery_j": 6_000.0, "ages": True, "base_radius_m": 200.0},
    {"num_uavs": 1, "battery_j": 4_000.0, "age_price": 1e-3, "ages": True, "objective": "data",
     "lost_uav_penalty": 77.0},
    {"num_uavs": 2, "ages": True, "association": "learned", "flight": "3d"},
], ids=["n3", "nearest-team", "segment-clustered-hover-energy", "per-episode-static", "max-cycles-fast-moves",
        "3d-n3", "3d-n1", "exact-data", "data-team", "learned-channels", "co-channel", "co-channel-learned-data-3d",
        "learned", "learned-j600-data", "learned-n1-clustered", "batteries-ages-price-data",
        "batteries-swap-exact-co-channel", "batteries-ages-n1", "lost-n1", "ages-learned-3d"])
def test_batched_missions_are_the_pettingzoo_missions_for_each_option(fields):
    run_both({"mission_s": 90.0, **fields}, num_envs=3, steps=150)


def test_batched_env_names_a_bad_action():
    env = BatchedUAVNetwork(num_envs=2, num_uavs=2)
    env.reset(seed=0)
    actions = np.zeros((2, 2, 2))
    actions[1, 0, 1] = np.nan
    with pytest.raises(ValueError, match="mission 1, uav_0"):
        env.step(actions)
    with pytest.raises(ValueError, match=r"shape \(2, 2, 2\)"):
        env.step(np.zeros((2, 2)))


def test_a_partial_reset_restarts_only_the_masked_missions():
    env = BatchedUAVNetwork(num_envs=3, num_uavs=2, mission_s=30.0)
    first, _ = env.reset(seed=5)
    moved = env.step(np.full((3, 2, 2), 0.5))[0]
    obs, infos = env.reset(options={"reset_mask": np.array([False, True, False])})
    assert np.array_equal(obs[[0, 2]], moved[[0, 2]])
    single = UAVNetworkEnv(num_uavs=2, mission_s=30.0)
    single.reset(seed=6)
    again, _ = single.reset()  # mission 1's next episode
    assert np.array_equal(obs[1], np.stack([again[a] for a in single.possible_agents]))
    with pytest.raises(ValueError, match="reset_mask"):
        env.reset(options={"reset_mask": [1, 0, 1]})


def test_torchrl_face_passes_its_spec_check_and_is_the_core_stepped_by_hand():
    torch = pytest.importorskip("torch")
    from torchrl.envs.utils import check_env_specs

    from marl_uav.envs.torchrl_batched import BatchedTorchRLEnv

    fields = {"num_uavs": 2, "mission_s": 15.0}
    env = BatchedTorchRLEnv(num_envs=3, **fields)
    check_env_specs(env)
    env.set_seed(11)
    torch.manual_seed(0)
    rollout = env.rollout(40, break_when_any_done=False)
    assert rollout.batch_size == (3, 40) and rollout["next", "done"].sum() >= 3
    core = BatchedUAVNetwork(num_envs=3, **fields)
    obs, _ = core.reset(seed=11)
    for t in range(40):
        assert np.array_equal(rollout["agents", "observation"][:, t].numpy(), obs)
        obs, rewards, _, truncations, _ = core.step(rollout["agents", "action"][:, t].numpy())
        assert np.array_equal(rollout["next", "agents", "observation"][:, t].numpy(), obs)
        assert np.array_equal(rollout["next", "agents", "reward"][:, t, :, 0].numpy(), rewards.astype(np.float32))
        assert np.array_equal(rollout["next", "done"][:, t, 0].numpy(), truncations.all(axis=1))
        if truncations.any():
            obs, _ = core.reset(options={"reset_mask": truncations.all(axis=1)})


def test_torchrl_collector_gathers_frames_from_the_batched_env():
    pytest.importorskip("torch")
    from torchrl.collectors import Collector

    from marl_uav.envs.torchrl_batched import BatchedTorchRLEnv

    env = BatchedTorchRLEnv(num_envs=8, num_uavs=2, mission_s=10.0)
    collector = Collector(env, policy=None, frames_per_batch=160, total_frames=320)
    batches = [batch for batch in collector]
    collector.shutdown()
    assert len(batches) == 2 and batches[0].numel() == 160
    assert batches[0]["next", "agents", "reward"].shape[-2:] == (2, 1)
