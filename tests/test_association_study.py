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
    # A budget past what the first call spent (its one update can outlast 0.02 min on a busy machine) buys more.
    longer = load_choice_experiment("association", [*sets[:-1], f"train.minutes={first['wall_s'] / 60 + 0.02}"])
    second = train_choices(longer, tmp_path, progress=lambda line: None)
    assert second["updates"] > first["updates"] >= 1
    curve = read_curve(tmp_path)
    assert [row["update"] for row in curve] == list(np.arange(1, second["updates"] + 1, dtype=float))
    with pytest.raises(Exception, match="another config"):
        train_choices(load_choice_experiment("association", [*sets, "algo.lr=0.1"]), tmp_path, progress=print)


def test_the_headroom_tour_visits_every_device_once_and_unties_a_crossed_square():
    import association_headroom

    # The corners of a 10 m square in the order 0 -> 1 -> 2 -> 3 cross: two diagonals and two sides, 48.3 m; 2-opt
    # reverses one stretch and leaves the perimeter, 40 m, with corner 0 still first.
    square = np.array([[0.0, 0.0], [10.0, 10.0], [10.0, 0.0], [0.0, 10.0]])

    def length(order):
        closed = [*order, order[0]]
        return sum(np.hypot(*(square[a] - square[b])) for a, b in zip(closed, closed[1:]))

    assert length([0, 1, 2, 3]) == pytest.approx(20.0 + 20.0 * np.sqrt(2.0))
    order = association_headroom.two_opt(square, [0, 1, 2, 3])
    assert sorted(order) == [0, 1, 2, 3] and order[0] == 0 and length(order) == pytest.approx(40.0)
    tour = association_headroom.tour_order(square, np.zeros(2))
    assert sorted(tour) == [0, 1, 2, 3] and tour[0] == 0 and length(tour) == pytest.approx(40.0)


def test_the_report_says_what_flight_a_visit_the_margin_asks(tmp_path):
    # 200 visits of 5 Mbit in 400 s of flight and 200 s of hover; the best heuristic collects 1000 Mbit, so 1.10x
    # is 1100 Mbit = 220 visits of 5 Mbit, which leave 600 - 220 x 1 = 380 s of flight: 1.73 s a visit.
    visit = {"data_collected_mbit": 1000.0, "held_at_end_mbit": 400.0, "overflow_mbit": 20.0, "visits": 200.0,
             "flight_time_s": 400.0, "hover_time_s": 200.0}
    headroom = {"N1-uniform": {"offered_mbit": [1420.0], "data-greedy at V_max": [visit]}}
    lines = association.headroom_section(headroom, {"N1-uniform": heuristics(1000.0, 1420.0)})
    assert lines[-1].split(" | ")[-1] == "1.73 |"
