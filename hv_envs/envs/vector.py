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

import contextlib
import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector.utils import batch_space

from hv_envs.envs.hypersonic import OBS_LIMIT, HypersonicEnv
from hv_envs.models import kernels
from hv_envs.models.crm import RigidState
from hv_envs.models.kernels import dynamic_pressure_row, njit, prange

__all__ = ["HypersonicVectorEnv"]

#: Departure reasons by the scoring kernel's code (0: none), in the single env's order of checks.
DEPARTURE_REASONS = (
    None,
    "non_finite_state",
    "alpha_out_of_envelope",
    "altitude_out_of_envelope",
    "airspeed_out_of_envelope",
    "dynamic_pressure_out_of_envelope",
)
_INTEGRAL_CODES = {"none": 0, "measured": 1, "true_sensed": 2}


@njit(cache=True, parallel=True)
def _score_rows(x, measured, t0, steps, max_steps, times, levels, pf, ad, bd, x_trim, idx, scales, cfg, packed,
                integral, sensed_gain, last_action, inv_scales, codes, terms, reward, obs):  # fmt: skip
    """Everything the single env does after integrating, for every vehicle, in one compiled loop.

    Per row: the command level in force at ``t0`` and one prefilter step (``pf`` (N, 2, 2) in
    place), the departure check (``codes``: index into :data:`DEPARTURE_REASONS`), the true
    tracking errors, the error integral (in place), the reward terms ``[h, V, effort, departure]``
    and their sum, and the observation (scaled, clipped, float32). ``idx`` = ``[i_h, i_V,
    first measured state, number measured, integral code, include last action]``; ``cfg`` =
    ``[level tolerance, control_dt, w_h, w_V, w_effort, w_departure, alpha (deg) lo, hi, h lo, hi,
    V lo, hi, q_bar lo, hi, observation limit]``; ``packed``: the vehicle's kernel parameters.
    The arithmetic is the single env's, term by term (equality to 1e-12 is tested).
    """
    n_rows, n = x.shape
    ih, iv, first, n_meas, integral_code, with_action = idx[0], idx[1], idx[2], idx[3], idx[4], idx[5]
    tol, dt, limit = cfg[0], cfg[1], cfg[14]
    for r in prange(n_rows):
        t = t0[r]
        k = -1
        for j in range(times.shape[0]):
            if t + tol >= times[j]:
                k = j
        for j in range(2):
            level = levels[r, k, j] if k >= 0 else 0.0
            y, d = pf[r, j, 0], pf[r, j, 1]
            pf[r, j, 0] = ad[0, 0] * y + ad[0, 1] * d + bd[0] * level
            pf[r, j, 1] = ad[1, 0] * y + ad[1, 1] * d + bd[1] * level
        ref_h, ref_v = pf[r, 0, 0], pf[r, 1, 0]
        total = 0.0
        for i in range(n):
            total += x[r, i]
        h, v, alpha_deg = x[r, RigidState.H], x[r, RigidState.V], math.degrees(x[r, RigidState.ALPHA])
        code = 0
        if not math.isfinite(total):
            code = 1
        elif not cfg[6] <= alpha_deg <= cfg[7]:
            code = 2
        elif not cfg[8] <= h <= cfg[9]:
            code = 3
        elif not cfg[10] <= v <= cfg[11]:
            code = 4
        elif not cfg[12] <= dynamic_pressure_row(h, v, packed) <= cfg[13]:
            code = 5
        codes[r] = code
        e_h = (x[r, ih] - x_trim[ih] - ref_h) / scales[0]
        e_v = (x[r, iv] - x_trim[iv] - ref_v) / scales[1]
        e_h = e_h if math.isfinite(e_h) else limit
        e_v = e_v if math.isfinite(e_v) else limit
        a0, a1 = last_action[r, 0], last_action[r, 1]
        terms[r, 0] = -cfg[2] * min(e_h * e_h, limit * limit)
        terms[r, 1] = -cfg[3] * min(e_v * e_v, limit * limit)
        terms[r, 2] = -cfg[4] * (a0 * a0 + a1 * a1)
        terms[r, 3] = -cfg[5] * (max_steps[r] - steps[r]) if code else 0.0
        reward[r] = terms[r, 0] + terms[r, 1] + terms[r, 2] + terms[r, 3]
        if code:
            continue  # the caller keeps the last observation of a departed vehicle
        if integral_code == 1:
            integral[r, 0] += dt * (measured[r, ih] - x_trim[ih] - ref_h)
            integral[r, 1] += dt * (measured[r, iv] - x_trim[iv] - ref_v)
        elif integral_code == 2:
            integral[r, 0] += dt * (x[r, ih] - x_trim[ih] - ref_h)
            integral[r, 1] += dt * (x[r, iv] - x_trim[iv] - ref_v)
        for i in range(n_meas):
            obs[r, i] = _clip((measured[r, first + i] - x_trim[first + i]) * inv_scales[i], limit)
        c = n_meas
        obs[r, c] = _clip(ref_h * inv_scales[c], limit)
        obs[r, c + 1] = _clip(ref_v * inv_scales[c + 1], limit)
        obs[r, c + 2] = _clip((measured[r, ih] - x_trim[ih] - ref_h) * inv_scales[c + 2], limit)
        obs[r, c + 3] = _clip((measured[r, iv] - x_trim[iv] - ref_v) * inv_scales[c + 3], limit)
        c += 4
        if integral_code:
            for j in range(2):
                value = integral[r, j] * sensed_gain[r, j] if integral_code == 2 else integral[r, j]
                obs[r, c + j] = _clip(value * inv_scales[c + j], limit)
            c += 2
        if with_action:
            obs[r, c] = _clip(a0 * inv_scales[c], limit)
            obs[r, c + 1] = _clip(a1 * inv_scales[c + 1], limit)


@njit(cache=True, inline="always")
def _clip(value, limit):
    return min(max(value, -limit), limit)


def _max_threads() -> int:
    try:
        import numba
    except ImportError:  # pragma: no cover - exercised only without numba
        return 1
    return numba.config.NUMBA_NUM_THREADS


@contextlib.contextmanager
def _threads(count: int):
    """Run the compiled kernels inside on ``count`` threads, then restore the caller's setting."""
    try:
        import numba
    except ImportError:  # pragma: no cover - exercised only without numba
        yield
        return
    previous = numba.get_num_threads()
    numba.set_num_threads(count)
    try:
        yield
    finally:
        numba.set_num_threads(previous)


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
    num_threads : int
        Threads of the compiled step (numba). 1 by default: a parallel region stalls when the
        cores are busy with anything else (a training's torch threads, other envs), and the
        rigid step is too short for a second thread to pay; on an idle machine the flexible
        vehicles (10 RK4 sub-steps per step) gain from more (``benchmarks/vector_throughput.py``).
        Every thread count gives the same trajectories bit for bit.
    **kwargs
        Any :class:`HypersonicEnv` keyword (``render_mode`` excepted).
    """

    metadata = {"autoreset_mode": gym.vector.AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, num_threads: int = 1, **kwargs: Any) -> None:
        if not (isinstance(num_envs, int) and num_envs >= 1):
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        max_threads = _max_threads()
        if not (isinstance(num_threads, int) and 1 <= num_threads <= max_threads):
            raise ValueError(f"num_threads must be an integer in [1, {max_threads}], got {num_threads!r}")
        self.num_threads = num_threads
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
        (ih, iv), measured = self._out, base._measured_slice
        self._score_idx = np.array(
            [ih, iv, measured.start, measured.stop - measured.start, _INTEGRAL_CODES[base.integral_mode],
             int(base.include_last_action)], dtype=np.int64,
        )  # fmt: skip
        w, env = base.reward_weights, base.envelope
        self._score_cfg = np.array(
            [1e-9 * base.control_dt, base.control_dt, w.h, w.V, w.effort, w.departure_per_step, *env.alpha_deg,
             *env.h_ft, *env.V_ftps, *env.q_bar_psf, OBS_LIMIT], dtype=float,
        )  # fmt: skip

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
            self._unit_gain = np.ones((n, 2))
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
        with _threads(self.num_threads):
            x = kernels.integrate(self._x, u, self._packed, t0, base.sim_dt, base.n_substeps, self._dist)
            self._steps += 1
            self._t = self._steps * base.control_dt
            self._x = x
            for batch in self._faults:
                batch.advance(base.control_dt)
            measured = self._measure(x)
            n = self.num_envs
            codes = np.empty(n, dtype=np.int8)
            terms = np.empty((n, 4))
            reward = np.empty(n)
            obs = np.empty((n, *self.single_observation_space.shape), dtype=np.float32)
            _score_rows(
                x, measured, t0, self._steps, self._max_steps, self._times, self._levels, self._prefilter,
                self._ad, self._bd, self._x_trim, self._score_idx, base._output_scales, self._score_cfg, self._packed,
                self._integral, self._sensed_gain(), a, base._obs_inv_scales, codes, terms, reward, obs,
            )  # fmt: skip
        self._last_action = a
        departed = codes > 0
        termination = np.full(n, None, dtype=object)
        if departed.any():  # the single env keeps its last finite observation
            termination[departed] = np.asarray(DEPARTURE_REASONS, dtype=object)[codes[departed]]
            obs[departed] = self._last_obs[departed]
        terms = {name: terms[:, j] for j, name in enumerate(("tracking_h", "tracking_V", "effort", "departure"))}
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

    def _observation(self, measured: np.ndarray) -> np.ndarray:
        base = self.template
        ref = self._prefilter[:, :, 0]
        dev = measured - self._x_trim
        parts = [dev[:, base._measured_slice], ref, dev[:, self._out] - ref]
        if base.integral_mode == "measured":
            parts.append(self._integral)
        elif base.integral_mode == "true_sensed":
            parts.append(self._integral * self._sensed_gain())
        if base.include_last_action:
            parts.append(self._last_action)
        obs = np.concatenate(parts, axis=1) * base._obs_inv_scales
        np.minimum(np.maximum(obs, -OBS_LIMIT, out=obs), OBS_LIMIT, out=obs)
        return obs.astype(np.float32)

    def _sensed_gain(self) -> np.ndarray:
        """(N, 2) factors of the sensor gain faults on h and V now (``true_sensed`` integrals)."""
        gain = self._unit_gain
        if self.template.integral_mode != "true_sensed":
            return gain
        for batch in self._faults:
            if batch.target == "sensor" and batch.kind == "gain" and batch.index in self._out:
                gain = gain.copy() if gain is self._unit_gain else gain
                j = self._out.index(batch.index)
                gain[:, j] *= 1.0 + batch.severity(self._t) * (batch.value - 1.0)
        return gain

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
