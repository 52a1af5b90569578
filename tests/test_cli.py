"""The trainer's, evaluator's and plotter's command lines, end to end and on bad input."""

import csv
import json

import pytest

from marl_uav.experiment import evaluate as evaluate_cli
from marl_uav.experiment import plot as plot_cli
from marl_uav.experiment import train as train_cli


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
