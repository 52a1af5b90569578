"""Sweeps: the grid a sweep file makes, its errors, and running, resuming and failing trials (tiny runs)."""

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from marl_uav.config import ConfigError
from marl_uav.experiment import sweep as sweep_cli
from marl_uav.experiment import sweep_report
from marl_uav.experiment.checkpoint import hold_directory
from marl_uav.experiment.sweep import load_sweep, run_sweep, status

CONFIGS = Path(__file__).resolve().parent.parent / "configs"


@pytest.mark.parametrize("path", sorted((CONFIGS / "sweeps").glob("*.yaml")), ids=lambda p: p.name)
def test_every_committed_sweep_file_loads_with_all_its_trials(path):
    sweep = load_sweep(path)  # checks every trial's experiment, as a sweep does before it starts any
    assert sweep.trials

TINY = f"""
extends: {CONFIGS / 'paper.yaml'}
env:
  area_width_m: 100.0
  area_height_m: 100.0
  start_box_m: [20.0, 80.0]
  num_devices: 10
  mobile_devices: 0
  mission_s: 20.0
  weights: [1.0, 1.0, 0.05, 0.01]
algo:
  buffer_size: 64
  learning_starts: 16
  batch_size: 16
  actor_hidden: [16, 16]
  actor_head: 16
  critic_hidden: [16, 16]
train:
  eval_every: 1
  eval_episodes: 1
"""


def write_sweep(tmp_path: Path, body: str, name: str = "sweep.yaml") -> Path:
    (tmp_path / "tiny.yaml").write_text(TINY)
    path = tmp_path / name
    path.write_text(body)
    return path


GRID = """
base: tiny.yaml
episodes: 2
grid:
  seed: [0, 1]
evaluate:
  episodes: 2
"""


def test_a_list_valued_axis_is_one_axis_of_the_trials_name_in_the_report(tmp_path):
    from marl_uav.experiment.sweep_report import group_trials

    path = write_sweep(tmp_path, "base: tiny.yaml\ntrials:\n  - {algo.weight_factors: [1.0, 1.0, 3.0, 1.0], seed: 1}\n")
    (trial,) = load_sweep(path).trials
    assert trial.name == "algo.weight_factors=[1.0,1.0,3.0,1.0],seed=1"
    axes = sweep_report.trial_axes(trial.name)
    assert axes == {"algo.weight_factors": "[1.0,1.0,3.0,1.0]", "seed": "1"}
    assert list(group_trials([{"axes": axes}])) == ["algo.weight_factors=[1.0,1.0,3.0,1.0]"]


def test_a_grid_is_every_combination_of_its_axes_in_order(tmp_path):
    (tmp_path / "other.yaml").write_text(TINY.replace("mission_s: 20.0", "mission_s: 30.0"))
    path = write_sweep(tmp_path, """
base: tiny.yaml
episodes: 3
grid:
  config: [tiny.yaml, other.yaml]
  num_uavs: [1, 2]
  algo.tau: [0.01]
  seed: [4, 5]
trials:
  - {seed: 9}
""")
    sweep = load_sweep(path)
    names = [t.name for t in sweep.trials]
    assert names[:3] == ["config=tiny,num_uavs=1,algo.tau=0.01,seed=4", "config=tiny,num_uavs=1,algo.tau=0.01,seed=5",
                         "config=tiny,num_uavs=2,algo.tau=0.01,seed=4"]
    assert len(names) == 2 * 2 * 1 * 2 + 1 and names[-1] == "seed=9"
    last_grid = sweep.trials[7].experiment
    assert (last_grid.env.mission_s, last_grid.env.num_uavs, last_grid.algo.tau, last_grid.train.seed) == (30.0, 2, 0.01, 5)
    assert last_grid.algorithm == "maddpg" and last_grid.train.episodes == 3
    assert sweep.trials[-1].experiment.algo.tau == 0.001  # the listed trial keeps the base's value


@pytest.mark.parametrize("body, message", [
    ("base: tiny.yaml\ngrid:\n  algo.nope: [1]\n", "'nope' is not a config field"),
    ("base: tiny.yaml\ngrid:\n  seed: []\n", "grid.seed is empty"),
    ("base: tiny.yaml\ngrid:\n  seed: 3\n", "grid.seed = 3: must be a list"),
    ("base: tiny.yaml\ngrid:\n  seed: [one]\n", "seed = 'one': must be an integer"),
    ("base: tiny.yaml\ngrid:\n  algo.tau: [fast]\n", "tau = 'fast': must be a number"),
    ("base: tiny.yaml\ngrid:\n  config: [missing.yaml]\n", "config file not found"),
    ("base: tiny.yaml\n", "no trials"),
    ("base: tiny.yaml\ngrid:\n  seed: [0]\nrepeats: 3\n", "unknown key(s) ['repeats']"),
    ("grid:\n  seed: [0]\n", "base = None"),
    ("base: tiny.yaml\ngrid:\n  seed: [0]\nevaluate:\n  checkpoints: [final]\n", "evaluate.checkpoints"),
    ("base: tiny.yaml\ngrid:\n  seed: [0]\nevaluate:\n  keep_checkpoints: [best]\n", "keep_checkpoints = ['best']"),
])
def test_bad_sweep_files_name_the_file_and_the_key(tmp_path, body, message):
    path = write_sweep(tmp_path, body)
    with pytest.raises(ConfigError, match="sweep.yaml") as caught:
        load_sweep(path)
    assert message in str(caught.value)


def test_a_sweep_directory_holding_another_sweep_is_refused(tmp_path, capsys):
    first = write_sweep(tmp_path, GRID)
    other = write_sweep(tmp_path, GRID.replace("[0, 1]", "[0, 1, 2]"), "other.yaml")
    out = tmp_path / "out"
    sweep_cli.prepare(load_sweep(first), out)
    assert sweep_cli.main([str(other), "--out", str(out), "--no-progress"]) == 2
    assert "holds another sweep" in capsys.readouterr().err


def rows(run_dir: Path) -> list[dict]:
    with (run_dir / "metrics.csv").open() as fh:
        return list(csv.DictReader(fh))


def test_trials_run_in_parallel_are_ordinary_runs_and_a_rerun_skips_them(tmp_path):
    path = write_sweep(tmp_path, GRID)
    out = tmp_path / "out"
    assert run_sweep(load_sweep(path), out, workers=2, progress=False) == {"done": 2}
    for seed in (0, 1):
        run_dir = out / "trials" / f"seed={seed}"
        assert len(rows(run_dir)) == 2 and (run_dir / "checkpoints" / "best.pt").is_file()
        evaluation = json.loads((run_dir / "evaluation.json").read_text())
        assert set(evaluation) == {"latest", "best"} and "served" in evaluation["latest"]["team"]
        assert "2 episode(s) from seed 10000" in evaluation["latest"]["title"]
    before = (out / "trials" / "seed=0" / "evaluation.json").stat().st_mtime_ns
    assert run_sweep(load_sweep(path), out, workers=2, progress=False) == {"done": 2}
    assert (out / "trials" / "seed=0" / "evaluation.json").stat().st_mtime_ns == before  # nothing ran again


def test_a_trial_keeps_only_the_checkpoints_its_sweep_keeps_once_it_is_evaluated(tmp_path):
    path = write_sweep(tmp_path, GRID.replace("  episodes: 2\n", "  episodes: 2\n  keep_checkpoints: [latest]\n"))
    out = tmp_path / "out"
    assert run_sweep(load_sweep(path), out, workers=2, progress=False) == {"done": 2}
    run_dir = out / "trials" / "seed=0"
    assert set(json.loads((run_dir / "evaluation.json").read_text())) == {"latest", "best"}  # evaluated, then gone
    assert (run_dir / "checkpoints" / "latest.pt").is_file() and not (run_dir / "checkpoints" / "best.pt").exists()


def test_a_resumed_sweeps_progress_bar_starts_at_the_episodes_earlier_runs_finished(tmp_path):
    # Its rate and time left then count this run's episodes only: 3 of 4 done before, none since (the first
    # trial's last episode counts once it is evaluated).
    from marl_uav.experiment.sweep import EVALUATION, _SweepProgress

    sweep = load_sweep(write_sweep(tmp_path, GRID))
    out = tmp_path / "out"
    first = out / "trials" / sweep.trials[0].name
    first.mkdir(parents=True)
    (first / "metrics.csv").write_text("episode\n0\n1\n")
    second = out / "trials" / sweep.trials[1].name
    second.mkdir(parents=True)
    (second / "metrics.csv").write_text("episode\n0\n")
    (first / EVALUATION).write_text("{}")
    bar = _SweepProgress(sweep.trials, enabled=True, out=out)
    try:
        info = bar._bar.format_dict
        assert (info["n"], info["initial"], info["total"]) == (3, 3, 4)
    finally:
        bar.close()


def test_the_progress_bar_stays_below_100_percent_while_a_trial_is_being_evaluated(tmp_path):
    from marl_uav.experiment.sweep import EVALUATION, _SweepProgress

    sweep = load_sweep(write_sweep(tmp_path, GRID))
    out = tmp_path / "out"
    for trial in sweep.trials:  # both trained all their episodes; the second is not evaluated yet
        (out / "trials" / trial.name).mkdir(parents=True)
        (out / "trials" / trial.name / "metrics.csv").write_text("episode\n0\n1\n")
    (out / "trials" / sweep.trials[0].name / EVALUATION).write_text("{}")
    bar = _SweepProgress(sweep.trials, enabled=True, out=out)
    try:
        assert (bar._bar.format_dict["n"], bar._bar.format_dict["total"]) == (3, 4)
        (out / "trials" / sweep.trials[1].name / EVALUATION).write_text("{}")
        bar.show(out, running=0)
        assert bar._bar.format_dict["n"] == 4
    finally:
        bar.close()


def test_a_second_sweep_on_a_sweep_directory_in_use_stops_naming_the_holder(tmp_path, capsys):
    path = write_sweep(tmp_path, GRID)
    out = tmp_path / "out"
    sweep_cli.prepare(load_sweep(path), out)
    with hold_directory(out, "the first sweep"):
        assert sweep_cli.main([str(path), "--out", str(out), "--no-progress"]) == 2
        assert "in use by pid" in capsys.readouterr().err
        assert not (out / "trials").exists()
    assert run_sweep(load_sweep(path), out, workers=2, progress=False) == {"done": 2}


# A script that calls run_sweep itself, as benchmarks/learners.py does.
SCRIPT = ("import sys; from pathlib import Path; from marl_uav.experiment.sweep import load_sweep, run_sweep\n"
          "try:\n    run_sweep(load_sweep(Path(sys.argv[1])), Path(sys.argv[2]), 2, progress=False)\n"
          "except KeyboardInterrupt:\n    sys.exit(130)\n")


@pytest.mark.parametrize("entry", ["cli", "script"])
@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM])
def test_a_sweep_started_with_sigint_ignored_stops_its_trials_on_sigint_or_sigterm(tmp_path, stop, entry):
    path = write_sweep(tmp_path, GRID.replace("episodes: 2\ngrid", "episodes: 2000\ngrid"))
    out = tmp_path / "out"
    argv = ([sys.executable, "-m", "marl_uav.sweep", str(path), "--out", str(out), "--workers", "2", "--no-progress"]
            if entry == "cli" else [sys.executable, "-c", SCRIPT, str(path), str(out)])
    # As under `nohup ... &`: the sweep, and through it its trials, inherit an ignored SIGINT.
    process = subprocess.Popen(argv, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN),
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    trials = [out / "trials" / f"seed={seed}" for seed in (0, 1)]
    deadline = time.monotonic() + 120
    while not all((t / "checkpoints" / "latest.pt").is_file() for t in trials) and time.monotonic() < deadline:
        time.sleep(0.2)
    process.send_signal(stop)
    assert process.wait(timeout=60) == 130
    assert [status(t) for t in trials] == ["interrupted", "interrupted"]
    with hold_directory(out, "the test"):  # free: neither the sweep nor a trial holds it any more
        pass


def test_an_interrupted_trial_continues_to_the_metrics_of_an_uninterrupted_one(tmp_path):
    path = write_sweep(tmp_path, GRID.replace("[0, 1]", "[0]").replace("episodes: 2\ngrid", "episodes: 3\ngrid"))
    whole, split = tmp_path / "whole", tmp_path / "split"
    assert run_sweep(load_sweep(path), whole, workers=1, progress=False) == {"done": 1}
    # The split sweep stops after its first episode (as after Ctrl-C), then the same command resumes it.
    sweep_cli.prepare(load_sweep(path), split)
    trial = load_sweep(path).trials[0]
    argv = sweep_cli.trial_argv(load_sweep(path), trial, split / "trials" / trial.name)
    argv[argv.index("--episodes") + 1] = "1"
    assert subprocess.run(argv).returncode == 0 and status(split / "trials" / trial.name) == "interrupted"
    assert run_sweep(load_sweep(path), split, workers=1, progress=False) == {"done": 1}
    drop = ("wall_s",)
    strip = lambda table: [{k: v for k, v in r.items() if k not in drop} for r in table]  # noqa: E731
    assert strip(rows(split / "trials" / "seed=0")) == strip(rows(whole / "trials" / "seed=0"))


def test_a_failing_trial_is_recorded_the_others_finish_and_retry_is_on_request(tmp_path, capsys):
    path = write_sweep(tmp_path, GRID)
    out = tmp_path / "out"
    sweep_cli.prepare(load_sweep(path), out)
    broken = out / "trials" / "seed=1" / "checkpoints"
    broken.mkdir(parents=True)
    (broken / "latest.pt").write_bytes(b"not a checkpoint")  # a checkpoint but no run around it: its resume fails
    assert sweep_cli.main([str(path), "--out", str(out), "--no-progress", "--workers", "2"]) == 1
    captured = capsys.readouterr()
    assert json.loads(captured.out)["trials"] == {"done": 1, "failed": 1}
    last = captured.err.strip().splitlines()  # the sweep's last lines say which trial failed, where, why, and what next
    trial = out / "trials" / "seed=1"
    head = last.index("1 trial(s) failed:")
    assert last[head + 1] == (f"  seed=1: train exited with status 2; see {trial / 'failed.json'} and "
                              f"{out / 'trials' / 'seed=1.log'}")
    assert last[head + 2].startswith("    | $ ") and "marl_uav.train --resume" in last[head + 2]  # the log's end
    assert last[head + 3].startswith("    | error: ") and "is not a run directory" in last[head + 3]
    assert last[head + 4:] == [f"Once mended, run them again with: python -m marl_uav.sweep {path} --out {out} "
                               "--retry-failed"]
    (invocation,) = [json.loads(line) for line in (out / "invocations.jsonl").read_text().splitlines()]
    assert invocation["trials"] == {"done": 1, "failed": 1} and invocation["workers"] == 2 and invocation["wall_min"] > 0
    failed = json.loads((out / "trials" / "seed=1" / "failed.json").read_text())
    assert failed["stage"] == "train" and failed["exit_status"] == 2 and "is not a run directory" in failed["log_tail"]
    assert run_sweep(load_sweep(path), out, workers=2, progress=False) == {"done": 1, "failed": 1}  # left alone
    (broken / "latest.pt").unlink()
    assert run_sweep(load_sweep(path), out, workers=2, retry_failed=True, progress=False) == {"done": 2}


def test_the_reports_iqm_and_interval_are_rlibles_on_the_same_numbers():
    import numpy as np
    from rliable import library as rly
    from rliable import metrics

    from marl_uav.experiment.sweep_report import interval_estimates

    scores = np.array([1.0, 2.0, 3.0, 4.0, 10.0])
    estimates = interval_estimates(scores, seed=0)
    assert estimates["iqm"][0] == pytest.approx(3.0)  # the middle three of five: (2 + 3 + 4) / 3
    assert estimates["mean"][0] == pytest.approx(4.0)
    assert interval_estimates(scores, seed=0) == estimates  # repeatable
    aggregate = lambda x: np.array([metrics.aggregate_iqm(x), metrics.aggregate_mean(x)])  # noqa: E731
    np.random.seed(0)  # rliable draws its resamples from numpy's global generator
    points, intervals = rly.get_interval_estimates({"x": scores.reshape(-1, 1)}, aggregate, reps=10_000,
                                                   random_state=np.random.RandomState(0))
    np.random.seed(12345)
    state = np.random.get_state()[1].copy()
    interval_estimates(scores, seed=0)
    assert np.array_equal(np.random.get_state()[1], state)  # the report gives the global generator its state back
    assert estimates["iqm"] == (points["x"][0], intervals["x"][0, 0], intervals["x"][1, 0])
    assert estimates["mean"] == (points["x"][1], intervals["x"][0, 1], intervals["x"][1, 1])
    assert estimates["iqm"][1] < 3.0 < estimates["iqm"][2]


def test_a_heuristics_mean_interval_is_the_same_percentile_bootstrap_as_rliables():
    import numpy as np

    from marl_uav.experiment.sweep_report import interval_estimates, mean_interval

    episodes = np.array([1.0, 2.0, 3.0, 4.0, 10.0])
    point, low, high = mean_interval(episodes, seed=0)
    assert point == pytest.approx(4.0)  # (1 + 2 + 3 + 4 + 10) / 5
    assert mean_interval(episodes, seed=0) == (point, low, high)  # repeatable
    _, rliable_low, rliable_high = interval_estimates(episodes, seed=0)["mean"]
    # Two draws of 10,000 resamples each: their 2.5 % and 97.5 % quantiles agree within resampling noise (the means
    # of five resampled values move in steps of 0.2).
    assert low == pytest.approx(rliable_low, abs=0.21) and high == pytest.approx(rliable_high, abs=0.21)
    assert 1.0 < low < point < high < 10.0
    assert mean_interval(np.zeros(30)) == (0.0, 0.0, 0.0)  # no near-collision in any episode: no spread


def test_iqm_difference_is_the_gap_of_the_two_iqms_with_an_interval_around_it():
    import numpy as np

    from marl_uav.experiment.sweep_report import iqm_difference

    better = np.array([10.0, 11.0, 12.0, 13.0, 30.0])  # IQM (11 + 12 + 13) / 3 = 12
    worse = np.array([0.0, 1.0, 2.0, 3.0, 4.0])  # IQM (1 + 2 + 3) / 3 = 2
    point, low, high = iqm_difference(better, worse, seed=0)
    assert point == pytest.approx(10.0)
    assert 0.0 < low < 10.0 < high  # no resample of these seeds closes the gap
    assert iqm_difference(better, worse, seed=0) == (point, low, high)  # repeatable
    assert iqm_difference(worse, better, seed=0)[0] == pytest.approx(-10.0)
    same = iqm_difference(better, better, seed=0)
    assert same[0] == 0.0 and same[1] < 0.0 < same[2]  # equal groups: an interval around no gap


def test_report_rebuilds_csv_markdown_and_figure_from_the_run_directories(tmp_path, capsys):
    import yaml

    from marl_uav.metrics import TEAM_METRICS

    path = write_sweep(tmp_path, GRID.replace("[0, 1]", "[0, 1, 2]"))
    sweep = load_sweep(path)
    out = tmp_path / "out"
    sweep_cli.prepare(sweep, out)
    returns = {0: -100.0, 1: -200.0, 2: -600.0}
    for trial in sweep.trials:  # hand-made results, as a finished trial leaves them
        run_dir = out / "trials" / trial.name
        run_dir.mkdir(parents=True)
        (run_dir / "config.yaml").write_text(yaml.safe_dump(trial.experiment.to_dict()))
        team = {m: [returns[trial.experiment.train.seed] if m == "return" else 1.0, 0.0] for m in TEAM_METRICS}
        if trial.experiment.train.seed == 2:
            del team["fairness"]  # evaluated by a version without that metric: the report leaves it out
        title = "moddpg ..., N = 1, 2 episode(s) from seed 10000"
        (run_dir / "evaluation.json").write_text(json.dumps({"latest": {"title": title, "team": team}}))
    assert sweep_cli.main(["report", str(out)]) == 0
    table = list(csv.DictReader((out / "sweep.csv").open()))
    assert [(r["trial"], float(r["latest.return"])) for r in table] == [("seed=0", -100.0), ("seed=1", -200.0),
                                                                        ("seed=2", -600.0)]
    assert "latest.fairness" not in table[0] and "latest.packets_lost" in table[0]
    report = (out / "report.md").read_text()
    (row,) = [line for line in report.splitlines() if line.startswith("| latest | return |")]
    assert row.split(" | ")[2].startswith("-300 [") and row.split(" | ")[3].startswith("-300 [")  # IQM = mean of 3
    assert "best straight line (" in report and (out / "report.png").stat().st_size > 5000
    (baselines,) = json.loads((out / "baselines.json").read_text()).values()
    speed, line = sweep_report.best_line(baselines)
    assert baselines[f"best straight line ({speed:g} m/s)"] == line and 0 < speed <= 20.0
    (tmp_path / "empty").mkdir()
    assert sweep_cli.main(["report", str(tmp_path / "empty")]) == 2
    assert "not a sweep directory" in capsys.readouterr().err


def test_the_ray_engine_runs_a_two_trial_sweep_on_a_local_instance(tmp_path):
    path = write_sweep(tmp_path, GRID)
    out = tmp_path / "out"
    assert run_sweep(load_sweep(path), out, workers=2, progress=False, engine="ray") == {"done": 2}
    for seed in (0, 1):
        run_dir = out / "trials" / f"seed={seed}"
        assert len(rows(run_dir)) == 2 and "latest" in json.loads((run_dir / "evaluation.json").read_text())
    assert run_sweep(load_sweep(path), out, workers=2, progress=False, engine="ray") == {"done": 2}  # resumed: skipped


def test_only_runs_the_named_trials_and_refuses_a_name_the_sweep_lacks(tmp_path, capsys):
    sweep = load_sweep(write_sweep(tmp_path, GRID))
    out = tmp_path / "out"
    assert run_sweep(sweep, out, workers=1, progress=True, only=["seed=1"]) == {"done": 1, "new": 1}
    assert "2/2" in capsys.readouterr().err  # the bar counts the named trial's 2 episodes, not the sweep's 4
    assert status(out / "trials" / "seed=1") == "done" and status(out / "trials" / "seed=0") == "new"
    with pytest.raises(ConfigError, match="no trial named 'seed=7'"):
        run_sweep(sweep, out, workers=1, progress=False, only=["seed=7"])


def test_a_sweep_killed_with_sigkill_takes_its_trainers_with_it_and_its_rerun_goes_on(tmp_path):
    from marl_uav.experiment.checkpoint import load_checkpoint, lock_holder

    path = write_sweep(tmp_path, GRID.replace("[0, 1]", "[0]").replace("episodes: 2\ngrid", "episodes: 5000\ngrid"))
    out = tmp_path / "out"
    argv = [sys.executable, "-m", "marl_uav.sweep", str(path), "--out", str(out), "--no-progress"]
    sweep = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    trial = out / "trials" / "seed=0"
    deadline = time.monotonic() + 300
    while not (trial / "checkpoints" / "latest.pt").is_file() and time.monotonic() < deadline:
        time.sleep(0.05)
    holder = lock_holder(trial)
    assert holder is not None and holder.endswith("(marl_uav.train)"), "the trainer saved no episode in 5 min"
    orphan = int(holder.split()[1])
    sweep.kill()  # SIGKILL, as the out-of-memory killer sends: the sweep forwards nothing
    sweep.wait()
    # The rerun the docs recommend, at once, while the orphan may still be stopping: it waits for it, not failing.
    rerun = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        holder = lock_holder(trial)
        if holder is not None and int(holder.split()[1]) != orphan:
            break  # the rerun's own trainer holds the trial
        time.sleep(0.05)
    with pytest.raises(ProcessLookupError):
        os.kill(orphan, 0)  # the orphan did not outlive its sweep (5000 episodes would take it many minutes)
    assert holder is not None and int(holder.split()[1]) != orphan, "the rerun started no trainer of its own"
    rerun.send_signal(signal.SIGINT)
    assert rerun.wait(timeout=60) == 130
    assert status(trial) == "interrupted"  # not failed: no "is in use by pid"
    assert load_checkpoint(trial)["episodes_done"] >= 1


def test_a_trial_held_by_a_live_trainer_is_waited_for_and_never_marked_failed(tmp_path, monkeypatch, capsys):
    import threading

    from marl_uav.experiment.sweep import FAILED, _Runner

    path = write_sweep(tmp_path, GRID.replace("[0, 1]", "[0]"))
    out = tmp_path / "out"
    sweep_cli.prepare(load_sweep(path), out)
    (trial,) = load_sweep(path).trials
    run_dir = out / "trials" / trial.name
    monkeypatch.setattr(sweep_cli, "HELD_WAIT_S", 0.5)
    with hold_directory(run_dir, "marl_uav.train"):  # a trainer that does not stop in time: left as it stands
        assert _Runner(load_sweep(path), out).run(trial) == "new"
    assert "still held by pid" in capsys.readouterr().err and not (run_dir / FAILED).exists()
    monkeypatch.setattr(sweep_cli, "HELD_WAIT_S", 60.0)
    held, release = threading.Event(), threading.Event()

    def stopping_trainer():
        with hold_directory(run_dir, "marl_uav.train"):
            held.set()
            release.wait(1.0)

    threading.Thread(target=stopping_trainer).start()
    held.wait()
    assert _Runner(load_sweep(path), out).run(trial) == "done"  # it waited, then trained
    assert "waiting up to 60 s" in capsys.readouterr().err


def test_an_undefined_figure_is_a_dash_and_stays_out_of_the_statistics():
    import math

    import numpy as np

    from marl_uav.experiment.sweep_report import format_estimate, format_number, interval_estimates, mean_interval

    assert format_number(math.nan) == "-" and format_estimate((math.nan, math.nan, math.nan)) == "-"
    assert format_number(244.37) == "244.4"
    with_nan = np.array([math.nan, 1.0, 2.0, 3.0])
    assert mean_interval(with_nan) == mean_interval(with_nan[1:])  # the episode that collected nothing is left out
    assert interval_estimates(with_nan) == interval_estimates(with_nan[1:])
    assert all(math.isnan(v) for v in mean_interval(np.array([math.nan, math.nan])))
