"""The thesis' future-work options (issue 16): 3-D flight, user association, channels and co-channel
interference over a whole hover, clustered layouts, the N > 1 metrics and the hover release rule.
Numbers are worked by hand from the formulas the docstrings cite."""

import math
from pathlib import Path

import numpy as np
import pytest

from marl_uav.baselines import AssignmentPolicy, StraightLinePolicy, run_episode
from marl_uav.config import ConfigError, EnvConfig
from marl_uav.envs import UAVNetworkEnv
from marl_uav.metrics import jain_index
from marl_uav.physics import channel_gain, climb_power_w, propulsion_power_w, uplink_rate_bps

P_HOV = 79.86 + 88.63
FAR = [[300.0, 300.0], [50.0, 350.0], [350.0, 50.0]]


def quiet_env(**overrides):
    """Devices without traffic or mobility, so that every number below is deterministic."""
    return UAVNetworkEnv(**{"num_devices": 3, "mobile_devices": 0, **overrides})


def pin(env, uavs, devices, buffers, **more):
    options = {"uav_positions_m": uavs, "device_positions_m": devices, "buffers_packets": buffers,
               "arrival_rates_pps": [0.0] * len(devices), **more}
    return env.reset(seed=0, options=options)


def overhead_rate_bps(altitude_m: float, offset_m: float = 0.0) -> float:
    """Eqs 3.5-3.7 and 3.12 written out: d = sqrt(offset^2 + H^2), theta = asin(H/d) in degrees,
    P_LoS = 1 / (1 + 10 exp(-0.6 (theta - 10))), g = (P_LoS + 0.2 (1 - P_LoS)) 1e-3 d^-2.3,
    R = 1 MHz log2(1 + 1e-5 g / 1e-12)."""
    d = math.hypot(offset_m, altitude_m)
    theta = math.degrees(math.asin(altitude_m / d))
    p_los = 1.0 / (1.0 + 10.0 * math.exp(-0.6 * (theta - 10.0)))
    g = (p_los + 0.2 * (1.0 - p_los)) * 1e-3 * d ** -2.3
    return 1e6 * math.log2(1.0 + 1e-5 * g / 1e-12)


# --- 3-D flight ---------------------------------------------------------------------------
def test_climb_power_is_weight_times_climb_rate_and_a_descent_costs_nothing_extra():
    assert climb_power_w(2.0, weight_n=20.0) == 40.0  # W V_z = 20 N * 2 m/s
    assert climb_power_w(-3.0, weight_n=20.0) == 0.0  # no energy is returned on the way down
    np.testing.assert_array_equal(climb_power_w(np.array([0.0, 1.5]), weight_n=10.0), [0.0, 15.0])


@pytest.mark.parametrize("altitude_m, offset_m", [(10.0, 0.0), (50.0, 0.0), (30.0, 6.0)])
def test_the_3d_hover_rate_uses_the_3d_distance_and_its_elevation(altitude_m, offset_m):
    env = quiet_env(flight="3d")
    pin(env, [[200.0, 200.0]], [[200.0 + offset_m, 200.0], *FAR[:2]], [2500.0, 0.0, 0.0], uav_altitudes_m=[altitude_m])
    infos = env.step({"uav_0": [0.0, 0.0, 0.0]})[4]
    assert infos["uav_0"]["hover_rate_bps"] == pytest.approx(overhead_rate_bps(altitude_m, offset_m), rel=1e-12)
    # By hand, overhead (theta = 90 deg, P_LoS = 1): at 10 m the SNR is 1e-5 * 1e-3 * 10^-2.3 / 1e-12 = 50.12 and
    # R = log2(51.12) = 5.6758 Mbit/s; at 50 m d^-2.3 is 5^2.3 = 40.5x smaller, SNR 1.2369, R = 1.1616 Mbit/s.
    assert overhead_rate_bps(10.0) == pytest.approx(5.6758e6, rel=1e-4)
    assert overhead_rate_bps(50.0) == pytest.approx(1.1616e6, rel=1e-4)


def test_altitude_trades_los_probability_against_path_loss():
    # 60 m off, a UAV at 10 m sees the device at 9.46 deg: P_LoS = 1 / (1 + 10 exp(0.32)) = 0.068, so the link
    # is mostly NLoS (g x 0.25 of LoS) over d = 60.8 m: 0.263 Mbit/s. At 40 m, 33.7 deg: P_LoS = 1.0 over
    # d = 72.1 m: 0.616 Mbit/s.
    low, high = overhead_rate_bps(10.0, 60.0), overhead_rate_bps(40.0, 60.0)
    assert low == pytest.approx(0.2633e6, rel=1e-3) and high == pytest.approx(0.6162e6, rel=1e-3)
    assert high > low  # climbing wins where the link is mostly NLoS ...
    assert overhead_rate_bps(40.0, 0.0) < overhead_rate_bps(10.0, 0.0)  # ... and loses overhead


def test_a_climb_is_clipped_at_the_bounds_and_costs_weight_times_the_climb_it_made():
    env = quiet_env(flight="3d")
    pin(env, [[200.0, 200.0]], FAR, [100.0, 100.0, 100.0], uav_altitudes_m=[98.0])
    speed = 0.5  # 10 m/s
    obs, _, _, _, infos = env.step({"uav_0": [speed, 0.0, 1.0]})  # asks for +5 m, gets +2 m (top 100 m)
    assert env.uav_altitudes_m[0] == 100.0
    p_level = float(propulsion_power_w(10.0, **env.config.rotor_kwargs()))
    assert infos["uav_0"]["reward_vector"][2] == pytest.approx(-(p_level + 20.0 * 2.0), rel=1e-6)
    assert obs["uav_0"][6] == pytest.approx(1.0)  # altitude / altitude_max_m
    infos = env.step({"uav_0": [speed, 0.0, -1.0]})[4]  # down 5 m: level power only
    assert env.uav_altitudes_m[0] == 95.0
    assert infos["uav_0"]["reward_vector"][2] == pytest.approx(-p_level, rel=1e-6)
    pin(env, [[200.0, 200.0]], FAR, [100.0, 100.0, 100.0], uav_altitudes_m=[12.0])
    env.step({"uav_0": [0.0, 0.0, -1.0]})
    assert env.uav_altitudes_m[0] == 10.0  # clipped at altitude_min_m
    assert env.state()[6] == pytest.approx(0.1)  # the global state holds each UAV's altitude too


def test_near_collisions_in_3d_use_the_3d_distance():
    env = quiet_env(num_uavs=2, flight="3d")
    pin(env, [[200.0, 200.0], [203.0, 200.0]], FAR, [10.0, 10.0, 10.0], uav_altitudes_m=[10.0, 30.0])
    env.step({"uav_0": [0.0, 0.0, 0.0], "uav_1": [0.0, 0.0, 0.0]})
    assert env.stats.near_collision_pairs == 0  # 3 m apart on the ground, 20 m in height
    pin(env, [[200.0, 200.0], [203.0, 200.0]], FAR, [10.0, 10.0, 10.0], uav_altitudes_m=[10.0, 12.0])
    env.step({"uav_0": [0.0, 0.0, 0.0], "uav_1": [0.0, 0.0, 0.0]})
    assert env.stats.near_collision_pairs == 1  # sqrt(9 + 4) = 3.6 m < 5 m


# --- association --------------------------------------------------------------------------
def test_nearest_association_targets_the_closest_untargeted_device():
    env = quiet_env(num_uavs=2, association="nearest")
    devices = [[210.0, 200.0], [230.0, 200.0], [100.0, 100.0]]
    _, infos = pin(env, [[200.0, 200.0], [205.0, 200.0]], devices, [10.0, 10.0, 4000.0])
    # uav_0 first: device 0 at 10 m; uav_1 would take device 0 too (5 m), but it is taken: device 1 at 25 m.
    assert (infos["uav_0"]["target"], infos["uav_1"]["target"]) == (0, 1)


def test_nearest_association_tours_every_device_before_it_serves_one_again():
    env = quiet_env(association="nearest")
    obs, _ = pin(env, [[200.0, 200.0]], [[200.0, 200.0], [230.0, 200.0], [260.0, 200.0]], [10.0, 10.0, 10.0])
    policy, served = StraightLinePolicy(10.0, env.config), []
    for _ in range(60):  # five hovers take 10 steps here (30 m legs at 10 m/s); 60 bounds a broken tour
        obs, _, _, _, infos = env.step(policy(obs))
        if infos["uav_0"]["hover_device"] >= 0:
            served.append(infos["uav_0"]["hover_device"])
        if len(served) == 5:
            break
    # Device 0 lies below the UAV: served first, it is not the nearest target again (it would be, at 0 m) until
    # the round has served 1 and 2; the next round starts at 2, where the UAV is, and sweeps back.
    assert served == [0, 1, 2, 1, 0]


def test_candidates_are_the_k_nearest_devices_with_their_features():
    env = quiet_env(num_uavs=2, association="learned", candidates_k=2, num_devices=4)
    devices = [[210.0, 200.0], [200.0, 240.0], [100.0, 100.0], [195.0, 200.0]]
    obs, _ = env.reset(seed=0, options={"uav_positions_m": [[200.0, 200.0], [300.0, 300.0]],
                                        "device_positions_m": devices, "buffers_packets": [2500.0, 5000.0, 0.0, 1000.0],
                                        "arrival_rates_pps": [4.0, 20.0, 8.0, 15.0]})
    assert env.candidates[0].tolist() == [3, 0]  # 5 m, then 10 m
    features = obs["uav_0"][env.observation_layout["candidates"]].reshape(2, 5)
    assert env.targets[1] == 1  # uav_1 is far away: its provisional target is its own nearest device, not one of these
    np.testing.assert_allclose(features[0], [-5 / 400, 0.0, 0.2, 15 / 20, 0.0], rtol=1e-6)
    np.testing.assert_allclose(features[1], [10 / 400, 0.0, 0.5, 4 / 20, 0.0], rtol=1e-6)


def test_learned_association_takes_the_highest_scoring_untargeted_candidate():
    env = quiet_env(num_uavs=2, association="learned", candidates_k=3)
    devices = [[210.0, 200.0], [230.0, 200.0], [250.0, 200.0]]
    pin(env, [[200.0, 200.0], [201.0, 200.0]], devices, [10.0, 10.0, 10.0])
    assert env.candidates.tolist() == [[0, 1, 2], [0, 1, 2]]
    scores = {"uav_0": [0.0, 0.0, -1.0, 0.5, 1.0], "uav_1": [0.0, 0.0, 0.2, 0.1, 0.9]}
    obs, _, _, _, infos = env.step(scores)
    # uav_0 scores device 2 highest and takes it; uav_1 also prefers device 2, which is taken: device 0.
    assert (infos["uav_0"]["target"], infos["uav_1"]["target"]) == (2, 0)
    # Each sees the other's target flagged among its candidates, and not its own.
    flags = {a: obs[a][env.observation_layout["candidates"]].reshape(3, 5)[:, 4].tolist() for a in obs}
    assert env.candidates.tolist() == [[0, 1, 2], [0, 1, 2]]
    assert flags == {"uav_0": [1.0, 0.0, 0.0], "uav_1": [0.0, 0.0, 1.0]}


def test_a_learned_target_is_committed_only_when_the_uav_hovers():
    env = quiet_env(association="learned", candidates_k=2)
    pin(env, [[200.0, 200.0]], [[200.0, 205.0], [200.0, 260.0], [100.0, 100.0]], [2500.0, 2500.0, 0.0])
    infos = env.step({"uav_0": [0.0, 0.0, -1.0, 1.0]})[4]  # picks device 1, 60 m away: no hover
    assert infos["uav_0"]["target"] == 1 and infos["uav_0"]["hover_device"] == -1
    infos = env.step({"uav_0": [0.0, 0.0, 1.0, -1.0]})[4]  # changes its mind: device 0, 5 m away, within D_dc
    assert infos["uav_0"]["hover_device"] == 0


def test_the_assignment_baseline_maximises_priority_per_second_over_all_free_uavs():
    env = quiet_env(num_uavs=2, association="learned", candidates_k=3)
    # uav_0 is next to device 0, uav_1 next to device 1; device 1 has the higher priority, but sending uav_0
    # there would cost more than it gains: the assignment keeps each UAV on its own neighbour.
    devices = [[110.0, 100.0], [300.0, 100.0], [200.0, 300.0]]
    obs, _ = env.reset(seed=0, options={"uav_positions_m": [[100.0, 100.0], [290.0, 100.0]], "device_positions_m": devices,
                                        "buffers_packets": [2500.0, 5000.0, 5000.0], "arrival_rates_pps": [8.0, 20.0, 20.0]})
    actions = AssignmentPolicy(env, 18.0)(obs)
    chosen = {a: int(env.candidates[i][np.argmax(actions[a][env.action_layout["targets"]])]) for i, a in enumerate(env.agents)}
    assert chosen == {"uav_0": 0, "uav_1": 1}
    infos = env.step(actions)[4]
    assert (infos["uav_0"]["target"], infos["uav_1"]["target"]) == (0, 1)


# --- channels and co-channel interference ----------------------------------------------------
def overlapping_hovers(**overrides):
    """Two UAVs 4 m apart start hovering over their devices at once: 2 Mbit and 6 Mbit to upload (both of
    priority 0.6; the far device's is 1e-6, so that a UAV freed early does not hover on an empty buffer)."""
    env = quiet_env(num_uavs=2, interference="co_channel", **overrides)
    env.reset(seed=0, options={"uav_positions_m": [[100.0, 100.0], [104.0, 100.0]],
                               "device_positions_m": [[100.0, 100.0], [104.0, 100.0], [300.0, 300.0]],
                               "buffers_packets": [1000.0, 3000.0, 4000.0], "arrival_rates_pps": [3.0, 1.0, 1e-6]})
    infos = env.step({"uav_0": [0.0, 0.0], "uav_1": [0.0, 0.0]})[4]
    return env, infos


def test_a_co_channel_hover_follows_the_other_uplinks_over_its_whole_duration():
    env, infos = overlapping_hovers()
    kw = env.config.channel_kwargs()
    own, cross = channel_gain(10.0, **kw), channel_gain(math.sqrt(16.0 + 100.0), **kw)
    alone = 1e6 * math.log2(1 + 1e-5 * own / 1e-12)
    shared = 1e6 * math.log2(1 + 1e-5 * own / (1e-12 + 1e-5 * cross))
    assert infos["uav_0"]["hover_rate_bps"] == pytest.approx(shared, rel=1e-12)
    # Both upload at the shared rate until uav_0's q0 bits (2 Mbit and the few packets of the first slot) are
    # done at t0 = q0 / shared; uav_1 then has q1 - shared t0 left (about 4 Mbit), sent alone: it ends at
    # 1 + t0 + (q1 - shared t0) / alone, not at 1 + q1 / shared.
    q0, q1 = env.stats.device_bits[:2]
    assert q0 == pytest.approx(2e6, rel=0.01) and q1 == pytest.approx(6e6, rel=0.01)
    t0 = q0 / shared
    t1 = t0 + (q1 - shared * t0) / alone
    np.testing.assert_allclose(env.hover_end_s, [1 + t0, 1 + t1], rtol=1e-12)
    env.step({"uav_0": [0.0, 0.0], "uav_1": [0.0, 0.0]})  # uav_1 finishes
    assert not env.busy[1]
    # The rate metric is each hover's mean rate Q / duration.
    assert env.episode_summary()["per_uav"]["uav_1"]["mean_hover_rate_mbps"] == pytest.approx(q1 / t1 / 1e6, rel=1e-9)


def test_uplinks_on_different_channels_do_not_interfere():
    env, infos = overlapping_hovers(num_channels=2)  # channel_choice 'fixed': uav_0 on 0, uav_1 on 1
    alone = 1e6 * math.log2(1 + 1e-5 * channel_gain(10.0, **env.config.channel_kwargs()) / 1e-12)
    assert infos["uav_0"]["hover_rate_bps"] == pytest.approx(alone, rel=1e-12)
    assert infos["uav_1"]["hover_rate_bps"] == pytest.approx(alone, rel=1e-12)
    assert env.uplink_channels.tolist() == [0, 1]
    assert env.started_hovers["uav_1"].channel == 1


def test_co_channel_with_a_fixed_channel_per_uav_plays_the_episodes_of_orthogonal_uplinks():
    """configs/sweeps/multi_uav_slices.yaml counts on it: with C = N fixed channels (UAV i on channel i) no
    uplink shares a channel, so every metric of every episode is that of interference 'none'."""
    summaries = []
    for options in ({}, {"interference": "co_channel", "num_channels": 4}):
        env = UAVNetworkEnv(num_uavs=4, device_layout="clustered", mission_s=120.0, **options)
        policy = StraightLinePolicy(13.0, env.config)
        summaries.append([run_episode(env, policy, seed) for seed in (0, 1)])
    assert summaries[0] == summaries[1]


def test_a_learned_channel_is_the_highest_scoring_one():
    env = quiet_env(num_uavs=2, interference="co_channel", num_channels=3, channel_choice="learned")
    pin(env, [[100.0, 100.0], [104.0, 100.0]], [[100.0, 100.0], [104.0, 100.0], [300.0, 300.0]], [1000.0, 3000.0, 0.0])
    env.step({"uav_0": [0.0, 0.0, 0.1, 0.9, -1.0], "uav_1": [0.0, 0.0, 0.1, 0.9, 0.0]})
    assert env.uplink_channels.tolist() == [1, 1]  # both chose channel 1: they interfere


def test_at_one_uav_a_co_channel_hover_lasts_exactly_q_over_r():
    env = quiet_env(interference="co_channel")
    pin(env, [[100.0, 100.0]], [[100.0, 100.0], *FAR[:2]], [2500.0, 0.0, 0.0])
    infos = env.step({"uav_0": [0.0, 0.0]})[4]
    rate = float(uplink_rate_bps(channel_gain(10.0, **env.config.channel_kwargs()), **env.config.rate_kwargs()))
    assert infos["uav_0"]["hover_duration_s"] == 5e6 / rate
    assert env.mission_time_s == 1.0 + 5e6 / rate


# --- layouts, metrics, slot padding -------------------------------------------------------------
def test_a_clustered_layout_puts_devices_around_a_few_hotspots_fixed_by_its_seed():
    config = EnvConfig(device_layout="clustered", clusters=3, cluster_spread_m=10.0, num_devices=300)
    a, b = UAVNetworkEnv(config), UAVNetworkEnv(config)
    a.reset(seed=1)
    b.reset(seed=2)
    xy = a.device_positions_m
    np.testing.assert_array_equal(xy, b.device_positions_m)  # layout: fixed, from layout_seed, whatever the reset
    centres = np.random.default_rng(0).uniform([10, 10], [390, 390], size=(3, 2))  # layout_seed 0's first draw
    nearest = np.min(np.linalg.norm(xy[:, None, :] - centres[None], axis=2), axis=1)
    assert np.mean(nearest < 30.0) > 0.95  # 3 sigma of a 2-D Gaussian holds 98.9 %
    assert (xy >= 10.0).all() and (xy <= 390.0).all()


def test_jains_index_by_hand():
    assert jain_index(np.array([1.0, 1.0, 1.0, 1.0])) == 1.0
    assert jain_index(np.array([1.0, 0.0, 0.0, 0.0])) == 0.25  # 1 / n
    assert jain_index(np.array([2.0, 1.0])) == pytest.approx(9.0 / 10.0)  # (2 + 1)^2 / (2 (4 + 1))
    assert jain_index(np.zeros(3)) == 0.0


def test_the_n_uav_metrics_add_up():
    env = UAVNetworkEnv("configs/paper_static.yaml", num_uavs=3)
    summary = run_episode(env, StraightLinePolicy(18.0, env.config), seed=1)
    team, per_uav = summary["team"], summary["per_uav"]
    energy = team["flight_energy_j"] + team["hover_energy_j"]
    assert team["energy_per_mbit_j"] == pytest.approx(energy / team["data_collected_mbit"])
    assert team["packets_lost"] >= sum(m["packets_lost"] for m in per_uav.values())
    bits = env.stats.device_bits
    assert bits.sum() / 1e6 == pytest.approx(team["data_collected_mbit"])
    assert team["fairness"] == pytest.approx(bits.sum() ** 2 / (len(bits) * (bits ** 2).sum()))


@pytest.mark.parametrize("release", ["slot", "exact"])
def test_exact_release_flies_the_rest_of_the_slot_instead_of_idling(release):
    env = quiet_env(num_uavs=2, hover_release=release)
    # uav_0 sits on device 0 (0.5 Mbit: about 0.09 s of upload); uav_1 flies east, far from anything.
    pin(env, [[100.0, 100.0], [150.0, 200.0]], [[100.0, 100.0], [390.0, 390.0], [390.0, 10.0]], [250.0, 0.0, 0.0])
    env.step({"uav_0": [0.0, 0.0], "uav_1": [0.5, 0.0]})
    upload_s = env.started_hovers["uav_0"].duration_s
    env.step({"uav_0": [0.0, 0.0], "uav_1": [0.5, 0.0]})  # uav_0 ends its upload in this slot
    x0 = env.uav_positions_m[0, 0]
    env.step({"uav_0": [0.5, 0.5], "uav_1": [0.5, 0.0]})  # uav_0 flies north at 10 m/s
    stats = env.stats.per_uav
    idle = 1.0 - upload_s if release == "slot" else 0.0
    assert stats["hover_time_s"][0] == pytest.approx(upload_s + idle, rel=1e-9)
    flown_s = 1.0 if release == "slot" else 1.0 + (1.0 - upload_s)
    assert env.uav_positions_m[0, 1] - 100.0 == pytest.approx(10.0 * flown_s, rel=1e-9)
    assert env.uav_positions_m[0, 0] == pytest.approx(x0, abs=1e-9)
    assert stats["flight_time_s"][0] + stats["hover_time_s"][0] == pytest.approx(env.mission_time_s)


# --- configuration -------------------------------------------------------------------------------
@pytest.mark.parametrize("overrides, key", [
    ({"candidates_k": 0}, "candidates_k"),
    ({"num_channels": 0}, "num_channels"),
    ({"altitude_min_m": 50.0, "altitude_max_m": 20.0}, "altitude_max_m"),
    ({"association": "learned", "candidates_k": 11, "num_devices": 10, "mobile_devices": 0}, "candidates_k"),
    ({"flight": "3d", "altitude_m": 5.0}, "altitude_m"),
    ({"clusters": 0}, "clusters"),
    ({"association": "closest"}, "association"),
])
def test_bad_option_values_are_clear_errors(overrides, key):
    with pytest.raises(ConfigError, match=key):
        EnvConfig(**overrides)


def test_the_action_and_observation_grow_with_the_options():
    env = UAVNetworkEnv(num_uavs=3, flight="3d", association="learned", candidates_k=4, num_channels=2,
                        channel_choice="learned")
    assert env.action_space("uav_0").shape == (2 + 1 + 4 + 2,)
    assert list(env.action_layout) == ["speed", "yaw", "climb", "targets", "channels"]
    assert env.observation_space("uav_0").shape == (7 + 3 * 2 + 5 * 4 + 2,)
    assert env.state_space.shape == (7 * 3 + 100 + 2,)
    obs, _ = env.reset(seed=0)
    assert all(env.observation_space(a).contains(o) for a, o in obs.items())


def test_energy_per_mbit_is_undefined_when_nothing_was_collected(tmp_path, capsys):
    import json

    from marl_uav.experiment import evaluate as evaluate_cli
    from marl_uav.metrics import mean_std

    env = UAVNetworkEnv("configs/paper_static.yaml", mission_s=2.0)  # no UAV reaches a device in 2 s
    summary = run_episode(env, StraightLinePolicy(10.0, env.config), seed=1)
    assert summary["team"]["data_collected_mbit"] == 0 and math.isnan(summary["team"]["energy_per_mbit_j"])
    assert mean_std([{"x": math.nan}, {"x": 2.0}, {"x": 4.0}])["x"] == (3.0, 1.0)  # over the episodes it is defined in
    assert all(math.isnan(v) for v in mean_std([{"x": math.nan}])["x"])
    config = tmp_path / "short.yaml"
    config.write_text(f"extends: {Path(__file__).resolve().parent.parent / 'configs' / 'paper_static.yaml'}\n"
                      "env:\n  mission_s: 2.0\n")
    assert evaluate_cli.main(["--baseline", "vmr", "--config", str(config), "--episodes", "1"]) == 0
    (row,) = [line for line in capsys.readouterr().out.splitlines() if line.startswith("energy_per_mbit_j")]
    assert row.split()[1:] == ["-", "-"]  # not 0.000, which would read as the best figure
    assert evaluate_cli.main(["--baseline", "vmr", "--config", str(config), "--episodes", "1", "--json"]) == 0
    assert all(math.isnan(v) for v in json.loads(capsys.readouterr().out)["team"]["energy_per_mbit_j"])


@pytest.mark.parametrize("association", ["priority", "learned"])
def test_chosen_targets_is_the_target_each_free_uav_flies_to_and_changes_nothing(association):
    env = UAVNetworkEnv(num_uavs=4, association=association, candidates_k=3, num_devices=12, mobile_devices=0)
    rng = np.random.default_rng(3)
    box = env.action_space("uav_0")
    env.reset(seed=5)
    checked, passed_over = 0, 0
    for _ in range(200):
        actions = {a: rng.uniform(box.low, box.high) for a in env.agents}
        before = env.state()
        chosen = env.chosen_targets(actions)
        if association == "learned":  # the candidates' best score, which another UAV may hold
            best = [env.candidates[i][int(np.argmax(actions[a][env.action_layout["targets"]]))]
                    for i, a in enumerate(env.possible_agents)]
            passed_over += int(np.sum((np.array(best) != chosen) & ~env.busy))
        np.testing.assert_array_equal(env.state(), before)  # a preview: nothing changed
        free = ~env.busy
        _, _, _, truncations, infos = env.step(actions)
        for i, agent in enumerate(env.possible_agents):
            if free[i]:  # its move flew to the chosen device, where it hovers or still heads
                hovered = infos[agent]["hover_device"]
                assert (hovered if hovered >= 0 else infos[agent]["target"]) == chosen[i]
                checked += 1
        if not env.agents:
            break
    assert checked > 100
    assert association == "priority" or passed_over > 0  # the choice the env made, not the scores' first guess
