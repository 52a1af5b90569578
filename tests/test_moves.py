"""The moves wrapper: the target frame, the heading limit, the speed caps, the slot fit, the area projection."""

import math

import numpy as np
import pytest
import torch

from marl_uav.algos import DDPGConfig, make_learner
from marl_uav.config import ConfigError
from marl_uav.envs import Moves, MovesConfig, UAVNetworkEnv
from marl_uav.envs.wrappers import (
    disc_legs, fit_to_slots, project_into_area, slot_range_middle, target_bearing, target_reach, turn_yaw,
)

SMALL_NETS = dict(actor_hidden=(16,), actor_head=8, critic_hidden=(16,))


def _bearing_to(env: UAVNetworkEnv, uav: int, device: int) -> float:
    """The bearing (rad) from a UAV to a device, from the env's own positions (not the observation)."""
    (x, y), (tx, ty) = env.uav_positions_m[uav], env.device_positions_m[device]
    return math.atan2(ty - y, tx - x)


def test_target_bearing_and_turning_a_yaw_by_it():
    # Area 400 m x 200 m: the offset (dx/X, dy/Y) = (0.5, 0.5) is (200 m, 100 m), bearing atan2(100, 200) =
    # 26.565 deg = 0.14758 pi; (-0.25, 0) is due west, 1 pi; at the target atan2(0, 0) = 0.
    obs = np.array([[0.5, 0.5, 0.1], [-0.25, 0.0, 0.5], [0.0, 0.0, 0.2]])
    bearing = target_bearing(obs, (400.0, 200.0))
    np.testing.assert_allclose(bearing, [26.565051 / 180, 1.0, 0.0], atol=1e-7)
    # Turning wraps into [-1, 1): 0.9 + 0.3 = 1.2 is -0.8; the speed and the extras are untouched.
    turned = turn_yaw(np.array([[0.4, 0.9, 0.7], [0.4, -0.5, -0.7]]), np.array([0.3, -0.25]))
    np.testing.assert_allclose(turned, [[0.4, -0.8, 0.7], [0.4, -0.75, -0.7]], atol=1e-12)


def test_the_default_moves_hand_every_action_on_unchanged():
    env = Moves(UAVNetworkEnv(num_uavs=2))
    assert env.action_space("uav_0") == env.unwrapped.action_space("uav_0")
    observations, _ = env.reset(seed=0)
    actions = {a: np.array([0.3, -0.7]) for a in env.agents}
    assert all(np.array_equal(env.env_actions(actions)[a], actions[a]) for a in env.agents)
    _, _, _, _, infos = env.step(actions)
    assert all(np.array_equal(infos[a]["move"], actions[a]) for a in env.agents)


def test_in_the_target_frame_a_yaw_of_zero_flies_straight_at_the_target():
    env = Moves(UAVNetworkEnv(area_width_m=300.0, area_height_m=120.0, start_box_m=(0.0, 100.0)),
                MovesConfig(frame="target"))
    env.reset(seed=0)
    flown = env.env_actions({"uav_0": np.array([0.5, 0.0])})["uav_0"]
    assert flown[1] * np.pi == pytest.approx(_bearing_to(env.unwrapped, 0, env.targets[0]), abs=1e-5)
    _, _, _, _, infos = env.step({"uav_0": np.array([0.5, 0.0])})
    assert infos["uav_0"]["move"] == pytest.approx([0.5, 0.0], abs=1e-6)  # the move, in the target's frame again


def test_with_learned_association_the_moves_fly_at_the_candidate_the_scores_choose():
    env = Moves(UAVNetworkEnv(association="learned", candidates_k=4, start_box_m=(100.0, 300.0)),
                MovesConfig(frame="target", heading_limit_deg=0.0))
    assert env.action_layout == {"speed": slice(0, 1), "targets": slice(1, 5)}  # no yaw: the scores move up
    assert env.action_space("uav_0").shape == (5,)
    env.reset(seed=3)
    action = np.array([0.2, -1.0, -1.0, 1.0, -1.0])  # 4 m in the slot; the third-nearest candidate scores highest
    chosen = int(env.candidates[0, 2])
    assert chosen != env.targets[0]  # the observation's target is the nearest device (reset's), not the choice
    assert env.chosen_targets({"uav_0": action}) == [chosen]
    flown = env.env_actions({"uav_0": action})["uav_0"]
    assert flown[1] * np.pi == pytest.approx(_bearing_to(env.unwrapped, 0, chosen), abs=1e-5)
    before = np.hypot(*(env.device_positions_m[chosen] - env.uav_positions_m[0]))
    env.step({"uav_0": action})
    assert env.targets[0] == chosen
    after = np.hypot(*(env.device_positions_m[chosen] - env.uav_positions_m[0]))
    assert before - after == pytest.approx(0.2 * env.config.max_speed_mps * env.config.slot_s, abs=1e-3)  # 4 m nearer


def test_the_moves_aim_at_the_env_choice_when_another_uav_took_the_best_candidate():
    # Two UAVs started in one 2 m box share their nearest devices. Both score the first UAV's nearest candidate
    # highest; the env gives it to uav_0 (agent order) and uav_1 its second choice, which the moves fly uav_1 to.
    env = Moves(UAVNetworkEnv(num_uavs=2, association="learned", candidates_k=4, start_box_m=(200.0, 202.0)),
                MovesConfig(frame="target", heading_limit_deg=0.0))
    env.reset(seed=1)
    contested = int(env.candidates[0, 0])
    row = list(env.candidates[1])
    assert contested in row
    second = next(d for d in row if d != contested)
    scores = {0: np.where(env.candidates[0] == contested, 1.0, -1.0),
              1: np.array([1.0 if d == contested else 0.5 if d == second else -1.0 for d in row])}
    actions = {f"uav_{i}": np.concatenate([[0.1], s]) for i, s in scores.items()}
    assert list(env.chosen_targets(actions)) == [contested, second]
    flown = env.env_actions(actions)
    assert flown["uav_1"][1] * np.pi == pytest.approx(_bearing_to(env.unwrapped, 1, second), abs=1e-5)
    assert flown["uav_0"][1] * np.pi == pytest.approx(_bearing_to(env.unwrapped, 0, contested), abs=1e-5)


def test_stop_at_target_caps_the_speed_at_the_targets_distance_in_one_slot():
    # The paper's 400 m x 400 m area, V_max 20 m/s, 1-s slots: a target 6 m east and 8 m north is 10 m away, which
    # one slot reaches at 10 m/s, the speed fraction 0.5; one 200 m away is beyond every speed's reach.
    near, far = np.zeros(6, np.float32), np.zeros(6, np.float32)
    near[:2] = [6 / 400, 8 / 400]
    far[:2] = [120 / 400, 160 / 400]
    assert target_reach(np.stack([near, far]), (400.0, 400.0), 20.0) == pytest.approx([0.5, 10.0])
    env = Moves(UAVNetworkEnv(mobile_devices=0), MovesConfig(frame="target", stop_at_target=True))
    observations, _ = env.reset(seed=0)
    rng, capped = np.random.default_rng(0), 0
    while env.agents:  # an episode at random speeds towards the target: each flown as commanded, cut to the reach
        action = np.array([rng.uniform(), 0.0])
        reach = target_reach(observations["uav_0"], (400.0, 400.0), 20.0)
        flown = env.env_actions({"uav_0": action})["uav_0"]
        assert flown[0] == pytest.approx(min(action[0], reach))
        capped += action[0] > reach
        observations, *_ = env.step({"uav_0": action})
    assert capped > 0


def test_fit_slots_flies_the_least_speed_that_arrives_on_the_same_slot():
    # V_max 20 m/s, 1-s slots (R = 20 m), D_dc 10 m. A target 40 m east: the disc, 0.5 m inside its edge, is
    # l = 30.5 m away. At 13 m/s that takes ceil(30.5 / 13) = 3 slots, flown at 30.5 / 3 = 10.17 m/s; at 20 m/s
    # ceil(1.525) = 2 slots at 15.25 m/s; at 5 m/s ceil(6.1) = 7 slots at 4.36 m/s. A target 10.2 m away is
    # 0.7 m from the disc: one slot at 0.7 m/s. One 8 m away is inside the disc: at most its distance, 8 m/s.
    obs = np.zeros((6, 6), np.float32)
    obs[:4, 0], obs[4, 0], obs[5, 0] = 40 / 400, 10.2 / 400, 8 / 400
    speed = np.array([13, 20, 5, 0, 13, 13]) / 20
    assert disc_legs(obs, (400.0, 400.0), 20.0, 10.0)[[0, 4, 5]] == pytest.approx([30.5 / 20, 0.7 / 20, -1.5 / 20])
    fitted = fit_to_slots(speed, obs, (400.0, 400.0), 20.0, 10.0) * 20
    assert fitted == pytest.approx([30.5 / 3, 15.25, 30.5 / 7, 0.0, 0.7, 8.0], abs=1e-4)
    with pytest.raises(ConfigError, match="stop_at_target = True: must be false with fit_slots"):
        MovesConfig(fit_slots=True, stop_at_target=True)


def test_fit_slots_reports_the_middle_of_the_commands_that_fly_the_move():
    # R = 20 m, D_dc 10 m, a target 40 m east: l = 30.5 m. Flown 10.17 m/s (3 slots) is what every command in
    # [30.5 / 3, 30.5 / 2) = [10.17, 15.25) m/s flies: the move reported is 12.71 m/s. Flown 15.25 (2 slots): commands
    # [15.25, 30.5) capped at V_max 20, reported as 17.625. A speed no slot count fits (12 m/s) is kept as it is.
    obs = np.zeros((3, 6), np.float32)
    obs[:, 0] = 40 / 400
    flown = np.array([30.5 / 3, 15.25, 12.0]) / 20
    kept = slot_range_middle(flown, obs, (400.0, 400.0), 20.0, 10.0) * 20
    assert kept == pytest.approx([(30.5 / 3 + 15.25) / 2, (15.25 + 20) / 2, 12.0], abs=1e-4)
    assert fit_to_slots(kept[:2] / 20, obs[:2], (400.0, 400.0), 20.0, 10.0) == pytest.approx(flown[:2], abs=1e-6)
    env = Moves(UAVNetworkEnv(mobile_devices=0), MovesConfig(fit_slots=True))
    observations, _ = env.reset(seed=0)
    rng = np.random.default_rng(1)
    for _ in range(100):  # the move reported flies the same leg as the command: the fit of either is the same
        action = rng.uniform([0.0, -1.0], [1.0, 1.0])
        obs = observations["uav_0"][None]
        flown = env.env_actions({"uav_0": action})["uav_0"]
        assert flown[0] == pytest.approx(fit_to_slots(action[:1], obs, (400.0, 400.0), 20.0, 10.0)[0])
        observations, _, _, _, infos = env.step({"uav_0": action})
        move = infos["uav_0"]["move"]
        assert fit_to_slots(move[:1], obs, (400.0, 400.0), 20.0, 10.0)[0] == pytest.approx(flown[0], abs=1e-6)


def test_stay_in_area_slides_a_move_that_would_leave_along_the_edge():
    # 400 m x 400 m, V_max 20 m/s, 1-s slots; a UAV at (390, 200). Due east at 20 m/s it would end at x = 410: it
    # ends 1 cm inside the edge, at (399.99, 200), 9.99 m flown (fraction 0.4995), yaw still 0. At 45 deg and
    # 20 m/s it would end at (404.14, 214.14): it slides to (399.99, 214.14), a move of (9.99, 14.14) m, 17.32 m
    # at atan2(14.14, 9.99) = 54.76 deg. Due west it stays inside and is unchanged, bit for bit.
    obs = np.zeros((3, 6), np.float32)
    obs[:, 2:4] = [390 / 400, 200 / 400]
    actions = np.array([[1.0, 0.0], [1.0, 0.25], [0.7, 1.0]])
    projected = project_into_area(obs, actions, (400.0, 400.0), 20.0)
    x0 = float(obs[0, 2]) * 400  # 390 as float32 reads it
    rise = 20 * math.sin(math.pi / 4)
    assert projected[0] == pytest.approx([(399.99 - x0) / 20, 0.0])
    assert projected[1, 0] == pytest.approx(math.hypot(399.99 - x0, rise) / 20)
    assert projected[1, 1] * 180 == pytest.approx(math.degrees(math.atan2(rise, 399.99 - x0)))
    assert math.degrees(math.atan2(rise, 9.99)) == pytest.approx(54.76, abs=0.01)
    assert np.array_equal(projected[2], actions[2])
    for stay, expected in ((False, lambda n: n > 0), (True, lambda n: n == 0)):  # a whole random episode
        env = Moves(UAVNetworkEnv(), MovesConfig(stay_in_area=stay))
        env.reset(seed=0)
        rng = np.random.default_rng(0)
        while env.agents:
            env.step({"uav_0": rng.uniform([0.0, -1.0], [1.0, 1.0])})
        assert expected(env.stats.per_uav["rejected_moves"][0]), env.stats.per_uav["rejected_moves"]


def test_the_heading_limit_bounds_the_yaw_off_the_targets_bearing():
    # A 30 deg limit: the yaw part of the action space is [-1/6, 1/6]; a yaw beyond it flies at the limit.
    env = Moves(UAVNetworkEnv(), MovesConfig(frame="target", heading_limit_deg=30.0))
    space = env.action_space("uav_0")
    assert space.low.tolist() == pytest.approx([0.0, -1 / 6]) and space.high.tolist() == pytest.approx([1.0, 1 / 6])
    env.reset(seed=0)
    bearing = _bearing_to(env.unwrapped, 0, env.targets[0])
    flown = env.env_actions({"uav_0": np.array([0.5, 1.0])})["uav_0"]
    assert (flown[1] * np.pi - bearing) * 180 / np.pi == pytest.approx(30.0, abs=1e-3)
    with pytest.raises(ConfigError, match=r"heading_limit_deg = 30.0: must be 180 with frame 'world'"):
        MovesConfig(heading_limit_deg=30.0)
    with pytest.raises(ConfigError, match=r"heading_limit_deg = -1.0: must be in \[0, 180\]"):
        MovesConfig(frame="target", heading_limit_deg=-1.0)


def test_a_learner_keeps_its_yaw_within_the_wrappers_heading_limit():
    # sigma-2 exploration noise, far wider than the 30 deg limit, is clipped there, not wrapped (at the space's
    # float32 bound, 1/6 + 5e-9).
    env = Moves(UAVNetworkEnv(), MovesConfig(frame="target", heading_limit_deg=30.0))
    learner = make_learner("moddpg", env, DDPGConfig(yaw_encoding="vector", **SMALL_NETS), seed=0)
    observations, _ = env.reset(seed=0)
    yaws = np.array([learner.act(observations, explore=explore)["uav_0"][1] for explore in [False] + [True] * 200])
    assert yaws.min() >= -1 / 6 - 1e-7 and yaws.max() <= 1 / 6 + 1e-7
    assert np.mean(np.isclose(yaws, 1 / 6)) > 0.2
    core = learner.cores[0]
    outputs = core.actor(torch.randn(500, learner.spec.obs_dim, generator=torch.Generator().manual_seed(1)) * 50)
    assert core.env_action(outputs)[:, 1].abs().max().item() <= 1 / 6 + 1e-6


def test_a_learner_on_a_heading_limit_of_zero_chooses_its_speed_alone():
    env = Moves(UAVNetworkEnv(), MovesConfig(frame="target", heading_limit_deg=0.0))
    learner = make_learner("moddpg", env, DDPGConfig(yaw_encoding="vector", **SMALL_NETS), seed=0)
    assert learner.cores[0].actor.yaw is None and learner.spec.yaw_limit == 0  # no yaw head to learn
    observations, _ = env.reset(seed=0)
    acts = [learner.act(observations, explore=explore)["uav_0"] for explore in [False] + [True] * 50]
    assert {a.shape for a in acts} == {(1,)} and len({round(float(a[0]), 6) for a in acts}) > 10  # the speed explores
    bearing = _bearing_to(env.unwrapped, 0, env.targets[0])
    assert all(env.env_actions({"uav_0": a})["uav_0"][1] * np.pi == pytest.approx(bearing, abs=1e-5) for a in acts)
