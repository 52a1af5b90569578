"""benchmarks/association.py's goal checks (issue 49, point 4) and the choice learner's run: a run resumes where it
stopped, and a record of a changed config is left out of the report."""

import sys
from pathlib import Path

import numpy as np
import pytest

from marl_uav.experiment.choice_train import load_choice_experiment, read_curve, train_choices

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
import association  # noqa: E402


def rows(data, energy=100.0, collisions=0.0, n=30):
    return [{"data_collected_mbit": data, "energy_per_mbit_j": energy, "near_collisions": collisions}] * n


def heuristics(best_data, offered):
    evaluation = {name: rows(best_data - 50.0) for name in association.HEURISTICS}
    evaluation["data-greedy at V_max"] = rows(best_data)
    return {"offered_mbit": [offered], "evaluation": evaluation}


@pytest.mark.parametrize(("offered", "needed"), [(1500.0, 1.10), (1100.0, 1.0)])
def test_the_goal_asks_ten_percent_more_data_where_the_best_heuristic_collects_under_80_percent_of_the_offered(
        offered, needed):
    # The best heuristic collects 1000 Mbit: 67 % of 1500 offered (the learner must collect 1100), 91 % of 1100 (1000).
    trials = [{"episodes": rows(1050.0, energy=90.0)} for _ in range(5)]
    v = association.verdict(trials, heuristics(1000.0, offered))
    assert v["best"] == "data-greedy at V_max" and v["factor"] == needed
    assert v["checks"]["data"] is (needed == 1.0)
    assert v["checks"]["energy"] and v["checks"]["collisions"] and v["checks"]["every seed"]


def test_one_seed_below_the_best_heuristic_fails_the_every_seed_check():
    trials = [{"episodes": rows(1050.0)} for _ in range(4)] + [{"episodes": rows(990.0)}]
    assert not association.verdict(trials, heuristics(1000.0, 1100.0))["checks"]["every seed"]


def test_a_choice_run_resumes_where_it_stopped(tmp_path):
    sets = ["env.num_uavs=2", "env.mission_s=30.0", "env.candidates_k=8", "algo.episodes_per_update=2",
            "algo.hidden=8", "train.eval_every=1", "train.eval_episodes=1", "train.minutes=0.02"]
    experiment = load_choice_experiment("association", sets)
    first = train_choices(experiment, tmp_path, progress=lambda line: None)
    longer = load_choice_experiment("association", [*sets[:-1], "train.minutes=0.04"])
    second = train_choices(longer, tmp_path, progress=lambda line: None)
    assert second["updates"] > first["updates"] >= 1
    curve = read_curve(tmp_path)
    assert [row["update"] for row in curve] == list(np.arange(1, second["updates"] + 1, dtype=float))
    with pytest.raises(Exception, match="another config"):
        train_choices(load_choice_experiment("association", [*sets, "algo.lr=0.1"]), tmp_path, progress=print)
