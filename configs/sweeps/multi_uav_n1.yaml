# Issue 17's main table at N = 1 over clustered devices: issue 15's N = 1 preset (configs/paper_tuned.yaml:
# MODDPG, the tuned learner, 300 episodes, about 15 min a run with two on the machine's two cores) with the
# devices around hotspots. The N = 1 uniform cell is learners_n1.yaml's paper_tuned trials (the same env, seeds
# and evaluation episodes), recorded in benchmarks/results/learners_n1/. 5 seeds: about 40 min with 2 workers.
# benchmarks/multi_uav.py runs it; to run it alone, or to resume it:
#   python -m marl_uav.sweep configs/sweeps/multi_uav_n1.yaml --out ~/sweeps/multi_uav_n1 --workers 2
base: ../paper_tuned.yaml
grid:
  device_layout: [clustered]
  seed: [1, 2, 3, 4, 5]
evaluate:
  episodes: 30
  checkpoints: [latest]
  keep_checkpoints: [latest]   # best.pt is not evaluated: not kept (a full replay is 541 MB at N = 4, 1.7 GB at N = 8)
