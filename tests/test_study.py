"""benchmarks/study.py, what the studies share: records that outlive their run directories, deadlines of the studies'
command line, and trials passed over that would end too late."""

import json
import shutil
import sys
import time
from pathlib import Path

import pytest

from marl_uav.config import ConfigError
from marl_uav.experiment.sweep import load_sweep, run_sweep
from test_sweep import GRID, TINY, write_sweep

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
import study  # noqa: E402


def test_a_record_outlives_its_run_directory_and_a_changed_preset_drops_it(tmp_path):


    path = write_sweep(tmp_path, GRID)
    out, folder = tmp_path / "out", tmp_path / "records"
    sweep = load_sweep(path)
    assert study.update_records(sweep, out, folder) == {}  # no run directory yet: nothing to record
    run_sweep(sweep, out, workers=2, progress=False)
    records = study.update_records(sweep, out, folder, {"measured": lambda run_dir, episodes: [run_dir.name, episodes]})
    assert sorted(records) == ["seed=0", "seed=1"]
    assert records["seed=1"]["measured"] == ["seed=1", 2]  # what the caller measured of the run directory
    later = study.update_records(sweep, out, folder, {"later": lambda run_dir, episodes: run_dir.name})
    assert later["seed=0"]["later"] == "seed=0" and later["seed=0"]["measured"] == ["seed=0", 2]  # added, kept
    records = later
    evaluation = json.loads((out / "trials" / "seed=0" / "evaluation.json").read_text())
    record = records["seed=0"]
    assert record["results"]["latest"]["return"] == evaluation["latest"]["team"]["return"][0]
    assert record["episodes"] == 2 and record["train"]["seed"] == 0 and record["env"]["num_devices"] == 10
    assert len(record["validation"]["returns"]) == 2 == len(record["validation"]["minutes"])  # eval_every 1, 2 episodes
    assert record["validation"]["episodes"] == 1 and record["minutes"] > 0
    assert set(record["flight"]) == {"speed_mps", "heading_error_deg", "median_heading_error_deg", "off_30_deg"}
    shutil.rmtree(out)  # the machine is gone; the records stay
    assert study.update_records(sweep, out, folder) == study.read_records(folder) == records
    older = {name: r | {"algo": {k: v for k, v in r["algo"].items() if k != "layer_norm"}} for name, r in records.items()}
    (folder / "trials.json").write_text(json.dumps(older))  # recorded before layer_norm existed: at its default
    assert sorted(study.update_records(sweep, out, folder)) == ["seed=0", "seed=1"]
    (tmp_path / "tiny.yaml").write_text(TINY.replace("batch_size: 16", "batch_size: 8"))
    assert study.update_records(load_sweep(path), out, folder) == {}  # trained with batch 16, the sweep now makes 8
    assert study.read_records(folder) == {}


def test_run_and_record_records_each_trial_as_it_ends_before_the_next_starts(tmp_path, monkeypatch):
    path = write_sweep(tmp_path, GRID)
    out, folder = tmp_path / "out", tmp_path / "records"
    started, recorded_before, runs = [], [], []

    def run(sweep, sweep_dir, workers, only, may_start, on_done):
        def asked(trial):
            started.append(trial.name)
            recorded_before.append(sorted(study.read_records(folder)))
            return may_start(trial)

        runs.append(list(only))
        return run_sweep(sweep, sweep_dir, workers, progress=False, only=only, may_start=asked, on_done=on_done)

    monkeypatch.setattr(study, "run_sweep", run)
    monkeypatch.setattr(study, "write_report", lambda out: None)  # the sweep's own report: minutes of bootstrap
    study.run_and_record(path, out, folder, workers=1)
    assert runs == [["seed=0", "seed=1"]] and started == ["seed=0", "seed=1"]
    assert recorded_before == [[], ["seed=0"]]  # the first trial's record was written before the second started
    assert sorted(study.read_records(folder)) == ["seed=0", "seed=1"]
    study.run_and_record(path, out, folder, workers=1)
    assert len(runs) == 1  # every trial recorded: nothing runs again


def test_run_and_record_without_run_records_what_the_sweep_dir_holds_and_writes_nothing_there(tmp_path, monkeypatch):
    path = write_sweep(tmp_path, GRID)
    out, folder = tmp_path / "out", tmp_path / "records"
    monkeypatch.setattr(study, "write_report", lambda out: None)
    study.run_and_record(path, out, folder, workers=1)  # both trials run, are evaluated and recorded
    held = study.read_records(folder)
    (folder / study.TRIALS_FILE).write_text(json.dumps({"seed=0": held["seed=0"]}))
    reports, batches = [], []
    monkeypatch.setattr(study, "write_report", reports.append)
    monkeypatch.setattr(study, "run_sweep", lambda sweep, sweep_dir, workers, **kw: batches.append(kw))
    (out / "report.md").unlink(missing_ok=True)
    study.run_and_record(path, out, folder, workers=1, run=False)
    assert batches == [] and reports == []  # a report from the records alone: the sweep directory is only read
    assert sorted(study.read_records(folder)) == ["seed=0", "seed=1"]  # seed 1's evaluation recorded again


def test_no_batch_starts_after_start_before_whose_clock_time_is_the_next_occurrence_and_a_date_the_moment(tmp_path, monkeypatch, capsys):
    import datetime

    five = datetime.datetime(2026, 12, 21, 5, 0)
    assert study.clock_time("07:20", now=five) == datetime.datetime(2026, 12, 21, 7, 20).timestamp()
    assert study.clock_time("04:59", now=five) == datetime.datetime(2026, 12, 22, 4, 59).timestamp()
    # A date and time is that moment even once passed: scripts started one after another keep one deadline.
    assert study.clock_time("2026-12-21T04:30", now=five) == datetime.datetime(2026, 12, 21, 4, 30).timestamp()
    with pytest.raises(ConfigError, match="--start-before '7h20': need a clock time HH:MM"):
        study.clock_time("7h20")
    with pytest.raises(ConfigError, match="--start-before '2026-13-01T07:20'"):
        study.clock_time("2026-13-01T07:20")
    path = write_sweep(tmp_path, GRID)
    study.run_and_record(path, tmp_path / "out", tmp_path / "records", workers=1, start_before=time.time() - 1)
    out = capsys.readouterr().out
    assert "seed=0 not started: --start-before has passed" in out and "seed=1 not started" in out
    assert not list((tmp_path / "out").glob("trials/*/checkpoints/latest.pt"))  # nothing trained
    with pytest.raises(ConfigError, match="engine 'ray': may_start and on_done are for the local engine"):
        run_sweep(load_sweep(path), tmp_path / "out", 1, engine="ray", on_done=lambda name, state: None)


def test_expected_minutes_of_a_trial_is_the_margin_times_the_median_of_its_other_seeds():
    records = {name: {"name": name, "minutes": minutes} for name, minutes in [
        ("seed=0,num_uavs=2", 10.0), ("seed=1,num_uavs=2", 30.0), ("seed=2,num_uavs=2", 11.0),  # median 11
        ("seed=0,num_uavs=4", 40.0)]}
    assert study.expected_minutes("seed=3,num_uavs=2", records) == pytest.approx(study.MARGIN * 11.0)
    assert study.expected_minutes("seed=3,num_uavs=4", records) == pytest.approx(study.MARGIN * 40.0)
    assert study.expected_minutes("seed=3,num_uavs=8", records) is None  # N = 8 never recorded


def test_a_trial_expected_to_end_after_end_by_is_passed_over_for_a_later_shorter_one(tmp_path, monkeypatch):
    path = write_sweep(tmp_path, GRID.replace("seed: [0, 1]", "seed: [0, 1, 2]\n  env.mission_s: [20.0, 40.0]"))
    # Seed 0 is recorded: its 40-s missions took 100 min, its 20-s ones 10; an hour is left.
    held = {name: {"name": name, "minutes": minutes}
            for name, minutes in [("seed=0,env.mission_s=20.0", 10.0), ("seed=0,env.mission_s=40.0", 100.0)]}
    monkeypatch.setattr(study, "update_records", lambda sweep, sweep_dir, folder, measures: held)
    started, passed_over = [], {}

    def run(sweep, sweep_dir, workers, only, may_start, on_done):  # starts what may_start lets, in order
        for trial in (t for t in sweep.trials if t.name in only):
            why = may_start(trial)
            if why is None:
                started.append(trial.name)
            else:
                passed_over[trial.name] = why

    monkeypatch.setattr(study, "run_sweep", run)
    study.run_and_record(path, tmp_path / "out", tmp_path / "records", workers=1, end_by=time.time() + 3600)
    assert started == ["seed=1,env.mission_s=20.0", "seed=2,env.mission_s=20.0"]
    assert passed_over == {name: "expected to take 125 min, it would end after --end-by"
                           for name in ("seed=1,env.mission_s=40.0", "seed=2,env.mission_s=40.0")}
    with pytest.raises(ConfigError, match="--end-by '7h20': need a clock time HH:MM"):
        study.clock_time("7h20", option="--end-by")
