"""The learners learn, and each piece of their algorithm does what it says (the paper's Algorithm 1, TD3's options)."""

import numpy as np
import pytest
import torch
import yaml

from marl_uav.algos import DDPGConfig, make_learner
from marl_uav.algos.ddpg import ExplorationNoise, adam_step
from marl_uav.algos.networks import decode_action, encode_action
from marl_uav.config import ConfigError
from marl_uav.envs import UAVNetworkEnv
from marl_uav.experiment import evaluate as evaluate_cli
from marl_uav.experiment import plot as plot_cli
from marl_uav.experiment import load_experiment
from marl_uav.experiment.checkpoint import load_trained
from marl_uav.experiment.train import train
from helpers import CONFIGS, filled_learner, greedy_return, random_return, rows


@pytest.mark.parametrize("yaw", [["algo.yaw_encoding=angle"], ["algo.yaw_encoding=vector"],
                                 ["algo.yaw_encoding=vector", "moves.frame=target"]], ids=["angle", "vector", "target"])
def test_moddpg_beats_random_on_a_small_map(small, tmp_path, yaw):
    run = tmp_path / "moddpg"
    train(load_experiment(small, yaw, episodes=40), run, progress=False)
    learned, chance = greedy_return(run), random_return(small)
    assert learned > chance + 400, (learned, chance)  # random scores about -780 here


@pytest.mark.parametrize("preset", sorted((CONFIGS / "learners").glob("*.yaml")), ids=lambda p: p.stem)
def test_each_learner_preset_loads_on_an_env_and_beats_random_on_a_small_map(small, tmp_path, preset):
    # The preset as a user puts it on an env (extends: [env, preset]), brought to the small map's scale: its
    # missions are 100 steps, so the replay and its warm-up shrink, and its weights are the paper's / 100, so the
    # reward scale grows 100-fold to keep the critic's values where the preset puts them. The rest is the preset's.
    config = tmp_path / "preset_on_small.yaml"
    config.write_text(f"extends: [{small}, {preset}]\n")
    sections = yaml.safe_load(preset.read_text())
    algo = sections.get("algo") or {}
    scale = 100 * algo.get("reward_scale", 0.01)
    experiment = load_experiment(config, ["algo.buffer_size=5000", "algo.learning_starts=500",
                                          f"algo.reward_scale={scale}"], episodes=40)
    for key, value in algo.items():
        if key not in ("buffer_size", "learning_starts", "reward_scale"):
            assert getattr(experiment.algo, key) == (tuple(value) if isinstance(value, list) else value), key
    for key, value in (sections.get("moves") or {}).items():
        assert getattr(experiment.moves, key) == value, key
    train(experiment, tmp_path / "run", progress=False)
    learned, chance = greedy_return(tmp_path / "run"), random_return(small)
    assert learned > chance + 400, (learned, chance)  # random scores about -780 here


def test_maddpg_beats_random_with_two_uavs(small, tmp_path):
    run = tmp_path / "maddpg"
    experiment = load_experiment(small, ["num_uavs=2"], episodes=50)
    assert experiment.algorithm == "maddpg"
    train(experiment, run, progress=False)
    learned, chance = greedy_return(run), random_return(small, ["num_uavs=2"])
    assert learned > chance + 400, (learned, chance)  # random scores about -1500 here
    assert plot_cli.main([str(run)]) == 0  # with each UAV's curves
    for row in rows(run):  # each UAV's metrics beside the team's, and they add up
        assert float(row["served"]) == float(row["uav_0.served"]) + float(row["uav_1.served"])
        assert float(row["flight_energy_j"]) == pytest.approx(float(row["uav_0.flight_energy_j"])
                                                              + float(row["uav_1.flight_energy_j"]))


def test_default_algorithm_follows_the_number_of_uavs():
    assert load_experiment(CONFIGS / "paper.yaml").algorithm == "moddpg"
    assert load_experiment(CONFIGS / "multi_uav.yaml").algorithm == "maddpg"
    assert load_experiment(CONFIGS / "paper.yaml", ["train.algo=maddpg"]).algorithm == "maddpg"
    assert load_experiment(CONFIGS / "paper.yaml").algo == DDPGConfig()


def test_the_learner_defaults_are_the_papers_algorithm_1():
    config = DDPGConfig()
    assert (config.gamma, config.buffer_size, config.batch_size, config.actor_lr, config.critic_lr, config.tau) == (
        0.9, 8000, 64, 1e-3, 1e-3, 0.001)
    assert (config.noise_sigma, config.noise_decay, config.noise_floor, config.warmup) == (2.0, 0.9999, 0.1, 8000)
    assert (config.actor_hidden, config.actor_head, config.critic_hidden, config.yaw_encoding) == (
        (400, 300), 300, (400, 300), "angle")
    td3_off = (config.twin_critics, config.target_noise, config.policy_delay, config.grad_clip_norm,
               config.updates_per_step, config.share_parameters)
    assert td3_off == (False, 0.0, 1, 0.0, 1, False)
    assert config.preference == "fixed"  # the env's own weights, no preference input


def test_parameter_sharing_is_refused_by_a_learner_without_it():
    with pytest.raises(ValueError, match="share_parameters=True with moddpg"):
        make_learner("moddpg", UAVNetworkEnv(num_uavs=2), DDPGConfig(share_parameters=True), seed=0)


def test_shared_maddpg_target_actions_in_one_pass_equal_one_pass_per_uav():
    env = UAVNetworkEnv(num_uavs=3)
    config = DDPGConfig(share_parameters=True, actor_hidden=(32,), actor_head=16, critic_hidden=(32,))
    learner = make_learner("maddpg", env, config, seed=0)
    next_obs_all = torch.randn(5, 3, learner.spec.obs_dim, generator=torch.Generator().manual_seed(1))
    per_uav = torch.stack([learner.cores[0].target_action(learner.policy_input(next_obs_all[:, j], j), learner.generator)
                           for j in range(3)], dim=1)
    torch.testing.assert_close(learner._next_joint_action(next_obs_all), per_uav)


def test_vector_yaw_encoding_is_cos_and_sin_of_the_yaw_and_decodes_back():
    # yaw fractions 0, 1/2, 1 and -1/2 are 0, 90, 180 and -90 deg.
    env_actions = torch.tensor([[0.2, 0.0], [0.5, 0.5], [1.0, 1.0], [0.0, -0.5]])
    encoded = encode_action(env_actions, "vector")
    expected = torch.tensor([[0.2, 1.0, 0.0], [0.5, 0.0, 1.0], [1.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
    torch.testing.assert_close(encoded, expected, atol=1e-6, rtol=0)
    decoded = decode_action(encoded, "vector")
    torch.testing.assert_close(decoded[[0, 1, 3]], env_actions[[0, 1, 3]], atol=1e-6, rtol=0)
    assert abs(decoded[2, 1]) == pytest.approx(1.0)  # 180 deg is +1 or -1, the same heading
    assert encode_action(env_actions, "angle") is env_actions


def test_vector_actor_outputs_a_unit_direction_and_acts_inside_the_box():
    env = UAVNetworkEnv()
    config = DDPGConfig(yaw_encoding="vector", actor_hidden=(16,), actor_head=8, critic_hidden=(16,))
    learner = make_learner("moddpg", env, config, seed=0)
    obs = torch.randn(50, learner.spec.obs_dim, generator=torch.Generator().manual_seed(2))
    output = learner.cores[0].actor(obs)
    assert output.shape == (50, 3)
    torch.testing.assert_close(output[:, 1:].norm(dim=1), torch.ones(50))
    observations, _ = env.reset(seed=0)
    action = learner.act(observations, explore=False)["uav_0"]
    assert env.action_space("uav_0").contains(action.astype(np.float32))


def test_layer_norm_normalises_each_hidden_layer_and_is_off_in_the_paper_learner():
    small_nets = dict(actor_hidden=(16, 12), actor_head=8, critic_hidden=(16, 12))
    env = UAVNetworkEnv()
    for norm, per_actor, per_critic in ((False, 0, 0), (True, 4, 2)):  # actor: 2 trunk layers + 2 heads
        core = make_learner("moddpg", env, DDPGConfig(layer_norm=norm, **small_nets), seed=0).cores[0]
        assert sum(isinstance(m, torch.nn.LayerNorm) for m in core.actor.modules()) == per_actor
        assert sum(isinstance(m, torch.nn.LayerNorm) for m in core.critics[0].modules()) == per_critic
    # What the first hidden ReLU of the critic gets has mean 0 and variance 1 over its 16 units.
    critic = core.critics[0].net
    x = torch.randn(5, critic[0].in_features, generator=torch.Generator().manual_seed(0)) * 100
    pre = critic[1](critic[0](x))
    torch.testing.assert_close(pre.mean(dim=1), torch.zeros(5), atol=1e-5, rtol=0)
    torch.testing.assert_close(pre.var(dim=1, unbiased=False), torch.ones(5), atol=1e-3, rtol=0)


def test_reward_scale_multiplies_what_the_critic_learns():
    # w = [100, 100, 5, 1]: w . [1, 2, 3, 4] = 100 + 200 + 15 + 4 = 319, times 0.001.
    env = UAVNetworkEnv()
    small_nets = dict(actor_hidden=(16,), actor_head=8, critic_hidden=(16,))
    reward = torch.tensor([[1.0, 2.0, 3.0, 4.0]])
    for scale, expected in ((1.0, 319.0), (0.001, 0.319)):
        learner = make_learner("moddpg", env, DDPGConfig(reward_scale=scale, **small_nets), seed=0)
        assert learner.scalarise(reward, torch.zeros(1, learner.obs_dim)).item() == pytest.approx(expected, rel=1e-6)
    with pytest.raises(ConfigError, match="reward_scale"):
        DDPGConfig(reward_scale=0.0)


def test_the_learning_rates_fall_linearly_to_their_final_fraction_and_stay(small, tmp_path):
    config = DDPGConfig(lr_decay_steps=100, lr_final_fraction=0.1)
    # 1 - (1 - 0.1) * 50 / 100 = 0.55 halfway; 0.1 from step 100 on.
    assert [config.lr_fraction(k) for k in (0, 50, 100, 250)] == pytest.approx([1.0, 0.55, 0.1, 0.1])
    assert DDPGConfig().lr_fraction(10**6) == 1.0  # the paper's constant rates
    sets = ["algo.learning_starts=100", "algo.batch_size=32", "algo.lr_decay_steps=300", "algo.actor_lr=0.002"]
    train(load_experiment(small, sets, episodes=3), tmp_path / "run", progress=False)
    state = torch.load(tmp_path / "run" / "checkpoints" / "latest.pt", weights_only=True)["learner"]
    steps, (core,) = state["learning_steps"], state["cores"]
    assert steps > 0
    fraction = max(1 - 0.9 * steps / 300, 0.1)
    assert core["actor_optimizer"]["param_groups"][0]["lr"] == pytest.approx(0.002 * fraction)
    assert core["critic_optimizer"]["param_groups"][0]["lr"] == pytest.approx(1e-3 * fraction)
    with pytest.raises(ConfigError, match=r"lr_final_fraction = 1.5: must be in \[0, 1\]"):
        DDPGConfig(lr_final_fraction=1.5)


def test_weight_factors_multiply_the_envs_weights_in_what_the_critic_learns():
    # w * f = [100, 100, 5, 1] * [1, 1, 0.6, 1] = [100, 100, 3, 1]; . [1, 2, 3, 4] = 100 + 200 + 9 + 4 = 313,
    # times 0.001. The env's w alone gives 319 (above).
    env = UAVNetworkEnv()
    small_nets = dict(actor_hidden=(16,), actor_head=8, critic_hidden=(16,))
    learner = make_learner("moddpg", env, DDPGConfig(weight_factors=(1.0, 1.0, 0.6, 1.0), reward_scale=0.001,
                                                     **small_nets), seed=0)
    assert learner.scalarise(torch.tensor([[1.0, 2.0, 3.0, 4.0]]), torch.zeros(1, learner.obs_dim)).item() == pytest.approx(0.313, rel=1e-6)
    assert env.config.weights == (100.0, 100.0, 5.0, 1.0)  # the objective the env returns is untouched
    with pytest.raises(ConfigError, match=r"weight_factors = \(1.0, 2.0\): must be \(\) or 4 finite factors"):
        DDPGConfig(weight_factors=(1.0, 2.0))


def test_exploration_wraps_the_yaw_with_the_vector_encoding_and_clips_it_with_the_angle():
    near_180_deg = np.tile([0.5, 0.95], (2000, 1))
    for encoding in ("angle", "vector"):
        noise = ExplorationNoise(DDPGConfig(noise_sigma=0.2, yaw_encoding=encoding))
        yaw = noise.perturb(near_180_deg, np.random.default_rng(0))[:, 1]
        assert yaw.min() >= -1.0 and yaw.max() <= 1.0
        if encoding == "angle":
            assert np.mean(yaw == 1.0) > 0.3  # the noise past 180 deg piles up on the box's edge
        else:
            assert np.mean(yaw == 1.0) == 0.0
            assert np.mean(yaw < -0.5) > 0.3  # ... and goes on round the circle here


def test_adam_step_is_torch_adam_bit_for_bit():
    generator = torch.Generator().manual_seed(3)
    nets = [torch.nn.Linear(5, 4), torch.nn.Linear(5, 4)]
    nets[1].load_state_dict(nets[0].state_dict())
    optimizers = [torch.optim.Adam(net.parameters(), lr=1e-3, fused=True) for net in nets]
    for _ in range(5):
        x = torch.randn(8, 5, generator=generator)
        for net, optimizer in zip(nets, optimizers):
            optimizer.zero_grad()
            net(x).square().mean().backward()
        optimizers[0].step()
        adam_step(optimizers[1])
    for a, b in zip(nets[0].parameters(), nets[1].parameters(), strict=True):
        assert torch.equal(a, b)
        for key in ("step", "exp_avg", "exp_avg_sq"):
            assert torch.equal(optimizers[0].state[a][key], optimizers[1].state[b][key])


def test_the_actor_step_changes_the_actor_only():
    learner = make_learner("moddpg", UAVNetworkEnv(), DDPGConfig(actor_hidden=(16,), actor_head=8, critic_hidden=(16,)),
                           seed=0)
    core = learner.cores[0]
    before = {name: p.clone() for name, p in core.named_parameters()}
    obs = torch.randn(32, learner.spec.obs_dim, generator=torch.Generator().manual_seed(4))
    core.update_actor(torch.cat([obs, core.actor(obs)], dim=1))
    for name, p in core.named_parameters():
        assert torch.equal(p, before[name]) != name.startswith("actor."), name
        if name.startswith("critics."):
            assert p.grad is None and p.requires_grad, name


def test_policy_delay_updates_actor_and_targets_every_kth_critic_update_and_noise_once_per_step(monkeypatch):
    learner = filled_learner(policy_delay=3, updates_per_step=2, noise_sigma=1.0, noise_decay=0.5, noise_floor=0.0)
    core = learner.cores[0]
    calls = {"actor": 0, "targets": 0}

    def counted(name: str):
        method = getattr(core, f"update_{name}")

        def call(*args):
            calls[name] += 1
            return method(*args)

        return call

    for name in calls:
        monkeypatch.setattr(core, f"update_{name}", counted(name))
    for _ in range(3):
        learner.update()
    assert core.critic_updates == 6  # two gradient updates per learning step
    assert calls == {"actor": 2, "targets": 2}  # after critic updates 3 and 6
    assert learner.learning_steps == 3 and learner.noise.sigma == 0.125  # one decay per learning step


def test_twin_critics_bootstrap_from_the_smaller_target_and_train_on_the_summed_loss():
    core = filled_learner(twin_critics=True).cores[0]
    for critic, q in [*zip(core.critics, (0.0, 0.0)), *zip(core.critics_target, (5.0, 2.0))]:
        last = critic.net[-1]
        with torch.no_grad():
            last.weight.zero_()
            last.bias.fill_(q)
    inputs = torch.zeros(4, core.critics[0].net[0].in_features)
    # y = r + discount * min(5, 2) = 1 + 0.5 * 2 = 2; each online critic says 0: loss (0 - 2)^2 per critic, summed.
    loss = core.update_critic(inputs, inputs, torch.ones(4), torch.full((4,), 0.5))
    assert loss == pytest.approx(8.0)


def test_gradient_clipping_limits_the_norm_of_each_step():
    learner = filled_learner(grad_clip_norm=1e-3)
    learner.update()
    core = learner.cores[0]
    for params in (core._critic_params, core._actor_params):
        norm = torch.linalg.vector_norm(torch.stack([p.grad.norm() for p in params]))
        assert norm == pytest.approx(1e-3, rel=1e-4)  # the raw gradients are far larger


@pytest.mark.parametrize("algo, uavs", [("moddpg", 1), ("maddpg", 2)])
def test_every_env_option_trains_and_evaluates_with_both_learners(small, tmp_path, algo, uavs):
    options = ["flight=3d", "association=learned", "candidates_k=3", "num_channels=2", "channel_choice=learned",
               "interference=co_channel", "device_layout=clustered", "hover_release=exact"]
    sets = [f"num_uavs={uavs}", f"train.algo={algo}", "algo.learning_starts=100", "algo.batch_size=16", *options]
    experiment = load_experiment(small, sets, episodes=3)
    run = tmp_path / algo
    train(experiment, run, progress=False)
    _, learner, _ = load_trained(run)
    env = UAVNetworkEnv(experiment.env)
    obs, _ = env.reset(seed=0)
    actions = learner.act(obs, explore=True)
    assert all(env.action_space(a).contains(actions[a].astype(np.float32)) for a in env.agents)
    assert learner.learning_steps > 0  # the networks sized from the spaces were updated
    assert evaluate_cli.main([str(run), "--episodes", "1"]) == 0
