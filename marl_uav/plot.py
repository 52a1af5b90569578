"""``python -m marl_uav.plot``: the command line of marl_uav/experiment/plot.py (its docstring is the manual)."""

import sys

from marl_uav.experiment.plot import main

if __name__ == "__main__":
    sys.exit(main())
