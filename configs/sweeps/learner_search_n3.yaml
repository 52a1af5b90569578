# Issue 15's learner search at N = 3 (configs/multi_uav_static.yaml with configs/learners/search_base.yaml),
# seed 0: does MADDPG learn at N > 1, with separate or shared parameters, and do independent MODDPG
# learners (each UAV its own actor and critic on its own observation) do better? Each trial gets
# episodes in proportion to their cost: 3-episode runs learning from step 300, on a machine running
# two other trainers, took 23 s an episode for MADDPG with separate parameters, 8 s with shared
# parameters (one actor and critic, one update a step) and 15 s for independent MODDPG. Trials are
# compared on the trainer's validation episodes (eval.csv), never on the
# evaluation seeds. Resume with the same command:
#   python -m marl_uav.sweep configs/sweeps/learner_search_n3.yaml --out ~/sweeps/learner_search_n3 --workers 2
base: ../multi_uav_static_search.yaml
trials:
  - {train.algo: maddpg, algo.share_parameters: true, train.episodes: 330, train.eval_every: 30}
  - {train.algo: moddpg, train.episodes: 180, train.eval_every: 20}
  - {train.algo: maddpg, train.episodes: 120, train.eval_every: 20}
evaluate:
  episodes: 30
  checkpoints: [latest, best]
