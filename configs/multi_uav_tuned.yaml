# multi_uav.yaml learned with issue 15's tuned learner (configs/learners/tuned.yaml): MADDPG by default, or
# independent MODDPG learners with --set train.algo=moddpg.
extends: [multi_uav.yaml, learners/tuned.yaml]
