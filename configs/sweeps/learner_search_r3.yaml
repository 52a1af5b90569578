# Issue 15's learner search, round 3, on top of configs/learners/search_base.yaml, seed 0, 350 episodes.
# The discount table of docs/learner-search.md: with w = [100, 100, 5, 1] the discounted return of
# every gamma up to 0.99 peaks at 12 m/s, the episode return at 13. With w_ec = 3 in the weights the
# learner trains on (algo.weight_factors 0.6 on w_ec; evaluation keeps the objective's w), the discounted return
# peaks at 12.5-13 m/s for gamma 0.9 and at 13 for gamma 0.95. Resume with the same command:
#   python -m marl_uav.sweep configs/sweeps/learner_search_r3.yaml --out ~/sweeps/learner_search_r3 --workers 2
base: ../paper_static_search.yaml
episodes: 350
trials:
  - {algo.gamma: 0.95, algo.weight_factors: [1.0, 1.0, 0.6, 1.0]}
  - {algo.weight_factors: [1.0, 1.0, 0.6, 1.0]}
evaluate:
  episodes: 30
  checkpoints: [latest, best]
