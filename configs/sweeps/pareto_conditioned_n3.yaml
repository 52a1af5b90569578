# Issue 18, point 4: the preference-conditioned MADDPG on configs/multi_uav.yaml (N = 3,
# configs/multi_uav_conditioned.yaml), 3 seeds; benchmarks/pareto.py evaluates each final policy at every weight of
# the grid (team objectives) beside the straight-line family. About 60 min a trial with two on the machine's two
# cores (3 x the 20 min of a fixed-weight run): the 3 trials take about 2 h.
# benchmarks/pareto.py runs it; to run it alone, or to resume it:
#   python -m marl_uav.sweep configs/sweeps/pareto_conditioned_n3.yaml --out ~/sweeps/pareto_conditioned_n3 --workers 2
base: ../multi_uav_conditioned.yaml
grid:
  seed: [1, 2, 3]
evaluate:
  episodes: 30
  checkpoints: [latest]
