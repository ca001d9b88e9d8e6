"""stable-baselines3 ``VecEnv`` adapter for the batched :class:`~hv_envs.envs.vector.HypersonicVectorEnv`.

SB3 resets finished sub-envs in the same step and puts the final observation in
``info["terminal_observation"]``; the adapter does that with the vector env's ``reset_rows``.
Seeding: ``seed(s)`` seeds sub-env ``i`` with ``s + i`` at the next reset, as SB3's
``DummyVecEnv`` does.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from hv_envs.envs.vector import HypersonicVectorEnv

__all__ = ["HypersonicSB3VecEnv", "make_sb3_vec_env"]


class HypersonicSB3VecEnv(VecEnv):
    """SB3 view of a :class:`HypersonicVectorEnv`."""

    def __init__(self, venv: HypersonicVectorEnv) -> None:
        self.venv = venv
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self._seed: int | None = None
        self._actions: np.ndarray | None = None
        self._episode_returns = np.zeros(venv.num_envs)
        self._episode_lengths = np.zeros(venv.num_envs, dtype=int)

    def reset(self) -> np.ndarray:
        obs, _ = self.venv.reset(seed=self._seed)
        self._seed = None
        self._episode_returns[:] = 0.0
        self._episode_lengths[:] = 0
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=np.float32).reshape(self.num_envs, -1)

    def step_wait(self):
        obs, rewards, terminated, truncated, info = self.venv.step(self._actions)
        dones = terminated | truncated
        self._episode_returns += rewards
        self._episode_lengths += 1
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        done_rows = np.flatnonzero(dones)
        if done_rows.size:
            for i in done_rows:
                infos[i] = {
                    "terminal_observation": obs[i].copy(),
                    "TimeLimit.truncated": bool(truncated[i] and not terminated[i]),
                    "episode": {"r": float(self._episode_returns[i]), "l": int(self._episode_lengths[i])},
                    "termination": info["termination"][i],
                }
            obs = self.venv.reset_rows(done_rows)
            self._episode_returns[done_rows] = 0.0
            self._episode_lengths[done_rows] = 0
        return obs, rewards.astype(np.float32), dones, infos

    def seed(self, seed: int | None = None):
        self._seed = seed
        return [None if seed is None else seed + i for i in range(self.num_envs)]

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        """An attribute of the vector env; every vehicle shares its configuration."""
        return [getattr(self.venv, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        """Set an attribute of the vector env (shared by every vehicle, so only for all indices)."""
        if len(list(self._get_indices(indices))) != self.num_envs:
            raise ValueError(f"the vehicles share one configuration: set_attr({attr_name!r}) needs every index")
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        """Call a method of the vector env once per index (the vehicles share it)."""
        method = getattr(self.venv, method_name)
        return [method(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]


def make_sb3_vec_env(env_id: str, num_envs: int, **kwargs: Any) -> HypersonicSB3VecEnv:
    """``gym.make_vec(env_id, num_envs, vectorization_mode="vector_entry_point")`` as an SB3 VecEnv."""
    venv = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs)
    return HypersonicSB3VecEnv(venv)
