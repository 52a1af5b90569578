"""Physics functions against hand-worked values from the thesis parameters, and their shapes."""

import math

import numpy as np
import pytest

from marl_uav.config import EnvConfig
from marl_uav.physics import (
    PowerCurve,
    SlotArrivals,
    buffer_packets,
    channel_gain,
    data_bits,
    draw_steps_m,
    elevation_deg,
    harvested_power_w,
    los_probability,
    lost_packets,
    max_endurance_speed_mps,
    max_range_speed_mps,
    offered_bits,
    propulsion_power_w,
    upload_priority,
    uplink_rate_bps,
    walk_m,
)

CFG = EnvConfig()
CHANNEL = CFG.channel_kwargs()
ROTOR = CFG.rotor_kwargs()
HARVEST = CFG.harvest_kwargs()


def test_gain_directly_overhead_is_gamma0_times_h_to_minus_alpha():
    # d = H = 10 m: elevation 90 deg, P_LoS = 1/(1 + 10 exp(-48)) = 1, so g = 1e-3 * 10^-2.3.
    assert channel_gain(10.0, **CHANNEL) == pytest.approx(1e-3 * 10 ** -2.3, rel=1e-12)
    assert elevation_deg(10.0, 10.0) == pytest.approx(90.0)


def test_los_probability_is_half_at_elevation_a_when_a_is_one():
    # 1 / (1 + a exp(-b (theta - a))) with a = 1 and theta = a gives 1/2.
    assert los_probability(1.0, 1.0, 0.6) == pytest.approx(0.5)


def test_gain_falls_with_distance():
    d = np.linspace(10.0, 600.0, 500)
    assert np.all(np.diff(channel_gain(d, **CHANNEL)) < 0)


def test_rate_directly_overhead_is_the_5_676_mbps_bound():
    # SNR = 1e-5 W * 5.0119e-6 / 1e-12 W = 50.119; 1 MHz * log2(51.119) = 5.6758 Mbit/s.
    rate = uplink_rate_bps(channel_gain(10.0, **CHANNEL), **CFG.rate_kwargs())
    assert rate == pytest.approx(5.6758e6, rel=1e-4)


def test_interference_lowers_the_rate_as_sinr_says():
    g = channel_gain(10.0, **CHANNEL)
    rate = uplink_rate_bps(g, **CFG.rate_kwargs(), interference_w=1e-12)
    assert rate == pytest.approx(1e6 * math.log2(1 + 1e-5 * g / 2e-12))


def test_harvested_power_directly_overhead_is_7_418_uw():
    # P_r = 10 W * 5.0119e-6 = 5.0119e-5 W; logistic 1/(1+exp(-47083 (P_r - 2.9e-6))) = 0.90228;
    # Omega = 1/(1+exp(47083 * 2.9e-6)) = 0.46592; (9.079 * 0.90228 - 9.079 * 0.46592) / 0.53408 = 7.418 uW.
    p_r = 10.0 * channel_gain(10.0, **CHANNEL)
    assert harvested_power_w(p_r, **HARVEST) == pytest.approx(7.418e-6, rel=1e-3)


def test_harvested_power_is_zero_without_input_and_stays_below_m():
    # Up to 1e-4 W: twice the most a device can receive (P_d g at d = H is 5e-5 W). Far above
    # that the logistic curve equals M to double precision.
    p_r = np.concatenate([[0.0], np.logspace(-9, -4, 300)])
    p_h = harvested_power_w(p_r, **HARVEST)
    assert p_h[0] == pytest.approx(0.0, abs=1e-18)
    assert np.all(p_h >= -1e-18) and np.all(p_h < CFG.eh_max_power_w)
    assert np.all(np.diff(p_h) >= 0)


def test_hover_power_is_p0_plus_pi():
    assert propulsion_power_w(0.0, **ROTOR) == pytest.approx(79.86 + 88.63)


def test_power_at_5_mps_by_hand():
    # blade 79.86 (1 + 75/14400) = 80.276; induced 88.63 sqrt(sqrt(1 + 625/1055.07) - 25/32.482) = 62.182;
    # parasite 0.5 * 0.6 * 1.225 * 0.05 * 0.503 * 125 = 1.155; total 143.61 W.
    assert propulsion_power_w(5.0, **ROTOR) == pytest.approx(143.61, abs=0.01)


def test_power_minimum_is_126_w_near_the_max_endurance_speed():
    v_me = max_endurance_speed_mps(20.0, **ROTOR)
    assert v_me == pytest.approx(10.2, abs=0.1)
    assert propulsion_power_w(v_me, **ROTOR) == pytest.approx(126.0, abs=0.05)
    v = np.linspace(0, 20, 2001)
    assert propulsion_power_w(v, **ROTOR).min() >= propulsion_power_w(v_me, **ROTOR) - 1e-9


def test_max_range_speed_minimises_energy_per_metre():
    v_mr = max_range_speed_mps(20.0, **ROTOR)
    assert v_mr == pytest.approx(18.3, abs=0.1)
    v = np.linspace(1, 20, 1901)
    assert np.all(propulsion_power_w(v, **ROTOR) / v >= propulsion_power_w(v_mr, **ROTOR) / v_mr - 1e-9)


def test_power_curve_matches_the_formula_to_a_microwatt():
    curve = PowerCurve(20.0, **ROTOR)
    fractions = np.random.default_rng(0).uniform(0, 1, 2000).tolist() + [0.0, 1.0]
    exact = propulsion_power_w(np.array(fractions) * 20.0, **ROTOR)
    looked_up = np.array([curve.at_fraction(f) for f in fractions])
    assert np.max(np.abs(looked_up - exact)) < 1e-6


def test_buffer_reads_clip_the_backlog_exactly_like_clipping_every_slot():
    rng = np.random.default_rng(1)
    arrivals = rng.poisson(900.0, size=(12, 50)).astype(float)
    clipped = np.full(50, 300.0)
    lost = np.zeros(50)
    for row in arrivals:  # eq 3.1 applied slot by slot
        clipped += row
        lost += np.maximum(clipped - 5000.0, 0.0)
        clipped = np.minimum(clipped, 5000.0)
    backlog = 300.0 + arrivals.sum(axis=0)
    np.testing.assert_array_equal(buffer_packets(backlog, 5000.0), clipped)
    np.testing.assert_array_equal(lost_packets(backlog, 5000.0), lost)


def test_data_and_priority_of_a_half_full_buffer():
    assert data_bits(np.array([2500.0]), 5000.0, 10e6)[0] == 5e6
    assert upload_priority(np.array([2500.0]), np.array([8.0]), 5000.0)[0] == 4.0


@pytest.mark.parametrize("mean", [0.0, 0.3, 4.0, 20.0, 150.0])
def test_slot_arrivals_follow_the_poisson_pmf(mean):
    draws = SlotArrivals(np.full(4, mean)).draw(np.random.default_rng(2), 50_000).ravel()
    k = np.arange(int(mean + 8 * math.sqrt(mean) + 10))
    pmf = np.array([math.exp(x * math.log(mean) - mean - math.lgamma(x + 1)) if mean else float(x == 0) for x in k])
    freq = np.bincount(draws.astype(int), minlength=len(k))[: len(k)] / draws.size
    assert np.max(np.abs(freq - pmf)) < 5 * math.sqrt(pmf.max() / draws.size) + 1e-12
    assert draws.mean() == pytest.approx(mean, abs=5 * math.sqrt(max(mean, 1e-9) / draws.size) + 1e-12)


def test_offered_data_is_initial_buffers_plus_expected_arrivals():
    # Two devices with 100 and 300 packets at rates 4 and 20 packets/s over 600 s:
    # 100 + 300 + (4 + 20) 600 = 14800 packets at 10 Mbit / 5000 packets = 2000 bit each: 29.6 Mbit.
    bits = offered_bits(np.array([100.0, 300.0]), np.array([4.0, 20.0]), 600.0, 5000.0, 10e6)
    assert bits == pytest.approx(29.6e6, rel=1e-12)


def test_slot_arrivals_keep_each_device_on_its_own_rate():
    draws = SlotArrivals(np.array([4.0, 20.0, 0.0])).draw(np.random.default_rng(3), 20_000)
    np.testing.assert_allclose(draws.mean(axis=0), [4.0, 20.0, 0.0], atol=0.15)


def test_walk_steps_are_bounded_and_stay_in_the_area():
    rng = np.random.default_rng(4)
    steps = draw_steps_m(rng, 100, 30, step_x_m=4.0, step_y_m=8.0)
    assert np.all(np.abs(steps[..., 0]) <= 4.0) and np.all(np.abs(steps[..., 1]) <= 8.0)
    positions = np.zeros((30, 2)) + [1.0, 399.0]
    for s in steps:
        positions = walk_m(positions, s, np.array([400.0, 400.0]))
    assert np.all((positions >= 0) & (positions <= 400))
