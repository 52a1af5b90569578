# Issue 15's learner search, round 2, on top of configs/learners/search_base.yaml, seed 0, 350 episodes
# (under 30 min a trial on one core of this machine, shared with a second trial).
# Round 1 (learner_search.yaml) left every trial between -387k and -400k on the validation
# episodes, the best line at -381k. Its policies fly at about 12 m/s, and their critics put the
# best speed there too (docs/learner-search.md, "the discount"): among straight lines, the
# discounted return of every gamma up to 0.97 peaks at 12 m/s, at 0.99 between 12 and 13, while the
# undiscounted episode return peaks at 13. Round 2 tries a longer horizon that still learns
# (gamma 0.99 with 5-step targets) and a critic that tracks its target faster (tau 0.005).
# Resume with the same command:
#   python -m marl_uav.sweep configs/sweeps/learner_search_r2.yaml --out ~/sweeps/learner_search_r2 --workers 2
base: ../paper_static_search.yaml
episodes: 350
trials:
  - {algo.gamma: 0.99, algo.n_step: 5}
  - {algo.tau: 0.005}
  - {algo.gamma: 0.99, algo.n_step: 5, algo.tau: 0.005}
evaluate:
  episodes: 30
  checkpoints: [latest, best]
