"""Straight-line and random baselines, and the evaluator that averages SPEC section 4 metrics."""

import json

import numpy as np
import pytest

from marl_uav.baselines import (
    RandomPolicy,
    StraightLinePolicy,
    baseline_speed_mps,
    evaluate,
    make_baseline,
    speed_sweep,
    sweep_speeds_mps,
)
from marl_uav.config import EnvConfig
from marl_uav.envs import UAVNetworkEnv
from marl_uav.experiment import evaluate as evaluate_cli


def test_baseline_speeds_are_vmax_vme_and_vmr():
    cfg = EnvConfig()
    assert baseline_speed_mps("vmax", cfg) == 20.0
    assert baseline_speed_mps("vme", cfg) == pytest.approx(10.2, abs=0.1)
    assert baseline_speed_mps("vmr", cfg) == pytest.approx(18.3, abs=0.1)
    with pytest.raises(ValueError, match="vfast"):
        baseline_speed_mps("vfast", cfg)


def test_straight_line_stops_on_a_near_target_instead_of_overshooting():
    cfg = EnvConfig()
    policy = StraightLinePolicy(20.0, cfg)
    obs = np.array([3.0 / 400, 4.0 / 400, 0.5, 0.5, 0.0, 0.0], np.float32)  # target 5 m away
    speed, yaw = policy({"uav_0": obs})["uav_0"]
    assert speed * 20.0 == pytest.approx(5.0, abs=1e-2)
    assert yaw * np.pi == pytest.approx(np.arctan2(4.0, 3.0), abs=1e-6)


def test_flying_at_v_me_averages_the_minimum_flight_power():
    env = UAVNetworkEnv("configs/paper_static.yaml")
    result = evaluate(env, make_baseline("vme", env.config), episodes=2)
    assert result["team"]["mean_flight_power_w"][0] == pytest.approx(126.0, abs=0.1)
    assert result["team"]["rejected_moves"][0] == 0


def test_faster_baselines_serve_more_and_beat_random():
    env = UAVNetworkEnv("configs/paper_static.yaml", mission_s=200.0)
    served = {name: evaluate(env, make_baseline(name, env.config), episodes=2)["team"]["served"][0]
              for name in ("vmax", "vme", "random")}
    assert served["vmax"] > served["vme"] > served["random"]


def test_baselines_work_for_several_uavs():
    env = UAVNetworkEnv(num_uavs=3, mission_s=100.0)
    result = evaluate(env, make_baseline("vmr", env.config), episodes=1)
    assert set(result["per_uav"]) == {"uav_0", "uav_1", "uav_2"}
    assert result["team"]["served"][0] == sum(result["per_uav"][a]["served"][0] for a in result["per_uav"])


def test_random_policy_is_reproducible_from_its_seed():
    obs = {"uav_0": np.zeros(6, np.float32)}
    a, b = RandomPolicy(3)(obs), RandomPolicy(3)(obs)
    np.testing.assert_array_equal(a["uav_0"], b["uav_0"])


def test_evaluate_rejects_zero_episodes():
    env = UAVNetworkEnv()
    with pytest.raises(ValueError, match="episodes = 0"):
        evaluate(env, make_baseline("vmax", env.config), episodes=0)


def test_speed_sweep_return_is_weights_dot_summed_reward_vector():
    env = UAVNetworkEnv("configs/paper_static.yaml", mission_s=120.0)
    points = speed_sweep(env.config, [6.0, 14.0], episodes=2, seed=5)
    for point in points:
        assert point["reward_vector"] @ np.array(env.config.weights) == pytest.approx(point["team"]["return"][0])
        # r_ec = -P(v) per 1-s slot and no move is rejected: its sum is minus the flight energy in J
        # (to float32 precision, that of the reward vector).
        assert point["reward_vector"][2] == pytest.approx(-point["team"]["flight_energy_j"][0], rel=1e-6)
    assert points[1]["team"]["served"][0] > points[0]["team"]["served"][0]


def test_sweep_speeds_cover_the_grid_and_the_two_named_speeds():
    cfg = EnvConfig()
    speeds = sweep_speeds_mps(cfg, step_mps=5.0)
    assert speeds[:1] == [5.0] and speeds[-1] == 20.0
    assert baseline_speed_mps("vme", cfg) in speeds and baseline_speed_mps("vmr", cfg) in speeds
    assert len(speeds) == 6
    # A V_max off the grid is its last speed, and no speed exceeds it (17.3 = 3 x 5 + 2.3).
    slower = EnvConfig(max_speed_mps=17.3)
    assert sweep_speeds_mps(slower, 5.0)[-1] == 17.3 and max(sweep_speeds_mps(slower, 0.1)) == 17.3


def test_evaluate_shows_the_single_uav_references_for_one_uav_only(capsys):
    argv = ["--baseline", "vmr", "--episodes", "1"]
    assert evaluate_cli.main([*argv, "--uavs", "1", "--json"]) == 0
    assert "reference_yu_et_al" in json.loads(capsys.readouterr().out)
    assert evaluate_cli.main([*argv, "--uavs", "3", "--json"]) == 0
    assert "reference_yu_et_al" not in json.loads(capsys.readouterr().out)
    assert evaluate_cli.main([*argv, "--uavs", "3"]) == 0
    table = capsys.readouterr().out
    assert "Yu et al." not in table.splitlines()[1] and "165.70" not in table and "N = 1 only" in table


def test_the_flight_recorder_measures_the_move_flown_before_an_options_action_parts():
    from marl_uav.envs import Moves, MovesConfig
    from marl_uav.experiment.evaluate import FlightRecorder

    # 3-D flight: the action is [speed, yaw, climb]. Through the moves' target frame, yaw 0.2 flies 0.2 pi = 36 deg
    # off the target's bearing: half of V_max = 10 m/s, 36 deg of heading error, the climb part aside.
    env = Moves(UAVNetworkEnv(flight="3d"), MovesConfig(frame="target"))
    observations, _ = env.reset(seed=0)
    assert np.hypot(*(env.device_positions_m[env.targets[0]] - env.uav_positions_m[0])) > FlightRecorder.FAR_M
    action = np.array([0.5, 0.2, 0.9], dtype=np.float32)
    recorder = FlightRecorder(lambda obs: {"uav_0": action}, env)
    assert recorder(observations)["uav_0"] is action  # the policy's own action goes on to the env
    assert recorder.speeds_mps == [pytest.approx(10.0)]
    assert recorder.heading_errors_deg == [pytest.approx(36.0, abs=1e-3)]


def test_under_learned_association_the_flight_recorder_measures_against_the_target_the_scores_choose():
    from marl_uav.experiment.evaluate import FlightRecorder

    # The observation's target is reset's nearest device; this step's scores choose the third candidate, which the
    # env flies to. Heading straight at that one is 0 deg off it.
    env = UAVNetworkEnv(association="learned", candidates_k=4)
    observations, _ = env.reset(seed=3)
    chosen = int(env.candidates[0, 2])
    assert chosen != env.targets[0]
    dx, dy = env.device_positions_m[chosen] - env.uav_positions_m[0]
    assert np.hypot(dx, dy) > FlightRecorder.FAR_M
    action = np.array([0.5, np.arctan2(dy, dx) / np.pi, -1.0, -1.0, 1.0, -1.0], dtype=np.float32)
    recorder = FlightRecorder(lambda obs: {"uav_0": action}, env)
    recorder(observations)
    assert recorder.speeds_mps == [pytest.approx(10.0)]
    assert recorder.heading_errors_deg == [pytest.approx(0.0, abs=1e-3)]


def test_evaluate_flight_shows_the_straight_line_at_its_speed_with_no_heading_error(capsys):
    # More than 20 m from its target a line at V_mr never slows (a slot flies at most V_max x 1 s = 20 m) and
    # heads straight at it.
    assert evaluate_cli.main(["--baseline", "vmr", "--episodes", "1", "--flight", "--json"]) == 0
    flight = json.loads(capsys.readouterr().out)["flight"]
    assert flight["speed_mps"] == pytest.approx(baseline_speed_mps("vmr", EnvConfig()))
    assert flight["heading_error_deg"] == pytest.approx(0.0, abs=1e-6) and flight["off_30_deg"] == 0.0
    assert evaluate_cli.main(["--baseline", "vmr", "--episodes", "1", "--flight"]) == 0
    assert "flight, steps begun more than 20 m from the target: speed_mps" in capsys.readouterr().out


@pytest.mark.parametrize(("far_m", "chosen"), [(100.0, 1), (300.0, 0)])
def test_the_data_greedy_planner_goes_where_the_bits_per_second_are_highest(far_m, chosen):
    # At V_MR = 18.3 m/s: device 0, 10 m away (on the D_dc disc) with 500 of 5000 packets (1 Mbit), is reached in one
    # slot and stopped over: 1 + 1e6 / R_top (0.176 s) + half a slot = 1.676 s, 0.60 Mbit/s. Device 1 holds a full
    # buffer (10 Mbit). 100 m away, the slot that ends within 10 m of it is the 5th (ceil(90 / 18.3)), 8.5 m off:
    # at 13.1 m slant R = 4.79 Mbit/s, 2.09 s of upload, 10 / 7.59 s = 1.32 Mbit/s, and the planner goes there.
    # 300 m away it is 16 slots off (ceil(290 / 18.3)), 7.2 m off, 2.0 s of upload: 0.54 Mbit/s, and it takes the
    # near one.
    from marl_uav.baselines import DataGreedyPolicy

    env = UAVNetworkEnv(num_devices=2, mobile_devices=0, association="learned", candidates_k=2, objective="data")
    speed = baseline_speed_mps("vmr", env.config)
    assert speed == pytest.approx(18.3, abs=0.05)
    obs, _ = env.reset(seed=0, options={"uav_positions_m": [[50.0, 100.0]],
                                         "device_positions_m": [[60.0, 100.0], [50.0 + far_m, 100.0]],
                                         "buffers_packets": [500.0, 5000.0], "arrival_rates_pps": [0.0, 0.0]})
    planner = DataGreedyPolicy(env, speed)
    assert env.chosen_targets(planner(obs)).tolist() == [chosen]
    assert env.chosen_targets(make_baseline("greedy", env.config, env=env)(obs)).tolist() == [chosen]


def test_straight_line_act_flies_each_mission_at_its_own_speed_and_stops_short_of_a_near_target():
    # Mission 0's UAV is 3.125 m from its target (1 / 128 of 400 m, exact in float32): it flies 3.125 - 0.001 m in
    # its 1-s slot. Mission 1's is 200 m off, straight down (-y): it flies its own 8 m/s, yaw -pi / 2.
    cfg = EnvConfig()
    obs = np.zeros((2, 1, 6), np.float32)
    obs[0, 0, :2] = (1 / 128, 0.0)
    obs[1, 0, :2] = (0.0, -0.5)
    actions = StraightLinePolicy([20.0, 8.0], cfg).act(obs)
    np.testing.assert_allclose(actions[:, 0, 0] * 20.0, [3.124, 8.0], rtol=1e-12)
    np.testing.assert_allclose(actions[:, 0, 1], [0.0, -0.5], atol=1e-15)


def test_straight_line_names_a_speed_out_of_range():
    with pytest.raises(ValueError, match=r"\[10.0, 25.0\]"):
        StraightLinePolicy([10.0, 25.0], EnvConfig())


@pytest.mark.parametrize("planner", ["line", "assign", "greedy"])
def test_batched_play_is_the_pettingzoo_envs_episodes_to_the_last_bit(planner):
    # Candidates scored, channels chosen, co-channel interference: every part of the heuristics' actions is used.
    from marl_uav.baselines import AssignmentPolicy, DataGreedyPolicy, play, play_batched
    from marl_uav.envs import BatchedUAVNetwork

    env = UAVNetworkEnv(num_uavs=3, mission_s=120.0, association="learned", channel_choice="learned",
                        num_channels=2, interference="co_channel", device_layout="clustered")
    core = BatchedUAVNetwork(env.config, 3)
    if planner == "line":
        one, many = StraightLinePolicy(14.0, env.config), StraightLinePolicy(14.0, env.config).act
    else:
        kind = AssignmentPolicy if planner == "assign" else DataGreedyPolicy
        one, many = kind(env, 14.0), kind(core, 14.0).act
    expected = play(env, one, 3, seed=7)
    assert json.dumps(play_batched(core, many, [7, 8, 9])) == json.dumps(expected)


def test_speed_sweep_in_batched_chunks_is_the_sweep_one_episode_at_a_time():
    from marl_uav.baselines import RewardTotals

    env = UAVNetworkEnv(num_uavs=2, mission_s=80.0)
    points = speed_sweep(env.config, [6.0, 14.0], episodes=2, seed=5, max_missions=3)  # chunks of 3 and 1 missions
    for point, speed in zip(points, [6.0, 14.0]):
        totals = RewardTotals()
        team = evaluate(env, StraightLinePolicy(speed, env.config), 2, 5, totals)["team"]
        assert json.dumps(point["team"]) == json.dumps(team)
        np.testing.assert_array_equal(point["reward_vector"], np.mean(totals.episodes, axis=0))


def test_straight_line_act_flies_what_towards_gives_each_offset_to_the_last_bit():
    # 4000 offsets, half within a slot of the target, where the stop-short speed is Python's math.hypot less 1 mm
    # (libm's hypot, which the kernel takes elsewhere, differs from it in the last bit for some of them).
    from marl_uav.baselines import _towards

    cfg = EnvConfig()
    rng = np.random.default_rng(0)
    obs = np.zeros((2, 2000, 6), np.float32)
    obs[0, :, :2] = rng.uniform(-18.0, 18.0, (2000, 2)) / 400 / np.sqrt(2)  # within 18 m: near
    obs[1, :, :2] = rng.uniform(-0.5, 0.5, (2000, 2))
    actions = StraightLinePolicy(18.0, cfg).act(obs)
    offsets = obs[..., :2].astype(np.float64) * 400.0
    expected = np.array([[_towards(dx, dy, 18.0, cfg) for dx, dy in row.tolist()] for row in offsets])
    np.testing.assert_array_equal(actions[..., :2], expected)
