from marl_uav.baselines import evaluate, make_baseline
from marl_uav.envs import UAVNetworkEnv


def test_straight_line_baseline_serves_devices_in_a_paper_episode():
    env = UAVNetworkEnv()
    result = evaluate(env, make_baseline("vmax", env.config), episodes=1)
    assert result["team"]["served"][0] > 10
