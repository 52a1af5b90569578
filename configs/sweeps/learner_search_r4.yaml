# Issue 15's learner search, round 4, on top of configs/learners/search_base.yaml, seed 0, 350 episodes.
# Round 3's learner with w_ec x 0.6 (gamma 0.95) flew faster (131-132 W against B2's 127) but its
# validations swung between -387k and -427k, and its final policy made 45 rejected moves an
# episode: a policy that flies faster overshoots targets near the area's edge, and a deterministic
# policy repeats a rejected move until N_f changes its action. stop_at_target caps each speed at the
# target's distance (as the straight line does), so no move overshoots; lr_decay_steps brings the
# learning rates down to a tenth over the run's ~190k learning steps (350 episodes of ~560 steps,
# less the warm-up), so that the final policy stops drifting. Resume with the same command:
#   python -m marl_uav.sweep configs/sweeps/learner_search_r4.yaml --out ~/sweeps/learner_search_r4 --workers 2
base: ../paper_static_search.yaml
episodes: 350
trials:
  - {algo.weight_factors: [1.0, 1.0, 0.6, 1.0], algo.stop_at_target: true}
  - {algo.weight_factors: [1.0, 1.0, 0.6, 1.0], algo.stop_at_target: true, algo.lr_decay_steps: 190000}
evaluate:
  episodes: 30
  checkpoints: [latest, best]
