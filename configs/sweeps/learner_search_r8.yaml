# Issue 15's learner search, round 8, on top of configs/learners/search_base.yaml, seed 0, 300 episodes.
# Round 7's 5-deg heading limit learned fastest of the search (-388652 after 50 episodes, -388511 after
# 100, no rejected move), but its actor sat on the limit: every heading 5 deg off the target's bearing,
# half of them each side (a tanh head driven to its bounds, bang-bang), which lengthens its path
# 0.4 %. With heading_limit_deg 0 the actor flies straight at its target and learns its speed alone,
# the straight line's shape with a learned speed. The second trial puts w_ec x 0.5 in place of 0.6, so
# that the discounted optimum moves up from 12.5-13 m/s (round 7's actor flew 12.6). The search reads
# eval.csv (validation) only. Resume with the same command:
#   python -m marl_uav.sweep configs/sweeps/learner_search_r8.yaml --out ~/sweeps/learner_search_r8 --workers 2
base: ../paper_static_search.yaml
episodes: 300
trials:
  - {algo.weight_factors: [1.0, 1.0, 0.6, 1.0], algo.stop_at_target: true, algo.stay_in_area: true, algo.heading_limit_deg: 0, algo.lr_decay_steps: 160000}
  - {algo.weight_factors: [1.0, 1.0, 0.5, 1.0], algo.stop_at_target: true, algo.stay_in_area: true, algo.heading_limit_deg: 0, algo.lr_decay_steps: 160000}
