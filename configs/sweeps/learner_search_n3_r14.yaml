# Issue 15's learner search, round 14, at N = 3 (multi_uav_static_tuned.yaml, separate MADDPG, 80 episodes as
# in learners_n3.yaml; the search reads eval.csv, the validation returns, only). Round 13 left the learners
# giving back most of the +1.6 % that the slot fit is worth to a constant command: their speeds vary with the
# state where the best constant does not. Each lever below is measured alone against the baseline on training
# seeds 6 and 7, seeds that no other sweep trains on (round 13's seed 0 settled on a faster policy that no
# other seed showed, so one seed does not decide):
#   - n_step 3: the slot a leg saves reaches the critic's target sooner (round 13: seed 0 from -4.2 to -2.4 %);
#   - actor_lr 1e-4: the actor follows the critic's gradient ten times slower, so it is less the critic's noise;
#   - batch_size 256: each update averages four times the transitions (the same number of updates);
#   - layer_norm: every hidden layer of the actors and critics normalised.
# About 90 min with 2 workers. Resume with:
#   python -m marl_uav.sweep configs/sweeps/learner_search_n3_r14.yaml --out ~/sweeps/learner_search_n3_r14 --workers 2
base: ../multi_uav_static_tuned.yaml
trials:
  - {train.algo: maddpg, train.episodes: 80, train.eval_every: 20, algo.lr_decay_steps: 43000, algo.actor_lr: 0.001, seed: 6}
  - {train.algo: maddpg, train.episodes: 80, train.eval_every: 20, algo.lr_decay_steps: 43000, algo.actor_lr: 0.001, seed: 7}
  - {train.algo: maddpg, train.episodes: 80, train.eval_every: 20, algo.lr_decay_steps: 43000, algo.n_step: 3, algo.actor_lr: 0.001, seed: 6}
  - {train.algo: maddpg, train.episodes: 80, train.eval_every: 20, algo.lr_decay_steps: 43000, algo.n_step: 3, algo.actor_lr: 0.001, seed: 7}
  - {train.algo: maddpg, train.episodes: 80, train.eval_every: 20, algo.lr_decay_steps: 43000, algo.actor_lr: 0.0001, seed: 6}
  - {train.algo: maddpg, train.episodes: 80, train.eval_every: 20, algo.lr_decay_steps: 43000, algo.actor_lr: 0.0001, seed: 7}
  - {train.algo: maddpg, train.episodes: 80, train.eval_every: 20, algo.lr_decay_steps: 43000, algo.batch_size: 256, algo.actor_lr: 0.001, seed: 6}
  - {train.algo: maddpg, train.episodes: 80, train.eval_every: 20, algo.lr_decay_steps: 43000, algo.batch_size: 256, algo.actor_lr: 0.001, seed: 7}
  - {train.algo: maddpg, train.episodes: 80, train.eval_every: 20, algo.lr_decay_steps: 43000, algo.layer_norm: true, algo.actor_lr: 0.001, seed: 6}
  - {train.algo: maddpg, train.episodes: 80, train.eval_every: 20, algo.lr_decay_steps: 43000, algo.layer_norm: true, algo.actor_lr: 0.001, seed: 7}
evaluate:
  episodes: 30
  checkpoints: [latest]
