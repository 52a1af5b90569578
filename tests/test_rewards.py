"""The objectives (issue 49, point 1): the paper's reward stays the default; the data objective pays each step the
bits uploaded, the energy harvested and the energy spent within it. Numbers are worked by hand below."""

import math

import numpy as np
import pytest

from marl_uav.baselines import make_baseline, play
from marl_uav.config import ConfigError, EnvConfig
from marl_uav.envs import UAVNetworkEnv, candidate_features

P_HOV_KW = (79.86 + 88.63) / 1e3
#: The uplink rate from 10 m overhead (eqs 3.5-3.7, 3.12): theta = 90 deg, so P_LoS = 1 / (1 + 10 e^-48) ~ 1 and
#: g = 1e-3 * 10^-2.3 = 5.0119e-6; R = 1 MHz log2(1 + 1e-5 g / 1e-12) = 1e6 log2(51.119) = 5.6758 Mbit/s.
RATE_BPS = 1e6 * math.log2(1.0 + 1e-5 * 1e-3 * 10.0 ** -2.3 / 1e-12)


def two_uavs(**overrides):
    """UAV 0 right above device 0, UAV 1 far from every device; no traffic, no mobility."""
    env = UAVNetworkEnv(num_uavs=2, num_devices=3, mobile_devices=0, association="nearest", objective="data",
                        **overrides)
    return env


def pin(env, buffer_packets):
    env.reset(seed=0, options={"uav_positions_m": [[100.0, 100.0], [200.0, 390.0]],
                               "device_positions_m": [[100.0, 100.0], [300.0, 300.0], [350.0, 50.0]],
                               "buffers_packets": [buffer_packets, 0.0, 0.0], "arrival_rates_pps": [0.0] * 3})


STAY = {"uav_0": np.array([0.0, 0.0]), "uav_1": np.array([0.0, 0.0])}


def test_the_paper_objective_is_the_default():
    assert EnvConfig().objective == "paper"
    assert UAVNetworkEnv().reward_weights == (100.0, 100.0, 5.0, 1.0)


def test_a_hover_that_straddles_two_slots_pays_each_slot_its_own_bits():
    # 4000 of 5000 packets are Q = 0.8 * 1e7 = 8 Mbit, uploaded at R = 5.6758 Mbit/s in 1.4095 s: the hover starts
    # at the end of slot 1 (t = 1 s), sends R * 1 s in slot 2 and the other 2.3242 Mbit in slot 3.
    env = two_uavs()
    pin(env, 4000.0)
    paid = []
    for _ in range(4):
        _, rewards, _, _, infos = env.step(STAY)
        paid.append(infos["uav_0"]["reward_vector"].astype(float))
        if len(paid) == 1:
            assert infos["uav_0"]["hover_rate_bps"] == pytest.approx(RATE_BPS)
    mbit = [row[0] for row in paid]
    assert mbit == pytest.approx([0.0, RATE_BPS / 1e6, 8.0 - RATE_BPS / 1e6, 0.0], abs=1e-6)
    # Each slot costs P_hov for 1 s whether the UAV stays (speed 0) or hovers: 0.16849 kJ; no device is in range.
    assert [row[2] for row in paid] == pytest.approx([-P_HOV_KW] * 4, rel=1e-6)
    assert [row[1] for row in paid] == [0.0] * 4
    assert rewards["uav_0"] == pytest.approx(1.0 * 0.0 + 0.01 * 0.0 + 1.0 * -P_HOV_KW)  # data_weights . r


def test_hovering_over_an_empty_buffer_pays_nothing_and_costs_hover_energy():
    env = two_uavs()
    pin(env, 0.0)
    _, _, _, _, infos = env.step(STAY)
    assert infos["uav_0"]["hover_device"] == 0
    assert infos["uav_0"]["reward_vector"][0] == 0.0
    _, rewards, _, _, infos = env.step(STAY)
    assert infos["uav_0"]["busy"] is False  # released at the end of the slot it hovered
    np.testing.assert_allclose(infos["uav_0"]["reward_vector"], [0.0, 0.0, -P_HOV_KW, 0.0], rtol=1e-6)
    # The paper's reward pays the same hover its rate and +500.
    paper = UAVNetworkEnv(num_uavs=2, num_devices=3, mobile_devices=0, association="nearest")
    pin(paper, 0.0)
    _, _, _, _, infos = paper.step(STAY)
    assert infos["uav_0"]["reward_vector"][0] == pytest.approx(RATE_BPS / 1e6)
    assert infos["uav_0"]["reward_vector"][3] > 400.0


def test_one_uavs_data_return_is_its_data_and_harvest_less_its_energy():
    # At N = 1 a step with a hover lasts until the upload ends, so every bit collected is paid by the end.
    env = UAVNetworkEnv("multi_uav", num_uavs=1, association="learned", objective="data", mission_s=120.0)
    team = play(env, make_baseline("assign", env.config, env=env), 1, seed=3)[0]["team"]
    energy_kj = (team["flight_energy_j"] + team["hover_energy_j"]) / 1e3
    assert team["data_collected_mbit"] > 50
    assert team["return"] == pytest.approx(team["data_collected_mbit"] + 0.01 * team["harvested_energy_uj"] - energy_kj)


class NearestFarm:
    """A hover farm: each UAV flies at its nearest candidate, which after a hover is the device it has just emptied,
    so that it hovers again and again over the little that arrived meanwhile."""

    def __init__(self, config: EnvConfig) -> None:
        self.config = config

    def __call__(self, observations):
        cfg = self.config
        actions = {}
        for agent, obs in observations.items():
            dx, dy = candidate_features(obs, cfg)[0, :2].astype(float) * (cfg.area_width_m, cfg.area_height_m)
            action = np.full(2 + cfg.candidates_k, -1.0)
            action[2] = 1.0  # the nearest candidate scores highest
            action[0] = min(cfg.max_speed_mps, max(math.hypot(dx, dy) - 1e-3, 0.0)) / cfg.max_speed_mps
            action[1] = math.atan2(dy, dx) / math.pi
            actions[agent] = action
        return actions


@pytest.mark.parametrize("farm", ["nearest_farm", "nearest_tour_without_rounds"])
def test_every_hover_farm_scores_below_the_assignment_planner_under_the_data_objective(farm):
    # The farms found so far: learned association's hover farm at N = 4 clustered (many hovers of 0.1 Mbit), and
    # the nearest device without rounds. Both are the nearest-candidate farm here ('nearest' without its round
    # bookkeeping is the nearest untargeted device, which the env's tie rule makes of equal scores).
    env = UAVNetworkEnv("multi_uav", num_uavs=4, device_layout="clustered", association="learned", objective="data",
                        mission_s=120.0)
    policy = NearestFarm(env.config)
    if farm == "nearest_tour_without_rounds":
        policy = _equal_scores(policy, env.config)
    farmed = [s["team"] for s in play(env, policy, 2, seed=10_000)]
    planned = [s["team"] for s in play(env, make_baseline("assign", env.config, env=env), 2, seed=10_000)]
    def mbit_a_hover(teams):
        return sum(s["data_collected_mbit"] for s in teams) / sum(s["served"] for s in teams)

    assert mbit_a_hover(farmed) < 0.25 * mbit_a_hover(planned)  # it does farm: many hovers of little data
    assert max(s["return"] for s in farmed) < min(s["return"] for s in planned)
    assert max(s["return"] for s in farmed) < 0 < min(s["return"] for s in planned)


def _equal_scores(policy, config):
    def act(observations):
        actions = policy(observations)
        for action in actions.values():
            action[2:2 + config.candidates_k] = 0.0  # all equal: the env takes the nearest untargeted candidate
        return actions
    return act


def test_data_weights_must_not_be_negative():
    with pytest.raises(ConfigError, match="data_weights"):
        EnvConfig(data_weights=(1.0, 0.0, -1.0, 0.0))
