# paper.yaml learned with issue 15's tuned learner (configs/learners/tuned.yaml).
extends: [paper.yaml, learners/tuned.yaml]
