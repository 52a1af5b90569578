# Issue 15, point 4 at N = 3: the paper's learner (MADDPG with Algorithm 1's hyperparameters, what
# multi_uav.yaml trains by default) for about the budget of the tuned N = 3 learners of
# learners_n3.yaml (110 episodes: at the tuned MADDPG's 15-20 min for 80, an estimated 25 min a run with
# two runs on the machine's two cores), so that docs/results/learners.md draws its validation curves beside
# theirs. 3 seeds each on the mobile and the static network, a validation every 20 episodes as there. An
# estimated 1 h 20 min with 2 workers.
# benchmarks/learners.py runs it; to run it alone, or to resume it:
#   python -m marl_uav.sweep configs/sweeps/learners_n3_paper.yaml --out ~/sweeps/learners_n3_paper --workers 2
base: ../multi_uav_static.yaml
episodes: 110
grid:
  config: [../multi_uav_static.yaml, ../multi_uav.yaml]
  train.eval_every: [20]
  seed: [1, 2, 3]
evaluate:
  episodes: 30
  checkpoints: [latest, best]
