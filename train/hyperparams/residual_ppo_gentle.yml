# Ablation of the residual recipe (train.agents.campaign's ablation_residual_gentle_*): a third of the
# authority, a third of the learning rate and 4x the envs per update (16,384 steps), against the
# drift of the mean action that the default recipe's noisy updates cause (see its validation curve).
HypersonicSensorFault-v0:
  n_timesteps: 1000000
  policy: MlpPolicy
  n_envs: 64
  normalize: true
  env_wrapper:
    - train.agents.training_env.TrainingDistribution:
        target: sensor
        episode_s: 60.0
  residual:
    ref_bound: 0.3
    input_bound: 0.1
    critic_warmup_steps: 100000
  n_steps: 256
  batch_size: 1024
  gamma: 0.995
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: 3.0e-5
  clip_range: 0.1
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.5, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
HypersonicActuatorFault-v0:
  n_timesteps: 1000000
  policy: MlpPolicy
  n_envs: 64
  normalize: true
  env_wrapper:
    - train.agents.training_env.TrainingDistribution:
        target: actuator
        episode_s: 60.0
  residual:
    ref_bound: 0.3
    input_bound: 0.1
    critic_warmup_steps: 100000
  n_steps: 256
  batch_size: 1024
  gamma: 0.995
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: 3.0e-5
  clip_range: 0.1
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.5, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
FlexibleHypersonicSensorFault-v0:
  n_timesteps: 1000000
  policy: MlpPolicy
  n_envs: 64
  normalize: true
  env_wrapper:
    - train.agents.training_env.TrainingDistribution:
        target: sensor
        episode_s: 100.0
  residual:
    ref_bound: 0.3
    input_bound: 0.1
    critic_warmup_steps: 100000
  n_steps: 256
  batch_size: 1024
  gamma: 0.995
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: 3.0e-5
  clip_range: 0.1
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.5, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
FlexibleHypersonicActuatorFault-v0:
  n_timesteps: 1000000
  policy: MlpPolicy
  n_envs: 64
  normalize: true
  env_wrapper:
    - train.agents.training_env.TrainingDistribution:
        target: actuator
        episode_s: 100.0
  residual:
    ref_bound: 0.3
    input_bound: 0.1
    critic_warmup_steps: 100000
  n_steps: 256
  batch_size: 1024
  gamma: 0.995
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: 3.0e-5
  clip_range: 0.1
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.5, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
