"""How a learner's commands become moves: the target frame, the speed caps, the slot fit, the area projection."""

import math

import numpy as np
import pytest
import torch

from marl_uav.algos import DDPGConfig, Transition, make_learner
from marl_uav.algos.moves import (
    disc_legs, fit_to_slots, project_into_area, slot_range_middle, target_bearing, target_reach, turn_yaw,
)
from marl_uav.config import ConfigError
from marl_uav.envs import UAVNetworkEnv


def test_target_bearing_and_turning_a_yaw_by_it():
    # Area 400 m x 200 m: the offset (dx/X, dy/Y) = (0.5, 0.5) is (200 m, 100 m), bearing atan2(100, 200) =
    # 26.565 deg = 0.14758 pi; (-0.25, 0) is due west, 1 pi; at the target atan2(0, 0) = 0.
    obs = np.array([[0.5, 0.5, 0.1], [-0.25, 0.0, 0.5], [0.0, 0.0, 0.2]])
    bearing = target_bearing(obs, (400.0, 200.0))
    np.testing.assert_allclose(bearing, [26.565051 / 180, 1.0, 0.0], atol=1e-7)
    # Turning wraps into [-1, 1): 0.9 + 0.3 = 1.2 is -0.8; the speed and the extras are untouched.
    turned = turn_yaw(np.array([[0.4, 0.9, 0.7], [0.4, -0.5, -0.7]]), np.array([0.3, -0.25]))
    np.testing.assert_allclose(turned, [[0.4, -0.8, 0.7], [0.4, -0.75, -0.7]], atol=1e-12)


def test_the_target_frame_learner_flies_at_its_target_when_its_actor_outputs_yaw_zero():
    env = UAVNetworkEnv(area_width_m=300.0, area_height_m=120.0, start_box_m=(0.0, 100.0))
    learner = make_learner("moddpg", env, DDPGConfig(yaw_encoding="target", actor_hidden=(16,), actor_head=8,
                                                     critic_hidden=(16,)), seed=0)
    assert learner.spec.target_scale == (300.0, 120.0)
    last = learner.cores[0].actor.yaw[-1]
    with torch.no_grad():  # the relative yaw head outputs (cos 0, sin 0) for every observation
        last.weight.zero_()
        last.bias.copy_(torch.tensor([1.0, 0.0]))
    observations, _ = env.reset(seed=0)
    obs = observations["uav_0"]
    action = learner.act(observations, explore=False)["uav_0"]
    (x, y), (tx, ty) = env.uav_positions_m[0], env.device_positions_m[env.targets[0]]  # from the env, not the obs
    assert action[1] * np.pi == pytest.approx(np.arctan2(ty - y, tx - x), abs=1e-5)  # straight at the target
    # The replay gets the action back in the target's frame: yaw 0.
    next_obs, _, _, _, infos = env.step({"uav_0": action})
    learner.store(0, Transition(obs, action, infos["uav_0"]["reward_vector"], next_obs["uav_0"], 0.9, None, None,
                                None, None))
    assert learner.buffers[0].data["action"][0, 1] == pytest.approx(0.0, abs=1e-6)


def test_aim_at_chosen_takes_the_offset_of_the_candidate_the_clipped_scores_choose():
    from marl_uav.algos.moves import aim_at_chosen

    # Own part [dx, dy, x, y] then 3 candidates of 5 features, dx / X and dy / Y first.
    own = [0.9, 0.9, 0.5, 0.5]
    candidates = [0.1, 0.0, 0.3, 0.2, 0.0, 0.0, -0.2, 0.5, 0.1, 0.0, 0.4, 0.4, 0.9, 1.0, 1.0]
    obs = np.array([own + candidates] * 3)
    scores = np.array([[-1.0, 0.5, 0.2],    # the second
                       [0.3, 0.3, -0.5],    # a tie: the first, the nearer (the env's rule)
                       [1.7, 2.5, 0.0]])    # both above 1 clip to 1 in the env: a tie again, the first
    aimed = aim_at_chosen(obs, scores, candidates=slice(4, 19))
    np.testing.assert_allclose(aimed[:, :2], [[0.0, -0.2], [0.1, 0.0], [0.1, 0.0]])
    np.testing.assert_array_equal(aimed[:, 2:], obs[:, 2:])  # the rest as observed
    assert obs[0, 0] == 0.9  # a copy: the observation itself is kept


def test_with_learned_association_the_learner_flies_at_the_candidate_its_scores_choose():
    env = UAVNetworkEnv(association="learned", candidates_k=4, start_box_m=(100.0, 300.0))
    learner = make_learner("moddpg", env, DDPGConfig(yaw_encoding="target", heading_limit_deg=0.0,
                                                     actor_hidden=(16,), actor_head=8, critic_hidden=(16,)), seed=0)
    observations, _ = env.reset(seed=3)
    obs = observations["uav_0"]
    scores = env.action_layout["targets"]
    commands = np.zeros((1, env.action_space("uav_0").shape[0]))
    commands[0, 0] = 0.2  # 4 m in the slot; the third-nearest candidate scores highest
    commands[0, scores] = [-1.0, -1.0, 1.0, -1.0]
    chosen = int(env.candidates[0, 2])
    assert chosen != env.targets[0]  # the observation's target is the nearest device (reset's), not the choice
    action = learner.shape(commands, obs[None])[0]
    (x, y), (cx, cy) = env.uav_positions_m[0], env.device_positions_m[chosen]
    assert action[1] * np.pi == pytest.approx(np.arctan2(cy - y, cx - x), abs=1e-5)  # straight at the choice
    env.step({"uav_0": action})
    assert env.targets[0] == chosen
    assert np.hypot(cx - x, cy - y) - np.hypot(*(env.device_positions_m[chosen] - env.uav_positions_m[0])) == (
        pytest.approx(0.2 * env.config.max_speed_mps * env.config.slot_s, abs=1e-3))  # 4 m nearer to it


def test_stop_at_target_caps_the_speed_at_the_targets_distance_in_one_slot():
    # The paper's 400 m x 400 m area, V_max 20 m/s, 1-s slots: a target 6 m east and 8 m north is 10 m away, which
    # one slot reaches at 10 m/s, the speed fraction 0.5; one 200 m away is beyond every speed's reach.
    env = UAVNetworkEnv()
    near, far = np.zeros(6, np.float32), np.zeros(6, np.float32)
    near[:2] = [6 / 400, 8 / 400]
    far[:2] = [120 / 400, 160 / 400]
    assert target_reach(np.stack([near, far]), (400.0, 400.0), 20.0) == pytest.approx([0.5, 10.0])
    small_nets = dict(actor_hidden=(16,), actor_head=8, critic_hidden=(16,))
    capped, free = (make_learner("moddpg", env, DDPGConfig(stop_at_target=flag, **small_nets), seed=0)
                    for flag in (True, False))
    above_cap = 0
    for obs, cap in ((near, 0.5), (far, None)):
        for explore in [False] + [True] * 20:
            speed = capped.act({"uav_0": obs}, explore=explore)["uav_0"][0]
            unlimited = free.act({"uav_0": obs}, explore=explore)["uav_0"][0]  # the same seed: the same draws
            assert speed == pytest.approx(unlimited if cap is None else min(unlimited, cap))
            above_cap += cap is not None and unlimited > cap
    assert above_cap > 0  # the cap did cut some speeds (the exploration noise's sigma is 2)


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
    env = UAVNetworkEnv()
    assert env.config.dc_radius_m == 10.0
    small_nets = dict(actor_hidden=(16,), actor_head=8, critic_hidden=(16,))
    fit, free = (make_learner("moddpg", env, DDPGConfig(fit_slots=flag, **small_nets), seed=0) for flag in (True, False))
    for explore in [False] + [True] * 20:  # the same seed: the same draws
        a, b = fit.act({"uav_0": obs[0]}, explore=explore)["uav_0"], free.act({"uav_0": obs[0]}, explore=explore)["uav_0"]
        legs = 30.5 / 20
        assert a[0] == pytest.approx(legs / math.ceil(legs / b[0]) if b[0] > 0 else 0.0, abs=1e-6) and a[1] == b[1]
    with pytest.raises(ConfigError, match="stop_at_target = True: must be false with fit_slots"):
        DDPGConfig(fit_slots=True, stop_at_target=True)


def test_act_is_the_actors_command_then_the_move_shaping():
    env = UAVNetworkEnv(num_uavs=2, num_devices=10, mobile_devices=0)
    config = DDPGConfig(fit_slots=True, stay_in_area=True, yaw_encoding="target", actor_hidden=(16,), actor_head=8,
                        critic_hidden=(16,))
    acting, commanding = (make_learner("maddpg", env, config, seed=3) for _ in range(2))
    observations, _ = env.reset(seed=0)
    obs = np.stack([observations[a] for a in env.possible_agents])
    for explore in (False, True, True):  # the same seed: the same noise draws
        acted = acting.act(observations, explore=explore)
        commands = commanding.command(obs, explore=explore)
        assert commands.shape == (2, 2)
        shaped = commanding.shape(commands, obs)
        assert np.array_equal(np.stack([acted[a] for a in env.possible_agents]), shaped)
    assert not np.allclose(commands, shaped)  # the target frame turned the yaws


def test_fit_slots_replay_keeps_the_middle_of_the_commands_that_fly_the_move():
    # R = 20 m, D_dc 10 m, a target 40 m east: l = 30.5 m. Flown 10.17 m/s (3 slots) is what every command in
    # [30.5 / 3, 30.5 / 2) = [10.17, 15.25) m/s flies: the replay keeps 12.71 m/s. Flown 15.25 (2 slots): commands
    # [15.25, 30.5) capped at V_max 20, kept as 17.625. A speed no slot count fits (12 m/s) is kept as it is.
    obs = np.zeros((3, 6), np.float32)
    obs[:, 0] = 40 / 400
    flown = np.array([30.5 / 3, 15.25, 12.0]) / 20
    kept = slot_range_middle(flown, obs, (400.0, 400.0), 20.0, 10.0) * 20
    assert kept == pytest.approx([(30.5 / 3 + 15.25) / 2, (15.25 + 20) / 2, 12.0], abs=1e-4)
    assert fit_to_slots(kept[:2] / 20, obs[:2], (400.0, 400.0), 20.0, 10.0) == pytest.approx(flown[:2], abs=1e-6)  # same moves
    env = UAVNetworkEnv()
    small_nets = dict(actor_hidden=(16,), actor_head=8, critic_hidden=(16,))
    learner = make_learner("moddpg", env, DDPGConfig(fit_slots=True, **small_nets), seed=0)
    learner.store(0, Transition(obs[0], np.array([flown[0], 0.0]), np.zeros(4), obs[0], 0.9, None, None, None, None))
    assert learner.buffers[0].data["action"][0, 0] == pytest.approx(kept[0] / 20, abs=1e-6)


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
    env = UAVNetworkEnv()
    small_nets = dict(actor_hidden=(16,), actor_head=8, critic_hidden=(16,))
    inside, free = (make_learner("moddpg", env, DDPGConfig(stay_in_area=flag, **small_nets), seed=0)
                    for flag in (True, False))
    changed = 0
    for explore in [False] + [True] * 50:  # the same seed: the same draws
        a, b = inside.act({"uav_0": obs[0]}, explore=explore)["uav_0"], free.act({"uav_0": obs[0]}, explore=explore)["uav_0"]
        x = 390 + a[0] * 20 * math.cos(a[1] * math.pi)
        assert 0 <= x <= 400  # the env would not reject this move
        changed += not np.array_equal(a, b)
    assert changed > 0  # some of the noisy moves east were brought inside
    for learner, expected in ((free, lambda n: n > 0), (inside, lambda n: n == 0)):  # a whole noisy episode
        observations, _ = env.reset(seed=0)
        while env.agents:
            observations, *_ = env.step(learner.act(observations, explore=True))
        assert expected(env.stats.per_uav["rejected_moves"][0]), env.stats.per_uav["rejected_moves"]


def test_the_heading_limit_keeps_every_move_within_the_limit_of_the_targets_bearing():
    # A target 100 m due north (bearing +90 deg, the yaw fraction +0.5). With a 30 deg limit every heading flown,
    # with or without exploration noise (sigma 2, far wider than the limit), lies in [60, 120] deg, and the replay
    # stores it measured from the bearing, within +- 30 deg (+- 1/6 of pi).
    env = UAVNetworkEnv()
    obs = np.zeros(6, np.float32)
    obs[:2] = [0.0, 100 / 400]
    config = DDPGConfig(yaw_encoding="target", heading_limit_deg=30.0, actor_hidden=(16,), actor_head=8,
                        critic_hidden=(16,))
    learner = make_learner("moddpg", env, config, seed=0)
    yaws = np.array([learner.act({"uav_0": obs}, explore=explore)["uav_0"][1] for explore in [False] + [True] * 200])
    assert yaws.min() >= 0.5 - 1 / 6 - 1e-9 and yaws.max() <= 0.5 + 1 / 6 + 1e-9
    assert np.mean(np.isclose(yaws, 0.5 + 1 / 6)) > 0.2  # the noise was clipped at the limit, not wrapped
    core = learner.cores[0]
    outputs = core.actor(torch.randn(500, learner.spec.obs_dim, generator=torch.Generator().manual_seed(1)) * 50)
    assert core.env_action(outputs)[:, 1].abs().max().item() <= 1 / 6 + 1e-6
    with pytest.raises(ConfigError, match=r"heading_limit_deg = 30.0: must be 180 with yaw_encoding 'angle'"):
        DDPGConfig(heading_limit_deg=30.0)
    with pytest.raises(ConfigError, match=r"heading_limit_deg = -1.0: must be in \[0, 180\]"):
        DDPGConfig(yaw_encoding="target", heading_limit_deg=-1.0)


def test_a_heading_limit_of_zero_flies_straight_at_the_target_with_or_without_noise():
    # The target 30 m east and 40 m south of the UAV: bearing atan2(-40, 30) = -53.13 deg, every yaw flown.
    env = UAVNetworkEnv()
    obs = np.zeros(6, np.float32)
    obs[:2] = [30 / 400, -40 / 400]
    config = DDPGConfig(yaw_encoding="target", heading_limit_deg=0.0, actor_hidden=(16,), actor_head=8,
                        critic_hidden=(16,))
    learner = make_learner("moddpg", env, config, seed=0)
    assert learner.cores[0].actor.yaw is None  # no yaw head to learn
    acts = [learner.act({"uav_0": obs}, explore=explore)["uav_0"] for explore in [False] + [True] * 50]
    assert [a[1] * 180 for a in acts] == pytest.approx([math.degrees(math.atan2(-40, 30))] * 51)
    assert len({round(a[0], 6) for a in acts}) > 10  # the speed still explores
