# gym.make kwargs of the zoo agents (rl-zoo takes them as --env-kwargs, not from its yml).
# RL agents measure every state and see their last action.
HypersonicSensorFault-v0:
  observation: full
  include_last_action: true
HypersonicActuatorFault-v0:
  observation: full
  include_last_action: true
FlexibleHypersonicSensorFault-v0:
  observation: full
  include_last_action: true
FlexibleHypersonicActuatorFault-v0:
  observation: full
  include_last_action: true
