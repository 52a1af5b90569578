# paper_static.yaml learned by issue 18's preference-conditioned learner: issue 15's tuned learner
# (configs/learners/tuned.yaml) with algo.preference: sampled, one run for every weight of the simplex of the
# three objectives (docs/learning.md, "Preference-conditioned learning"). Three times the episodes of one
# fixed-weight run (the issue's budget), and the learning-rate decay stretched with them.
extends: [paper_static.yaml, learners/tuned.yaml]
algo:
  preference: sampled
  preference_concentration: 1.0    # uniform on the simplex
  lr_decay_steps: 480000           # 3 x the fixed-weight run's 160000, over 3 x its episodes
train:
  episodes: 900
