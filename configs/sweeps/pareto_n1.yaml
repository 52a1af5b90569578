# Issue 18, point 1 (b): issue 15's tuned learner (configs/paper_static_tuned.yaml) trained at each weight of the
# simplex grid of the three objective weights (marl_uav.multi_objective.simplex_grid(3): corners, edge thirds and
# centre, as weights_of(lambda, [100, 100, 5, 1]) = [3 l_dc 100, 3 l_eh 100, 3 l_ec 5, 1]), 3 seeds each; the
# final policies on the 30 evaluation episodes. The centre is the paper's w = [100, 100, 5, 1], whose seeds 1-3
# are configs/sweeps/learners_n1.yaml's paper_static_tuned trials: benchmarks/pareto.py takes them from there, so
# this file holds the other nine weights. The seed is the outer axis (a sweep cut short has every weight at its
# first seeds). About 25 min a trial with two on the machine's two cores (the 23 recorded took 21-45, median 25):
# the 27 trials take about 5.6 h.
# benchmarks/pareto.py runs it; to run it alone, or to resume it:
#   python -m marl_uav.sweep configs/sweeps/pareto_n1.yaml --out ~/sweeps/pareto_n1 --workers 2
base: ../paper_static_tuned.yaml
grid:
  seed: [1, 2, 3]
  env.weights:
    - [300.0, 0.0, 0.0, 1.0]     # lambda (1, 0, 0): sum rate only
    - [0.0, 300.0, 0.0, 1.0]     # (0, 1, 0): harvest only
    - [0.0, 0.0, 15.0, 1.0]      # (0, 0, 1): flight energy only
    - [200.0, 100.0, 0.0, 1.0]   # (2/3, 1/3, 0)
    - [100.0, 200.0, 0.0, 1.0]   # (1/3, 2/3, 0)
    - [200.0, 0.0, 5.0, 1.0]     # (2/3, 0, 1/3)
    - [0.0, 200.0, 5.0, 1.0]     # (0, 2/3, 1/3)
    - [100.0, 0.0, 10.0, 1.0]    # (1/3, 0, 2/3)
    - [0.0, 100.0, 10.0, 1.0]    # (0, 1/3, 2/3)
evaluate:
  episodes: 30
  checkpoints: [latest]
