# Issue 15's learner search, round 1: one lever at a time on top of
# configs/learners/search_base.yaml, seed 0, 400 episodes (about 30 min a trial on one core). The
# base itself is trial B2 of docs/learner-search.md (python -m marl_uav.train --config
# configs/paper_static_search.yaml --episodes 400). Trials are compared on the trainer's validation
# episodes (seeds 20000+, eval.csv), never on the evaluation seeds; docs/learner-search.md logs
# them. B2 flies straight at its targets but at about 11 m/s (127 W), where the best line flies at
# 13: gamma and n_step are the levers on how far ahead the critic sees arriving sooner. Resume with
# the same command:
#   python -m marl_uav.sweep configs/sweeps/learner_search.yaml --out ~/sweeps/learner_search --workers 2
base: ../paper_static_search.yaml
episodes: 400
trials:
  - {algo.gamma: 0.99}
  - {algo.n_step: 3}
  - {algo.gamma: 0.95}
  - {algo.layer_norm: true}
  - {algo.twin_critics: true, algo.target_noise: 0.2, algo.policy_delay: 2}
  - {algo.yaw_encoding: vector}
evaluate:
  episodes: 30
  checkpoints: [latest, best]
