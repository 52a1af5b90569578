"""Run-level code: what one training run is and everything that drives, saves, evaluates and sweeps runs.

- ``experiment.py``: an :class:`Experiment` (the ``env``, ``algo`` and ``train`` configs of a run) from YAML
  and ``--set`` overrides.
- ``train.py``: the trainer (``python -m marl_uav.train``).
- ``checkpoint.py``: the run directory's checkpoints, written atomically, and loading a trained run.
- ``evaluate.py``: a trained run or a baseline on the evaluation episodes (``python -m marl_uav.evaluate``).
- ``sweep.py`` and ``sweep_report.py``: grids of runs and their report (``python -m marl_uav.sweep``).
- ``lifeline.py``: the trainers of a sweep end with it, however it ends.
- ``plot.py``: a run's training curves (``python -m marl_uav.plot``).

The envs, learners and physics know nothing of this layer; it joins them. What only the studies of
benchmarks/ use (records, their command line) is in ``benchmarks/study.py``.
"""

from marl_uav.experiment.experiment import Experiment, TrainConfig, load_experiment

__all__ = ["Experiment", "TrainConfig", "load_experiment"]
