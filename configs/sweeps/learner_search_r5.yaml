# Issue 15's learner search, round 5, on top of configs/learners/search_base.yaml, seed 0, 300 episodes
# (about 28 min with two trainers on the machine's two cores). Round 4's rejected moves came from headings
# far off the target's bearing near the area's edge (at the top edge, 345 m from the target, the final
# policy of round 3 flew 60-80 deg off the bearing for 30 slots running: ~/explore/rejects.py). The
# heading limit lets the actor fly at most 30 deg off its target's bearing: the straight line lies inside,
# the wide detours that leave the area do not. The second trial adds the learning-rate decay over the
# run's ~160k learning steps (300 episodes of ~560 steps, less the warm-up). The search reads eval.csv
# (validation) only, not the evaluation.json every sweep writes at its end. Resume with the same command:
#   python -m marl_uav.sweep configs/sweeps/learner_search_r5.yaml --out ~/sweeps/learner_search_r5 --workers 2
base: ../paper_static_search.yaml
episodes: 300
trials:
  - {algo.weight_factors: [1.0, 1.0, 0.6, 1.0], algo.stop_at_target: true, algo.heading_limit_deg: 30}
  - {algo.weight_factors: [1.0, 1.0, 0.6, 1.0], algo.stop_at_target: true, algo.heading_limit_deg: 30, algo.lr_decay_steps: 160000}
