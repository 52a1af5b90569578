# Issue 15's learner search, round 7, on top of configs/learners/search_base.yaml, seed 0, 300 episodes.
# Round 6's learner with the 30-deg heading limit, stay_in_area and the learning-rate decay validated at
# -388k to -393k from 100 episodes on, no rejected move, its final policy -388467 (-1.9 % against the best
# line): stable, but at the plateau of every trial. Its final policy flies 12.0 m/s (p10 10.4, p90 13.9)
# with a mean heading error of 10.5 deg (median 8.0): a path 1-1.5 % longer than the line's, most of the
# gap (python ~/explore/flight.py RUN, on the validation episodes). Round 7 narrows the limit to 10 and
# 5 deg, so that the actor's heading can be no worse than that; stay_in_area is now the projection
# (commit 966af25). The search reads eval.csv (validation) only. Resume with the same command:
#   python -m marl_uav.sweep configs/sweeps/learner_search_r7.yaml --out ~/sweeps/learner_search_r7 --workers 2
base: ../paper_static_search.yaml
episodes: 300
trials:
  - {algo.weight_factors: [1.0, 1.0, 0.6, 1.0], algo.stop_at_target: true, algo.stay_in_area: true, algo.heading_limit_deg: 10, algo.lr_decay_steps: 160000}
  - {algo.weight_factors: [1.0, 1.0, 0.6, 1.0], algo.stop_at_target: true, algo.stay_in_area: true, algo.heading_limit_deg: 5, algo.lr_decay_steps: 160000}
