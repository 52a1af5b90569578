# Issue 15's learner search, round 11: round 10's fit_slots learner on paper_static_tuned.yaml, seed 0, 300
# episodes, against its drift to slower flight. Round 10 validated at -380961 after 50 episodes (+0.06 %
# against the best line), flying 11.77 m/s, and at -387132 at the end (-1.6 %), flying 11.29 m/s and
# serving 2.1 devices fewer (benchmarks/against_line.py RUN); the slot-fitted flight's discounted return on the
# critic's weights is best at 13 m/s (docs/learner-search.md, round 10). Both trials move the critic's
# optimum faster: a smaller w_ec factor, or a longer discount. The search reads eval.csv (validation) only.
# Resume with:
#   python -m marl_uav.sweep configs/sweeps/learner_search_r11.yaml --out ~/sweeps/learner_search_r11 --workers 2
base: ../paper_static_tuned.yaml
episodes: 300
trials:
  - {algo.fit_slots: true, algo.weight_factors: [1.0, 1.0, 0.5, 1.0]}
  - {algo.fit_slots: true, algo.gamma: 0.97}
