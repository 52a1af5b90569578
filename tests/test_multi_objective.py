"""The multi-objective side: preferences and their weights, fronts, hypervolume, the preference-conditioned learner."""

from pathlib import Path

import json

import numpy as np
import pytest
import torch

from marl_uav.algos import DDPGConfig, Transition, make_learner
from marl_uav.baselines import evaluate, make_baseline
from marl_uav.config import ConfigError
from marl_uav.envs import UAVNetworkEnv
from marl_uav.experiment import evaluate as evaluate_cli
from marl_uav.experiment import load_experiment
from marl_uav.experiment.checkpoint import load_trained
from marl_uav.experiment.train import train
from marl_uav.multi_objective import preference_of, sample_preferences, simplex_grid, weights_of
from marl_uav.multi_objective.front import expected_utility, hypervolume, non_dominated, normalise
from helpers import CONFIGS

PAPER_W = (100.0, 100.0, 5.0, 1.0)
TINY = dict(actor_hidden=(16,), actor_head=8, critic_hidden=(16,), buffer_size=64, batch_size=8)


def test_the_simplex_centre_is_the_anchor_and_each_corner_triples_one_objective_weight():
    assert weights_of([1 / 3, 1 / 3, 1 / 3], PAPER_W) == pytest.approx(PAPER_W)
    assert weights_of([1, 0, 0], PAPER_W) == pytest.approx([300, 0, 0, 1])
    assert weights_of([0, 0, 1], PAPER_W) == pytest.approx([0, 0, 15, 1])
    # (0.5, 0.25, 0.25): [150, 75, 3.75, 1]; batched rows keep their own w_aux
    assert weights_of([[0.5, 0.25, 0.25], [0, 1, 0]], PAPER_W) == pytest.approx(np.array([[150, 75, 3.75, 1], [0, 300, 0, 1]]))


def test_a_preference_is_the_direction_of_the_objective_weights_over_the_anchor():
    assert preference_of(PAPER_W, PAPER_W) == pytest.approx([1 / 3, 1 / 3, 1 / 3])
    # [200, 100, 0, 7] / [100, 100, 5]: ratios 2, 1, 0 -> (2/3, 1/3, 0); w_aux and the scale do not count
    assert preference_of([200, 100, 0, 7], PAPER_W) == pytest.approx([2 / 3, 1 / 3, 0])
    assert preference_of([400, 200, 0, 0], PAPER_W) == pytest.approx([2 / 3, 1 / 3, 0])
    lam = np.array([0.2, 0.5, 0.3])
    assert preference_of(weights_of(lam, PAPER_W), PAPER_W) == pytest.approx(lam)
    with pytest.raises(ValueError, match="all 0, which is no preference"):
        preference_of([0, 0, 0, 1], PAPER_W)
    with pytest.raises(ValueError, match="non-negative"):
        preference_of([1, -1, 0, 1], PAPER_W)
    with pytest.raises(ValueError, match="anchor weights"):
        preference_of(PAPER_W, [100, 0, 5, 1])


def test_a_simplex_grid_of_three_divisions_is_corners_edge_thirds_and_centre():
    grid = simplex_grid(3)
    assert grid.shape == (10, 3)
    assert np.allclose(grid.sum(axis=1), 1)
    assert sorted(map(tuple, grid[:3])) == [(0, 0, 1), (0, 1, 0), (1, 0, 0)]
    assert any(np.allclose(p, 1 / 3) for p in grid)
    assert len({tuple(np.round(p, 9)) for p in grid}) == 10
    assert len(simplex_grid(4)) == 15


def test_dirichlet_preferences_lie_on_the_simplex_and_crowd_the_centre_as_the_concentration_grows():
    rng = np.random.default_rng(0)
    uniform, peaked = sample_preferences(rng, 1.0, 2000), sample_preferences(rng, 50.0, 2000)
    assert np.allclose(uniform.sum(axis=1), 1) and uniform.min() >= 0
    spread = lambda p: np.abs(p - 1 / 3).mean()  # noqa: E731
    assert spread(peaked) < spread(uniform) / 3
    with pytest.raises(ValueError, match="concentration = 0"):
        sample_preferences(rng, 0)


def test_non_dominated_keeps_the_points_no_other_beats_and_one_of_equal_twins():
    points = [[1, 2], [2, 1], [1, 1], [2, 1], [0, 3]]
    assert non_dominated(points).tolist() == [True, True, False, False, True]


def test_hypervolume_of_hand_made_points():
    # 2-D, normalised [0.5, 1] and [1, 0.5]: 0.5 + 0.5 - 0.25 (their overlap) = 0.75
    assert hypervolume([[0.5, 1.0], [1.0, 0.5]], [0, 0], [1, 1]) == pytest.approx(0.75)
    # 3-D in raw units, bounds low [0, 0, -2000], high [400, 200, 0]: the points normalise to (1, .5, .5) and
    # (.5, 1, .5): boxes of .25 each overlapping in .5 * .5 * .5 = .125, so .375. A dominated point adds nothing
    # and one below the reference (negative harvest) scores nothing.
    low, high = [0, 0, -2000], [400, 200, 0]
    points = [[400, 100, -1000], [200, 200, -1000]]
    assert hypervolume(points, low, high) == pytest.approx(0.375)
    assert hypervolume([*points, [100, 50, -1500], [400, -1, 0]], low, high) == pytest.approx(0.375)
    assert hypervolume([[400, -1, 0]], low, high) == 0.0
    assert normalise([[200, 100, -500]], low, high) == pytest.approx(np.array([[0.5, 0.5, 0.75]]))
    with pytest.raises(ValueError, match="high > low"):
        hypervolume(points, [0, 0, 0], [1, 1, 0])


def test_expected_utility_is_the_mean_of_each_preferences_best_point():
    # points (1, 0) and (0.4, 0.4); preference (1, 0) picks the first (1.0), (0, 1) the second (0.4),
    # (0.5, 0.5) the first (0.5 against 0.4): mean (1 + 0.4 + 0.5) / 3
    value = expected_utility([[1, 0], [0.4, 0.4]], [[1, 0], [0, 1], [0.5, 0.5]], [0, 0], [1, 1])
    assert value == pytest.approx(1.9 / 3)


def conditioned(num_uavs: int = 1, algo: str = "moddpg", **options):
    env = UAVNetworkEnv(num_uavs=num_uavs)
    return env, make_learner(algo, env, DDPGConfig(**TINY, preference="sampled", **options), seed=0)


def test_the_conditioned_actor_takes_the_preference_and_its_output_changes_with_it():
    env, learner = conditioned()
    assert learner.obs_dim == env.observation_space("uav_0").shape[0] + 3
    assert learner.cores[0].actor.trunk[0][0].in_features == learner.obs_dim
    obs, _ = env.reset(seed=0)
    actions = []
    for weights in ([300, 0, 0, 1], [0, 0, 15, 1]):
        learner.set_preference(weights)
        actions.append(learner.act(obs, explore=False)["uav_0"])
    assert not np.allclose(*actions)
    assert learner.condition(np.zeros((2, 6))).tolist() == [[0] * 6 + [0, 0, 1]] * 2


@pytest.mark.parametrize("algo, num_uavs", [("moddpg", 1), ("maddpg", 2)])
def test_the_conditioned_critic_takes_the_preference_and_its_value_changes_with_it(algo, num_uavs):
    env, learner = conditioned(num_uavs=num_uavs, algo=algo)
    fixed = make_learner(algo, env, DDPGConfig(**TINY), seed=0)
    critic = learner.cores[0].critics[0]
    width = critic.net[0].in_features
    assert width == fixed.cores[0].critics[0].net[0].in_features + 3  # the UAV's own observation carries lambda
    # lambda ends the own observation: [obs, action] (MODDPG), [state, obs, joint action] (MADDPG)
    end = learner.obs_dim + (learner.spec.state_dim if algo == "maddpg" else 0)
    x = torch.zeros(2, width)
    x[0, end - 3:end], x[1, end - 3:end] = torch.tensor([1.0, 0.0, 0.0]), torch.tensor([0.0, 0.0, 1.0])
    with torch.no_grad():
        q = critic(x)
    assert q[0].item() != q[1].item()


def test_the_conditioned_critic_scalarises_each_transition_with_its_own_preferences_weights():
    _, learner = conditioned(reward_scale=0.01, weight_factors=(1.0, 1.0, 0.6, 1.0))
    r = torch.tensor([[1.0, 2.0, 3.0, 4.0], [1.0, 2.0, 3.0, 4.0]])
    lam = torch.tensor([[1.0, 0.0, 0.0], [0.2, 0.5, 0.3]])
    obs = torch.cat([torch.zeros(2, 6), lam], dim=1)
    # row 1: weights_of((1, 0, 0)) = [300, 0, 0, 1] -> 300 + 4 = 304, times 0.01
    # row 2: [60, 150, 4.5 * 0.6, 1] . r = 60 + 300 + 8.1 + 4 = 372.1, times 0.01
    assert learner.scalarise(r, obs).tolist() == pytest.approx([3.04, 3.721])
    for row in range(2):
        w = weights_of(lam[row].numpy(), PAPER_W) * np.array([1, 1, 0.6, 1]) * 0.01
        assert learner.scalarise(r, obs)[row].item() == pytest.approx(float(w @ r[row].numpy()), rel=1e-6)


def test_each_episode_draws_a_preference_and_the_replay_keeps_it_with_the_observations():
    _, learner = conditioned(num_uavs=2, algo="maddpg")
    assert learner.preference == pytest.approx([1 / 3] * 3)  # the env's own weights until an episode starts
    learner.begin_episode()
    first = learner.preference.copy()
    learner.begin_episode()
    assert not np.allclose(first, learner.preference) and learner.preference.sum() == pytest.approx(1)
    rng = np.random.default_rng(0)
    dim, state = learner.spec.obs_dim, np.zeros(learner.spec.state_dim)
    obs_all = rng.normal(size=(2, dim))
    learner.store(0, Transition(obs_all[0], rng.uniform(0, 1, 2), np.zeros(4), obs_all[0], 0.9, state, state,
                                rng.uniform(0, 1, (2, 2)), obs_all))
    data = learner.buffers[0].data
    assert data["obs"][0, dim:] == pytest.approx(learner.preference)
    assert data["next_obs_all"][0, :, dim:] == pytest.approx(np.tile(learner.preference, (2, 1)))


def test_a_fixed_weight_learner_refuses_another_preference_and_draws_nothing():
    env = UAVNetworkEnv()
    learner = make_learner("moddpg", env, DDPGConfig(**TINY), seed=0)
    state = learner.rng.bit_generator.state
    learner.begin_episode()
    assert learner.rng.bit_generator.state == state and learner.preference is None
    assert learner.obs_dim == env.observation_space("uav_0").shape[0]
    with pytest.raises(ValueError, match="preference 'fixed'"):
        learner.set_preference([300, 0, 0, 1])
    with pytest.raises(ConfigError, match="preference_concentration"):
        DDPGConfig(preference_concentration=0.0)


@pytest.fixture
def conditioned_run(small, tmp_path) -> Path:
    sets = ["algo.preference=sampled", "algo.learning_starts=100", "algo.batch_size=16"]
    run = tmp_path / "run"
    train(load_experiment(small, sets, episodes=3), run, progress=False)
    return run


def test_evaluate_weights_acts_for_them_and_scores_the_return_with_them(conditioned_run, capsys):
    experiment, learner, _ = load_trained(conditioned_run)
    learner.set_preference([3, 0, 0, 0.01])  # the small map's weights are the paper's / 100: the data corner
    scored = experiment.env.replace(weights=(3.0, 0.0, 0.0, 0.01))
    expected = evaluate(UAVNetworkEnv(scored), lambda obs: learner.act(obs, explore=False), 2, seed=10_000)
    assert evaluate_cli.main([str(conditioned_run), "--episodes", "2", "--weights", "3,0,0,0.01", "--json"]) == 0
    out = capsys.readouterr().out
    assert "acting for the preference [1.0, 0.0, 0.0]" in out
    team = json.loads(out)["team"]
    assert team["return"][0] == pytest.approx(expected["team"]["return"][0])
    assert team["served"][0] == pytest.approx(expected["team"]["served"][0])


def test_evaluate_weights_of_a_baseline_or_fixed_run_score_the_return_only(capsys):
    assert evaluate_cli.main(["--baseline", "vme", "--episodes", "1", "--weights", "0,0,1,0", "--json"]) == 0
    team = json.loads(capsys.readouterr().out)["team"]
    expected = evaluate(UAVNetworkEnv(), make_baseline("vme", UAVNetworkEnv().config), 1, seed=10_000)["team"]
    assert team["return"][0] == pytest.approx(-expected["flight_energy_j"][0], rel=1e-3)  # w . r = r_ec: -P(v) a slot


@pytest.mark.parametrize("value, message", [
    ("1,2,3", "need 4 comma-separated numbers w_dc,w_eh,w_ec,w_aux, e.g. 100,100,5,1 (got 3)"),
    ("1,2,x,4", "need 4 comma-separated numbers"),
    ("1,-2,3,4", "every weight must be finite and >= 0"),
    ("1,nan,3,4", "every weight must be finite and >= 0"),
    ("0,0,0,0", "the weights are all 0"),
])
def test_evaluate_weights_are_validated_with_a_clear_message(value, message, capsys):
    assert evaluate_cli.main(["--baseline", "vme", "--weights", value]) == 2
    err = capsys.readouterr().err
    assert message in err and repr(value) in err


def test_a_conditioned_run_needs_a_preference_between_the_objectives(conditioned_run, capsys):
    assert evaluate_cli.main([str(conditioned_run), "--weights", "0,0,0,1"]) == 2
    assert "no preference between the objectives" in capsys.readouterr().err


def test_one_conditioned_run_learns_the_centre_and_every_corner_of_the_simplex_on_a_small_map(small, tmp_path):
    # The small map's weights are the paper's / 100, so its corners are [3, 0, 0, .01], [0, 3, 0, .01] and
    # [0, 0, .15, .01]. One run of 120 episodes (a fixed-weight learner needs 40 here) beats random play at each of them.
    train(load_experiment(small, ["algo.preference=sampled"], episodes=120), tmp_path / "run", progress=False)
    experiment, learner, _ = load_trained(tmp_path / "run")
    anchor = experiment.env.weights
    for lam in ([1 / 3, 1 / 3, 1 / 3], [1, 0, 0], [0, 1, 0], [0, 0, 1]):
        weights = tuple(weights_of(lam, anchor))
        learner.set_preference(weights)
        env = UAVNetworkEnv(experiment.env.replace(weights=weights))
        learned = evaluate(env, lambda obs: learner.act(obs, explore=False), 5, seed=10_000)["team"]["return"][0]
        chance = evaluate(env, make_baseline("random", env.config), 5, seed=10_000)["team"]["return"][0]
        margin = 400 if lam[0] == 1 / 3 else 0  # random scores about -800 at the centre, -60 to -2300 at the corners
        assert learned > chance + margin, (lam, learned, chance)


def test_the_mo_gymnasium_adapter_folds_the_shaping_into_each_objective_so_any_preference_scalarises_to_ours():
    import warnings

    from gymnasium.utils.env_checker import check_env

    from marl_uav.envs.mo_gymnasium import MOUAVNetworkEnv

    env = MOUAVNetworkEnv(scale=0.001)
    assert env.reward_space.shape == (3,) and env.observation_space.shape == (6,)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Gymnasium's checker warns of the vector reward, MO-Gymnasium's point
        check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=3)
    lams = simplex_grid(3)
    flight_only = 0
    for _ in range(40):
        obs, reward, terminated, truncated, info = env.step(np.array([0.6, 0.25]))
        for lam in lams:
            expected = 0.001 * weights_of(lam, PAPER_W) @ info["reward_vector"]
            assert float(lam @ reward) == pytest.approx(expected, rel=1e-5, abs=1e-6)
        assert not terminated
        r_dc, r_eh, r_ec, r_aux = info["reward_vector"]
        if r_dc == r_eh == 0:  # a slot of flight alone: r = [0, 0, -P, r_aux] -> 0.001 [r_aux, r_aux, -15 P + r_aux]
            flight_only += 1
            assert reward == pytest.approx(0.001 * np.array([r_aux, r_aux, 15 * r_ec + r_aux]), rel=1e-5)
    assert flight_only > 0  # the branch above ran
    a, b = MOUAVNetworkEnv(), MOUAVNetworkEnv()
    first = a.reset(seed=5)[0], b.reset(seed=5)[0]
    assert np.array_equal(*first)
    again = a.reset()[0], b.reset()[0]  # unseeded resets continue the seeded stream: the same next episode
    assert np.array_equal(*again) and not np.array_equal(first[0], again[0])
    with pytest.raises(ValueError, match="single-agent"):
        MOUAVNetworkEnv(num_uavs=2)


def _pareto_capql():
    """benchmarks/pareto_capql.py, imported as its folder's scripts import each other."""
    import importlib
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
    try:
        return importlib.import_module("pareto_capql")
    finally:
        sys.path.pop(0)


def test_capqls_target_moves_are_the_tuned_learners_moves_wrapper():
    capql = _pareto_capql()
    env = capql.make_env("target")
    assert env.action_space.shape == (1,)  # the speed alone
    assert capql.TARGET_MOVES == load_experiment(CONFIGS / "paper_static_tuned.yaml").moves
    obs, _ = env.reset(seed=3)
    served = 0
    for speed in np.linspace(0.05, 1.0, 60):
        obs, _, _, _, info = env.step(np.array([speed], dtype=np.float32))
        served += info["reward_vector"][0] > 0
    assert served > 0  # flown straight at its targets, it reaches some and serves them


def test_capqls_simplex_weights_reach_the_corners_its_published_cone_never_draws():
    drawn = _pareto_capql().SimplexWeights(np.random.default_rng(0)).sample(2000).numpy()
    assert drawn.shape == (2000, 3) and (drawn >= 0).all()
    np.testing.assert_allclose(drawn.sum(axis=1), 1.0, rtol=1e-6)
    # the cone within 22.5 deg of (1, 1, 1) keeps every weight at or above (1 - sqrt(2) tan 22.5 deg) / 3 = 0.138
    assert (drawn.min(axis=1) < 0.138).mean() > 0.5 and (drawn.max(axis=1) > 0.9).any()
