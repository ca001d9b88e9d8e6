# sb3-contrib RecurrentPPO (an LSTM policy that can infer a fault from the history of its
# observations), keyed by env id; `python -m train.agents.sb3 --algo recurrent_ppo` and rl-zoo3's
# `--algo ppo_lstm` with this file.
HypersonicSensorFault-v0:
  n_timesteps: 1000000
  policy: MlpLstmPolicy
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
  n_epochs: 5
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.0, lstm_hidden_size=64, net_arch=dict(pi=[64], vf=[64]))"
HypersonicActuatorFault-v0:
  n_timesteps: 1000000
  policy: MlpLstmPolicy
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
  n_epochs: 5
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.0, lstm_hidden_size=64, net_arch=dict(pi=[64], vf=[64]))"
FlexibleHypersonicSensorFault-v0:
  n_timesteps: 1000000
  policy: MlpLstmPolicy
  n_envs: 16
  normalize: true
  env_wrapper:
    - train.agents.training_env.TrainingDistribution:
        target: sensor
        episode_s: 100.0
  n_steps: 256
  batch_size: 1024
  gamma: 0.995
  gae_lambda: 0.95
  n_epochs: 5
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.0, lstm_hidden_size=64, net_arch=dict(pi=[64], vf=[64]))"
FlexibleHypersonicActuatorFault-v0:
  n_timesteps: 1000000
  policy: MlpLstmPolicy
  n_envs: 16
  normalize: true
  env_wrapper:
    - train.agents.training_env.TrainingDistribution:
        target: actuator
        episode_s: 100.0
  n_steps: 256
  batch_size: 1024
  gamma: 0.995
  gae_lambda: 0.95
  n_epochs: 5
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.0, lstm_hidden_size=64, net_arch=dict(pi=[64], vf=[64]))"
