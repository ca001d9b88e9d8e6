# rl-zoo hyper-parameters, keyed by env id. Used by `python -m train.agents.sb3` and by
# `python -m rl_zoo3.train --algo td3 --env <id> --gym-packages hv_envs -conf train/hyperparams/td3.yml
#  --env-kwargs observation:"'full'" include_last_action:True reference_rate:True output_rates:True`
# (see env_kwargs.yml). 8 batched envs per step and one gradient step per 4 env steps keep the
# off-policy learners at several hundred env-steps/s on 2 cores; gamma 0.995 (a 10 s horizon
# against the prefilter's 10-30 s). The first-generation zoo agents record their own configs.
HypersonicSensorFault-v0:
  n_timesteps: 300000
  policy: MlpPolicy
  n_envs: 8
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_wrapper:
    - train.agents.training_env.TrainingDistribution:
        target: sensor
        episode_s: 60.0
  learning_rate: 3.0e-4
  buffer_size: 300000
  batch_size: 256
  learning_starts: 10000
  gamma: 0.995
  tau: 0.005
  train_freq: 1
  gradient_steps: 2
  noise_type: normal
  noise_std: 0.1
  policy_kwargs: "dict(net_arch=[128, 128])"
HypersonicActuatorFault-v0:
  n_timesteps: 300000
  policy: MlpPolicy
  n_envs: 8
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_wrapper:
    - train.agents.training_env.TrainingDistribution:
        target: actuator
        episode_s: 60.0
  learning_rate: 3.0e-4
  buffer_size: 300000
  batch_size: 256
  learning_starts: 10000
  gamma: 0.995
  tau: 0.005
  train_freq: 1
  gradient_steps: 2
  noise_type: normal
  noise_std: 0.1
  policy_kwargs: "dict(net_arch=[128, 128])"
FlexibleHypersonicSensorFault-v0:
  n_timesteps: 300000
  policy: MlpPolicy
  n_envs: 8
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_wrapper:
    - train.agents.training_env.TrainingDistribution:
        target: sensor
        episode_s: 100.0
  learning_rate: 3.0e-4
  buffer_size: 300000
  batch_size: 256
  learning_starts: 10000
  gamma: 0.995
  tau: 0.005
  train_freq: 1
  gradient_steps: 2
  noise_type: normal
  noise_std: 0.1
  policy_kwargs: "dict(net_arch=[128, 128])"
FlexibleHypersonicActuatorFault-v0:
  n_timesteps: 300000
  policy: MlpPolicy
  n_envs: 8
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_wrapper:
    - train.agents.training_env.TrainingDistribution:
        target: actuator
        episode_s: 100.0
  learning_rate: 3.0e-4
  buffer_size: 300000
  batch_size: 256
  learning_starts: 10000
  gamma: 0.995
  tau: 0.005
  train_freq: 1
  gradient_steps: 2
  noise_type: normal
  noise_std: 0.1
  policy_kwargs: "dict(net_arch=[128, 128])"
