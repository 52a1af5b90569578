# Issue 15, point 4 at N = 1: the paper's learner (MODDPG with Algorithm 1's hyperparameters, what
# paper_static.yaml and paper.yaml train by default) for the tuned learner's 300 episodes of
# learners_n1.yaml, so that docs/results/learners.md draws its validation curves beside the tuned one's on
# the same wall-clock axis. 3 seeds on the static and the mobile network, a validation every 50 episodes as
# there. The paper learner's full 1600 episodes (90 min a run) are docs/results/paper-static-5seeds.md (seed 0)'s
# (paper_static_5seeds.yaml). An estimated 20 min a run with two on the machine's two cores: 1 h with 2
# workers. benchmarks/learners.py runs it; to run it alone, or to resume it:
#   python -m marl_uav.sweep configs/sweeps/learners_n1_paper.yaml --out ~/sweeps/learners_n1_paper --workers 2
base: ../paper_static.yaml
episodes: 300
grid:
  config: [../paper_static.yaml, ../paper.yaml]
  seed: [1, 2, 3]
evaluate:
  episodes: 30
  checkpoints: [latest, best]
