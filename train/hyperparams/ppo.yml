# rl-zoo hyper-parameters, keyed by env id. Used by `python -m train.sb3` and by
# `python -m rl_zoo3.train --algo ppo --env <id> --gym-packages hv_envs -conf train/hyperparams/ppo.yml
#  --env-kwargs observation:"'full'" include_last_action:True` (see env_kwargs.yml).
HypersonicSensorFault-v0:
  n_timesteps: 1500000
  policy: MlpPolicy
  n_envs: 8
  normalize: true
  env_wrapper:
    - train.training_env.TrainingDistribution:
        target: sensor
        episode_s: 60.0
  n_steps: 512
  batch_size: 256
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
HypersonicActuatorFault-v0:
  n_timesteps: 1500000
  policy: MlpPolicy
  n_envs: 8
  normalize: true
  env_wrapper:
    - train.training_env.TrainingDistribution:
        target: actuator
        episode_s: 60.0
  n_steps: 512
  batch_size: 256
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
FlexibleHypersonicSensorFault-v0:
  n_timesteps: 1500000
  policy: MlpPolicy
  n_envs: 8
  normalize: true
  env_wrapper:
    - train.training_env.TrainingDistribution:
        target: sensor
        episode_s: 60.0
  n_steps: 512
  batch_size: 256
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
FlexibleHypersonicActuatorFault-v0:
  n_timesteps: 1500000
  policy: MlpPolicy
  n_envs: 8
  normalize: true
  env_wrapper:
    - train.training_env.TrainingDistribution:
        target: actuator
        episode_s: 60.0
  n_steps: 512
  batch_size: 256
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
