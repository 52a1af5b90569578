"""Learners and the trainer: they learn, they are reproducible, runs resume exactly, the CLIs work."""

import csv
import json
import math
import os
import pickle
import signal
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from marl_uav.algos import DDPGConfig, Learner, Transition, make_learner
from marl_uav.algos.ddpg import ExplorationNoise, adam_step
from marl_uav.algos.moves import (
    disc_legs, fit_to_slots, project_into_area, slot_range_middle, target_bearing, target_reach, turn_yaw,
)
from marl_uav.algos.networks import decode_action, encode_action
from marl_uav.baselines import evaluate, make_baseline
from marl_uav.config import ConfigError
from marl_uav.envs import UAVNetworkEnv
from marl_uav.experiment import evaluate as evaluate_cli
from marl_uav.experiment import plot as plot_cli
from marl_uav.experiment import train as train_cli
from marl_uav.experiment import load_experiment
from marl_uav.experiment.checkpoint import hold_directory, load_trained, write_atomically
from marl_uav.experiment.train import run_episode, train

CONFIGS = Path(__file__).resolve().parent.parent / "configs"


def rows(run_dir: Path, name: str = "metrics.csv") -> list[dict]:
    with (run_dir / name).open() as fh:
        return [{k: v for k, v in r.items() if k != "wall_s"} for r in csv.DictReader(fh)]


def greedy_return(run_dir: Path, episodes: int = 5) -> float:
    experiment, learner, _ = load_trained(run_dir)
    env = UAVNetworkEnv(experiment.env)
    return evaluate(env, lambda obs: learner.act(obs, explore=False), episodes, seed=10_000)["team"]["return"][0]


def random_return(config_path: Path, sets=(), episodes: int = 5) -> float:
    env = UAVNetworkEnv(load_experiment(config_path, list(sets)).env)
    return evaluate(env, make_baseline("random", env.config), episodes, seed=10_000)["team"]["return"][0]


@pytest.mark.parametrize("yaw_encoding", ["angle", "vector", "target"])
def test_moddpg_beats_random_on_a_small_map(small, tmp_path, yaw_encoding):
    run = tmp_path / "moddpg"
    train(load_experiment(small, [f"algo.yaw_encoding={yaw_encoding}"], episodes=40), run, progress=False)
    learned, chance = greedy_return(run), random_return(small)
    assert learned > chance + 400, (learned, chance)  # random scores about -780 here


@pytest.mark.parametrize("preset", sorted((CONFIGS / "learners").glob("*.yaml")), ids=lambda p: p.stem)
def test_each_learner_preset_loads_on_an_env_and_beats_random_on_a_small_map(small, tmp_path, preset):
    # The preset as a user puts it on an env (extends: [env, preset]), brought to the small map's scale: its
    # missions are 100 steps, so the replay and its warm-up shrink, and its weights are the paper's / 100, so the
    # reward scale grows 100-fold to keep the critic's values where the preset puts them. The rest is the preset's.
    config = tmp_path / "preset_on_small.yaml"
    config.write_text(f"extends: [{small}, {preset}]\n")
    algo = yaml.safe_load(preset.read_text()).get("algo") or {}
    scale = 100 * algo.get("reward_scale", 0.01)
    experiment = load_experiment(config, ["algo.buffer_size=5000", "algo.learning_starts=500",
                                          f"algo.reward_scale={scale}"], episodes=40)
    for key, value in algo.items():
        if key not in ("buffer_size", "learning_starts", "reward_scale"):
            assert getattr(experiment.algo, key) == (tuple(value) if isinstance(value, list) else value), key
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


def test_the_same_seed_gives_the_same_first_episodes(small, tmp_path):
    sets = ["algo.learning_starts=100", "algo.batch_size=32"]
    for name in ("a", "b"):
        train(load_experiment(small, sets, episodes=3), tmp_path / name, progress=False)
    assert rows(tmp_path / "a") == rows(tmp_path / "b")
    assert float(rows(tmp_path / "a")[-1]["learning_steps"]) > 0
    train(load_experiment(small, sets, episodes=3, seed=1), tmp_path / "c", progress=False)
    assert rows(tmp_path / "a") != rows(tmp_path / "c")


def assert_same_weights(a: Path, b: Path) -> None:
    first, second = (torch.load(path, weights_only=True) for path in (a, b))
    for x, y in zip(first["learner"]["cores"], second["learner"]["cores"], strict=True):
        for key in x["modules"]:
            assert torch.equal(x["modules"][key], y["modules"][key]), key


@pytest.mark.parametrize("sets", [
    pytest.param(["num_uavs=1"], id="moddpg"),
    pytest.param(["num_uavs=2", "share_parameters=true", "twin_critics=true", "target_noise=0.2", "policy_delay=2",
                  "grad_clip_norm=10"], id="maddpg-shared-td3"),
    pytest.param(["num_uavs=2", "yaw_encoding=vector", "target_noise=0.2", "n_step=3", "layer_norm=true"],
                 id="maddpg-vector-nstep-layernorm"),
    pytest.param(["num_uavs=2", "yaw_encoding=target", "share_parameters=true", "target_noise=0.2", "reward_scale=0.01",
                  "heading_limit_deg=45", "fit_slots=true"],
                 id="maddpg-shared-target-fit-slots"),
    pytest.param(["num_uavs=1", "yaw_encoding=target", "lr_decay_steps=150", "weight_factors=[1.0,1.0,0.6,1.0]",
                  "stop_at_target=true", "stay_in_area=true"],
                 id="moddpg-lr-decay-weight-factors-stop"),
    pytest.param(["num_uavs=2", "preference=sampled", "share_parameters=true", "n_step=2"],
                 id="maddpg-shared-preference-nstep"),
])
def test_resume_equals_an_uninterrupted_run(small, tmp_path, sets):
    sets = [*sets, "algo.learning_starts=100", "algo.batch_size=32", "train.eval_every=1", "train.eval_episodes=1"]
    train(load_experiment(small, sets, episodes=4), tmp_path / "whole", progress=False)
    train(load_experiment(small, sets, episodes=2), tmp_path / "split", progress=False)
    train(load_experiment(tmp_path / "split" / "config.yaml", episodes=4), tmp_path / "split", resume=True, progress=False)
    assert rows(tmp_path / "whole") == rows(tmp_path / "split")
    assert rows(tmp_path / "whole", "eval.csv") == rows(tmp_path / "split", "eval.csv")
    for name in ("latest.pt", "best.pt"):
        assert_same_weights(tmp_path / "whole" / "checkpoints" / name, tmp_path / "split" / "checkpoints" / name)


def test_an_interrupted_atomic_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "checkpoints" / "latest.pt"
    write_atomically(path, lambda tmp: tmp.write_text("old"))

    def half_written(tmp: Path) -> None:
        tmp.write_text("ne")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_atomically(path, half_written)
    assert path.read_text() == "old"
    assert list(path.parent.iterdir()) == [path]


def test_an_interrupt_between_latest_and_best_checkpoints_resumes_to_the_same_run(small, tmp_path, monkeypatch):
    # Every validation is made to improve on the last, so best.pt is written after every episode;
    # the interrupt falls after latest.pt of episode 3 is written and before best.pt is.
    real_validate, real_save = train_cli.validate, train_cli.save_checkpoint
    monkeypatch.setattr(train_cli, "validate", lambda env, learner, episodes: {
        **real_validate(env, learner, episodes), "return": float(learner.learning_steps)})
    sets = ["algo.learning_starts=100", "algo.batch_size=32", "train.eval_every=1", "train.eval_episodes=1"]
    train(load_experiment(small, sets, episodes=5), tmp_path / "whole", progress=False)

    def interrupted(path: Path, payload: dict) -> None:
        if path.name == "best.pt" and payload["episodes_done"] == 3:
            raise KeyboardInterrupt
        real_save(path, payload)

    monkeypatch.setattr(train_cli, "save_checkpoint", interrupted)
    with pytest.raises(KeyboardInterrupt):
        train(load_experiment(small, sets, episodes=5), tmp_path / "split", progress=False)
    monkeypatch.setattr(train_cli, "save_checkpoint", real_save)
    split = tmp_path / "split"
    assert torch.load(split / "checkpoints" / "latest.pt", weights_only=True)["episodes_done"] == 3
    assert torch.load(split / "checkpoints" / "best.pt", weights_only=True)["episodes_done"] == 2
    train(load_experiment(split / "config.yaml", episodes=3), split, resume=True, progress=False)
    assert torch.load(split / "checkpoints" / "best.pt", weights_only=True)["episodes_done"] == 3  # from latest.pt
    train(load_experiment(split / "config.yaml", episodes=5), split, resume=True, progress=False)
    assert rows(tmp_path / "whole") == rows(split)
    assert rows(tmp_path / "whole", "eval.csv") == rows(split, "eval.csv")
    assert_same_weights(tmp_path / "whole" / "checkpoints" / "best.pt", split / "checkpoints" / "best.pt")


def test_validation_keeps_the_best_policy_and_changes_nothing_learned(small, tmp_path, capsys):
    sets = ["algo.learning_starts=100", "algo.batch_size=32", "train.eval_episodes=2"]
    train(load_experiment(small, [*sets, "train.eval_every=0"], episodes=4), tmp_path / "plain", progress=False)
    summary = train(load_experiment(small, [*sets, "train.eval_every=1"], episodes=4), tmp_path / "checked",
                    progress=False)
    assert rows(tmp_path / "plain") == rows(tmp_path / "checked")  # validation draws from no training generator
    assert_same_weights(tmp_path / "plain" / "checkpoints" / "latest.pt", tmp_path / "checked" / "checkpoints" / "latest.pt")
    assert not (tmp_path / "plain" / "eval.csv").exists()

    validation = rows(tmp_path / "checked", "eval.csv")
    assert [int(r["episode"]) for r in validation] == [0, 1, 2, 3]
    returns = [float(r["return"]) for r in validation]
    best = int(np.argmax(returns))
    assert summary["best_validation"]["return"] == pytest.approx(max(returns))
    assert summary["validation_s"] > 0 and json.loads((tmp_path / "plain" / "summary.json").read_text())["validation_s"] == 0
    experiment, learner, checkpoint = load_trained(tmp_path / "checked", "best")
    assert checkpoint["episodes_done"] == best + 1
    again = train_cli.validate(UAVNetworkEnv(experiment.env), learner, 2)  # the same policy on the same seeds
    assert again["return"] == pytest.approx(max(returns)) and again["served"] == float(validation[best]["served"])

    assert evaluate_cli.main([str(tmp_path / "checked"), "--checkpoint", "best", "--episodes", "1"]) == 0
    assert f"best checkpoint ({best + 1} episodes trained)" in capsys.readouterr().out
    assert evaluate_cli.main([str(tmp_path / "plain"), "--checkpoint", "best", "--episodes", "1"]) == 2
    assert "not been validated" in capsys.readouterr().err
    assert evaluate_cli.main(["--baseline", "vme", "--checkpoint", "best"]) == 2
    assert "a baseline has none" in capsys.readouterr().err


def send_sigterm() -> None:
    os.kill(os.getpid(), signal.SIGTERM)


def press_ctrl_c() -> None:
    raise KeyboardInterrupt


@pytest.mark.parametrize("checkpoint_every, stop, code", [(1, press_ctrl_c, 130), (3, press_ctrl_c, 130),
                                                          (3, send_sigterm, 143)])
def test_ctrl_c_or_sigterm_saves_the_last_finished_episode_and_the_run_resumes(small, tmp_path, monkeypatch, capsys,
                                                                               checkpoint_every, stop, code):
    run = tmp_path / "run"
    calls = {"n": 0}
    real, handler = train_cli.run_episode, signal.getsignal(signal.SIGTERM)

    def interrupted(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 3:
            stop()
        return real(*args, **kwargs)

    monkeypatch.setattr(train_cli, "run_episode", interrupted)
    assert train_cli.main(["--config", str(small), "--episodes", "5", "--out", str(run), "--no-progress",
                           "--set", f"checkpoint_every={checkpoint_every}"]) == code
    assert "holds the 2 episodes finished" in capsys.readouterr().err
    assert signal.getsignal(signal.SIGTERM) is handler  # the CLI's handler is gone again
    assert torch.load(run / "checkpoints" / "latest.pt", weights_only=True)["episodes_done"] == 2
    assert len(rows(run)) == 2
    monkeypatch.setattr(train_cli, "run_episode", real)
    assert train_cli.main(["--resume", str(run), "--no-progress"]) == 0
    assert [int(r["episode"]) for r in rows(run)] == [0, 1, 2, 3, 4]


@pytest.mark.parametrize("written", [False, True])
def test_ctrl_c_while_latest_is_written_leaves_that_episode_and_says_so(small, tmp_path, monkeypatch, capsys, written):
    # The interrupt falls in the write of episode 2's latest.pt: before its rename (the file still holds episode
    # 1) or after it, while the folder is synced (the file holds 2, but the save has not returned).
    real = train_cli.save_checkpoint
    pressed = []

    def interrupted(path: Path, payload: dict) -> None:
        if path.name == "latest.pt" and payload["episodes_done"] == 2 and not pressed:
            pressed.append(True)
            if written:
                real(path, payload)
            raise KeyboardInterrupt
        real(path, payload)

    monkeypatch.setattr(train_cli, "save_checkpoint", interrupted)
    run = tmp_path / "run"
    assert train_cli.main(["--config", str(small), "--episodes", "4", "--out", str(run), "--no-progress"]) == 130
    assert "holds the 2 episodes finished" in capsys.readouterr().err
    assert torch.load(run / "checkpoints" / "latest.pt", weights_only=True)["episodes_done"] == 2


def test_ctrl_c_in_the_first_episode_says_there_is_nothing_to_resume(small, tmp_path, monkeypatch, capsys):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(train_cli, "run_episode", interrupted)
    run = tmp_path / "run"
    assert train_cli.main(["--config", str(small), "--episodes", "2", "--out", str(run), "--no-progress"]) == 130
    assert "before the first one ended; there is nothing to resume" in capsys.readouterr().err
    assert not (run / "checkpoints" / "latest.pt").exists()


def test_a_resume_may_extend_the_run_but_not_change_what_it_learns(small, tmp_path, capsys):
    run = tmp_path / "run"
    assert train_cli.main(["--config", str(small), "--episodes", "2", "--out", str(run), "--no-progress"]) == 0
    capsys.readouterr()
    assert train_cli.main(["--resume", str(run), "--set", "algo.gamma=0.5", "--no-progress"]) == 2
    assert "algo.gamma = 0.5 (the run has 0.9)" in capsys.readouterr().err
    assert train_cli.main(["--resume", str(run), "--episodes", "1", "--no-progress"]) == 2
    assert "already trained 2" in capsys.readouterr().err
    assert train_cli.main(["--resume", str(run), "--algo", "moddpg", "--episodes", "3", "--no-progress"]) == 0
    assert load_experiment(run / "config.yaml").train.episodes == 3
    assert [int(r["episode"]) for r in rows(run)] == [0, 1, 2]


def test_a_checkpoint_of_another_format_is_refused(small, tmp_path):
    run = tmp_path / "run"
    assert train_cli.main(["--config", str(small), "--episodes", "1", "--out", str(run), "--no-progress"]) == 0
    path = run / "checkpoints" / "latest.pt"
    torch.save({**torch.load(path, weights_only=True), "format": 0}, path)
    with pytest.raises(train_cli.ConfigError, match="checkpoint format 0"):
        load_trained(run)


def test_hovering_uavs_store_no_transitions_and_folded_slots_are_discounted():
    env = UAVNetworkEnv(num_uavs=2, num_devices=20, mobile_devices=0, area_width_m=60.0, area_height_m=60.0,
                        start_box_m=(10.0, 50.0), mission_s=120.0)
    config = DDPGConfig(buffer_size=5000, learning_starts=5000, actor_hidden=(8,), actor_head=8, critic_hidden=(8,),
                        noise_sigma=0.5)
    learner = make_learner("maddpg", env, config, seed=0)
    acted = np.zeros(2)
    original = env.step

    def counting_step(actions):
        acted[:] += ~env.busy
        return original(actions)

    env.step = counting_step
    timing = {"env_s": 0.0, "update_s": 0.0, "updates": 0, "env_steps": 0}
    result = run_episode(env, learner, seed=0, timing=timing)
    assert result["served"] > 0
    sizes = [b.size for b in learner.buffers]
    assert sizes == acted.tolist()  # one transition per decision, none for ignored actions
    discounts = np.concatenate([b.data["discount"][: b.size] for b in learner.buffers])
    assert np.all(discounts <= 0.9 + 1e-6) and np.any(discounts < 0.9 - 1e-6)  # folded hovers: gamma^k


def test_cli_train_evaluate_plot_end_to_end(small, tmp_path, capsys):
    run = tmp_path / "run"
    argv = ["--config", str(small), "--episodes", "2", "--out", str(run), "--no-progress", "--set", "eval_every=1"]
    assert train_cli.main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["episodes"] == 2 and out["algo"] == "moddpg"
    for name in ("config.yaml", "metrics.csv", "eval.csv", "summary.json", "checkpoints/latest.pt", "checkpoints/best.pt"):
        assert (run / name).is_file(), name
    assert evaluate_cli.main([str(run), "--episodes", "1", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert "served" in report["team"] and report["bounds"]["mean_hover_rate_mbps"] == pytest.approx(5.6758, rel=1e-4)
    assert evaluate_cli.main(["--baseline", "vme", "--config", str(small), "--episodes", "1"]) == 0
    table = capsys.readouterr().out
    assert "mean_flight_power_w" in table and "165.70" in table and "120.76" in table  # thesis Table 5.3 beside it
    assert plot_cli.main([str(run), "--window", "2"]) == 0
    with pytest.raises(SystemExit, match="window = 0"):
        plot_cli.main([str(run), "--window", "0"])
    for name in ("return_and_losses.png", "objectives.png", "served.png"):
        assert (run / "plots" / name).stat().st_size > 1000


def test_plots_of_a_resumed_run_skip_per_uav_cells_written_before_the_columns_existed(tmp_path):
    columns = ["episode", "return", "critic_loss", "actor_loss", "sum_rate", "harvested_energy_uj",
               "mean_flight_power_w", "served", "uav_0.served", "uav_1.served"]
    old_row = dict.fromkeys(columns, "1.0") | {"episode": "0", "uav_0.served": "", "uav_1.served": ""}
    new_row = dict.fromkeys(columns, "2.0") | {"episode": "1"}
    with (tmp_path / "metrics.csv").open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns)
        writer.writeheader()
        writer.writerows([old_row, new_row])
    assert plot_cli.main([str(tmp_path)]) == 0
    assert (tmp_path / "plots" / "served.png").is_file()


def test_a_plot_of_fewer_episodes_than_the_window_says_so_in_its_legend(tmp_path, monkeypatch):
    import matplotlib.figure

    columns = ["episode", "return", "critic_loss", "actor_loss", "sum_rate", "harvested_energy_uj",
               "mean_flight_power_w", "served"]
    with (tmp_path / "metrics.csv").open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns)
        writer.writeheader()
        writer.writerows([dict.fromkeys(columns, "1.0") | {"episode": str(k)} for k in range(3)])
    legends = []
    save = matplotlib.figure.Figure.savefig

    def keep_legend(fig, *args, **kwargs):
        legends.append([text.get_text() for text in fig.axes[0].get_legend().get_texts()])
        return save(fig, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", keep_legend)
    assert plot_cli.main([str(tmp_path), "--window", "50"]) == 0
    assert legends[0] == ["running mean (only 3 episodes, fewer than the window of 50)"]
    assert plot_cli.main([str(tmp_path), "--window", "3"]) == 0
    assert legends[-1] == ["moving average (3)"]


@pytest.mark.parametrize("make, message", [
    (lambda path: path.mkdir(), "is not a run directory of marl_uav.train (it has no config.yaml)"),
    (lambda path: path.write_text("x"), "is a file, not a run directory"),
    (lambda path: None, "no such directory"),
])
def test_resume_or_evaluate_of_a_path_that_is_not_a_run_says_so(tmp_path, capsys, make, message):
    path = tmp_path / "not-a-run"
    make(path)
    assert train_cli.main(["--resume", str(path), "--no-progress"]) == 2
    assert f"{path}: {message}" in capsys.readouterr().err
    assert evaluate_cli.main([str(path), "--episodes", "1"]) == 2
    assert f"{path}: {message}" in capsys.readouterr().err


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


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--set", "num_drones=3"], "num_drones"),
        (["--set", "algo.gamma=1.5"], "gamma"),
        (["--set", "batch_size"], "key=value"),
        (["--set", "num_devices="], "--set 'num_devices=': needs a value"),
        (["--set", "num_devices=0"], "--set num_devices=0: num_devices = 0: must be >= 1"),
        (["--uavs", "200"], "--uavs 200: num_uavs = 200: must be <= num_devices"),
        (["--episodes", "0"], "--episodes 0: episodes = 0"),
        (["--config", "no/such.yaml"], "not found"),
        (["--seed", "-1"], "--seed -1: seed = -1: must be >= 0"),
        (["--set", "algo.noise_floor=3"], "noise_floor = 3.0: must be <= noise_sigma (2.0)"),
        (["--set", "eval_every=-1"], "eval_every"),
        (["--uavs", "0"], "num_uavs"),
        (["--set", "algo.num_uavs=2"], "did you mean env.num_uavs"),
        (["--set", "share_parameters=true"], "parameter sharing is an option of MADDPG"),
    ],
)
def test_train_cli_errors_are_clear(argv, message, tmp_path, capsys):
    assert train_cli.main([*argv, "--out", str(tmp_path / "r"), "--no-progress"]) == 2
    assert message in capsys.readouterr().err


def test_a_checkpoint_for_another_setup_is_refused(small, tmp_path, capsys):
    run = tmp_path / "run"
    assert train_cli.main(["--config", str(small), "--episodes", "1", "--out", str(run), "--no-progress"]) == 0
    capsys.readouterr()
    assert train_cli.main(["--resume", str(run), "--uavs", "2", "--no-progress"]) == 2
    assert "checkpoint is for moddpg with 1 UAV" in capsys.readouterr().err
    assert train_cli.main(["--resume", str(run), "--algo", "maddpg", "--no-progress"]) == 2
    assert "checkpoint is for moddpg with 1 UAV(s), but the run asks for maddpg with 1" in capsys.readouterr().err
    assert train_cli.main(["--resume", str(run), "--seed", "5", "--no-progress"]) == 2
    assert "trained with seed 0, but the run asks for seed 5" in capsys.readouterr().err
    original = (run / "config.yaml").read_text()
    (run / "config.yaml").write_text(original.replace("num_uavs: 1", "num_uavs: 2"))
    assert evaluate_cli.main([str(run), "--episodes", "1"]) == 2
    assert "checkpoint is for moddpg with 1 UAV" in capsys.readouterr().err
    (run / "config.yaml").write_text(original.replace("yaw_encoding: angle", "yaw_encoding: vector"))
    assert evaluate_cli.main([str(run), "--episodes", "1"]) == 2
    assert "algo.yaw_encoding = 'vector' (the run has 'angle')" in capsys.readouterr().err


def test_a_config_yaml_edited_after_the_checkpoint_is_refused_by_resume_and_evaluate(small, tmp_path, capsys):
    run = tmp_path / "run"
    assert train_cli.main(["--config", str(small), "--episodes", "1", "--out", str(run), "--no-progress"]) == 0
    text = (run / "config.yaml").read_text()
    assert "gamma: 0.9\n" in text
    (run / "config.yaml").write_text(text.replace("gamma: 0.9\n", "gamma: 0.5\n"))
    capsys.readouterr()
    assert train_cli.main(["--resume", str(run), "--episodes", "2", "--no-progress"]) == 2
    assert "algo.gamma = 0.5 (the run has 0.9)" in capsys.readouterr().err
    assert evaluate_cli.main([str(run), "--episodes", "1"]) == 2
    assert "algo.gamma = 0.5 (the run has 0.9)" in capsys.readouterr().err


@pytest.mark.parametrize("edit", [("yaw_encoding: angle", "yaw_encoding: vector"),
                                  ("train:\n  algo: auto", "train:\n  algo: maddpg")])
def test_a_checkpoint_that_does_not_fit_the_networks_is_a_clear_error(small, tmp_path, capsys, edit):
    run = tmp_path / "run"
    assert train_cli.main(["--config", str(small), "--episodes", "1", "--out", str(run), "--no-progress"]) == 0
    path = run / "checkpoints" / "latest.pt"
    checkpoint = torch.load(path, weights_only=True)
    del checkpoint["experiment"]  # as written before checkpoints stored their experiment: config.yaml is trusted
    torch.save({**checkpoint, "algo": "maddpg"} if "maddpg" in edit[1] else checkpoint, path)
    text = (run / "config.yaml").read_text()
    assert edit[0] in text
    (run / "config.yaml").write_text(text.replace(*edit))
    capsys.readouterr()
    assert evaluate_cli.main([str(run), "--episodes", "1"]) == 2
    assert "does not fit the networks of config.yaml" in capsys.readouterr().err


@pytest.mark.parametrize("damage, message", [
    (lambda data: b"", "is empty (0 bytes)"),
    (lambda data: data[:1000], "is corrupt or truncated"),
    (lambda data: bytes(range(256)) * 4, "is not a checkpoint that marl_uav wrote"),
    (lambda data: pickle.dumps({"format": 1, "hook": print}), "is not a checkpoint that marl_uav wrote"),
    (lambda data: b"episodes_done: 3\n" * 20, "is corrupt or truncated"),  # a text file
    (lambda data: bytes(len(data)), "is corrupt or truncated"),  # zeros, as some crashes leave a file
    (lambda data: data.replace(b"learner", b"le\xffrner", 1), "is corrupt or truncated"),  # a flipped byte
])
def test_an_empty_truncated_or_corrupt_checkpoint_is_a_clear_error(small, tmp_path, capsys, damage, message):
    run = tmp_path / "run"
    assert train_cli.main(["--config", str(small), "--episodes", "1", "--out", str(run), "--no-progress"]) == 0
    path = run / "checkpoints" / "latest.pt"
    path.write_bytes(damage(path.read_bytes()))
    capsys.readouterr()
    assert train_cli.main(["--resume", str(run), "--episodes", "2", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert message in err and str(path) in err
    assert "weights_only" not in err  # torch's advice to load untrusted code is not passed on
    assert evaluate_cli.main([str(run), "--episodes", "1"]) == 2
    assert message in capsys.readouterr().err


def test_a_file_that_holds_no_checkpoint_is_a_clear_error(small, tmp_path, capsys):
    run = tmp_path / "run"
    assert train_cli.main(["--config", str(small), "--episodes", "1", "--out", str(run), "--no-progress"]) == 0
    path = run / "checkpoints" / "latest.pt"
    checkpoint = torch.load(path, weights_only=True)
    capsys.readouterr()
    torch.save(torch.zeros(3), path)
    assert train_cli.main(["--resume", str(run), "--episodes", "2", "--no-progress"]) == 2
    assert "holds a Tensor, not a marl_uav checkpoint" in capsys.readouterr().err
    del checkpoint["learner"]
    torch.save(checkpoint, path)
    assert evaluate_cli.main([str(run), "--episodes", "1"]) == 2
    assert "not a whole checkpoint, it lacks learner" in capsys.readouterr().err


def test_a_non_empty_out_dir_or_a_file_is_refused(small, tmp_path, capsys):
    (tmp_path / "r").mkdir()
    (tmp_path / "r" / "x").write_text("")
    assert train_cli.main(["--config", str(small), "--out", str(tmp_path / "r"), "--no-progress"]) == 2
    assert "not empty" in capsys.readouterr().err
    assert train_cli.main(["--config", str(small), "--out", str(tmp_path / "r" / "x"), "--no-progress"]) == 2
    assert "is a file, not a directory" in capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    (["--baseline", "vme", "--seed", "-1"], "--seed -1: must be >= 0"),
    (["--baseline", "vme", "--episodes", "0"], "--episodes 0: must be >= 1"),
    (["--baseline", "vme", "--config", "no/such.yaml"], "not found"),
])
def test_evaluate_cli_errors_are_clear(argv, message, capsys):
    assert evaluate_cli.main(argv) == 2
    assert message in capsys.readouterr().err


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


def test_n_step_chains_a_uavs_decisions_and_flushes_the_rest_at_the_episode_end():
    # Decisions of one step, of a two-step hover and of one step (discounts 0.9, 0.81, 0.9), rewards 1, 2, 4:
    # the 3-step chain is 1 + 0.9 * 2 + 0.9 * 0.81 * 4 = 5.716 with discount 0.9 * 0.81 * 0.9 = 0.6561; at the
    # episode's end the chains left are 2 + 0.81 * 4 = 5.24 (discount 0.729) and 4 (0.9).
    env = UAVNetworkEnv()
    learner = make_learner("moddpg", env, DDPGConfig(n_step=3, actor_hidden=(16,), actor_head=8, critic_hidden=(16,)),
                           seed=0)
    dim = learner.spec.obs_dim
    steps = [(float(k), np.full(dim, k, np.float32), r, d) for k, r, d in ((1, 1.0, 0.9), (2, 2.0, 0.81), (3, 4.0, 0.9))]
    for k, obs, r, d in steps:
        learner.store(0, Transition(obs, np.array([0.5, 0.1 * k]), np.array([r, 0, 0, 0]), obs + 1, d, None, None,
                                    None, None))
    data = learner.buffers[0].data
    assert learner.buffers[0].size == 1
    assert data["reward"][0, 0] == pytest.approx(5.716) and data["discount"][0] == pytest.approx(0.6561)
    assert data["obs"][0, 0] == 1.0 and data["next_obs"][0, 0] == 4.0  # the first's start, the last's end
    assert data["action"][0, 1] == pytest.approx(0.1)
    learner.end_episode()
    assert learner.buffers[0].size == 3
    np.testing.assert_allclose(data["reward"][1:3, 0], [5.24, 4.0], rtol=1e-6)
    np.testing.assert_allclose(data["discount"][1:3], [0.729, 0.9], rtol=1e-6)
    np.testing.assert_allclose(data["obs"][1:3, 0], [2.0, 3.0])
    learner.end_episode()  # nothing left
    assert learner.buffers[0].size == 3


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


TINY = dict(actor_hidden=(16,), actor_head=8, critic_hidden=(16,), buffer_size=64, batch_size=8)


def filled_learner(**options) -> Learner:
    """A MODDPG learner on the paper's env whose replay is full of random transitions."""
    env = UAVNetworkEnv()
    learner = make_learner("moddpg", env, DDPGConfig(**TINY, **options), seed=0)
    rng = np.random.default_rng(1)
    dim = learner.spec.obs_dim
    for _ in range(64):
        learner.store(0, Transition(rng.normal(size=dim), rng.uniform(0, 1, 2), rng.normal(size=4),
                                    rng.normal(size=dim), 0.9, None, None, None, None))
    return learner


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


def test_the_last_transition_of_an_episode_bootstraps_through_the_truncation():
    env = UAVNetworkEnv(num_devices=5, mobile_devices=0, area_width_m=60.0, area_height_m=60.0,
                        start_box_m=(10.0, 50.0), mission_s=30.0)
    learner = make_learner("moddpg", env, DDPGConfig(**{**TINY, "buffer_size": 5000}), seed=0)
    timing = {"env_s": 0.0, "update_s": 0.0, "updates": 0, "env_steps": 0}
    result = run_episode(env, learner, seed=0, timing=timing)
    buffer = learner.buffers[0]
    assert buffer.size == result["steps"]  # N = 1: one transition per step, the truncated one included
    assert buffer.data["discount"][buffer.size - 1] == pytest.approx(0.9)  # gamma, not 0: no terminal mask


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


def test_a_second_trainer_on_a_run_directory_in_use_stops_naming_the_holder(small, tmp_path, capsys):
    run = tmp_path / "run"
    argv = ["--config", str(small), "--episodes", "1", "--out", str(run), "--no-progress"]
    with hold_directory(run, "the first trainer"):
        assert train_cli.main(argv) == 2
        assert f"in use by pid {os.getpid()} (the first trainer)" in capsys.readouterr().err
        assert not (run / "config.yaml").exists()  # it stopped before writing anything there
    assert train_cli.main(argv) == 0  # free again; the lock file alone does not make the directory "not empty"
    with hold_directory(run, "the first trainer"):
        assert train_cli.main(["--resume", str(run), "--no-progress"]) == 2
    assert train_cli.main(["--resume", str(run), "--no-progress"]) == 0


def test_a_trainer_started_with_sigint_ignored_still_saves_and_stops_on_sigint(small, tmp_path):
    import subprocess
    import sys
    import time

    run = tmp_path / "run"
    argv = [sys.executable, "-m", "marl_uav.train", "--config", str(small), "--episodes", "1000", "--out", str(run),
            "--no-progress"]
    # As under `nohup ... &`: the process inherits an ignored SIGINT.
    process = subprocess.Popen(argv, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN),
                               stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 600  # a first episode takes seconds; minutes on a loaded machine
    while not (run / "checkpoints" / "latest.pt").is_file() and time.monotonic() < deadline:
        time.sleep(0.2)
    assert (run / "checkpoints" / "latest.pt").is_file(), "the trainer saved no episode in 10 min"
    process.send_signal(signal.SIGINT)
    assert process.wait(timeout=60) == 130
    assert "Continue with: python -m marl_uav.train --resume" in process.stderr.read()
