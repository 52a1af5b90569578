# Issue 15's learner search, round 10: algo.fit_slots on the tuned preset (configs/learners/tuned.yaml), on
# both N = 1 envs, seed 0, 300 episodes. Every trial so far plateaued at -1.2 to -1.7 % against the best
# line on the validation episodes, flying straight at the target at 12.3 m/s. fit_slots flies each leg at
# the least speed that arrives on the same slot as the commanded one, stopping 0.5 m inside the D_dc disc:
# the slot-fitted flight of benchmarks/discounted_lines.py, +0.9 % against the best line at 13 m/s and, on
# the critic's weights (w_ec x 0.6), the best of 12-14 m/s in discounted return at every gamma from 0.9 to
# 0.99 (docs/learner-search.md, round 10). The search reads eval.csv (validation) only. Resume with:
#   python -m marl_uav.sweep configs/sweeps/learner_search_r10.yaml --out ~/sweeps/learner_search_r10 --workers 2
base: ../paper_static_tuned.yaml
episodes: 300
grid:
  config: [../paper_static_tuned.yaml, ../paper_tuned.yaml]
  algo.fit_slots: [true]
