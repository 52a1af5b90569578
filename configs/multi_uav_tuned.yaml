# multi_uav.yaml learned with issue 15's tuned learner for N > 1 (configs/learners/tuned_multi.yaml): MADDPG by
# default, or independent MODDPG learners with --set train.algo=moddpg.
extends: [multi_uav.yaml, learners/tuned_multi.yaml]
