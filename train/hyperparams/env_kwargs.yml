# gym.make kwargs of the RL recipes (rl-zoo takes them as --env-kwargs, not from its yml).
# Agents measure every state, see their last input, the prefilter's rates (the feedforward the LQR
# effectively uses) and the measured outputs' rates; the reward is the env's default ("tracking").
# The zoo agents of the first generation record their own kwargs in their config.json.
HypersonicSensorFault-v0:
  observation: full
  include_last_action: true
  reference_rate: true
  output_rates: true
HypersonicActuatorFault-v0:
  observation: full
  include_last_action: true
  reference_rate: true
  output_rates: true
FlexibleHypersonicSensorFault-v0:
  observation: full
  include_last_action: true
  reference_rate: true
  output_rates: true
FlexibleHypersonicActuatorFault-v0:
  observation: full
  include_last_action: true
  reference_rate: true
  output_rates: true
