# The paper's MODDPG (Algorithm 1) on Yu et al.'s static setting, five seeds; its report is the
# multi-seed row of docs/results/paper-static-5seeds.md (seed 0). About 90 min a trial on one core: 5 trials take about 4 h
# with 2 workers. Rerun the same command to resume:
#   python -m marl_uav.sweep configs/sweeps/paper_static_5seeds.yaml --out ~/sweeps/paper_static_5seeds --workers 2
base: ../paper_static.yaml
episodes: 1600
grid:
  seed: [0, 1, 2, 3, 4]
evaluate:
  episodes: 30
  checkpoints: [latest, best]
