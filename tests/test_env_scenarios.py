"""Hand-built scenarios whose outcome is worked out by hand from SPEC sections 1-3."""

import math

import numpy as np
import pytest

from marl_uav.envs import UAVNetworkEnv
from marl_uav.physics import channel_gain, uplink_rate_bps

P_HOV = 79.86 + 88.63


def quiet_env(**overrides):
    """Three devices without traffic or mobility, so that every number below is deterministic."""
    return UAVNetworkEnv(num_devices=3, mobile_devices=0, **overrides)


def pin(env, uavs, devices, buffers, rates=(0.0, 0.0, 0.0)):
    return env.reset(
        seed=0,
        options={"uav_positions_m": uavs, "device_positions_m": devices, "buffers_packets": buffers, "arrival_rates_pps": rates},
    )


def test_one_uav_hover_by_hand():
    env = quiet_env()
    _, info = pin(env, [[100.0, 100.0]], [[105.0, 100.0], [120.0, 100.0], [300.0, 300.0]], [2500.0, 1000.0, 100.0])
    assert info["uav_0"]["target"] == 0
    # Fly 5 m east at 5 m/s and stop right above device 0.
    _, rewards, _, _, infos = env.step({"uav_0": [5.0 / 20.0, 0.0]})
    hover = env.started_hovers["uav_0"]
    # Overhead: R = 1 MHz log2(1 + 1e-5 * 5.0119e-6 / 1e-12) = 5.6758 Mbit/s.
    assert hover.device == 0 and hover.rate_bps == pytest.approx(5.6758e6, rel=1e-4)
    # Q_0 = 10 Mbit * 2500/5000 = 5 Mbit, so t = 5e6 / 5.6758e6 = 0.88094 s.
    assert hover.duration_s == pytest.approx(0.88094, rel=1e-4)
    assert hover.charged.tolist() == [1]  # device 1 is 15 m away (D_eh = 30 m), device 2 far
    info = infos["uav_0"]
    assert (info["hover_device"], info["hover_rate_bps"], info["hover_duration_s"], info["hover_charged_devices"]) \
        == (0, hover.rate_bps, hover.duration_s, 1)
    assert env.mission_time_s == pytest.approx(1.88094, rel=1e-5)
    assert env.buffers_packets[0] == 0.0
    # Device 1 is 15 m away horizontally, d = sqrt(325) = 18.028 m, elevation 33.69 deg,
    # P_LoS = 0.9999933, g = 1e-3 * 18.028^-2.3 = 1.2930e-6, P_r = 12.930 uW, and
    # P_h = (9.079 / (1 + exp(-47083 (12.930e-6 - 2.9e-6))) - 4.2301) / 0.53408 = 2.5496 uW.
    r_dc, r_eh, r_ec, r_aux = infos["uav_0"]["reward_vector"]
    assert r_dc == pytest.approx(5.6758, rel=1e-4)
    assert r_eh == pytest.approx(1 + 2.5496, rel=1e-3)  # one charged device + its uW
    # P(5 m/s) = 80.276 + 62.182 + 1.155 = 143.61 W.
    assert r_ec == pytest.approx(-143.61, abs=0.01)
    assert r_aux == pytest.approx(500.0)  # on the target, no rejections, no full buffer, hover bonus
    assert rewards["uav_0"] == pytest.approx(100 * 5.6758 + 100 * 3.5496 - 5 * 143.61 + 500.0, rel=1e-3)
    stats = env.stats.per_uav
    assert stats["served"][0] == 1 and stats["charged_devices"][0] == 1
    assert stats["harvested_energy_uj"][0] == pytest.approx(2.5496 * 0.88094, rel=1e-3)
    assert stats["flight_energy_j"][0] == pytest.approx(143.61, abs=0.01)
    assert stats["hover_energy_j"][0] == pytest.approx(P_HOV * 0.88094, rel=1e-4)
    assert stats["flight_time_s"][0] + stats["hover_time_s"][0] == pytest.approx(env.mission_time_s)


def test_hover_time_is_data_over_rate():
    env = quiet_env()
    pin(env, [[200.0, 200.0]], [[203.0, 204.0], [50.0, 50.0], [350.0, 50.0]], [5000.0, 10.0, 10.0])
    infos = env.step({"uav_0": [0.0, 0.0]})[4]  # hover in place: 5 m from the target
    gain = channel_gain(math.sqrt(25.0 + 100.0), **env.config.channel_kwargs())
    rate = uplink_rate_bps(gain, **env.config.rate_kwargs())
    assert infos["uav_0"]["hover_duration_s"] == pytest.approx(10e6 / rate)


def test_include_hover_energy_charges_the_hover_in_r_ec():
    env = quiet_env(include_hover_energy=True)
    pin(env, [[100.0, 100.0]], [[100.0, 100.0], [300.0, 300.0], [350.0, 350.0]], [2500.0, 0.0, 0.0])
    infos = env.step({"uav_0": [0.0, 0.0]})[4]
    duration = infos["uav_0"]["hover_duration_s"]
    assert infos["uav_0"]["reward_vector"][2] == pytest.approx(-P_HOV - P_HOV * duration, rel=1e-6)


def test_target_is_the_device_of_highest_priority_and_targets_are_exclusive():
    env = quiet_env(num_uavs=2)
    # q = lambda L / L_max = [4 * 1.0, 20 * 0.06, 8 * 0.2] = [4.0, 1.2, 1.6]
    _, info = pin(env, [[50.0, 50.0], [60.0, 60.0]], [[300.0, 300.0], [200.0, 200.0], [100.0, 300.0]],
                  [5000.0, 300.0, 1000.0], rates=(4.0, 20.0, 8.0))
    assert info["uav_0"]["target"] == 0 and info["uav_1"]["target"] == 2


def test_a_move_out_of_the_area_is_rejected_and_costs_hover_power():
    env = quiet_env()
    pin(env, [[5.0, 200.0]], [[300.0, 200.0], [300.0, 300.0], [350.0, 350.0]], [100.0, 0.0, 0.0])
    obs, _, _, _, infos = env.step({"uav_0": [1.0, 1.0]})  # 20 m due west from x = 5 m
    np.testing.assert_allclose(env.uav_positions_m[0], [5.0, 200.0])
    assert obs["uav_0"][4] == pytest.approx(1 / 400)
    r_dc, r_eh, r_ec, r_aux = infos["uav_0"]["reward_vector"]
    assert r_ec == pytest.approx(-P_HOV)
    assert r_aux == pytest.approx(-100 * (295 / 400) - 10 * 1, rel=1e-6)
    obs = env.step({"uav_0": [1.0, 1.0]})[0]
    assert obs["uav_0"][4] == pytest.approx(2 / 400)  # consecutive
    obs = env.step({"uav_0": [0.5, 0.0]})[0]
    assert obs["uav_0"][4] == 0.0


def test_segment_arrival_catches_a_pass_through_the_disc():
    devices = [[110.0, 103.0], [300.0, 300.0], [350.0, 350.0]]
    endpoint, segment = quiet_env(), quiet_env(arrival_check="segment")
    for env in (endpoint, segment):
        pin(env, [[100.0, 100.0]], devices, [1000.0, 0.0, 0.0])
    # 20 m east ends at (120, 100), 10.44 m from the target; the path passes 3 m from it at (110, 100).
    assert endpoint.step({"uav_0": [1.0, 0.0]})[4]["uav_0"]["hover_device"] == -1
    assert endpoint.started_hovers == {}
    infos = segment.step({"uav_0": [1.0, 0.0]})[4]
    assert infos["uav_0"]["hover_device"] == 0
    np.testing.assert_allclose(segment.uav_positions_m[0], [110.0, 100.0])
    assert infos["uav_0"]["reward_vector"][2] == pytest.approx(-178.30, abs=0.01)  # the slot still costs P(20)


def test_simultaneous_hovers_report_whom_each_one_charges():
    env = UAVNetworkEnv(num_devices=5, mobile_devices=0, num_uavs=2)
    env.reset(seed=0, options={
        "uav_positions_m": [[100.0, 100.0], [300.0, 300.0]],
        "device_positions_m": [[100.0, 100.0], [300.0, 300.0], [120.0, 100.0], [300.0, 280.0], [310.0, 310.0]],
        "buffers_packets": [2500.0, 2000.0, 10.0, 10.0, 10.0], "arrival_rates_pps": [0.0] * 5})
    infos = env.step({"uav_0": [0.0, 0.0], "uav_1": [0.0, 0.0]})[4]
    assert infos["uav_0"]["hover_device"] == 0 and infos["uav_1"]["hover_device"] == 1
    assert env.started_hovers["uav_0"].charged.tolist() == [2]
    assert env.started_hovers["uav_1"].charged.tolist() == [3, 4]
    assert [infos[a]["hover_charged_devices"] for a in ("uav_0", "uav_1")] == [1, 2]
    assert env.stats.per_uav["charged_devices"] == [1, 2]


def test_busy_uavs_ignore_actions_and_the_clock_jumps_when_all_hover():
    env = quiet_env(num_uavs=2)
    pin(env, [[100.0, 100.0], [300.0, 300.0]], [[100.0, 100.0], [300.0, 300.0], [200.0, 50.0]], [2500.0, 1000.0, 0.0])
    infos = env.step({"uav_0": [0.0, 0.0], "uav_1": [0.0, 0.0]})[4]
    t0, t1 = infos["uav_0"]["hover_duration_s"], infos["uav_1"]["hover_duration_s"]
    assert t1 < t0  # the smaller buffer uploads faster
    # Both hovered: the clock jumps to uav_1's end, which is free at once; uav_0 keeps hovering.
    assert env.mission_time_s == pytest.approx(1.0 + t1)
    assert infos["uav_1"]["busy"] is False and infos["uav_0"]["busy"] is True
    before = env.uav_positions_m[0]
    infos = env.step({"uav_0": [1.0, 0.0], "uav_1": [0.0, 0.0]})[4]
    np.testing.assert_array_equal(env.uav_positions_m[0], before)  # its action was ignored
    np.testing.assert_array_equal(infos["uav_0"]["reward_vector"], np.zeros(4, np.float32))
    # uav_0's upload ends at 1 + t0 < 2 + t1, inside that slot: it is free at the slot's end.
    assert infos["uav_0"]["busy"] is False
    stats = env.stats.per_uav
    for i in range(2):
        assert stats["flight_time_s"][i] + stats["hover_time_s"][i] == pytest.approx(env.mission_time_s)
    assert stats["hover_time_s"][0] == pytest.approx(1.0 + t1)  # its hover rounds up to the slot boundary


def test_co_channel_interference_uses_the_other_uplinks_at_the_start():
    devices = [[100.0, 100.0], [104.0, 100.0], [300.0, 300.0]]
    quiet, shared = quiet_env(num_uavs=2), quiet_env(num_uavs=2, interference="co_channel")
    for env in (quiet, shared):
        pin(env, [[100.0, 100.0], [104.0, 100.0]], devices, [3000.0, 2000.0, 0.0])
    r_quiet = quiet.step({"uav_0": [0.0, 0.0], "uav_1": [0.0, 0.0]})[4]["uav_0"]["hover_rate_bps"]
    r_shared = shared.step({"uav_0": [0.0, 0.0], "uav_1": [0.0, 0.0]})[4]["uav_0"]["hover_rate_bps"]
    kw = shared.config.channel_kwargs()
    own, other = channel_gain(10.0, **kw), channel_gain(math.sqrt(16.0 + 100.0), **kw)
    assert r_quiet == pytest.approx(1e6 * math.log2(1 + 1e-5 * own / 1e-12))
    assert r_shared == pytest.approx(1e6 * math.log2(1 + 1e-5 * own / (1e-12 + 1e-5 * other)))


def test_near_collisions_are_counted_per_uav_and_penalised():
    env = quiet_env(num_uavs=2)
    pin(env, [[200.0, 200.0], [203.0, 200.0]], [[50.0, 50.0], [350.0, 350.0], [50.0, 350.0]], [10.0, 10.0, 10.0])
    infos = env.step({"uav_0": [0.0, 0.0], "uav_1": [0.0, 0.0]})[4]
    assert env.stats.per_uav["near_collisions"] == [1.0, 1.0]
    assert env.episode_summary()["team"]["near_collisions"] == 1.0  # the team counts the pair once
    far = quiet_env(num_uavs=2)
    pin(far, [[200.0, 200.0], [220.0, 200.0]], [[50.0, 50.0], [350.0, 350.0], [50.0, 350.0]], [10.0, 10.0, 10.0])
    far_infos = far.step({"uav_0": [0.0, 0.0], "uav_1": [0.0, 0.0]})[4]
    gap = far_infos["uav_1"]["reward_vector"][3] - infos["uav_1"]["reward_vector"][3]
    # uav_1 targets device 1 at (350, 350): from x = 203 it is 147 m away along x, from x = 220 130 m.
    assert gap == pytest.approx(100.0 + 100 * (147 - 130) / 400, rel=1e-5)


def test_a_hovering_uav_is_not_penalised_for_a_near_collision_it_cannot_avoid():
    env = quiet_env(num_uavs=2)
    # uav_0 starts on device 0 with a full buffer: it hovers from t = 1 s for 10 Mbit / 5.6758 Mbit/s = 1.76 s.
    pin(env, [[100.0, 100.0], [120.0, 100.0]], [[100.0, 100.0], [300.0, 300.0], [50.0, 350.0]], [5000.0, 10.0, 10.0])
    env.step({"uav_0": [0.0, 0.0], "uav_1": [0.0, 0.0]})
    # uav_1 flies 17 m west and ends 3 m from the hovering uav_0.
    infos = env.step({"uav_0": [0.0, 0.0], "uav_1": [17.0 / 20.0, 1.0]})[4]
    assert env.busy[0] and env.stats.per_uav["near_collisions"] == [1.0, 1.0]
    np.testing.assert_array_equal(infos["uav_0"]["reward_vector"], np.zeros(4, np.float32))
    # uav_1's r_aux: -100 (|300 - 103| + |300 - 100|) / 400 for the distance to device 1, -100 for the collision.
    assert infos["uav_1"]["reward_vector"][3] == pytest.approx(-100 * (197 + 200) / 400 - 100, rel=1e-6)


def test_team_reward_sums_the_vectors_with_the_shared_overflow_term_once():
    small = dict(num_uavs=3, buffer_capacity_packets=600.0)  # buffers fill within a minute
    alone, team = UAVNetworkEnv(**small), UAVNetworkEnv(**small, team_reward=True)
    _, infos = alone.reset(seed=7)
    team.reset(seed=7)
    rng = np.random.default_rng(0)
    for _ in range(60):
        actions = {a: rng.uniform([0, -1], [1, 1]) for a in alone.agents}
        acted = sum(not info["busy"] for info in infos.values())
        obs, r_alone, _, _, infos = alone.step(actions)
        _, r_team, _, _, i_team = team.step(actions)
        n_full = round(float(obs["uav_0"][5]) * alone.config.num_devices)
        # Each UAV that acted carried -5 N_d in its own r_aux; the team's vector carries it once.
        total = sum(infos[a]["reward_vector"].astype(np.float64) for a in alone.agents)
        total[3] += (acted - 1) * 5.0 * n_full
        for agent in team.agents:
            np.testing.assert_allclose(i_team[agent]["reward_vector"], total, rtol=1e-5, atol=1e-3)
        assert r_team["uav_0"] == pytest.approx(sum(r_alone.values()) + (acted - 1) * 5.0 * n_full, rel=1e-9)
    assert n_full > 0  # the overflow term was exercised


@pytest.mark.parametrize("team_reward", [False, True])
def test_episode_returns_are_each_uavs_own_and_the_teams_counts_the_overflow_term_once(team_reward):
    small = dict(num_uavs=3, mission_s=60.0, buffer_capacity_packets=600.0)  # buffers fill within a minute
    alone, team = UAVNetworkEnv(**small), UAVNetworkEnv(**small, team_reward=True)
    env = UAVNetworkEnv(**small, team_reward=team_reward)
    for e in (alone, team, env):
        e.reset(seed=3)
    rng = np.random.default_rng(1)
    own, team_total = dict.fromkeys(alone.agents, 0.0), 0.0
    while env.agents:
        actions = {a: rng.uniform([0, -1], [1, 1]) for a in env.agents}
        _, r_alone, _, _, _ = alone.step(actions)
        team_total += team.step(actions)[1]["uav_0"]
        env.step(actions)
        for agent, reward in r_alone.items():
            own[agent] += reward
    episode = env.episode_summary()
    for agent, total in own.items():
        assert episode["per_uav"][agent]["return"] == pytest.approx(total, rel=1e-12)
    # The team's return is the team reward's, with or without team_reward, and never N times it.
    assert episode["team"]["return"] == pytest.approx(team_total, rel=1e-12)
    assert team_total > sum(own.values())  # each UAV's own return carried the overflow term again


def test_mobile_devices_move_every_interval_within_their_step_and_others_stay():
    env = UAVNetworkEnv(mobile_devices=30)
    env.reset(seed=0)
    start = env.device_positions_m
    for _ in range(9):
        env.step({"uav_0": [0.0, 0.0]})
    np.testing.assert_array_equal(env.device_positions_m, start)
    while env.mission_time_s < 10.0:
        env.step({"uav_0": [0.0, 0.0]})
    moved = np.abs(env.device_positions_m - start)
    mobile = env.mobile_devices
    assert len(mobile) == 30 and np.all(moved[mobile].max(axis=1) > 0)
    assert np.all(moved[mobile, 0] <= 4.0) and np.all(moved[mobile, 1] <= 8.0)
    static = np.setdiff1d(np.arange(100), mobile)
    assert np.all(moved[static] == 0)


def test_buffers_fill_and_overflow_is_counted():
    env = quiet_env()
    pin(env, [[200.0, 200.0]], [[50.0, 50.0], [350.0, 350.0], [50.0, 350.0]], [4990.0, 0.0, 0.0], rates=(20.0, 0.0, 0.0))
    obs = env.step({"uav_0": [0.0, 0.0]})[0]
    for _ in range(5):
        obs = env.step({"uav_0": [0.0, 0.0]})[0]
    assert env.buffers_packets[0] == 5000.0
    assert obs["uav_0"][5] == pytest.approx(1 / 3)
    assert env.stats.overflow >= 5


@pytest.mark.parametrize("num_uavs", [1, 2])
def test_overflow_counts_each_slot_of_mission_time_and_a_jump_by_its_length(num_uavs):
    # Device 2 is full and idle (rate 0, priority 0); the UAVs sit on devices 0 and 1 and hover at once.
    env = UAVNetworkEnv(num_devices=3, mobile_devices=0, num_uavs=num_uavs)
    uavs = [[100.0, 100.0], [300.0, 300.0]][:num_uavs]
    pin(env, uavs, [[100.0, 100.0], [300.0, 300.0], [50.0, 350.0]], [2500.0, 1000.0, 5000.0], rates=(2.0, 1.0, 0.0))
    infos = env.step({a: [0.0, 0.0] for a in env.agents})[4]
    jump = min(infos[a]["hover_duration_s"] for a in env.possible_agents)  # every UAV hovers: the clock jumps
    assert env.mission_time_s == pytest.approx(1.0 + jump)
    # N_d = 1 for the slot, and for the jump of t seconds t / dt slots more.
    assert env.stats.overflow == pytest.approx(1.0 + jump)
