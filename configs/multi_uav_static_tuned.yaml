# multi_uav_static.yaml learned with issue 15's tuned learner for N > 1 (configs/learners/tuned_multi.yaml): MADDPG
# by default, or independent MODDPG learners with --set train.algo=moddpg.
extends: [multi_uav_static.yaml, learners/tuned_multi.yaml]
