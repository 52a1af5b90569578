# paper_static.yaml learned with issue 15's tuned learner (configs/learners/tuned.yaml).
extends: [paper_static.yaml, learners/tuned.yaml]
