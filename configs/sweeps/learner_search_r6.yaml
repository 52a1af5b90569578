# Issue 15's learner search, round 6, on top of configs/learners/search_base.yaml, seed 0, 300 episodes.
# Round 5's 30-deg heading limit did not end the rejected moves (30.6 an episode at 100 episodes without
# the learning-rate decay, 3.6 with it): a UAV at the edge whose target lies along it still turns out of the
# area, and a rejected move leaves its observation all but unchanged. stay_in_area caps each speed at the
# area's edge along the heading, so that no move is rejected at all. The first trial keeps the heading
# limit, the second drops it: does the limit still buy anything once no move can leave? Both decay the
# learning rates over the run (round 5's better trial). The search reads eval.csv (validation) only, not
# the evaluation.json every sweep writes at its end. Resume with the same command:
#   python -m marl_uav.sweep configs/sweeps/learner_search_r6.yaml --out ~/sweeps/learner_search_r6 --workers 2
base: ../paper_static_search.yaml
episodes: 300
trials:
  - {algo.weight_factors: [1.0, 1.0, 0.6, 1.0], algo.stop_at_target: true, algo.stay_in_area: true, algo.heading_limit_deg: 30, algo.lr_decay_steps: 160000}
  - {algo.weight_factors: [1.0, 1.0, 0.6, 1.0], algo.stop_at_target: true, algo.stay_in_area: true, algo.lr_decay_steps: 160000}
