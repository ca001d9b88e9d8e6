# Residual agents on lqr_integral (python -m train.agents.sb3 --algo ppo --residual), keyed by env id.
# rl-zoo3 cannot build the residual's base law (train.agents.residual.ResidualVecEnv needs the env's
# linearization), so this file is for train.agents.sb3 only. `residual` sets the law's authority (shift
# of the integrator's input in scaled units, residual input in action units) and the steps during
# which the actor is held at zero while the critic learns (train.agents.residual.CriticWarmup).
HypersonicSensorFault-v0:
  n_timesteps: 1000000
  policy: MlpPolicy
  n_envs: 16
  normalize: true
  env_wrapper:
    - train.agents.training_env.TrainingDistribution:
        target: sensor
        episode_s: 60.0
  residual:
    ref_bound: 1.0
    input_bound: 0.2
    critic_warmup_steps: 100000
  n_steps: 256
  batch_size: 1024
  gamma: 0.995
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: 1.0e-4
  clip_range: 0.1
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.5, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
HypersonicActuatorFault-v0:
  n_timesteps: 1000000
  policy: MlpPolicy
  n_envs: 16
  normalize: true
  env_wrapper:
    - train.agents.training_env.TrainingDistribution:
        target: actuator
        episode_s: 60.0
  residual:
    ref_bound: 1.0
    input_bound: 0.2
    critic_warmup_steps: 100000
  n_steps: 256
  batch_size: 1024
  gamma: 0.995
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: 1.0e-4
  clip_range: 0.1
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.5, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
FlexibleHypersonicSensorFault-v0:
  n_timesteps: 1000000
  policy: MlpPolicy
  n_envs: 16
  normalize: true
  env_wrapper:
    - train.agents.training_env.TrainingDistribution:
        target: sensor
        episode_s: 100.0
  residual:
    ref_bound: 1.0
    input_bound: 0.2
    critic_warmup_steps: 100000
  n_steps: 256
  batch_size: 1024
  gamma: 0.995
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: 1.0e-4
  clip_range: 0.1
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.5, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
FlexibleHypersonicActuatorFault-v0:
  n_timesteps: 1000000
  policy: MlpPolicy
  n_envs: 16
  normalize: true
  env_wrapper:
    - train.agents.training_env.TrainingDistribution:
        target: actuator
        episode_s: 100.0
  residual:
    ref_bound: 1.0
    input_bound: 0.2
    critic_warmup_steps: 100000
  n_steps: 256
  batch_size: 1024
  gamma: 0.995
  gae_lambda: 0.95
  n_epochs: 10
  learning_rate: 1.0e-4
  clip_range: 0.1
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.5, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
