"""Training curves of a run, like the thesis' Figs 5.1-5.2, as PNG files.

    python -m marl_uav.plot runs/20261213-101500-moddpg-n1 [--window 50] [--out DIR]

Writes ``return_and_losses.png`` (return, critic and actor loss), ``objectives.png`` (sum rate,
harvested energy, mean flight power) and ``served.png`` into ``RUN_DIR/plots`` (or ``--out``),
each with the raw curve faint and its moving average, with N > 1 each UAV's moving average too,
and the trainer's validation means of the noiseless policy (``eval.csv``) as points where the run
has them. Needs matplotlib (``pip install -e .[plot]``).
"""

from __future__ import annotations

import argparse
import csv
import itertools
import math
from pathlib import Path

import numpy as np

FIGURES = {
    "return_and_losses.png": [("return", "episode return (w . r)"), ("critic_loss", "critic loss"), ("actor_loss", "actor loss")],
    "objectives.png": [("sum_rate", "sum rate (bit/s/Hz)"), ("harvested_energy_uj", "harvested energy (uJ)"),
                       ("mean_flight_power_w", "mean flight power (W)")],
    "served.png": [("served", "devices served")],
}


#: Colours of the UAVs' own curves: apart from the team's blue and the validation points' orange.
UAV_COLORS = ("tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:gray", "tab:olive", "tab:cyan")


def _number(cell: str) -> float:
    """A CSV cell as a float; empty (e.g. a per-UAV column in rows written before it existed) is NaN."""
    return float(cell) if cell != "" else math.nan


def moving_average(values: np.ndarray, window: int) -> np.ndarray:
    """Mean of the last ``window`` finite values at each point (shorter at the start)."""
    out = np.full(len(values), np.nan)
    for i in range(len(values)):
        chunk = values[max(0, i - window + 1) : i + 1]
        chunk = chunk[np.isfinite(chunk)]
        if len(chunk):
            out[i] = chunk.mean()
    return out


def _read_csv(path: Path) -> list[dict[str, str]]:
    with path.open() as fh:
        return list(csv.DictReader(fh))


def plot_run(run_dir: Path, out_dir: Path | None = None, window: int = 50) -> list[Path]:
    """Write the training-curve PNGs of ``run_dir``; return their paths."""
    if window < 1:
        raise SystemExit(f"window = {window}: the moving average needs at least 1 episode")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:
        raise SystemExit("plotting needs matplotlib: pip install -e '.[plot]'") from exc
    metrics = run_dir / "metrics.csv"
    if not metrics.is_file():
        raise SystemExit(f"no metrics.csv in {run_dir}")
    rows = _read_csv(metrics)
    if not rows:
        raise SystemExit(f"{metrics} has no episodes yet")
    validation = _read_csv(run_dir / "eval.csv") if (run_dir / "eval.csv").is_file() else []
    episode = np.array([int(r["episode"]) for r in rows])
    # With fewer episodes than the window, every point averages all episodes so far: the legend says so.
    average = f"moving average ({window})" if len(rows) >= window else \
        f"running mean (only {len(rows)} episodes, fewer than the window of {window})"
    out_dir = out_dir or run_dir / "plots"
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, panels in FIGURES.items():
        fig, axes = plt.subplots(len(panels), 1, figsize=(8, 2.6 * len(panels)), sharex=True, squeeze=False)
        for ax, (key, label) in zip(axes[:, 0], panels):
            values = np.array([_number(r[key]) for r in rows])
            uavs = sorted((c.split(".")[0] for c in rows[0] if c.endswith(f".{key}")), key=lambda u: int(u.split("_")[-1]))
            ax.plot(episode, values, color="tab:blue", alpha=0.25, linewidth=0.8)
            ax.plot(episode, moving_average(values, window), color="tab:blue", linewidth=1.8,
                    label=f"{'team, ' if uavs else ''}{average}")
            for uav, color in zip(uavs, itertools.cycle(UAV_COLORS)):  # N > 1: each UAV's moving average
                ax.plot(episode, moving_average(np.array([_number(r[f"{uav}.{key}"]) for r in rows]), window),
                        color=color, linewidth=0.9, linestyle="--", label=f"{uav}, {average.split(' (')[0]}")
            if validation and key in validation[0]:
                ax.plot([int(r["episode"]) for r in validation], [float(r[key]) for r in validation], "o", ms=3.5,
                        color="tab:orange", label="validation, no noise")
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
        axes[0, 0].legend(loc="best", fontsize="small")
        axes[-1, 0].set_xlabel("episode")
        fig.suptitle(f"{run_dir.name}", fontsize="medium")
        fig.tight_layout()
        fig.savefig(out_dir / name, dpi=110)
        plt.close(fig)
        written.append(out_dir / name)
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m marl_uav.plot", description=__doc__.split("\n")[0])
    parser.add_argument("run_dir", type=Path, help="a run directory of marl_uav.train")
    parser.add_argument("--window", type=int, default=50, help="moving-average window in episodes")
    parser.add_argument("--out", type=Path, help="folder for the PNGs (default RUN_DIR/plots)")
    args = parser.parse_args(argv)
    for path in plot_run(args.run_dir, args.out, args.window):
        print(path)
    return 0
