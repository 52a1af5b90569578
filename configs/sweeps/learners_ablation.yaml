# Issue 15, point 5: the tuned learner (configs/learners/tuned.yaml) on paper_static.yaml with each of
# its changes undone (back to the paper learner's value), 3 seeds each; the preset itself is
# configs/sweeps/learners_n1.yaml's paper_static_tuned trials (seeds 1-5, of which this uses the same
# first three). About 15 min a trial with two on the machine's two cores: the 30 trials take about 4 h
# with 2 workers. benchmarks/learners.py runs it; to run it alone, or to resume it:
#   python -m marl_uav.sweep configs/sweeps/learners_ablation.yaml --out ~/sweeps/learners_ablation --workers 2
base: ../paper_static_tuned.yaml
trials:
  # undone: the longer discount (the paper's gamma 0.9)
  - {algo.gamma: 0.9, seed: 1}
  - {algo.gamma: 0.9, seed: 2}
  - {algo.gamma: 0.9, seed: 3}
  # undone: the target frame (and its heading limit): the paper's tanh yaw
  - {moves.frame: world, moves.heading_limit_deg: 180, algo.yaw_encoding: angle, seed: 1}
  - {moves.frame: world, moves.heading_limit_deg: 180, algo.yaw_encoding: angle, seed: 2}
  - {moves.frame: world, moves.heading_limit_deg: 180, algo.yaw_encoding: angle, seed: 3}
  # undone: the heading limit (0: straight at the target), the actor's own heading again
  - {moves.heading_limit_deg: 180, seed: 1}
  - {moves.heading_limit_deg: 180, seed: 2}
  - {moves.heading_limit_deg: 180, seed: 3}
  # undone: the reward scale
  - {algo.reward_scale: 1.0, seed: 1}
  - {algo.reward_scale: 1.0, seed: 2}
  - {algo.reward_scale: 1.0, seed: 3}
  # undone: the larger replay: the paper's 8000 transitions, learning once full
  - {algo.buffer_size: 8000, algo.learning_starts: 0, seed: 1}
  - {algo.buffer_size: 8000, algo.learning_starts: 0, seed: 2}
  - {algo.buffer_size: 8000, algo.learning_starts: 0, seed: 3}
  # undone: the weight factors
  - {algo.weight_factors: [], seed: 1}
  - {algo.weight_factors: [], seed: 2}
  - {algo.weight_factors: [], seed: 3}
  # undone: the slot fit, back to stop_at_target's cap at the target (the preset before round 10)
  - {moves.fit_slots: false, moves.stop_at_target: true, seed: 1}
  - {moves.fit_slots: false, moves.stop_at_target: true, seed: 2}
  - {moves.fit_slots: false, moves.stop_at_target: true, seed: 3}
  # undone: every speed cap (neither the slot fit nor stop_at_target)
  - {moves.fit_slots: false, seed: 1}
  - {moves.fit_slots: false, seed: 2}
  - {moves.fit_slots: false, seed: 3}
  # undone: stay_in_area
  - {moves.stay_in_area: false, seed: 1}
  - {moves.stay_in_area: false, seed: 2}
  - {moves.stay_in_area: false, seed: 3}
  # undone: the learning-rate decay
  - {algo.lr_decay_steps: 0, seed: 1}
  - {algo.lr_decay_steps: 0, seed: 2}
  - {algo.lr_decay_steps: 0, seed: 3}
evaluate:
  episodes: 30
  checkpoints: [latest, best]
