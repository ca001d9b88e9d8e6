"""The batched task core: configuration, episodes, faults as per-row tables, one compiled step.

The single env (:class:`hv_envs.envs.HypersonicEnv`) is the one-row view of :class:`BatchCore`
and the vector env (:class:`hv_envs.envs.vector.HypersonicVectorEnv`) its autoreset shell.
"""

from hv_envs.core.batch import BatchCore
from hv_envs.core.config import OBS_LIMIT, Departure, Envelope, ObservationLayout, RewardTerm, RewardWeights, TaskConfig
from hv_envs.core.episode import RESET_OPTIONS, EpisodePlan, EpisodeSampler, resolve_scenario

__all__ = [
    "OBS_LIMIT",
    "RESET_OPTIONS",
    "BatchCore",
    "Departure",
    "Envelope",
    "EpisodePlan",
    "EpisodeSampler",
    "ObservationLayout",
    "RewardTerm",
    "RewardWeights",
    "TaskConfig",
    "resolve_scenario",
]
