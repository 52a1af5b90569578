# Issue 15's tuned learner: MODDPG (N = 1) and MADDPG / independent MODDPG (N > 1) with the changes its
# search chose on validation episodes (docs/results/learner-search.md), each undone in
# configs/sweeps/learners_ablation.yaml. Only moves, algo and train: it sits on an env config,
# `extends: [paper_static.yaml, learners/tuned.yaml]` (configs/*_tuned.yaml). The paper learner stays the
# default; its values are those of Algorithm 1.
moves:                               # what an action means: the env's moves wrapper (marl_uav.envs.wrappers)
  frame: target                      # the yaw is measured from the target's bearing
  heading_limit_deg: 0               # straight at the target: the action is the speed alone
  fit_slots: true                    # each leg at the least speed that arrives on the same slot, inside the D_dc disc
  stay_in_area: true                 # no move leaves the area, so none is rejected
algo:
  gamma: 0.95                        # the critic sees further: 13 m/s is then 0.25 % above 12.5 in its return
  yaw_encoding: vector               # the actor's yaw as (cos, sin) (at heading_limit_deg 0 it has none)
  reward_scale: 0.001                # the critic learns Q of about -6.5 instead of -6500
  buffer_size: 100000                # 170 episodes of experience instead of 13
  learning_starts: 5000
  weight_factors: [1.0, 1.0, 0.6, 1.0]  # w_ec x 0.6 for the critic: gamma 0.9's optimum moves to 12.5-13 m/s
  lr_decay_steps: 160000             # the learning rates fall to a tenth over the run's ~165k learning steps
train:
  episodes: 300                      # about 15 min with two runs on the machine's two cores
