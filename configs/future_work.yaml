# The thesis' future work in one env (docs/model.md, "The thesis' future work as options"): four UAVs in
# 3-D that choose their devices and their uplink channels, over clustered devices, on Yu et al.'s static
# setting. Try:  python -m marl_uav.evaluate --baseline assign --config configs/future_work.yaml
#               python -m marl_uav.train --config configs/future_work.yaml
extends: paper_static.yaml
env:
  num_uavs: 4
  flight: 3d
  association: learned
  candidates_k: 8
  num_channels: 2
  channel_choice: learned
  interference: co_channel
  device_layout: clustered
  hover_release: exact
