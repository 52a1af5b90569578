"""``python -m marl_uav.sweep``: the command line of marl_uav/experiment/sweep.py (its docstring is the manual)."""

import sys

from marl_uav.experiment.sweep import main

if __name__ == "__main__":
    sys.exit(main())
