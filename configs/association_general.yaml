# Issue 49, point 5: one choice policy for every N. configs/association.yaml's learner, trained once on a mix of
# N (each rollout's episodes spread over 1, 2, 4 and 8 UAVs, num_uavs below only names the run's validation
# env), then evaluated unchanged at N = 1, 2, 4, 8, 16 and at J = 300 devices (benchmarks/association.py).
extends: association.yaml
env:
  num_uavs: 4
train:
  train_uavs: [1, 2, 4, 8]
