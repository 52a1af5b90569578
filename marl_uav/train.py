"""``python -m marl_uav.train``: the command line of marl_uav/experiment/train.py (its docstring is the manual)."""

from marl_uav.experiment.train import main
from marl_uav.viz.shutdown import exit_process

if __name__ == "__main__":
    exit_process(main())
