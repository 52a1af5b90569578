# Issue 17's slices at N = 4 over clustered devices: the main cell (multi_uav_main.yaml's num_uavs=4,
# device_layout=clustered: priority association, orthogonal uplinks, MADDPG with separate parameters, 2-D) with one
# thing changed at a time, 3 seeds each (the issue's fewer seeds where a cell would not fit: with 5, issue 17's
# grid would have taken about 25 h of wall-clock on this machine, over its ~24 h; docs/results/multi-uav.md,
# Compute), the final policies' team metrics on the 30 evaluation episodes; benchmarks/multi_uav.py plays the
# heuristics of every cell. The seed is the outer axis, so that a sweep cut short has every slice at its first
# seeds; add seeds 4 and 5 as a block of seven more trials. About 36 min a trial, two at once
# (multi_uav_main.yaml's N = 4 trials took 35-36), the 21 trials about 6.5 h with 2 workers.
# benchmarks/multi_uav.py runs it; to run it alone, or to resume it:
#   python -m marl_uav.sweep configs/sweeps/multi_uav_slices.yaml --out ~/sweeps/multi_uav_slices --workers 2
#
# The slices, each tried with every seed in this order:
#   association: nearest
#   association: learned
#   interference: co_channel, num_channels: 1
#   interference: co_channel, num_channels: 4, channel_choice: learned
#   train.algo: moddpg
#   algo.share_parameters: true
#   flight: 3d
base: ../multi_uav_tuned.yaml
trials:
  # association: the team's nearest-neighbour tour (the nearest device not served this round) instead of the
  # highest upload priority
  - {num_uavs: 4, device_layout: clustered, association: nearest, seed: 1}
  # association: learned from the action's scores over the K = 8 nearest devices
  - {num_uavs: 4, device_layout: clustered, association: learned, seed: 1}
  # interference: one channel for the four UAVs, SINR over the concurrent uplinks
  - {num_uavs: 4, device_layout: clustered, interference: co_channel, num_channels: 1, seed: 1}
  # interference: a channel per UAV, each UAV choosing its own from the action's scores (with fixed channels, C = N
  # is the main cell: channel i mod C gives each UAV its own, the episodes are those of interference 'none')
  - {num_uavs: 4, device_layout: clustered, interference: co_channel, num_channels: 4, channel_choice: learned, seed: 1}
  # learner: independent MODDPG learners, each UAV its own actor and critic on its own observation
  - {num_uavs: 4, device_layout: clustered, train.algo: moddpg, seed: 1}
  # learner: MADDPG with one actor and critic for all UAVs, fed a one-hot id
  - {num_uavs: 4, device_layout: clustered, algo.share_parameters: true, seed: 1}
  # flight: 3-D, the action also sets a climb rate within [10, 100] m
  - {num_uavs: 4, device_layout: clustered, flight: 3d, seed: 1}
  - {num_uavs: 4, device_layout: clustered, association: nearest, seed: 2}
  - {num_uavs: 4, device_layout: clustered, association: learned, seed: 2}
  - {num_uavs: 4, device_layout: clustered, interference: co_channel, num_channels: 1, seed: 2}
  - {num_uavs: 4, device_layout: clustered, interference: co_channel, num_channels: 4, channel_choice: learned, seed: 2}
  - {num_uavs: 4, device_layout: clustered, train.algo: moddpg, seed: 2}
  - {num_uavs: 4, device_layout: clustered, algo.share_parameters: true, seed: 2}
  - {num_uavs: 4, device_layout: clustered, flight: 3d, seed: 2}
  - {num_uavs: 4, device_layout: clustered, association: nearest, seed: 3}
  - {num_uavs: 4, device_layout: clustered, association: learned, seed: 3}
  - {num_uavs: 4, device_layout: clustered, interference: co_channel, num_channels: 1, seed: 3}
  - {num_uavs: 4, device_layout: clustered, interference: co_channel, num_channels: 4, channel_choice: learned, seed: 3}
  - {num_uavs: 4, device_layout: clustered, train.algo: moddpg, seed: 3}
  - {num_uavs: 4, device_layout: clustered, algo.share_parameters: true, seed: 3}
  - {num_uavs: 4, device_layout: clustered, flight: 3d, seed: 3}
evaluate:
  episodes: 30
  checkpoints: [latest]
  keep_checkpoints: [latest]   # best.pt is not evaluated: not kept (a full replay is 541 MB at N = 4, 1.7 GB at N = 8)
