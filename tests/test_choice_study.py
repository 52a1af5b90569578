"""benchmarks/choice_study.py, what the choice learner's studies share: a record is reported only while the configs
still make its trial, and a records file is written whole."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
import choice_study  # noqa: E402

from marl_uav.experiment.choice_train import load_choice_experiment  # noqa: E402

CONFIG = Path(__file__).resolve().parent.parent / "configs" / "missions.yaml"


def test_a_record_trained_on_other_values_or_no_longer_loading_is_left_out():
    today = load_choice_experiment(CONFIG)
    changed = load_choice_experiment(CONFIG, ["train.minutes=1.0"]).to_dict()
    broken = {**today.to_dict(), "env": {**today.to_dict()["env"], "no_such_field": 1}}
    trials = {"kept": {"config": today.to_dict()}, "changed": {"config": changed}, "broken": {"config": broken}}
    assert list(choice_study.current(trials, lambda record: today)) == ["kept"]


def test_records_are_written_sorted_and_read_back(tmp_path):
    path = tmp_path / "records" / "trials.json"
    assert choice_study.read_json(path) == {}
    choice_study.write_json(path, {"b": {"x": 1}, "a": {"x": 2}})
    assert list(choice_study.read_json(path)) == ["a", "b"]
    assert not path.with_suffix(".tmp").exists()


def test_an_interval_reads_as_a_table_cell():
    assert choice_study.ci(7066.2, 7062.0, 7074.4) == "7066 [7062, 7074]"
    assert choice_study.ci(float("nan"), 1.0, 2.0) == "nan [1, 2]"
