# rl-zoo hyper-parameters, keyed by env id. Used by `python -m train.agents.sb3` and by
# `python -m rl_zoo3.train --algo ppo --env <id> --gym-packages hv_envs -conf train/hyperparams/ppo.yml
#  --env-kwargs observation:"'full'" include_last_action:True reference_rate:True output_rates:True`
#  (see env_kwargs.yml). gamma 0.995: a 10 s horizon against the prefilter's 10-30 s time constants.
# Rollouts of 16 x 256 = 4096 steps in 4 minibatches of 1024 (10 epochs): the batched-env recipe
# (many envs, few large minibatches) that keeps a 2-core machine above 10,000 env-steps/s end to end
# (benchmarks/training_throughput.py). The zoo agents trained with 8 x 512 and minibatches of 256
# (each run records its own config.json).
HypersonicSensorFault-v0:
  n_timesteps: 1000000
  policy: MlpPolicy
  n_envs: 16
  normalize: true
  env_wrapper:
    - train.agents.training_env.TrainingDistribution:
        target: sensor
        episode_s: 60.0
  n_steps: 256
  batch_size: 1024
  gamma: 0.995
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
HypersonicActuatorFault-v0:
  n_timesteps: 1000000
  policy: MlpPolicy
  n_envs: 16
  normalize: true
  env_wrapper:
    - train.agents.training_env.TrainingDistribution:
        target: actuator
        episode_s: 60.0
  n_steps: 256
  batch_size: 1024
  gamma: 0.995
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
FlexibleHypersonicSensorFault-v0:
  n_timesteps: 1000000
  policy: MlpPolicy
  n_envs: 16
  normalize: true
  env_wrapper:
    - train.agents.training_env.TrainingDistribution:
        target: sensor
        episode_s: 60.0
  n_steps: 256
  batch_size: 1024
  gamma: 0.995
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
FlexibleHypersonicActuatorFault-v0:
  n_timesteps: 1000000
  policy: MlpPolicy
  n_envs: 16
  normalize: true
  env_wrapper:
    - train.agents.training_env.TrainingDistribution:
        target: actuator
        episode_s: 60.0
  n_steps: 256
  batch_size: 1024
  gamma: 0.995
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
