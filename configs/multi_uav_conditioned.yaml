# multi_uav.yaml (N = 3) learned by issue 18's preference-conditioned MADDPG: issue 15's tuned learner for N > 1
# (configs/learners/tuned_multi.yaml) with algo.preference: sampled, one run for every weight of the simplex of the
# three objectives, the team's preference shared by its UAVs (docs/learning.md, "Preference-conditioned
# learning"). Three times the episodes of one fixed-weight run, and the learning-rate decay stretched with them.
extends: [multi_uav.yaml, learners/tuned_multi.yaml]
algo:
  preference: sampled
  preference_concentration: 1.0    # uniform on the simplex
  lr_decay_steps: 129000           # 3 x the fixed-weight run's 43000, over 3 x its episodes
train:
  episodes: 240
