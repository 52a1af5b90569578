# Issue 18, point 2: the preference-conditioned learner (configs/paper_static_conditioned.yaml), 3 seeds; the
# sweep evaluates each final policy at the env's own w (the simplex's centre), benchmarks/pareto.py at every weight
# of the grid. About 75 min a trial beside another run on the machine's two cores (seed 1: 73.3 min), and
# 7 min to score it at the 28 preferences: the 3 trials take about 4 h, or about 2.5 h two at a time.
# benchmarks/pareto.py runs it; to run it alone, or to resume it:
#   python -m marl_uav.sweep configs/sweeps/pareto_conditioned_n1.yaml --out ~/sweeps/pareto_conditioned_n1 --workers 2
base: ../paper_static_conditioned.yaml
grid:
  seed: [1, 2, 3]
evaluate:
  episodes: 30
  checkpoints: [latest]
