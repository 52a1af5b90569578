# Issue 15, point 3: at N = 3 (configs/multi_uav.yaml, mobile devices, and its static variant), MADDPG with
# separate parameters (each UAV its own actor and centralised critic) and independent MODDPG learners (each
# UAV its own actor and critic on its own observation), both with the tuned learner for N > 1
# (configs/learners/tuned_multi.yaml: 80 episodes, the actor's learning rate 1e-4), 5 seeds each, the final
# policies' team return on the 30 evaluation episodes. Separate parameters, not shared: in the screen
# (configs/sweeps/learner_search_n3_tuned.yaml, seed 0, validation episodes) separate MADDPG validated at
# -992415 to -996946 (-1.2 % against the best line, -981310, at the end) over 80 episodes and shared MADDPG at
# -994737 to -1016623 (-2.2 % at the end) over 250, in about the same wall-clock. MADDPG took 19-22 min a run
# and independent MODDPG, whose critics see one UAV's observation, 15.6 (seed 1; two trials on the machine's two
# cores): about 3 h with 2 workers. benchmarks/learners.py runs what has no record in benchmarks/results/; to
# run it alone, or to resume it:
#   python -m marl_uav.sweep configs/sweeps/learners_n3.yaml --out ~/sweeps/learners_n3 --workers 2
base: ../multi_uav_static_tuned.yaml
trials:
  - {train.algo: maddpg, config: ../multi_uav_static_tuned.yaml, seed: 1}
  - {train.algo: maddpg, config: ../multi_uav_static_tuned.yaml, seed: 2}
  - {train.algo: maddpg, config: ../multi_uav_static_tuned.yaml, seed: 3}
  - {train.algo: maddpg, config: ../multi_uav_static_tuned.yaml, seed: 4}
  - {train.algo: maddpg, config: ../multi_uav_static_tuned.yaml, seed: 5}
  - {train.algo: moddpg, config: ../multi_uav_static_tuned.yaml, seed: 1}
  - {train.algo: moddpg, config: ../multi_uav_static_tuned.yaml, seed: 2}
  - {train.algo: moddpg, config: ../multi_uav_static_tuned.yaml, seed: 3}
  - {train.algo: moddpg, config: ../multi_uav_static_tuned.yaml, seed: 4}
  - {train.algo: moddpg, config: ../multi_uav_static_tuned.yaml, seed: 5}
  - {train.algo: maddpg, config: ../multi_uav_tuned.yaml, seed: 1}
  - {train.algo: maddpg, config: ../multi_uav_tuned.yaml, seed: 2}
  - {train.algo: maddpg, config: ../multi_uav_tuned.yaml, seed: 3}
  - {train.algo: maddpg, config: ../multi_uav_tuned.yaml, seed: 4}
  - {train.algo: maddpg, config: ../multi_uav_tuned.yaml, seed: 5}
  - {train.algo: moddpg, config: ../multi_uav_tuned.yaml, seed: 1}
  - {train.algo: moddpg, config: ../multi_uav_tuned.yaml, seed: 2}
  - {train.algo: moddpg, config: ../multi_uav_tuned.yaml, seed: 3}
  - {train.algo: moddpg, config: ../multi_uav_tuned.yaml, seed: 4}
  - {train.algo: moddpg, config: ../multi_uav_tuned.yaml, seed: 5}
evaluate:
  episodes: 30
  checkpoints: [latest, best]
