# Three UAVs over the paper's network with stationary devices: configs/multi_uav.yaml as
# paper_static.yaml is paper.yaml (issue 15's N > 1 learners are measured on both).
extends: multi_uav.yaml
env:
  mobile_devices: 0
