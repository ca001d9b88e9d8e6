# rl-zoo hyper-parameters, keyed by env id. Used by `python -m train.sb3` and by
# `python -m rl_zoo3.train --algo td3 --env <id> --gym-packages hv_envs -conf train/hyperparams/td3.yml
#  --env-kwargs observation:"'full'" include_last_action:True` (see env_kwargs.yml).
HypersonicSensorFault-v0:
  n_timesteps: 100000
  policy: MlpPolicy
  n_envs: 1
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_wrapper:
    - train.training_env.TrainingDistribution:
        target: sensor
        episode_s: 60.0
  learning_rate: 1.0e-3
  buffer_size: 200000
  batch_size: 256
  learning_starts: 2000
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.05
  policy_kwargs: "dict(net_arch=[128, 128])"
HypersonicActuatorFault-v0:
  n_timesteps: 100000
  policy: MlpPolicy
  n_envs: 1
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_wrapper:
    - train.training_env.TrainingDistribution:
        target: actuator
        episode_s: 60.0
  learning_rate: 1.0e-3
  buffer_size: 200000
  batch_size: 256
  learning_starts: 2000
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.05
  policy_kwargs: "dict(net_arch=[128, 128])"
FlexibleHypersonicSensorFault-v0:
  n_timesteps: 100000
  policy: MlpPolicy
  n_envs: 1
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_wrapper:
    - train.training_env.TrainingDistribution:
        target: sensor
        episode_s: 60.0
  learning_rate: 1.0e-3
  buffer_size: 200000
  batch_size: 256
  learning_starts: 2000
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.05
  policy_kwargs: "dict(net_arch=[128, 128])"
FlexibleHypersonicActuatorFault-v0:
  n_timesteps: 100000
  policy: MlpPolicy
  n_envs: 1
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_wrapper:
    - train.training_env.TrainingDistribution:
        target: actuator
        episode_s: 60.0
  learning_rate: 1.0e-3
  buffer_size: 200000
  batch_size: 256
  learning_starts: 2000
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.05
  policy_kwargs: "dict(net_arch=[128, 128])"
