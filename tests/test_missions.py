"""Persistent missions (issue 50): batteries, bases, landing and recharging, lost UAVs and the devices' ages, each
checked against numbers worked out by hand."""

import math
import warnings

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, seed_test
from pettingzoo.test.state_test import state_test
from pettingzoo.utils import parallel_to_aec

from marl_uav.config import ConfigError, EnvConfig
from marl_uav.envs import Moves, MovesConfig, UAVNetworkEnv, parallel_env
from marl_uav.physics import propulsion_power_w

P_HOV = 79.86 + 88.63
ROTOR = EnvConfig().rotor_kwargs()
FAR = [[380.0, 380.0], [385.0, 380.0], [380.0, 385.0]]  # devices no test UAV reaches


def quiet(**overrides):
    """Three static devices without traffic, one base at the area's centre (200, 200)."""
    return UAVNetworkEnv(num_devices=3, mobile_devices=0, **overrides)


def pin(env, uavs, devices=FAR, buffers=(100.0, 100.0, 100.0), rates=(0.0, 0.0, 0.0)):
    return env.reset(seed=0, options={"uav_positions_m": uavs, "device_positions_m": devices,
                                      "buffers_packets": list(buffers), "arrival_rates_pps": list(rates)})


def test_the_battery_is_drawn_by_the_flight_energy():
    env = quiet(battery_j=10_000.0)
    pin(env, [[100.0, 100.0]])
    for _ in range(3):  # 10 m/s east: P(10) = 147.1 W a slot, no arrival
        _, _, _, _, infos = env.step({"uav_0": [0.5, 0.0]})
    left = 10_000.0 - 3 * float(propulsion_power_w(10.0, **ROTOR))
    assert infos["uav_0"]["battery_fraction"] == pytest.approx(left / 10_000.0)
    assert env.episode_summary()["per_uav"]["uav_0"]["battery_left_j"] == pytest.approx(left)


def test_observation_and_state_hold_the_battery_and_the_offset_to_the_nearest_base():
    env = quiet(battery_j=10_000.0, bases_m=[[0.0, 0.0], [200.0, 300.0]])
    obs, _ = pin(env, [[100.0, 100.0]])
    part = obs["uav_0"][env.observation_layout["battery"]]
    assert part.tolist() == pytest.approx([1.0, -100.0 / 400.0, -100.0 / 400.0])  # (0, 0) is the nearer base
    assert env.state()[6:9].tolist() == pytest.approx(part.tolist())
    assert env.observation_space("uav_0").contains(obs["uav_0"]) and env.state_space.contains(env.state())


def test_bases_default_to_the_centres_of_a_grid():
    assert UAVNetworkEnv(battery_j=1.0).base_positions_m.tolist() == [[200.0, 200.0]]
    assert UAVNetworkEnv(battery_j=1.0, num_bases=4).base_positions_m.tolist() == [
        [100.0, 100.0], [300.0, 100.0], [100.0, 300.0], [300.0, 300.0]]


def test_a_landed_uav_recharges_at_the_charge_power_and_takes_off_full():
    env = quiet(battery_j=10_000.0, charge_power_w=10.0)
    pin(env, [[202.0, 200.0]])  # 2 m from the base (radius 5 m)
    _, _, _, _, infos = env.step({"uav_0": [0.0, 0.0]})  # one slot standing still (P_hov), then it lands
    # It lands at t = 1 s with 10000 - 168.49 J; refilling 168.49 J at 10 W takes 16.849 s, and at N = 1 the clock
    # jumps to the end of the charge, where it takes off full.
    assert env.mission_time_s == pytest.approx(1.0 + P_HOV / 10.0)
    assert infos["uav_0"]["battery_fraction"] == pytest.approx(1.0) and not infos["uav_0"]["busy"]
    summary = env.episode_summary()["per_uav"]["uav_0"]
    assert summary["recharges"] == 1 and summary["base_energy_j"] == pytest.approx(P_HOV)
    assert summary["hover_energy_j"] == 0.0 and summary["flight_energy_j"] == pytest.approx(P_HOV)  # on the base: 0 W


def test_a_swap_keeps_the_uav_busy_for_the_swap_time():
    env = quiet(battery_j=10_000.0, recharge="swap", swap_s=30.0, num_uavs=2)
    pin(env, [[200.0, 200.0], [100.0, 100.0]])
    _, _, _, _, infos = env.step({"uav_0": [0.0, 0.0], "uav_1": [0.0, 0.0]})
    assert infos["uav_0"]["landed"] and infos["uav_0"]["busy"] and infos["uav_0"]["target"] == -1
    for _ in range(29):  # busy on the base while uav_1 flies slot after slot
        _, _, _, _, infos = env.step({"uav_0": [1.0, 0.0], "uav_1": [0.0, 0.0]})
        assert infos["uav_0"]["busy"] and env.uav_positions_m[0].tolist() == [200.0, 200.0]
    _, _, _, _, infos = env.step({"uav_0": [1.0, 0.0], "uav_1": [0.0, 0.0]})  # t = 31: the swap ended at 31
    assert not infos["uav_0"]["busy"] and infos["uav_0"]["battery_fraction"] == 1.0 and infos["uav_0"]["target"] >= 0
    assert env.episode_summary()["team"]["base_energy_j"] == pytest.approx(P_HOV)


def test_a_uav_whose_battery_empties_away_from_a_base_is_lost_and_stops():
    env = quiet(battery_j=1000.0, num_uavs=2)
    pin(env, [[100.0, 100.0], [200.0, 200.0]])  # uav_1 stands on the base: it lands, recharges, lands again
    for step in range(1, 7):  # standing still costs P_hov a slot: 1000 J lasts 5.94 slots
        _, rewards, _, _, infos = env.step({"uav_0": [0.0, 0.0], "uav_1": [0.0, 0.0]})
        assert infos["uav_0"]["lost"] == (step == 6)
    assert infos["uav_0"]["busy"] and infos["uav_0"]["target"] == -1
    assert infos["uav_0"]["reward_vector"][3] < -1000.0 + 1e-6  # the penalty, on top of the slot's own r_aux
    position = env.uav_positions_m[0].tolist()
    _, rewards, _, _, infos = env.step({"uav_0": [1.0, 0.5], "uav_1": [0.0, 0.0]})
    assert env.uav_positions_m[0].tolist() == position and infos["uav_0"]["reward_vector"].tolist() == [0.0] * 4
    assert env.episode_summary()["per_uav"]["uav_0"]["flight_energy_j"] == pytest.approx(6 * P_HOV)  # no more drawn
    team = env.episode_summary()["team"]
    assert team["uavs_lost"] == 1 and team["recharges"] >= 3


def test_a_uav_lost_mid_hover_keeps_only_what_it_sent():
    env = quiet(battery_j=300.0, objective="data", association="nearest", ages=True)
    pin(env, [[100.0, 100.0]], devices=[[100.0, 100.0], *FAR[1:]], buffers=(5000.0, 0.0, 0.0))
    _, rewards, _, _, infos = env.step({"uav_0": [0.0, 0.0]})
    # The slot at speed 0 leaves 300 - 168.49 = 131.51 J: 0.7805 s of the full buffer's 1.7619 s hover at
    # 5.6758 Mbit/s, so the jump over the hover stops there, the UAV is lost, and 4.430 of the 10 Mbit were sent.
    sent_s = (300.0 - P_HOV) / P_HOV
    rate_bps = 10e6 / env.started_hovers["uav_0"].duration_s
    summary = env.episode_summary()
    assert summary["team"]["uavs_lost"] == 1
    assert summary["team"]["data_collected_mbit"] == pytest.approx(rate_bps * sent_s / 1e6)
    assert infos["uav_0"]["reward_vector"][0] == pytest.approx(rate_bps * sent_s / 1e6)  # the data objective's Mbit
    assert env.device_ages()["age_s"][0] == pytest.approx(env.mission_time_s)  # its upload never completed
    assert not env.agents  # the only UAV is lost: the clock runs to the mission's end


def test_a_uav_that_arrives_with_an_empty_battery_is_lost_without_a_hover():
    env = quiet(battery_j=2 * P_HOV, association="nearest")
    pin(env, [[100.0, 100.0]], devices=[[125.0, 100.0], *FAR[1:]], buffers=(5000.0, 0.0, 0.0))
    env.step({"uav_0": [0.0, 0.0]})  # P_hov: half the battery
    _, _, _, _, infos = env.step({"uav_0": [1.0, 0.0]})  # 20 m at V_max (178.3 W) ends within D_dc: empty
    assert infos["uav_0"]["lost"] and infos["uav_0"]["hover_device"] == -1
    assert env.episode_summary()["team"]["served"] == 0 and env.buffers_packets[0] > 0


def test_the_age_grows_one_slot_a_slot_and_drops_when_an_upload_ends():
    env = quiet(ages=True, association="nearest")
    pin(env, [[100.0, 100.0]], devices=[[100.0, 100.0], *FAR[1:]], buffers=(2500.0, 0.0, 0.0), rates=(20.0, 0.0, 0.0))
    env.step({"uav_0": [0.0, 0.0]})  # at t = 1 a hover over 2500 + the slot's packets starts, overhead
    end_s = 1.0 + env.started_hovers["uav_0"].duration_s
    assert env.mission_time_s == pytest.approx(end_s)
    ages = env.device_ages()
    assert ages["age_s"].tolist() == pytest.approx([0.0, end_s, end_s], rel=1e-5)
    for k in range(1, 4):  # the UAV flies away: every age grows a slot a slot
        env.step({"uav_0": [1.0, 0.5]})
        assert env.device_ages()["age_s"].tolist() == pytest.approx([k, end_s + k, end_s + k], rel=1e-5)
    t = env.mission_time_s
    ages = env.device_ages()
    # Device 0: A = t from 0 to the upload's end, then t - end: its time-average is (end^2 + (t - end)^2) / 2 / t.
    assert ages["mean_age_s"][0] == pytest.approx((end_s ** 2 + (t - end_s) ** 2) / 2 / t, rel=1e-5)
    assert ages["peak_age_s"].tolist() == pytest.approx([3.0, t, t], rel=1e-5)  # the largest age so far: now
    # The buffer: its initial packets from 0 until the hover emptied it at 1; the next packets arrived from t = 1.
    assert ages["buffer_age_s"].tolist() == pytest.approx([t - 1.0, 0.0, 0.0], rel=1e-5)
    team = env.episode_summary()["team"]
    assert team["mean_age_s"] == pytest.approx(ages["mean_age_s"].mean())
    assert team["peak_age_s"] == pytest.approx(t, rel=1e-5)


def test_the_age_price_charges_the_mean_age_over_the_step():
    env = quiet(ages=True, objective="data", age_price=0.5, data_weights=(1.0, 0.0, 0.0, 1.0))
    pin(env, [[100.0, 100.0]])
    _, rewards, _, _, _ = env.step({"uav_0": [0.0, 0.0]})
    # No upload yet: every age is t, so the mean age integrates to 1^2 / 2 over the first slot, priced 0.5.
    assert rewards["uav_0"] == pytest.approx(-0.25)
    _, rewards, _, _, _ = env.step({"uav_0": [0.0, 0.0]})
    assert rewards["uav_0"] == pytest.approx(-0.5 * (2.0 ** 2 - 1.0) / 2)


def test_the_default_env_has_no_battery_part_and_no_new_metrics():
    env = UAVNetworkEnv()
    env.reset(seed=0)
    assert "battery" not in env.observation_layout
    assert "uavs_lost" not in env.episode_summary()["team"] and "mean_age_s" not in env.episode_summary()["team"]
    assert env.battery_fractions.tolist() == [1.0] and env.base_positions_m.shape == (0, 2)


@pytest.mark.parametrize("overrides, message", [
    ({"battery_j": 0.0}, "battery_j"), ({"age_price": 1.0}, "age_price"), ({"num_bases": 0}, "num_bases"),
    ({"bases_m": [[500.0, 0.0]]}, "bases_m"), ({"recharge": "plug"}, "recharge"),
])
def test_bad_battery_settings_are_refused_by_name(overrides, message):
    with pytest.raises(ConfigError, match=message):
        EnvConfig(**overrides)


PERSISTENT = {"battery_j": 4000.0, "ages": True, "mission_s": 60.0}
COMBINATIONS = [
    pytest.param({}, id="n1"),
    pytest.param({"num_uavs": 3, "objective": "data", "age_price": 0.01, "team_reward": True}, id="n3-data-team"),
    pytest.param({"num_uavs": 3, "flight": "3d", "association": "learned", "candidates_k": 4,
                  "interference": "co_channel", "num_channels": 2, "channel_choice": "learned",
                  "hover_release": "exact", "recharge": "swap", "swap_s": 5.0, "num_bases": 4,
                  "moves": {"frame": "target", "heading_limit_deg": 0.0, "fit_slots": True}}, id="n3-future-work"),
]


@pytest.mark.parametrize("options", COMBINATIONS)
def test_batteries_pass_pettingzoos_api_seed_and_state_tests(options):
    def make():
        moves = options.get("moves", {})
        return Moves(parallel_env(**PERSISTENT, **{k: v for k, v in options.items() if k != "moves"}),
                     MovesConfig(**moves))

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="reset ignores unknown option")
        parallel_api_test(make(), num_cycles=200)
        api_test(parallel_to_aec(make()), num_cycles=200)
        parallel_seed_test(make, num_cycles=100)
        seed_test(lambda: parallel_to_aec(make()), num_cycles=100)
        state_test(parallel_to_aec(make()), make(), num_cycles=50)


def test_random_flight_lands_loses_and_keeps_the_energy_books():
    """Over random episodes with small batteries every UAV's energy drawn never exceeds what its battery and the
    bases gave it, and the mission's clock ends at T."""
    env = UAVNetworkEnv(num_uavs=3, battery_j=3000.0, ages=True, base_radius_m=60.0, recharge="charge",
                        mission_s=200.0)
    rng = np.random.default_rng(0)
    lost = recharges = 0
    for seed in range(3):
        env.reset(seed=seed)
        while env.agents:
            env.step({a: np.array([rng.choice([0.0, 0.4]), rng.uniform(-1, 1)]) for a in env.agents})
        summary = env.episode_summary()
        for row in summary["per_uav"].values():
            drawn = row["flight_energy_j"] + row["hover_energy_j"]
            assert drawn <= 3000.0 * (1 + row["recharges"]) + P_HOV * 3 + 1e-6  # a slot (or a hover) past empty
            assert math.isclose(row["battery_left_j"], 0.0) or not row["lost"]
        lost += summary["team"]["uavs_lost"]
        recharges += summary["team"]["recharges"]
        assert summary["team"]["mission_time_s"] >= 200.0
    assert lost > 0 and recharges > 0


@pytest.mark.parametrize("baseline", ["vmax", "vmr", "greedy"])
def test_the_return_rule_brings_every_uav_home(baseline):
    from marl_uav.baselines import ReturnHome, make_baseline, play

    config = EnvConfig(num_uavs=2, battery_j=30_000.0, association="learned" if baseline == "greedy" else "priority")
    env = UAVNetworkEnv(config)
    summaries = play(env, ReturnHome(make_baseline(baseline, config, env=env), config), episodes=2, seed=10_000)
    assert [s["team"]["uavs_lost"] for s in summaries] == [0, 0]
    assert all(s["team"]["recharges"] >= 2 for s in summaries)  # 30 kJ is about 3 minutes of flight
    # Without it the same UAVs are lost.
    lost = [s["team"]["uavs_lost"] for s in play(env, make_baseline(baseline, config, env=env), 2, seed=10_000)]
    assert min(lost) == 2


def test_the_way_home_costs_the_flight_at_v_mr_a_landing_slot_and_the_margin():
    from marl_uav.envs.batteries import WayHome
    from marl_uav.physics import max_range_speed_mps

    config = EnvConfig()
    way = WayHome(config, margin_s=10.0)
    v_mr = max_range_speed_mps(20.0, **ROTOR)  # 18.30 m/s at 161.53 W: 8.829 J a metre
    assert way.speed_mps == v_mr
    assert way.energy_j(100.0) == pytest.approx(float(propulsion_power_w(v_mr, **ROTOR)) * 100.0 / v_mr + P_HOV * 11)


def choice_env(**overrides):
    from marl_uav.envs.choices import Choices

    return Choices(UAVNetworkEnv(association="learned", candidates_k=4, objective="data", num_devices=6,
                                 mobile_devices=0, **overrides))


def test_choices_gain_a_home_action_and_the_battery_in_the_own_features():
    env = choice_env(battery_j=10_000.0)
    obs, _ = env.reset(seed=0)
    assert env.action_space("uav_0").n == 4 * 3 + 1 and env.observation_shapes["own"] == (6,)
    own = obs["uav_0"]["observation"][:6]
    assert own[3] == 1.0  # a full battery; home is masked while it is full
    assert obs["uav_0"]["action_mask"][-1] == 0 and obs["uav_0"]["action_mask"][:-1].all()


def test_the_mask_keeps_only_legs_the_battery_can_fly_and_still_get_home():
    from marl_uav.envs.batteries import WayHome
    from marl_uav.envs.choices import straight_arrival, upload_rate_bps

    config = EnvConfig(association="learned", candidates_k=4, objective="data", num_devices=6, mobile_devices=0,
                       battery_j=5000.0)
    env = choice_env(battery_j=5000.0)
    devices = [[200.0, 230.0], [200.0, 300.0], [380.0, 380.0], [20.0, 20.0], [390.0, 10.0], [10.0, 390.0]]
    obs, _ = env.reset(seed=0, options={"uav_positions_m": [[200.0, 200.0]], "device_positions_m": devices})
    mask = obs["uav_0"]["action_mask"][:-1].reshape(4, 3)
    # 5000 J: the nearest device (30 m; back 30 m: 4.6 kJ with the way home's 3.5 kJ of landing slot and margin)
    # fits at every speed, the next (100 m, and back: 5.9 kJ) at none.
    way = WayHome(config)
    for k, (d_m, back_m) in enumerate([(30.0, 30.0), (100.0, 100.0)]):
        for s, v in enumerate((14.0, 18.0, 20.0)):
            flight_s, offset_m = straight_arrival(np.array(d_m), v, 1.0, 10.0)
            slot_j = max(float(propulsion_power_w(v, **ROTOR)), P_HOV)
            need = (flight_s * slot_j + (10e6 / float(upload_rate_bps(offset_m, config)) + 1.0) * P_HOV
                    + way.energy_j(back_m))
            assert mask[k, s] == (need <= 5000.0), (k, s, need)
    assert mask[0].all() and not mask[1].any()


def test_home_flies_to_the_base_lands_and_decides_again_full():
    env = choice_env(battery_j=5000.0, charge_power_w=100.0)
    obs, infos = env.reset(seed=0, options={"uav_positions_m": [[150.0, 200.0]]})
    env.step({"uav_0": 0})  # a first leg, so that the battery is no longer full
    obs, _, _, _, infos = env.step({"uav_0": env.action_space("uav_0").n - 1})  # home: 50 m at V_MR, land, charge
    assert infos["uav_0"]["deciding"] and obs["uav_0"]["observation"][3] == 1.0
    assert env.episode_summary()["team"]["recharges"] == 1
    assert np.hypot(*(env.uav_positions_m[0] - [200.0, 200.0])) <= 2.5


def test_the_choice_learner_runs_with_batteries():
    from marl_uav.algos.choice_ppo import ChoicePolicy, ChoicePPOConfig, make_net

    env = choice_env(battery_j=20_000.0, num_uavs=2, mission_s=200.0)
    net = make_net(3, ChoicePPOConfig(hidden=8), seed=0, env=env.config)
    policy = ChoicePolicy(net, env, greedy=False)
    obs, _ = env.reset(seed=0)
    while env.agents:
        obs, *_ = env.step(policy(obs))
    assert env.episode_summary()["team"]["uavs_lost"] == 0  # the mask sends it home in time


def test_choices_with_batteries_pass_pettingzoos_parallel_api_test():
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="reset ignores unknown option")
        parallel_api_test(choice_env(battery_j=8000.0, num_uavs=2, mission_s=120.0), num_cycles=200)
