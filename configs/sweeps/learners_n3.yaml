# Issue 15, point 3: at N = 3 (configs/multi_uav.yaml, mobile devices, and its static variant), MADDPG with
# shared parameters and independent MODDPG learners (each UAV its own actor and critic on its own
# observation), both with the tuned learner (configs/learners/tuned.yaml), 5 seeds each, the final
# policies' team return on the 30 evaluation episodes. Episodes are set so that a trial fits 30 min
# with two trials on the machine's two cores: shared MADDPG made 5-7 s an episode and independent
# MODDPG 16-26 s in the search (one update of one actor and critic a step against three), so 250 and 100
# episodes, each with the learning-rate decay over its own run (episodes x 600 steps, less the warm-up).
# About 4 h with 2 workers. benchmarks/learners.py runs it; to run it alone, or to resume it:
#   python -m marl_uav.sweep configs/sweeps/learners_n3.yaml --out ~/sweeps/learners_n3 --workers 2
base: ../multi_uav_static_tuned.yaml
trials:
  - {train.algo: maddpg, algo.share_parameters: true, train.episodes: 250, algo.lr_decay_steps: 145000, config: ../multi_uav_static_tuned.yaml, seed: 1}
  - {train.algo: maddpg, algo.share_parameters: true, train.episodes: 250, algo.lr_decay_steps: 145000, config: ../multi_uav_static_tuned.yaml, seed: 2}
  - {train.algo: maddpg, algo.share_parameters: true, train.episodes: 250, algo.lr_decay_steps: 145000, config: ../multi_uav_static_tuned.yaml, seed: 3}
  - {train.algo: maddpg, algo.share_parameters: true, train.episodes: 250, algo.lr_decay_steps: 145000, config: ../multi_uav_static_tuned.yaml, seed: 4}
  - {train.algo: maddpg, algo.share_parameters: true, train.episodes: 250, algo.lr_decay_steps: 145000, config: ../multi_uav_static_tuned.yaml, seed: 5}
  - {train.algo: moddpg, train.episodes: 100, train.eval_every: 20, algo.lr_decay_steps: 55000, config: ../multi_uav_static_tuned.yaml, seed: 1}
  - {train.algo: moddpg, train.episodes: 100, train.eval_every: 20, algo.lr_decay_steps: 55000, config: ../multi_uav_static_tuned.yaml, seed: 2}
  - {train.algo: moddpg, train.episodes: 100, train.eval_every: 20, algo.lr_decay_steps: 55000, config: ../multi_uav_static_tuned.yaml, seed: 3}
  - {train.algo: moddpg, train.episodes: 100, train.eval_every: 20, algo.lr_decay_steps: 55000, config: ../multi_uav_static_tuned.yaml, seed: 4}
  - {train.algo: moddpg, train.episodes: 100, train.eval_every: 20, algo.lr_decay_steps: 55000, config: ../multi_uav_static_tuned.yaml, seed: 5}
  - {train.algo: maddpg, algo.share_parameters: true, train.episodes: 250, algo.lr_decay_steps: 145000, config: ../multi_uav_tuned.yaml, seed: 1}
  - {train.algo: maddpg, algo.share_parameters: true, train.episodes: 250, algo.lr_decay_steps: 145000, config: ../multi_uav_tuned.yaml, seed: 2}
  - {train.algo: maddpg, algo.share_parameters: true, train.episodes: 250, algo.lr_decay_steps: 145000, config: ../multi_uav_tuned.yaml, seed: 3}
  - {train.algo: maddpg, algo.share_parameters: true, train.episodes: 250, algo.lr_decay_steps: 145000, config: ../multi_uav_tuned.yaml, seed: 4}
  - {train.algo: maddpg, algo.share_parameters: true, train.episodes: 250, algo.lr_decay_steps: 145000, config: ../multi_uav_tuned.yaml, seed: 5}
  - {train.algo: moddpg, train.episodes: 100, train.eval_every: 20, algo.lr_decay_steps: 55000, config: ../multi_uav_tuned.yaml, seed: 1}
  - {train.algo: moddpg, train.episodes: 100, train.eval_every: 20, algo.lr_decay_steps: 55000, config: ../multi_uav_tuned.yaml, seed: 2}
  - {train.algo: moddpg, train.episodes: 100, train.eval_every: 20, algo.lr_decay_steps: 55000, config: ../multi_uav_tuned.yaml, seed: 3}
  - {train.algo: moddpg, train.episodes: 100, train.eval_every: 20, algo.lr_decay_steps: 55000, config: ../multi_uav_tuned.yaml, seed: 4}
  - {train.algo: moddpg, train.episodes: 100, train.eval_every: 20, algo.lr_decay_steps: 55000, config: ../multi_uav_tuned.yaml, seed: 5}
evaluate:
  episodes: 30
  checkpoints: [latest, best]
