# rl-zoo hyper-parameters, keyed by env id. Used by `python -m train.sb3` and by
# `python -m rl_zoo3.train --algo sac --env <id> --gym-packages hv_envs -conf train/hyperparams/sac.yml
#  --env-kwargs observation:"'full'" include_last_action:True` (see env_kwargs.yml).
HypersonicSensorFault-v0:
  n_timesteps: 150000
  policy: MlpPolicy
  n_envs: 1
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_wrapper:
    - train.training_env.TrainingDistribution:
        target: sensor
        episode_s: 60.0
  learning_rate: 3.0e-4
  buffer_size: 200000
  batch_size: 256
  learning_starts: 2000
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  use_sde: true
  policy_kwargs: "dict(log_std_init=-3.0, net_arch=[128, 128])"
HypersonicActuatorFault-v0:
  n_timesteps: 150000
  policy: MlpPolicy
  n_envs: 1
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_wrapper:
    - train.training_env.TrainingDistribution:
        target: actuator
        episode_s: 60.0
  learning_rate: 3.0e-4
  buffer_size: 200000
  batch_size: 256
  learning_starts: 2000
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  use_sde: true
  policy_kwargs: "dict(log_std_init=-3.0, net_arch=[128, 128])"
FlexibleHypersonicSensorFault-v0:
  n_timesteps: 150000
  policy: MlpPolicy
  n_envs: 1
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_wrapper:
    - train.training_env.TrainingDistribution:
        target: sensor
        episode_s: 100.0  # the nominal climb lasts 100 s; 60 s episodes left late departures untrained
  learning_rate: 3.0e-4
  buffer_size: 200000
  batch_size: 256
  learning_starts: 2000
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  use_sde: true
  policy_kwargs: "dict(log_std_init=-3.0, net_arch=[128, 128])"
FlexibleHypersonicActuatorFault-v0:
  n_timesteps: 150000
  policy: MlpPolicy
  n_envs: 1
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_wrapper:
    - train.training_env.TrainingDistribution:
        target: actuator
        episode_s: 60.0
  learning_rate: 3.0e-4
  buffer_size: 200000
  batch_size: 256
  learning_starts: 2000
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  use_sde: true
  policy_kwargs: "dict(log_std_init=-3.0, net_arch=[128, 128])"
