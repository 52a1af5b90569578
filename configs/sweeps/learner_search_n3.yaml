# Issue 15's learner search at N = 3 (configs/multi_uav_static.yaml with configs/learners/search_base.yaml),
# seed 0: does MADDPG learn at N > 1, with separate or shared parameters, and do independent MODDPG
# learners (each UAV its own actor and critic on its own observation) do better? Each trial gets
# about 30 min of one core: one episode costs MADDPG with separate parameters about 15 s there,
# with shared parameters about 5 s (one actor and critic, one update a step), independent MODDPG
# about 10 s. Trials are compared on the trainer's validation episodes (eval.csv), never on the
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
