"""RL agents: SB3 and ARS training, residual laws, distillation, validation-based selection, loading."""
