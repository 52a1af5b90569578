# Three UAVs over the paper's network (SPEC section 3). Targets are exclusive and each UAV gets
# its own reward vector. Knobs for N > 1 experiments: team_reward, arrival_check ('segment'
# catches a fast UAV passing through a target's disc), interference ('co_channel'),
# safety_distance_m and aux_collision_coef.
extends: paper.yaml
env:
  num_uavs: 3
