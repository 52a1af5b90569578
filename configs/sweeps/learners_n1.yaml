# Issue 15, point 2: the tuned learner (configs/learners/tuned.yaml) on the paper's static and mobile
# settings, w = [100, 100, 5, 1], 5 seeds each, its final policy on the 30 evaluation episodes. About
# 15 min a trial with two trials on the machine's two cores: the 10 trials take about 80 min with
# 2 workers. benchmarks/learners.py runs it and writes docs/results/learners.md; to run it alone, or to
# resume it, with the same command:
#   python -m marl_uav.sweep configs/sweeps/learners_n1.yaml --out ~/sweeps/learners_n1 --workers 2
base: ../paper_static_tuned.yaml
grid:
  config: [../paper_static_tuned.yaml, ../paper_tuned.yaml]
  seed: [1, 2, 3, 4, 5]          # the search trained seed 0: the measurement uses seeds it never saw
evaluate:
  episodes: 30
  checkpoints: [latest, best]
