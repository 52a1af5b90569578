# Yu et al.'s setting (paper_static.yaml) with w_ec = 1.75 instead of 5: the one change of weights
# at which the return-maximising straight-line flight (16.5 m/s, 42.6 served at 147 W) lies inside
# the paper run's goal of at least 40 served at no more than 156 W (docs/results/speed-frontier.md).
# Training on it asks whether MODDPG finds that operating point when the reward points there.
extends: paper_static.yaml
env:
  weights: [100.0, 100.0, 1.75, 1.0]
