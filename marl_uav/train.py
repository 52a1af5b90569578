"""``python -m marl_uav.train``: the command line of marl_uav/experiment/train.py (its docstring is the manual)."""

import sys

from marl_uav.experiment.train import main

if __name__ == "__main__":
    sys.exit(main())
