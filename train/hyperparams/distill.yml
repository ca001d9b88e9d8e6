# A recurrent residual on lqr_integral for the sensor ids (python -m train.agents.distill), keyed by env id:
# sb3-contrib RecurrentPPO's MlpLstmPolicy, taught by DAgger to shift the LQR integrators' input by the
# dead-reckoning innovation that it must infer from the observation history (train.agents.distill). `residual`:
# the law's authority; innovation_steps false: the agent sees no redundancy's residual, only the
# raw observations (chosen on validation, seed 0 rigid: 0.142 vs 0.167 with the residual's last step).
# `distill`: DAgger iterations, the actor LSTM's initial forget-gate bias (open_forget_gates), env
# steps per row per iteration (one training episode), truncated-BPTT chunk (steps), sequences per
# gradient step, Adam steps per iteration on the aggregated data, Adam's first step (then linearly
# down to a tenth at the last iteration).
# policy_kwargs build the agent's network; gamma is VecNormalize's (the saved statistics carry it).
HypersonicSensorFault-v0:
  n_envs: 256
  env_wrapper:
    - train.agents.training_env.TrainingDistribution:
        target: sensor
        episode_s: 60.0
  residual:
    ref_bound: 1.0
    input_bound: 0.2
    innovation_steps: false
  distill:
    iterations: 12
    forget_bias: 9.0
    rollout_steps: 1200
    chunk: 100
    batch_sequences: 48
    gradient_steps: 600
    learning_rate: 1.0e-3
  gamma: 0.995
  policy_kwargs: "dict(log_std_init=-3.0, lstm_hidden_size=64, net_arch=dict(pi=[64], vf=[64]))"
FlexibleHypersonicSensorFault-v0:
  n_envs: 256
  env_wrapper:
    - train.agents.training_env.TrainingDistribution:
        target: sensor
        episode_s: 100.0
  residual:
    ref_bound: 1.0
    input_bound: 0.2
    innovation_steps: false
  distill:
    iterations: 12
    forget_bias: 9.0
    rollout_steps: 2000
    chunk: 100
    batch_sequences: 48
    gradient_steps: 600
    learning_rate: 1.0e-3
  gamma: 0.995
  policy_kwargs: "dict(log_std_init=-3.0, lstm_hidden_size=64, net_arch=dict(pi=[64], vf=[64]))"
