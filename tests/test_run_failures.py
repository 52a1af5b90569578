"""What a run says when the machine fails it: a full disk, a directory it may not write, a size that cannot fit.

Each failure is one line that names the file or the keys and the cause, with the command that goes on, and an exit
status that is not 0; nothing saved before it is lost.
"""

import errno
import json
import os
import subprocess
from pathlib import Path

import pytest
import torch

from marl_uav.algos import make_learner
from marl_uav.envs import UAVNetworkEnv
from marl_uav.experiment import evaluate as evaluate_cli
from marl_uav.experiment import load_experiment
from marl_uav.experiment import train as train_cli
from marl_uav.experiment.checkpoint import load_checkpoint

QUICK = ["--set", "mission_s=30", "--set", "eval_every=1", "--set", "eval_episodes=1", "--no-progress"]


@pytest.fixture
def mount(tmp_path):
    """``mount(name, size, read_only)``: a tmpfs of ``size`` at tmp_path/name (a real full disk or read-only file
    system); skipped where this process may not mount (it needs root, as CI has)."""
    mounted = []

    def make(name: str, size: str, read_only: bool = False) -> Path:
        point = tmp_path / name
        point.mkdir()
        options = f"size={size}" + (",ro" if read_only else "")
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(point)], capture_output=True,
                              text=True)
        if done.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here ({done.stderr.strip() or done.returncode}): needs root")
        mounted.append(point)
        return point

    yield make
    for point in mounted:
        subprocess.run(["umount", "-l", str(point)], check=False)


def error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert err, "nothing on stderr"
    return err[-1]


def test_a_full_disk_while_saving_a_checkpoint_is_one_line_and_the_resume_is_whole(small, mount, capsys):
    disk = mount("disk", "16m")
    run = disk / "run"
    assert train_cli.main(["--config", str(small), "--episodes", "2", "--out", str(run), *QUICK]) == 0
    capsys.readouterr()
    size = (run / "checkpoints" / "latest.pt").stat().st_size
    filler = disk / "filler"
    with filler.open("wb") as fh:  # leave room for config.yaml and the logs, not for another checkpoint
        fh.write(b"\0" * max(os.statvfs(disk).f_bavail * os.statvfs(disk).f_frsize - size // 2, 0))
    assert train_cli.main(["--resume", str(run), "--episodes", "4", "--no-progress"]) == 1
    line = error_line(capsys)
    assert line.startswith(f"error: could not write {run / 'checkpoints' / 'latest.pt'}: the disk is full")
    assert f"holds the 2 episode(s) finished before. Free some space, then continue with: python -m marl_uav.train " \
           f"--resume {run}" in line
    assert load_checkpoint(run)["episodes_done"] == 2  # the old latest.pt survived whole
    assert not list((run / "checkpoints").glob("*.tmp"))
    filler.unlink()
    assert train_cli.main(["--resume", str(run), "--episodes", "4", "--no-progress"]) == 0
    assert load_checkpoint(run)["episodes_done"] == 4


@pytest.mark.parametrize("failure, cause", [
    (PermissionError(errno.EACCES, "Permission denied"), "permission denied"),
    # torch.save's C++ writer, as it reported a run directory made unwritable mid-run:
    (RuntimeError("[enforce fail at inline_container.cc:424] . open file failed with strerror: Permission denied"),
     "permission denied"),
])
def test_a_run_directory_that_becomes_unwritable_is_one_line_with_the_resume_command(small, tmp_path, capsys,
                                                                                     monkeypatch, failure, cause):
    run = tmp_path / "run"
    save, calls = torch.save, []

    def refuse_the_second(payload, path):
        calls.append(path)
        if len(calls) >= 2:
            raise failure
        save(payload, path)

    monkeypatch.setattr(torch, "save", refuse_the_second)
    assert train_cli.main(["--config", str(small), "--episodes", "3", "--out", str(run), *QUICK]) == 1
    line = error_line(capsys)
    assert line.startswith(f"error: could not write {run / 'checkpoints'}/")
    assert f": {cause}. Nothing saved is lost" in line and f"Make {run / 'checkpoints'} writable again" in line
    assert f"python -m marl_uav.train --resume {run}" in line


def test_a_full_disk_while_writing_eval_csv_names_it(small, tmp_path, capsys, monkeypatch):
    import csv

    write_row = csv.DictWriter.writerow

    def full_for_eval_csv(writer, row):
        if "steps" not in writer.fieldnames:  # eval.csv's columns (metrics.csv has the episode's steps)
            raise OSError(errno.ENOSPC, "No space left on device")
        return write_row(writer, row)

    monkeypatch.setattr(csv.DictWriter, "writerow", full_for_eval_csv)
    run = tmp_path / "run"
    assert train_cli.main(["--config", str(small), "--episodes", "2", "--out", str(run), *QUICK]) == 1
    line = error_line(capsys)
    assert line.startswith(f"error: could not write {run / 'eval.csv'}: the disk is full (")
    assert "No episode had been saved yet" in line  # the first validation comes before the first checkpoint


def test_an_unwritable_out_is_refused_before_anything_starts(small, tmp_path, capsys, monkeypatch):
    locked = tmp_path / "locked"
    real_mkdir = Path.mkdir

    def mkdir(path, *args, **kwargs):
        if locked in (path, *path.parents):
            raise PermissionError(errno.EACCES, "Permission denied", str(path))
        return real_mkdir(path, *args, **kwargs)

    monkeypatch.setattr(Path, "mkdir", mkdir)
    assert train_cli.main(["--config", str(small), "--episodes", "1", "--out", str(locked / "run"), *QUICK]) == 2
    assert error_line(capsys) == (f"error: {locked / 'run'}: cannot be written (permission denied); pick another "
                                  "directory or make it writable")
    monkeypatch.undo()
    (tmp_path / "a_file").write_text("")
    assert train_cli.main(["--config", str(small), "--episodes", "1", "--out", str(tmp_path / "a_file" / "run"),
                           *QUICK]) == 2
    assert "cannot be written (a part of the path is a file, not a directory)" in error_line(capsys)


def test_the_default_runs_folder_in_a_read_only_directory_is_refused_before_anything_starts(small, mount, capsys,
                                                                                           monkeypatch):
    monkeypatch.chdir(mount("readonly", "1m", read_only=True))
    assert train_cli.main(["--config", str(small), "--episodes", "1", *QUICK]) == 2
    line = error_line(capsys)
    assert line.startswith("error: runs/") and "cannot be written (the file system is read-only)" in line


def test_a_learner_too_large_for_the_memory_is_refused_before_its_replay_is_allocated(small, tmp_path, capsys,
                                                                                     monkeypatch):
    monkeypatch.setattr(train_cli, "available_memory_bytes", lambda: 2**20)
    run = tmp_path / "run"
    assert train_cli.main(["--config", str(small), "--uavs", "3", "--episodes", "1", "--out", str(run), *QUICK]) == 2
    line = error_line(capsys)
    assert "this machine has 0.0 GiB available" in line and "3 replays, one a UAV, of algo.buffer_size = 5000" in line
    assert "env.num_uavs = 3" in line and "algo.share_parameters: true" in line
    assert not (run / "config.yaml").exists()


def test_the_memory_estimate_is_what_the_full_replay_allocates(small):
    experiment = load_experiment(small, ["algo.buffer_size=64", "algo.learning_starts=64"], uavs=2)
    env = UAVNetworkEnv(experiment.env)
    seen = []
    learner = make_learner("maddpg", env, experiment.algo, 0, seen.append)
    assert all(b.data is None for b in learner.buffers)  # nothing allocated until a transition is stored
    assert seen == [learner.memory_bytes()]  # checked with the first core alone, the same as when all are built
    for b in learner.buffers:
        b._columns()
    assert learner.memory_bytes()["replay"] == sum(a.nbytes for b in learner.buffers for a in b.data.values())
    trained = sum(p.numel() for core in learner.cores for p in core.parameters() if p.requires_grad)
    targets = sum(p.numel() for core in learner.cores for p in core.parameters() if not p.requires_grad)
    assert learner.memory_bytes()["networks"] == 4 * (3 * trained + targets)


def test_the_summary_names_how_many_episodes_its_means_are_over(small, tmp_path, capsys):
    run = tmp_path / "run"
    assert train_cli.main(["--config", str(small), "--episodes", "2", "--out", str(run), *QUICK]) == 0
    summary = json.loads((run / "summary.json").read_text())
    assert summary["last_episodes"] == 2 and "last_100_mean" not in summary
    assert set(summary["last_episodes_mean"]) >= {"served", "return", "energy_per_mbit_j"}


def test_best_before_any_validation_says_how_to_get_one(small, tmp_path, capsys):
    run = tmp_path / "run"
    assert train_cli.main(["--config", str(small), "--episodes", "2", "--out", str(run), "--no-progress"]) == 0
    capsys.readouterr()
    assert evaluate_cli.main([str(run), "--checkpoint", "best"]) == 2
    line = error_line(capsys)
    assert "validates its policy every train.eval_every = 50 episodes and has trained 2" in line
    assert f"python -m marl_uav.train --resume {run} --episodes 50" in line
