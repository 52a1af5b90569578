# Issue 17's main table for N > 1: issue 15's best learner for N > 1 (configs/multi_uav_tuned.yaml: MADDPG with
# separate parameters, the tuned learner for N > 1, 80 episodes, on the paper's mobile network) with 2, 4 and
# 8 UAVs over uniform and clustered devices; N = 1 is multi_uav_n1.yaml. 5 seeds each, the final policies' team
# metrics on the 30 evaluation episodes; benchmarks/multi_uav.py plays the heuristics of every cell. The seed is
# the outer axis, so that a sweep cut short has every cell at its first seeds. Measured on seed 1, two trials on
# the machine's two cores: 15-16 min a trial at N = 2, 35-36 at N = 4, and at N = 8 60 of 80 episodes in 81 min
# (31 of them beside a report), so about 110 min (the estimate from 600 timed learning steps was 65). The 30
# trials: about 13.5 h with 2 workers (162 min a seed).
# benchmarks/multi_uav.py runs it; to run it alone, or to resume it:
#   python -m marl_uav.sweep configs/sweeps/multi_uav_main.yaml --out ~/sweeps/multi_uav_main --workers 2
base: ../multi_uav_tuned.yaml
grid:
  seed: [1, 2, 3, 4, 5]
  num_uavs: [2, 4, 8]
  device_layout: [uniform, clustered]
evaluate:
  episodes: 30
  checkpoints: [latest]
  keep_checkpoints: [latest]   # best.pt is not evaluated: not kept (a full replay is 541 MB at N = 4, 1.7 GB at N = 8)
