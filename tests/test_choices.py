"""The device-choosing wrapper and learner (issue 49, point 3): a UAV decides once a leg, among its candidates and
the speeds, a held candidate masked; one deep-set policy runs at any N and K."""

import math

import numpy as np
import pytest
import torch

from marl_uav.algos.choice_ppo import ChoicePolicy, ChoicePPOConfig, collect, evaluate_policy, make_net, update
from marl_uav.config import ConfigError
from marl_uav.envs import UAVNetworkEnv
from marl_uav.envs.choices import CANDIDATE_FEATURES, OWN_FEATURES, Choices, ChoicesConfig

SPEEDS = ChoicesConfig(speeds_mps=(10.0, 20.0))


def quiet(n=1, **overrides):
    env = UAVNetworkEnv(num_uavs=n, num_devices=4, mobile_devices=0, association="learned", candidates_k=3,
                        objective="data", **overrides)
    return Choices(env, SPEEDS)


def pin(wrapper, uavs, buffers=(4000.0, 4000.0, 4000.0, 4000.0)):
    return wrapper.reset(seed=0, options={
        "uav_positions_m": uavs, "device_positions_m": [[100.0, 100.0], [160.0, 100.0], [100.0, 300.0], [390.0, 390.0]],
        "buffers_packets": list(buffers), "arrival_rates_pps": [0.0] * 4})


def test_a_uav_decides_at_reset_then_flies_its_leg_and_hovers_before_it_decides_again():
    env = quiet()
    obs, infos = pin(env, [[100.0, 100.0]])
    assert infos["uav_0"]["deciding"]
    # Candidate 1 (60 m away) at 20 m/s (speed 1 of 2): 3 slots of flight, then 8 Mbit at 5.676 Mbit/s, 1.41 s, all
    # in the same decision epoch (N = 1: the env's step runs to the hover's end), and the next decision.
    obs, rewards, _, _, infos = env.step({"uav_0": 1 * 2 + 1})
    assert infos["uav_0"]["deciding"] and infos["uav_0"]["choice"] == 3
    assert infos["uav_0"]["elapsed_s"] == pytest.approx(3.0 + 8e6 / (1e6 * math.log2(1 + 1e-5 * 1e-3 * 10 ** -2.3 / 1e-12)))
    assert env.unwrapped.uav_positions_m[0].tolist() == pytest.approx([160.0, 100.0], abs=1e-2)
    assert env.unwrapped.episode_summary()["team"]["served"] == 1
    assert infos["uav_0"]["reward_vector"][0] == pytest.approx(8.0, rel=1e-6)


def test_the_chosen_speed_is_flown():
    env = quiet()
    pin(env, [[100.0, 100.0]])
    env.step({"uav_0": 1 * 2 + 0})  # 60 m at 10 m/s: after 5 slots it is 10 m off, on the D_dc disc, and hovers
    assert env.unwrapped.episode_summary()["team"]["flight_time_s"] == pytest.approx(5.0)


def test_a_candidate_another_uav_holds_is_masked_and_passed_over():
    env = quiet(n=2)
    obs, _ = pin(env, [[100.0, 100.0], [100.0, 110.0]])
    # Both see device 0 as their nearest. uav_0 takes it first (agent order); uav_1's same choice is passed over for
    # its nearest free candidate, and from then on device 0 is masked in uav_1's observation.
    obs, _, _, _, infos = env.step({"uav_0": 0, "uav_1": 0})
    assert env.unwrapped.targets.tolist()[0] == 0
    assert infos["uav_1"]["choice"] != 0
    mask = obs["uav_1"]["action_mask"].reshape(3, 2)
    candidates = env.unwrapped.candidates[1].tolist()
    assert 0 in candidates  # 10 m away: uav_1's nearest device, held by uav_0 (hovering over it now)
    assert mask[candidates.index(0)].tolist() == [0, 0]
    held = obs["uav_1"]["observation"][OWN_FEATURES:OWN_FEATURES + 3 * CANDIDATE_FEATURES].reshape(3, -1)[:, -1]
    assert held.tolist() == [0.0 if m else 1.0 for m in mask[:, 0].tolist()]


def test_choices_needs_learned_association_and_speeds_it_can_fly():
    with pytest.raises(ConfigError, match="association"):
        Choices(UAVNetworkEnv())
    with pytest.raises(ConfigError, match="speeds_mps"):
        Choices(UAVNetworkEnv(association="learned"), ChoicesConfig(speeds_mps=(25.0,)))
    env = quiet()
    pin(env, [[100.0, 100.0]])
    with pytest.raises(ValueError, match="uav_0"):
        env.step({"uav_0": 6})


@pytest.mark.parametrize("heads", [0, 2])
@pytest.mark.parametrize(("n", "k"), [(1, 3), (2, 4), (4, 8)])
def test_one_policy_runs_unchanged_at_any_number_of_uavs_and_candidates(n, k, heads):
    net = make_net(2, ChoicePPOConfig(hidden=8, attention_heads=heads), seed=0)
    env = Choices(UAVNetworkEnv("multi_uav", num_uavs=n, association="learned", candidates_k=k, objective="data",
                                mission_s=30.0), SPEEDS)
    summary = evaluate_policy(net, lambda: env, [3])[0]
    assert summary["served"] >= 1


def test_a_rollout_and_an_update_change_the_policy_and_are_reproducible():
    config = ChoicePPOConfig(hidden=8, episodes_per_update=2, minibatch=32, epochs=1)

    def run():
        net = make_net(2, config, seed=0)
        envs = [Choices(UAVNetworkEnv("multi_uav", num_uavs=2, association="learned", candidates_k=4,
                                      objective="data", mission_s=40.0), SPEEDS) for _ in range(2)]
        generator = torch.Generator().manual_seed(0)
        rollout = collect(net, envs, [1, 2], config, generator)
        before = [p.detach().clone() for p in net.parameters()]
        update(net, torch.optim.Adam(net.parameters(), lr=1e-2), rollout.batch, config, generator)
        return rollout, before, net

    rollout, before, net = run()
    assert len(rollout.summaries) == 2 and rollout.decisions == len(rollout.batch.action)
    assert torch.isfinite(rollout.batch.returns).all()
    assert any(not torch.equal(a, b) for a, b in zip(before, net.parameters()))
    again, _, net_again = run()
    assert torch.equal(rollout.batch.action, again.batch.action)
    assert all(torch.equal(a, b) for a, b in zip(net.parameters(), net_again.parameters()))


def test_the_greedy_policy_takes_the_most_likely_unmasked_choice():
    env = quiet()
    obs, _ = pin(env, [[100.0, 100.0]])
    net = make_net(2, ChoicePPOConfig(hidden=8), seed=0)
    with torch.no_grad():
        for p in net.logits[-1].parameters():
            p.zero_()
        net.logits[-1].bias[:] = torch.tensor([0.0, 1.0])  # every candidate alike; the faster speed more likely
    obs["uav_0"]["action_mask"][:] = [0, 0, 1, 1, 1, 1]
    assert ChoicePolicy(net, env)(obs) == {"uav_0": 3}  # the first unmasked candidate, at 20 m/s


def test_a_device_within_d_dc_and_a_slot_is_reached_in_one_slot_at_its_discs_edge():
    from marl_uav.envs.choices import straight_arrival

    # D_dc = 10 m, 20 m/s, 1-s slots: 25 m away the first slot ends 5 m off (inside the disc) and the hover starts
    # there; 35 m away the first slot ends 15 m off, the second on the device; 5 m away it stops on the device.
    flight_s, offset_m = straight_arrival(np.array([25.0, 35.0, 5.0]), 20.0, 1.0, 10.0)
    assert flight_s.tolist() == [1.0, 2.0, 1.0]
    assert offset_m.tolist() == [5.0, 0.0, 0.0]


def test_the_usage_page_s_choices_lines_run():
    from marl_uav.envs import Choices, ChoicesConfig, UAVNetworkEnv

    env = Choices(UAVNetworkEnv("association", num_uavs=2), ChoicesConfig(speeds_mps=(14.0, 18.0, 20.0)))
    assert env.action_space("uav_0").n == 300
    obs, infos = env.reset(seed=0)
    obs, rewards, terminations, truncations, infos = env.step({a: 0 * 3 + 2 for a in env.agents})
    assert infos["uav_0"]["elapsed_s"] >= 1.0 and infos["uav_0"]["choice"] in range(300)


def test_choices_passes_pettingzoo_s_parallel_api_test():
    from pettingzoo.test import parallel_api_test

    parallel_api_test(Choices(UAVNetworkEnv("association", num_uavs=3, mission_s=60.0)), num_cycles=200)
