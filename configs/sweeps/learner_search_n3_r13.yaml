# Issue 15's learner search, round 13, at N = 3 (multi_uav_static_tuned.yaml, seed 0; the search reads
# eval.csv, the validation returns, only). The first five seeds of learners_n3.yaml (separate MADDPG, 80
# episodes) validated at +1.1, -0.2, +0.5, -0.4, +0.7 % against the best line (-981310 at 13.5 m/s), but a
# straight line at 13.5 m/s with the slot fit (benchmarks/slot_choices.py --lines configs/multi_uav_static.yaml)
# validates at -965575, +1.6 %: the learners give back most of what the slot fit is worth. On the 20 validation
# episodes their commands take another slot count than that line's on 59-61 % of the steps far from the target
# (33-41 % fewer slots, 19-27 % more; benchmarks/slot_choices.py RUN_DIR...), and picking among nearby slot
# counts by the critic's Q instead of the actor's command does not help (--critic-choice, N = 1, seed 0: -0.8 %
# static, +0.3 % mobile): the critic does not rank slot counts well enough. Levers on that, each in 30 min a run:
#   - the baseline again at seed 0 (the screen ran it with the older preset);
#   - exploration noise floor 0.05 instead of 0.1, so the late replay is nearer the policy's commands;
#   - n_step 3: the saved slot reaches the critic's target sooner;
#   - independent MODDPG for 160 episodes: a step costs it half of MADDPG's (11.6 min for 80 episodes
#     against 15-20 in learners_n3), so the same budget buys twice the experience.
# It took 60 min with 2 workers, beside other work (docs/learner-search.md). Resume with:
#   python -m marl_uav.sweep configs/sweeps/learner_search_n3_r13.yaml --out ~/sweeps/learner_search_n3_r13 --workers 2
base: ../multi_uav_static_tuned.yaml
trials:
  - {train.algo: maddpg, train.episodes: 80, train.eval_every: 20, algo.lr_decay_steps: 43000, algo.actor_lr: 0.001}
  - {train.algo: moddpg, train.episodes: 160, train.eval_every: 20, algo.lr_decay_steps: 91000, algo.actor_lr: 0.001}
  - {train.algo: maddpg, train.episodes: 80, train.eval_every: 20, algo.lr_decay_steps: 43000, algo.noise_floor: 0.05, algo.actor_lr: 0.001}
  - {train.algo: maddpg, train.episodes: 80, train.eval_every: 20, algo.lr_decay_steps: 43000, algo.n_step: 3, algo.actor_lr: 0.001}
evaluate:
  episodes: 30
  checkpoints: [latest]
