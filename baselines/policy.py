"""The policy protocol shared by classical controllers and RL agents, and env adapters.

Every controller implements stable-baselines3's signature::

    predict(observation, state=None, episode_start=None, deterministic=True) -> (action, state)

so one evaluator runs them all. Classical controllers keep their internal state (observer,
reference model, integrators) per environment index and reset it where ``episode_start`` is
true (and on the first call).
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["ActionMapper", "ClassicalPolicy", "ObservationReader", "Policy"]


@runtime_checkable
class Policy(Protocol):
    """What the evaluator needs: SB3's ``predict``."""

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]: ...


class ObservationReader:
    """Read physical quantities out of an env's scaled observation, by entry name.

    Parameters
    ----------
    env : gymnasium.Env
        The env (wrapped or not) whose observations will be read.
    """

    def __init__(self, env: Any) -> None:
        base = env.unwrapped
        self.names = tuple(base.observation_names)
        self.scales = base.observation_scales
        self.state_names = base.vehicle.state_names
        self._index = {name: i for i, name in enumerate(self.names)}

    def has(self, name: str) -> bool:
        """Whether the observation contains entry ``name``."""
        return name in self._index

    def read(self, observation: np.ndarray, names: tuple[str, ...]) -> np.ndarray:
        """Physical values (deviations from trim) of the named entries, shape ``(..., len(names))``."""
        missing = [n for n in names if n not in self._index]
        if missing:
            raise ValueError(f"observation has no entries {missing}; it has {self.names}")
        idx = [self._index[n] for n in names]
        return np.asarray(observation, dtype=float)[..., idx] * self.scales[idx]

    def measured(self, observation: np.ndarray, channels: tuple[str, ...]) -> np.ndarray:
        """Measured deviations of the named state channels (``"h"``, ``"V"``, ...)."""
        return self.read(observation, tuple(f"meas_{c}" for c in channels))

    def reference(self, observation: np.ndarray) -> np.ndarray:
        """Reference deviation ``[dh_ref ft, dV_ref ft/s]``."""
        return self.read(observation, ("ref_h", "ref_V"))


class ActionMapper:
    """Physical input deviations ``[dPhi, d delta_e rad]`` to the env's normalized action.

    Uses the env's own scaling, then clips to [-1, 1] exactly as the env does.
    """

    def __init__(self, env: Any) -> None:
        self.half_range = np.asarray(env.unwrapped.action_half_range, dtype=float)

    def __call__(self, du: np.ndarray) -> np.ndarray:
        return np.clip(np.asarray(du) / self.half_range, -1.0, 1.0).astype(np.float32)


class ClassicalPolicy:
    """Base class for stateful classical controllers with SB3's ``predict``.

    Subclasses implement :meth:`_initial_state` (shape of the per-env state) and
    :meth:`_act(observation, state) -> (du, new_state)`` on one env's observation.
    """

    #: Env kwargs this controller needs (the evaluator applies them), e.g. full observation.
    required_env_kwargs: dict[str, Any] = {}
    name: str = "classical"

    def __init__(self) -> None:
        self._states: list[Any] = []

    def _initial_state(self) -> Any:
        raise NotImplementedError

    def _act(self, observation: np.ndarray, state: Any) -> tuple[np.ndarray, Any]:
        raise NotImplementedError

    def reset(self) -> None:
        """Forget every env's internal state."""
        self._states = []

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation, dtype=float)
        single = obs.ndim == 1
        batch = obs[None] if single else obs
        n = batch.shape[0]
        starts = np.zeros(n, dtype=bool) if episode_start is None else np.atleast_1d(episode_start).astype(bool)
        if len(self._states) != n:
            self._states = [self._initial_state() for _ in range(n)]
            starts = np.ones(n, dtype=bool)
        actions = []
        for i in range(n):
            if starts[i]:
                self._states[i] = self._initial_state()
            action, self._states[i] = self._act(batch[i], self._states[i])
            actions.append(action)
        out = np.stack(actions).astype(np.float32)
        return (out[0] if single else out), None
