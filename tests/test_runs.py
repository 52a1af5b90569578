"""Run directories: a seed repeats a run, a resume equals an uninterrupted run, interrupts save, checkpoints are
checked, one trainer holds a directory."""

import json
import os
import pickle
import signal
from pathlib import Path

import numpy as np
import pytest
import torch

from marl_uav.envs import UAVNetworkEnv
from marl_uav.experiment import evaluate as evaluate_cli
from marl_uav.experiment import train as train_cli
from marl_uav.experiment import load_experiment
from marl_uav.experiment.checkpoint import hold_directory, load_trained, write_atomically
from marl_uav.experiment.train import train
from helpers import rows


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
    pytest.param(["num_uavs=2", "yaw_encoding=vector", "moves.frame=target", "share_parameters=true", "target_noise=0.2", "reward_scale=0.01",
                  "heading_limit_deg=45", "fit_slots=true"],
                 id="maddpg-shared-target-fit-slots"),
    pytest.param(["num_uavs=1", "yaw_encoding=vector", "moves.frame=target", "lr_decay_steps=150", "weight_factors=[1.0,1.0,0.6,1.0]",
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
