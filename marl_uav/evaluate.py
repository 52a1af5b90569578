"""``python -m marl_uav.evaluate``: the command line of marl_uav/experiment/evaluate.py (its docstring is the manual)."""

import sys

from marl_uav.experiment.evaluate import main

if __name__ == "__main__":
    sys.exit(main())
