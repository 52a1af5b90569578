"""Invariants that must hold on every step of many random-action episodes, for N in {1, 2, 5}."""

import numpy as np
import pytest

from marl_uav.envs import UAVNetworkEnv

# The paper's network, and a dense one (small area, fast traffic) where random flight hovers often.
SETTINGS = {
    "paper": {},
    "dense": dict(area_width_m=100.0, area_height_m=100.0, start_box_m=(10.0, 90.0), num_devices=30,
                  mobile_devices=10, mission_s=200.0, interference="co_channel", arrival_check="segment"),
}


@pytest.mark.parametrize("num_uavs", [1, 2, 5])
@pytest.mark.parametrize("setting", sorted(SETTINGS))
def test_invariants_over_random_episodes(num_uavs, setting):
    env = UAVNetworkEnv(num_uavs=num_uavs, **SETTINGS[setting])
    cfg = env.config
    rng = np.random.default_rng(num_uavs)
    served_total = 0
    for seed in range(3):
        _, infos = env.reset(seed=seed)
        info_shapes = {a: {k: np.shape(v) for k, v in info.items()} for a, info in infos.items()}
        hovers = np.zeros(num_uavs)
        previous_busy, previous_targets = np.zeros(num_uavs, bool), env.targets
        while env.agents:
            actions = {a: rng.uniform([-0.2, -1.2], [1.2, 1.2]) for a in env.agents}  # some out of the box
            obs, rewards, _, trunc, infos = env.step(actions)
            buffers, positions, targets = env.buffers_packets, env.uav_positions_m, env.targets
            assert np.all((buffers >= 0) & (buffers <= cfg.buffer_capacity_packets))
            assert np.all((positions >= 0) & (positions <= [cfg.area_width_m, cfg.area_height_m]))
            assert len(set(targets.tolist())) == num_uavs and np.all((targets >= 0) & (targets < cfg.num_devices))
            still_busy = previous_busy & env.busy
            assert np.array_equal(targets[still_busy], previous_targets[still_busy])  # a hover keeps its target
            for i, agent in enumerate(env.possible_agents):
                assert env.observation_space(agent).contains(obs[agent])
                assert np.isfinite(rewards[agent])
                hovers[i] += infos[agent]["hover_device"] >= 0
                assert {k: np.shape(v) for k, v in infos[agent].items()} == info_shapes[agent]  # fixed keys, shapes
            previous_busy, previous_targets = env.busy, targets
        episode = env.episode_summary()
        mission = episode["team"]["mission_time_s"]
        assert mission >= cfg.mission_s
        for i, agent in enumerate(env.possible_agents):
            m = episode["per_uav"][agent]
            assert m["flight_time_s"] + m["hover_time_s"] == pytest.approx(mission)
            assert m["served"] == hovers[i]
            for key in ("flight_energy_j", "hover_energy_j", "harvested_energy_uj", "sum_rate", "data_collected_mbit"):
                assert m[key] >= 0
            assert m["flight_energy_j"] >= 126.0 * m["flight_time_s"] - 1e-6  # P(V) >= its minimum
        assert episode["team"]["packets_lost"] >= 0 and episode["team"]["overflow"] >= 0
        served_total += episode["team"]["served"]
    if setting == "dense":
        assert served_total > 0  # the invariants above were exercised on hovers too
