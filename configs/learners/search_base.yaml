# Issue 15's learner search: the changes that every trial of configs/sweeps/learner_search.yaml
# shares (trial B2 of docs/learner-search.md: validated at -387k after 200 episodes on
# paper_static.yaml, the paper learner at -404k). Only algo and train: it sits on an env config,
# `extends: [paper_static.yaml, learners/search_base.yaml]`.
algo:
  yaw_encoding: target     # the learner's yaw is measured from its target's bearing
  reward_scale: 0.001      # the critic learns Q of about -6.5 instead of -6500
  buffer_size: 100000      # 170 episodes of experience instead of 13
  learning_starts: 5000
