# Issue 49: the device-choosing learner (marl_uav.algos.choice_ppo) on the main table's env (multi_uav.yaml: the
# paper's mobile network; each cell of benchmarks/association.py sets num_uavs and device_layout) with association
# learned and the data objective. Train one run with
#   python -m marl_uav.experiment.choice_train configs/association.yaml runs/association --set env.num_uavs=4
# docs/learning.md says what each setting is; the values were chosen on the validation seeds (20000+).
extends: multi_uav.yaml
env:
  association: learned
  objective: data
  candidates_k: 100         # a UAV chooses among all 100 devices (16 or fewer never leave a hotspot of the clustered map)
choices:
  speeds_mps: [14.0, 18.0, 20.0]
algo:
  hidden: 64
  lr: 1.0e-3
  gamma_per_s: 0.99
  gae_lambda: 0.95
  episodes_per_update: 8
  epochs: 4
  minibatch: 256
  clip: 0.2
  entropy_coef: 0.01
  value_coef: 0.5
  max_grad_norm: 0.5
  reward_scale: 0.1
  greedy_prior: 20.0        # the policy starts near the data-greedy planner (validation: 1049 Mbit at once at N = 1)
train:
  minutes: 20.0
  eval_every: 20
  eval_episodes: 5
