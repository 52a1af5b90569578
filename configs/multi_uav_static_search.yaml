# multi_uav_static.yaml learned with the changes every trial of issue 15's learner search shares
# (configs/learners/search_base.yaml).
extends: [multi_uav_static.yaml, learners/search_base.yaml]
