"""Gymnasium environments of hv-ftc-bench."""

from hv_envs.envs.hypersonic import Envelope, HypersonicEnv, RewardWeights

__all__ = ["Envelope", "HypersonicEnv", "RewardWeights"]
