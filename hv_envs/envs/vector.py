"""The batched vector env: N vehicles as the rows of one :class:`~hv_envs.core.BatchCore`.

``gym.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")`` builds it. It is an
autoreset shell: the task itself (faults, integration, scoring, observation) is the core's, the
same code the single env runs, so sub-env ``i`` seeded ``seed + i`` (Gymnasium's convention)
flies exactly what a single env seeded ``seed + i`` flies, through any autoreset of the other
rows. Finished sub-envs reset on the next ``step`` (Gymnasium's default next-step autoreset),
returning their reset observation with reward 0.

Per-vehicle episodes: ``reset(options=...)`` takes the single env's keys for every row, or
``{"rows": [options_0, ..., options_{N-1}]}`` (``None`` entries keep the default), for that
episode; an ``episode_sampler`` keyword draws every (auto)reset's options per row, which is how
the fault-randomized training distribution runs batched. ``infos`` carry the single env's keys
as ``(N, ...)`` arrays with Gymnasium's ``_key`` masks; ``info["faults"]`` is a dict of
``(N, F)`` arrays over each row's fault slots. Every array is a fresh copy, except the masks,
the fault labels and onsets (they change only at a reset) and ``termination``: those are
read-only, and shared until a reset or a departure replaces them (never rewrites them).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector.utils import batch_space

from hv_envs.core import OBS_LIMIT, BatchCore, TaskConfig, resolve_scenario
from hv_envs.core.config import check_keywords
from hv_envs.core.episode import check_options, check_sampler
from hv_envs.envs.task_view import TaskView, real_array

__all__ = ["HypersonicVectorEnv"]

_EPISODE_KWARGS = ("scenario", "faults", "command", "disturbance", "episode_s")


_NO_ROWS = np.empty(0, dtype=np.int64)


def _is_integer(value: Any) -> bool:
    """Whether ``value`` is a Python or numpy integer (not a bool)."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def _max_threads() -> int:
    try:
        import numba
    except ImportError:  # pragma: no cover - exercised only without numba
        return 1
    return numba.config.NUMBA_NUM_THREADS


_MASK_KEYS: dict[str, str] = {}  # "_" + key, built once per key: the infos repeat the same keys every step


def _with_masks(info: dict[str, Any], mask: np.ndarray) -> dict[str, Any]:
    """Gymnasium's vector-info form: every key gets the all-true ``_key`` mask (nested dicts too)."""
    out: dict[str, Any] = {}
    for key, value in info.items():
        out[key] = _with_masks(value, mask) if type(value) is dict else value
        mask_key = _MASK_KEYS.get(key)
        if mask_key is None:
            mask_key = _MASK_KEYS[key] = "_" + key
        out[mask_key] = mask
    return out


class HypersonicVectorEnv(TaskView, gym.vector.VectorEnv):
    """N vehicles stepped as arrays (the same keywords as :class:`~hv_envs.envs.HypersonicEnv`).

    Parameters
    ----------
    num_envs : int
        Number of vehicles.
    num_threads : int
        Threads of the compiled step (numba). 1 by default: a parallel region stalls when the
        cores are busy with anything else (a training's torch threads, other envs); on an idle
        machine the flexible vehicles gain from more (``benchmarks/vector_throughput.py``).
        Every thread count gives the same trajectories bit for bit.
    **kwargs
        Any :class:`~hv_envs.envs.HypersonicEnv` keyword (``render_mode`` excepted), ``episode_sampler``
        included.
    """

    metadata = {"autoreset_mode": gym.vector.AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, num_threads: int = 1, **kwargs: Any) -> None:
        if not (_is_integer(num_envs) and num_envs >= 1):
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        max_threads = _max_threads()
        if not (_is_integer(num_threads) and 1 <= num_threads <= max_threads):
            raise ValueError(f"num_threads must be an integer in [1, {max_threads}], got {num_threads!r}")
        if kwargs.pop("render_mode", None) is not None:
            raise ValueError("render_mode is not supported by the vector env; use the single env")
        self.num_envs = int(num_envs)
        self.num_threads = int(num_threads)
        episode = {k: kwargs.pop(k) for k in _EPISODE_KWARGS if k in kwargs}
        self.episode_sampler = check_sampler(kwargs.pop("episode_sampler", None))
        check_keywords(kwargs, ("num_envs", "num_threads", *_EPISODE_KWARGS, "episode_sampler"))
        self.task = TaskConfig.from_kwargs(**kwargs)
        self.core = BatchCore(self.task, self.num_envs, parallel=True)
        self._base = resolve_scenario(episode.pop("scenario", "nominal"), **_renamed(episode))
        self.core.plan(self._base)
        self.single_observation_space = spaces.Box(-OBS_LIMIT, OBS_LIMIT, (self.task.layout.size,), np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, (len(self.task.vehicle.input_names),), np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rngs = [np.random.default_rng() for _ in range(self.num_envs)]
        self._needs_reset = np.ones(self.num_envs, dtype=bool)
        self._every_row = np.ones(self.num_envs, dtype=bool)  # every info key is set for every row
        self._every_row.flags.writeable = False  # shared by every step's infos

    # ---------------------------------------------------------------------------- reset

    def _row_options(self, options: dict[str, Any] | None) -> list[dict[str, Any] | None]:
        if not options:
            return [None] * self.num_envs
        if not isinstance(options, dict):
            raise ValueError(f"options must be a dict, got {type(options).__name__}")
        if "rows" not in options:
            check_options(options)
            return [options] * self.num_envs
        if len(options) != 1:
            raise ValueError(f"options with 'rows' take no other keys, got {sorted(options)}")
        rows = options["rows"]
        if not isinstance(rows, (list, tuple)) or len(rows) != self.num_envs:
            raise ValueError(f"options['rows'] must be a list of {self.num_envs} option dicts or None")
        for i, row in enumerate(rows):
            if row is not None:
                check_options(row, f"options['rows'][{i}]")
        return [row or None for row in rows]

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        self._check_open()
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif _is_integer(seed):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            if not isinstance(seed, (list, tuple)) or len(seed) != self.num_envs:
                raise ValueError(f"seed must be None, an int or a list of {self.num_envs} seeds, got {seed!r}")
            seeds = list(seed)
        row_options = self._row_options(options)
        # the generator a single env seeded with s has (Gymnasium's seeding.np_random); kept only if the reset succeeds
        rngs = [rng if s is None else _seeded(s) for rng, s in zip(self._rngs, seeds, strict=True)]
        self.core.reset_rows(np.arange(self.num_envs), rngs, self._base, row_options, self.episode_sampler)
        self._rngs = rngs
        self._needs_reset[:] = False
        return self.core.obs.copy(), self._infos()

    def reset_rows(self, rows: np.ndarray | list[int] | list[bool]) -> np.ndarray:
        """Reset the vehicles in ``rows`` now (same-step autoreset, e.g. for SB3); return all observations.

        The reset vehicles continue their generators (as ``reset()`` without a seed does).

        Parameters
        ----------
        rows : array-like
            Distinct integer row indices in ``[0, num_envs - 1]``, or a boolean mask of shape
            ``(num_envs,)`` (its true entries' rows). Empty: nothing is reset.

        Returns
        -------
        ndarray, shape (num_envs, m), float32
            Every row's observation (a copy).
        """
        self._check_open()
        if not self.core.started:
            raise gym.error.ResetNeeded("Cannot call reset_rows() before calling reset()")
        indices = self._row_indices(rows)
        if indices.size:
            self._autoreset(indices)
        return self.core.obs.copy()

    def _row_indices(self, rows: Any) -> np.ndarray:
        """``rows`` as int64 indices (:meth:`reset_rows`), else ``ValueError``."""
        n = self.num_envs
        try:
            values = np.asarray(rows)
        except (TypeError, ValueError):  # ragged nesting
            values = None
        if values is not None and values.ndim == 1:
            if values.dtype == np.bool_ and values.size == n:
                return np.flatnonzero(values)
            if not values.size:
                return _NO_ROWS
            if values.dtype.kind in "iu" and values.min() >= 0 and values.max() < n:
                indices = values.astype(np.int64)
                if np.unique(indices).size == indices.size:
                    return indices
        raise ValueError(
            f"rows must be distinct integer indices in [0, {n - 1}] or a boolean mask of shape ({n},), got {rows!r}"
        )

    def _autoreset(self, rows: np.ndarray) -> None:
        rngs = [self._rngs[i] for i in rows]
        self.core.reset_rows(rows, rngs, self._base, [None] * len(rows), self.episode_sampler)
        self._needs_reset[rows] = False

    # ---------------------------------------------------------------------------- step

    def step(self, actions: np.ndarray):
        core = self.core
        if self.closed or not core.started:
            self._check_open()
            raise gym.error.ResetNeeded("Cannot call step() before calling reset()")
        array = real_array(actions)
        if array.shape != self.action_space.shape:
            raise ValueError(f"{self._action_rule()}, got {actions!r}")
        core.actions[:] = array
        np.logical_not(self._needs_reset, out=core.live)
        if not core.step(self.num_threads):  # the kernel checks the live rows' actions first
            row = int(np.flatnonzero(core.live & ~np.isfinite(core.actions).all(axis=1))[0])
            raise ValueError(f"{self._action_rule()}, got {array[row]!r} in row {row}")
        resetting = np.flatnonzero(self._needs_reset) if np.count_nonzero(self._needs_reset) else _NO_ROWS
        ended = core.ended
        if resetting.size:
            self._autoreset(resetting)
            ended[resetting] = False
        terminated, truncated = ended.T.copy()
        np.logical_or(terminated, truncated, out=self._needs_reset)
        return core.obs.copy(), core.reward.copy(), terminated, truncated, self._infos()

    def _action_rule(self) -> str:
        return f"actions must be a finite array of shape {self.action_space.shape} of real numbers"

    def _check_open(self) -> None:
        if self.closed:  # as Gymnasium's AsyncVectorEnv
            raise gym.error.ClosedEnvironmentError(
                f"Trying to operate on `{type(self).__name__}`, after a call to `close()`."
            )

    def _infos(self) -> dict[str, Any]:
        return _with_masks(self.core.batch_info(self.core.terminations()), self._every_row)


def _seeded(seed: int) -> np.random.Generator:
    return gym.utils.seeding.np_random(seed)[0]


def _renamed(episode: dict[str, Any]) -> dict[str, Any]:
    return {k: episode[k] for k in ("faults", "command", "disturbance", "episode_s") if k in episode}
