# Issue 15's tuned learner for N > 1: configs/learners/tuned.yaml (chosen at N = 1) with what the N = 3 search
# changed on validation episodes (docs/results/learner-search.md, rounds 13-14). Only algo and train: it sits on an env
# config, `extends: [multi_uav.yaml, learners/tuned_multi.yaml]` (configs/multi_uav*_tuned.yaml). MADDPG with
# separate parameters by default; independent MODDPG learners with --set train.algo=moddpg.
extends: tuned.yaml
algo:
  actor_lr: 0.0001                   # round 14: +0.75 and +1.27 % against the line at 1e-4, +0.19 and +0.06 % at 1e-3
  lr_decay_steps: 43000              # the learning rates fall to a tenth over the run's ~43k learning steps
train:
  episodes: 80                       # 19-22 min for MADDPG with two runs on the machine's two cores
  eval_every: 20
