"""benchmarks/missions.py's goal checks (issue 50, point 5) and a choice run on batteries: the verdict asks no loss
on 99.5 % of the episodes, the data and the age, a lever is read against the planner on the same episodes, and a
run's curve records the UAVs lost."""

import sys
from pathlib import Path

import pytest

from marl_uav.experiment.choice_train import load_choice_experiment, read_curve

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
import choice_study  # noqa: E402
import missions  # noqa: E402


def rows(data, age, lost=0.0, n=30):
    return [{"data_collected_mbit": data, "mean_age_s": age, "uavs_lost": lost}] * n


def heuristics(data, age):
    evaluation = {name: rows(data - 100.0, age) for name in missions.HEURISTICS}
    evaluation["data-greedy at V_max"] = rows(data, age)
    return {"evaluation": evaluation}


@pytest.mark.parametrize(("lost_episodes", "passes"), [(0, True), (1, False)])
def test_one_lost_uav_in_150_episodes_fails_the_no_loss_check(lost_episodes, passes):
    trials = [{"episodes": rows(7100.0, 230.0)} for _ in range(5)]
    trials[0]["episodes"] = rows(7100.0, 230.0, n=30 - lost_episodes) + rows(7100.0, 230.0, lost=1.0, n=lost_episodes)
    v = missions.verdict(trials, heuristics(7090.0, 238.8))
    assert v["best"] == "data-greedy at V_max"
    assert v["checks"] == {"no loss": passes, "data": True, "age": True}


def test_older_data_than_the_best_heuristic_fails_the_age_check():
    trials = [{"episodes": rows(7100.0, 250.0)} for _ in range(5)]
    assert not missions.verdict(trials, heuristics(7090.0, 238.8))["checks"]["age"]


def test_a_lever_row_reads_the_learners_lead_over_the_planner_on_the_same_episodes():
    learner = [{"data_collected_mbit": d, "mean_age_s": a} for d, a in ((7000.0, 240.0), (7020.0, 236.0))]
    planner = [{"data_collected_mbit": d, "mean_age_s": a} for d, a in ((7010.0, 238.0), (7050.0, 240.0))]
    lines = missions.levers_section({"no energy price": {"episodes": learner, "planner": planner}})
    # data lead: 7000 - 7010 and 7020 - 7050, mean -20; age lead: 238 - 240 and 240 - 236, mean +1
    assert lines[-1].startswith("| no energy price | 7010 [7000, 7020] | 238 [236, 240] | 7030 [7010, 7050] | "
                                "239 [238, 240] | -20 [")
    assert "| 1 [" in lines[-1]


def test_the_heuristics_with_the_return_rule_lose_no_uav_on_a_short_mission():
    config = load_choice_experiment(missions.CONFIG, ["env.mission_s=240.0", "env.battery_j=20000.0"]).env
    for name in ("straight line at V_max", "data-greedy at V_MR", missions.UNGUIDED):
        rows_ = missions.play_heuristic(name, config, range(10_000, 10_001))
        assert (rows_[0]["uavs_lost"] == 0) is (name != missions.UNGUIDED)


def test_a_choice_run_on_batteries_records_its_losses_in_the_curve(tmp_path):
    sets = ["env.num_uavs=2", "env.mission_s=120.0", "env.battery_j=15000.0", "env.candidates_k=8",
            "algo.episodes_per_update=2", "algo.hidden=8", "train.eval_every=1", "train.eval_episodes=1",
            "train.minutes=0.02"]
    run_dir = tmp_path / "run"
    choice_study.train_logged(load_choice_experiment(missions.CONFIG, sets), run_dir)
    assert "validation" in (tmp_path / "run.log").read_text()  # the progress lines go to the log beside the run
    curve = read_curve(run_dir)
    assert {"val_uavs_lost", "val_mean_age_s", "train_uavs_lost"} <= set(curve[0])
    assert curve[0]["val_uavs_lost"] == 0.0
