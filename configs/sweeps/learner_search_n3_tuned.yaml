# Issue 15's N = 3 screen with the tuned preset (configs/multi_uav_static_tuned.yaml), seed 0: which MADDPG,
# shared or separate parameters, goes into configs/sweeps/learners_n3.yaml beside independent MODDPG? Each
# trial gets the episodes that fit 30 min with two trials on the machine's two cores, by the search's
# per-episode costs (shared MADDPG 5-7 s, separate MADDPG about 23 s and independent MODDPG 16-26 s on a
# busier machine), and the learning-rate decay over its own run (episodes x 600 steps, less the warm-up).
# Compared on the trainer's validation episodes (eval.csv) against wall-clock, never on the evaluation
# seeds. Resume with the same command:
#   python -m marl_uav.sweep configs/sweeps/learner_search_n3_tuned.yaml --out ~/sweeps/learner_search_n3_tuned --workers 2
base: ../multi_uav_static_tuned.yaml
trials:
  - {train.algo: maddpg, algo.share_parameters: true, train.episodes: 250, algo.lr_decay_steps: 145000, algo.actor_lr: 0.001, train.eval_every: 50}
  - {train.algo: maddpg, train.episodes: 80, train.eval_every: 20, algo.lr_decay_steps: 43000, algo.actor_lr: 0.001}
  - {train.algo: moddpg, train.episodes: 100, train.eval_every: 20, algo.lr_decay_steps: 55000, algo.actor_lr: 0.001}
evaluate:
  episodes: 30
  checkpoints: [latest, best]
