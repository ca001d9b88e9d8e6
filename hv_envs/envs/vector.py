"""A batched vector env: N vehicles as arrays through the same compiled dynamics.

``gym.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")`` builds it. Every
vehicle follows exactly what :class:`~hv_envs.envs.hypersonic.HypersonicEnv` does with the same
seed (same fault draws, commands, integration, observation, reward, termination; equal to
1e-12, tested); only the Python loop over vehicles is gone. Sub-env ``i`` is seeded
``seed + i`` (Gymnasium's convention); finished sub-envs reset on the next ``step``
(Gymnasium's default next-step autoreset), returning their reset observation with reward 0.
Per-episode ``reset(options=...)`` overrides are not supported here (use the single env).

Faults act per vehicle through vectorized versions of the kinds of
:mod:`hv_envs.faults.library`; their draws come from the same per-fault generators.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector.utils import batch_space

from hv_envs.envs.hypersonic import OBS_LIMIT, HypersonicEnv
from hv_envs.models import kernels
from hv_envs.models.atmosphere import dynamic_pressure
from hv_envs.models.crm import RigidState

__all__ = ["HypersonicVectorEnv"]


class _FaultBatch:
    """One expanded fault across N vehicles: per-vehicle factors, held values and generators."""

    def __init__(self, faults: list[Any]) -> None:
        self.faults = faults  # the single-env objects: specs, draws and generators
        spec = faults[0].spec
        self.spec, self.kind, self.target = spec, spec.kind, spec.target
        self.index = faults[0].index
        self.nominal = faults[0].nominal
        self.half_range = faults[0].half_range
        self.end = math.inf if spec.duration_s is None else spec.onset_s + spec.duration_s

    def refresh(self) -> None:
        """Re-read the per-vehicle factors after some vehicles' faults were reset."""
        self.value = np.array([f.value for f in self.faults])

    def severity(self, t: np.ndarray) -> np.ndarray:
        spec = self.spec
        active = (t >= spec.onset_s) & (t < self.end)
        if spec.ramp_s > 0:
            return np.where(active, np.minimum(1.0, (t - spec.onset_s) / spec.ramp_s), 0.0)
        return active.astype(float)

    def advance(self, dt: float) -> None:
        if self.spec.variation == "random_walk":
            for f in self.faults:
                f.advance(dt)
            self.value = np.array([f.value for f in self.faults])

    def apply(self, t: np.ndarray, values: np.ndarray) -> np.ndarray:
        s = self.severity(t)
        kind = self.kind
        if kind == "gain":
            f = 1.0 + s * (self.value - 1.0)
            return self.nominal + f * (values - self.nominal) if self.spec.about == "trim" else f * values
        if kind == "bias":
            return values + s * self.value
        if kind == "drift":
            return np.where(s > 0, values + s * self.value * (t - self.spec.onset_s), values)
        if kind == "noise":
            out = values.copy()
            for i in np.flatnonzero(s > 0):
                out[i] = self.faults[i].apply(float(t[i]), float(values[i]))
            return out
        if kind in ("frozen", "stuck"):
            out = values.copy()
            for i in np.flatnonzero(s > 0):
                out[i] = self.faults[i].apply(float(t[i]), float(values[i]))
            return out
        # limit
        width = (1.0 - s * (1.0 - self.value)) * self.half_range
        return np.where(s > 0, np.clip(values, self.nominal - width, self.nominal + width), values)


class HypersonicVectorEnv(gym.vector.VectorEnv):
    """N copies of :class:`HypersonicEnv` stepped as arrays (same kwargs as the single env).

    Parameters
    ----------
    num_envs : int
        Number of vehicles.
    **kwargs
        Any :class:`HypersonicEnv` keyword (``render_mode`` excepted).
    """

    metadata = {"autoreset_mode": gym.vector.AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, **kwargs: Any) -> None:
        if not (isinstance(num_envs, int) and num_envs >= 1):
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if kwargs.get("render_mode") is not None:
            raise ValueError("render_mode is not supported by the vector env; use the single env")
        self.num_envs = num_envs
        self.envs = [HypersonicEnv(**kwargs) for _ in range(num_envs)]
        base = self.template = self.envs[0]
        if base.plant != "nonlinear":
            raise ValueError("the vector env integrates the nonlinear plant only (plant='nonlinear')")
        self.single_observation_space = base.observation_space
        self.single_action_space = base.action_space
        self.observation_space = batch_space(base.observation_space, num_envs)
        self.action_space = batch_space(base.action_space, num_envs)
        self._x_trim = base.trim_point.x
        self._u_trim = base.trim_point.u
        self._half = base.action_half_range
        self._lo = np.asarray(base.vehicle.input_lower)
        self._hi = np.asarray(base.vehicle.input_upper)
        self._out = list(base.vehicle.output_states)
        self._packed = base.vehicle.params.packed
        self._needs_reset = np.ones(num_envs, dtype=bool)

    # ---------------------------------------------------------------------------- reset

    def _reset_rows(self, rows: np.ndarray, seeds: list[int | None]) -> None:
        for i, seed in zip(rows, seeds, strict=True):
            # the sub-env draws exactly what a single env reset with this seed draws
            self.envs[i].reset(seed=seed)
        self._gather(rows)

    def _gather(self, rows: np.ndarray) -> None:
        """Copy the per-vehicle episode state of ``rows`` out of the sub-env objects."""
        n = self.num_envs
        if not hasattr(self, "_x"):
            base = self.template
            self._x = np.tile(self._x_trim, (n, 1))
            self._t = np.zeros(n)
            self._steps = np.zeros(n, dtype=np.int64)
            self._max_steps = np.zeros(n, dtype=np.int64)
            self._integral = np.zeros((n, 2))
            self._last_action = np.zeros((n, 2))
            self._prefilter = np.zeros((n, 2, 2))
            pf = base._prefilter
            self._ad = np.array([[pf._a00, pf._a01], [pf._a10, pf._a11]])
            self._bd = np.array([pf._b0, pf._b1])
            ep = base.scenario
            self._times = np.asarray(ep.command.times_s)
            self._levels = np.zeros((n, len(self._times), 2))
            self._faults = [_FaultBatch([env._faults[k] for env in self.envs]) for k in range(len(base._faults))]
            self._dist = base._dist_args
            self._last_obs = np.zeros((n, *base.observation_space.shape), dtype=np.float32)
        for i in rows:
            env = self.envs[i]
            self._x[i] = env._x
            self._t[i] = 0.0
            self._steps[i] = 0
            self._max_steps[i] = env._max_steps
            self._integral[i] = 0.0
            self._last_action[i] = 0.0
            self._prefilter[i] = 0.0
            self._levels[i] = env._levels
            for k, batch in enumerate(self._faults):
                batch.faults[i] = env._faults[k]
        for batch in self._faults:
            batch.refresh()
        self._needs_reset[rows] = False

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        if options:
            raise ValueError("reset options are not supported by the vector env; use the single env")
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(self.num_envs)]
        else:
            if len(seed) != self.num_envs:
                raise ValueError(f"seed must be an int or a list of {self.num_envs} seeds, got {len(seed)}")
            seeds = list(seed)
        rows = np.arange(self.num_envs)
        self._reset_rows(rows, seeds)
        measured = self._measure(self._x)
        return self._observation(measured), self._infos(np.zeros(self.num_envs), None)

    def reset_rows(self, rows: np.ndarray) -> np.ndarray:
        """Reset the vehicles in ``rows`` now (same-step autoreset, e.g. for SB3) and return all observations.

        The reset vehicles continue their generators (as ``reset()`` without a seed does).
        """
        rows = np.asarray(rows, dtype=int)
        self._reset_rows(rows, [None] * len(rows))
        obs = self._observation(self._measure(self._x))
        self._last_obs[rows] = obs[rows]
        return obs

    # ---------------------------------------------------------------------------- step

    def _measure(self, x: np.ndarray) -> np.ndarray:
        y = x
        for batch in self._faults:
            if batch.target == "sensor":
                y = y.copy() if y is x else y
                y[:, batch.index] = batch.apply(self._t, y[:, batch.index])
        return y

    def step(self, actions: np.ndarray):
        base = self.template
        a = np.asarray(actions, dtype=float)
        if a.shape != self.action_space.shape or not np.all(np.isfinite(a)):
            raise ValueError(f"actions must be a finite array of shape {self.action_space.shape}")
        resetting = np.flatnonzero(self._needs_reset)
        a = np.minimum(np.maximum(a, -1.0), 1.0)
        t0 = self._t.copy()
        u_cmd = self._u_trim + a * self._half
        u = u_cmd.copy()
        for batch in self._faults:
            if batch.target == "actuator":
                u[:, batch.index] = batch.apply(t0, u[:, batch.index])
        np.minimum(np.maximum(u, self._lo, out=u), self._hi, out=u)
        x = kernels.integrate(self._x, u, self._packed, t0, base.sim_dt, base.n_substeps, self._dist)
        self._steps += 1
        self._t = self._steps * base.control_dt
        self._x = x
        for batch in self._faults:
            batch.advance(base.control_dt)
        level = self._levels_at(t0)
        pf = self._prefilter
        pf[:] = pf @ self._ad.T + level[:, :, None] * self._bd[None, None, :]
        ref = pf[:, :, 0]
        termination = self._departure(x)
        departed = termination != None  # noqa: E711  (object array of str / None)
        err_true = (x[:, self._out] - self._x_trim[self._out] - ref) / base._output_scales
        err_true = np.where(np.isfinite(err_true), err_true, OBS_LIMIT)
        measured = self._measure(x)
        if base.integral_mode == "measured":
            self._integral += base.control_dt * (measured[:, self._out] - self._x_trim[self._out] - ref)
        elif base.integral_mode == "true_sensed":
            self._integral += base.control_dt * (x[:, self._out] - self._x_trim[self._out] - ref)
        self._last_action = a
        w = base.reward_weights
        limit = OBS_LIMIT * OBS_LIMIT
        terms = {
            "tracking_h": -w.h * np.minimum(err_true[:, 0] ** 2, limit),
            "tracking_V": -w.V * np.minimum(err_true[:, 1] ** 2, limit),
            "effort": -w.effort * np.sum(a * a, axis=1),
            "departure": np.where(departed, -w.departure_per_step * (self._max_steps - self._steps), 0.0),
        }
        reward = terms["tracking_h"] + terms["tracking_V"] + terms["effort"] + terms["departure"]
        obs = self._observation(measured)
        if departed.any():  # the single env keeps its last finite observation
            obs[departed] = self._last_obs[departed]
        truncated = ~departed & (self._steps >= self._max_steps)
        terminated = departed.copy()
        self._last_obs = obs.copy()
        if resetting.size:  # next-step autoreset of the envs that ended on the previous step
            self._reset_rows(resetting, [None] * len(resetting))
            measured_r = self._measure(self._x)
            fresh = self._observation(measured_r)
            obs[resetting] = fresh[resetting]
            self._last_obs[resetting] = fresh[resetting]
            reward[resetting] = 0.0
            terminated[resetting] = False
            truncated[resetting] = False
            termination[resetting] = None
        self._needs_reset = terminated | truncated
        return obs, reward, terminated, truncated, self._infos(reward, termination, u_cmd, u, terms)

    def _levels_at(self, t: np.ndarray) -> np.ndarray:
        k = np.searchsorted(self._times, t + 1e-9 * self.template.control_dt, side="right") - 1
        out = self._levels[np.arange(self.num_envs), np.maximum(k, 0)]
        out[k < 0] = 0.0
        return out

    def _departure(self, x: np.ndarray) -> np.ndarray:
        env = self.template.envelope
        h, v, alpha = x[:, RigidState.H], x[:, RigidState.V], np.degrees(x[:, RigidState.ALPHA])
        q_bar = dynamic_pressure(h, v, self.template.vehicle.params)
        checks = (  # the single env's order: the first failing check names the departure
            ("non_finite_state", ~np.isfinite(x.sum(axis=1))),
            ("alpha_out_of_envelope", ~((alpha >= env.alpha_deg[0]) & (alpha <= env.alpha_deg[1]))),
            ("altitude_out_of_envelope", ~((h >= env.h_ft[0]) & (h <= env.h_ft[1]))),
            ("airspeed_out_of_envelope", ~((v >= env.V_ftps[0]) & (v <= env.V_ftps[1]))),
            ("dynamic_pressure_out_of_envelope", ~((q_bar >= env.q_bar_psf[0]) & (q_bar <= env.q_bar_psf[1]))),
        )
        out = np.full(self.num_envs, None, dtype=object)
        if not any(mask.any() for _, mask in checks):
            return out
        for reason, mask in reversed(checks):
            out[mask] = reason
        return out

    def _observation(self, measured: np.ndarray) -> np.ndarray:
        base = self.template
        ref = self._prefilter[:, :, 0]
        dev = measured - self._x_trim
        parts = [dev[:, base._measured_slice], ref, dev[:, self._out] - ref]
        if base.integral_mode != "none":
            if base.integral_mode == "measured":
                parts.append(self._integral)
            else:
                sensed = self._integral.copy()
                for batch in self._faults:
                    if batch.target == "sensor" and batch.kind == "gain" and batch.index in self._out:
                        j = self._out.index(batch.index)
                        sensed[:, j] *= 1.0 + batch.severity(self._t) * (batch.value - 1.0)
                parts.append(sensed)
        if base.include_last_action:
            parts.append(self._last_action)
        obs = np.concatenate(parts, axis=1) * base._obs_inv_scales
        np.minimum(np.maximum(obs, -OBS_LIMIT, out=obs), OBS_LIMIT, out=obs)
        return obs.astype(np.float32)

    def _infos(self, reward: np.ndarray, termination: Any, u_cmd=None, u=None, terms=None) -> dict[str, Any]:
        info = {
            "time_s": self._t.copy(),
            "state": self._x.copy(),
            "reference": self._prefilter[:, :, 0].copy(),
            "termination": termination if termination is not None else np.full(self.num_envs, None, dtype=object),
        }
        if u is not None:
            info.update(u_commanded=u_cmd, u_applied=u, reward_terms=terms)
        return info
