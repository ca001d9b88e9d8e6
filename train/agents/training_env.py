"""Fair training distributions: faults over the design bounds, commands over a documented range.

Agents train on what the reliable controllers are designed for — seed 001's actuator factors in
[0.6, 1] and sensor factors in [0.4, 1], seed 000's sensor gain on h and V drawn in [0.4, 0.6]
— plus fault-free episodes; never on the held-out scenarios (bias, drift, frozen, stuck,
range limit, mid-flight onset, combined). Commands are one step at t = 0 with
``dh ~ U[-1000, 1000] ft`` and ``dV ~ U[-100, 100] ft/s`` through seed 001's prefilter
(zeta = 0.9, wn = 0.1 rad/s), drawn by the env's own command stream.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from hv_envs.faults import FaultSpec
from hv_envs.tasks import Command

__all__ = ["TRAINING_COMMAND", "TRAINING_FAULTS", "TrainingDistribution", "TrainingSampler"]

TRAINING_COMMAND = Command(
    times_s=(0.0,),
    h_ft=(0.0,),
    V_ftps=(0.0,),
    zeta=0.9,
    omega_n=0.1,
    h_range_ft=(-1000.0, 1000.0),
    V_range_ftps=(-100.0, 100.0),
)

#: Fault sets drawn uniformly per episode, by the env id's fault target.
TRAINING_FAULTS: dict[str, list[list[FaultSpec]]] = {
    "sensor": [
        [],
        [FaultSpec("sensor", "all", "gain", bounds=(0.4, 1.0))],
        [FaultSpec("sensor", "h", "gain", bounds=(0.4, 0.6)), FaultSpec("sensor", "V", "gain", bounds=(0.4, 0.6))],
    ],
    "actuator": [
        [],
        [FaultSpec("actuator", "all", "gain", bounds=(0.6, 1.0))],
    ],
}


class TrainingSampler:
    """Draws one training episode's reset options: a fault set of the target and a random command.

    An ``episode_sampler`` for :class:`~hv_envs.envs.HypersonicEnv` and the batched
    :class:`~hv_envs.envs.vector.HypersonicVectorEnv`: each (auto)reset calls it with a generator
    seeded from the vehicle's own ``np_random``, so training is reproducible and every vehicle of
    a batch draws its own fault set. The fault factors and command levels are then drawn by the
    env's own streams.

    Parameters
    ----------
    target : {"sensor", "actuator"}
        Which fault family to train on.
    episode_s : float
        Training episode length, s.
    """

    def __init__(self, target: str, episode_s: float = 60.0) -> None:
        if target not in TRAINING_FAULTS:
            raise ValueError(f"target={target!r} is not allowed; allowed: {sorted(TRAINING_FAULTS)}")
        self.target = target
        self.choices = TRAINING_FAULTS[target]
        self.episode_s = float(episode_s)

    def __call__(self, rng: np.random.Generator) -> dict[str, Any]:
        faults = self.choices[int(rng.integers(len(self.choices)))]
        return {"faults": faults, "command": TRAINING_COMMAND, "episode_s": self.episode_s}

    def __repr__(self) -> str:
        return f"TrainingSampler(target={self.target!r}, episode_s={self.episode_s})"


class TrainingDistribution(gym.Wrapper):
    """The :class:`TrainingSampler` on a single env, for rl-zoo3's ``env_wrapper`` hook.

    It sets the env's ``episode_sampler``, so a single env, a ``DummyVecEnv`` of them and the
    batched vector env draw the same training distribution by the same rule.

    Parameters
    ----------
    env : gymnasium.Env
        A hv_envs env.
    target : {"sensor", "actuator"}
        Which fault family to train on.
    episode_s : float
        Training episode length, s.
    """

    def __init__(self, env: gym.Env, target: str, episode_s: float = 60.0) -> None:
        super().__init__(env)
        self.sampler = TrainingSampler(target, episode_s)
        env.unwrapped.episode_sampler = self.sampler
