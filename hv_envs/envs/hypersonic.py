"""The hypersonic fault-tolerant tracking env: a thin shell that integrates, injects faults and scores."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields, replace
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from hv_envs.faults import Fault, FaultSpec, Scenario, build_fault, get_scenario
from hv_envs.models import LinearModel, TrimPoint, Vehicle, kernels, make_vehicle, rk4_step
from hv_envs.models.atmosphere import dynamic_pressure
from hv_envs.models.crm import RigidState
from hv_envs.models.vehicle import CRM_TRIM_H_FT, CRM_TRIM_V_FTPS
from hv_envs.tasks import (
    DISTURBANCE_PRESETS,
    Command,
    Disturbance,
    Prefilter,
    disturbance_args,
    disturbance_derivative,
)

__all__ = ["Envelope", "HypersonicEnv", "RewardWeights"]

#: Observation entries are clipped to this magnitude (scaled units) so they stay in the Box.
OBS_LIMIT = 1000.0
#: Time constant that turns an integrated error into an observation: obs = int(e) dt / (T * scale).
INTEGRAL_SCALE_S = 10.0

_OBSERVATION_MODES = ("outputs", "full")
_INTEGRAL_MODES = ("measured", "true_sensed", "none")
_PLANTS = ("nonlinear", "linear")
_RESET_OPTIONS = ("scenario", "faults", "command", "disturbance", "episode_s")


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the reward terms (all reported in ``info["reward_terms"]``).

    ``reward = -(h * (e_h / 1000 ft)^2 + V * (e_V / 100 ft/s)^2) - effort * |a|^2 + departure_term``
    with the TRUE tracking errors ``e``. On departure the episode ends and
    ``departure_term = -departure_per_step * (steps left in the episode)``, so that ending an
    episode early never pays.
    """

    h: float = 1.0
    V: float = 1.0
    effort: float = 0.01
    departure_per_step: float = 4.0


@dataclass(frozen=True)
class Envelope:
    """Departure bounds (absolute values); leaving any of them terminates the episode."""

    alpha_deg: tuple[float, float] = (-10.0, 15.0)
    q_bar_psf: tuple[float, float] = (500.0, 5000.0)
    h_ft: tuple[float, float] = (60_000.0, 110_000.0)
    V_ftps: tuple[float, float] = (5000.0, 11_000.0)


def _dataclass_from(cls: type, value: Any, name: str) -> Any:
    if value is None:
        return cls()
    if isinstance(value, cls):
        return value
    if isinstance(value, dict):
        allowed = {f.name for f in fields(cls)}
        unknown = sorted(set(value) - allowed)
        if unknown:
            raise ValueError(f"{name} got unknown keys {unknown}; allowed: {sorted(allowed)}")
        return replace(cls(), **value)
    raise ValueError(f"{name} must be a {cls.__name__} or a dict, got {type(value).__name__}")


def _positive(name: str, value: Any) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive number, got {value!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return value


class HypersonicEnv(gym.Env[np.ndarray, np.ndarray]):
    """Altitude and airspeed tracking of a hypersonic vehicle under sensor and actuator faults.

    ## Description

    The vehicle (default: the rigid Parker et al. control-oriented model, seed 000's eqs. (1)–(5)
    with ``g`` restored) starts in trimmed level flight at 85,000 ft and 7702.08 ft/s and must
    follow altitude and airspeed step commands passed through a second-order prefilter, while
    the scenario's faults corrupt its sensors (what the policy observes) or its actuators
    (between the commanded and the applied input). The open-loop airframe is unstable
    (short-period pole near +1.69 rad/s).

    The ``Flexible*`` ids fly ``vehicle="crm_flexible"``: **CRM flexible (calibrated; the
    published coupling table is not reproduced)**, the same vehicle with two elastic modes
    (state ``[h, V, alpha, theta, q, eta1, eta1_dot, eta2, eta2_dot]``; ``"crm_flexible_3mode"``
    adds a third), whose coupling coefficients are a documented calibration that trims exactly
    at the published point (``docs/flexible_model.md``).

    ## Action Space

    ``Box(-1, 1, (2,), float32)``, mapped to input deviations from trim:
    ``u = u_trim + a * [phi_range, delta_e_range]``, then actuator faults, then the physical
    limits Phi in [0.05, 1.2] and delta_e in [-30, 30] deg. Actions outside [-1, 1] are clipped;
    a non-finite action raises ``ValueError``.

    | Num | Action | Min | Max | Unit |
    |-----|--------|-----|-----|------|
    | 0 | Phi - Phi_trim (fuel-to-air ratio) | -phi_range | +phi_range | - |
    | 1 | delta_e - delta_e_trim (trailing-edge down +) | -delta_e_range_deg | +delta_e_range_deg | deg |

    ## Observation Space

    ``Box(-1000, 1000, (n,), float32)``; every entry is a deviation divided by its scale
    (entries are clipped to +/-1000). ``env.unwrapped.observation_names`` lists them.

    | Entries | Observation | Scale |
    |---------|-------------|-------|
    | measured | h, V (``"outputs"``) or every state (``"full"``) as the sensors read them, minus trim | below |
    | 2 | reference ``y_ref`` (prefilter output) minus trim: h, V | 1000 ft, 100 ft/s |
    | 2 | measured tracking error ``y_meas - y_ref``: h, V | 1000 ft, 100 ft/s |
    | 2 (optional) | integral of the tracking error (``integral``) | 10 s x the channel scale |
    | 2 (optional) | last action (``include_last_action=True``) | 1 |

    Scales of the measured states: h 1000 ft, V 100 ft/s, alpha and theta 1 deg, q 1 deg/s,
    eta 0.1 ft, eta_dot 2 ft/s.
    ``integral="measured"`` (default) integrates the measured error, as a real controller can;
    a gain fault ``f`` on an output then makes the TRUE output settle at ``command / f``.
    ``integral="true_sensed"`` is seed 001's modelling: the integral of the TRUE error is a
    state that passes through the output's sensor gain faults (taken about zero).

    ## Rewards

    ``-(w_h (e_h / 1000 ft)^2 + w_V (e_V / 100 ft/s)^2) - w_effort |a|^2`` with the TRUE errors,
    plus ``-departure_per_step * steps_left`` on departure (:class:`RewardWeights`); the terms are
    in ``info["reward_terms"]`` and sum to the reward.

    ## Starting State

    The trim point, exactly (no random initial state); the prefilter at rest. Randomness comes
    only from the scenario: fault factors drawn in their bounds, random walks, sensor noise,
    randomized command levels, each from its own stream of ``self.np_random``.

    ## Episode End

    Terminated on departure: alpha, dynamic pressure, altitude or airspeed outside the
    :class:`Envelope`, or a non-finite state; ``info["termination"]`` names the reason and the
    observation stays finite. Truncated when the scenario's ``duration_s`` (or ``episode_s``)
    has elapsed.

    ## Faults

    ``scenario`` names a preset of ``hv_envs.faults.SCENARIOS`` (or is a ``Scenario`` or its
    dict); ``faults`` replaces its fault list with ``FaultSpec`` objects or dicts. The ground
    truth (each fault's activity, severity and factor) is in ``info["faults"]``, never in the
    observation.

    ## Arguments

    | Argument | Default | Meaning |
    |----------|---------|---------|
    | ``vehicle`` | ``"crm_rigid"`` | a key of ``hv_envs.models.VEHICLES`` |
    | ``scenario`` | ``"nominal"`` | preset name, ``Scenario`` or dict |
    | ``faults`` | ``None`` | replaces the scenario's faults |
    | ``command`` | ``None`` | replaces the scenario's ``Command`` (or dict) |
    | ``disturbance`` | ``None`` | replaces the scenario's ``Disturbance`` (or dict or preset name) |
    | ``episode_s`` | ``None`` | replaces the scenario's duration, s |
    | ``control_dt`` | 0.05 | control period, s |
    | ``sim_dt`` | vehicle default | RK4 step, s; ``control_dt`` must be a whole multiple |
    | ``observation`` | ``"outputs"`` | ``"outputs"`` (h, V) or ``"full"`` (all states) |
    | ``integral`` | ``"measured"`` | ``"measured"``, ``"true_sensed"`` or ``"none"`` |
    | ``include_last_action`` | ``False`` | append the last action to the observation |
    | ``plant`` | ``"nonlinear"`` | ``"linear"`` integrates the trim linearization (seed 000's setting) |
    | ``reward_weights`` | ``RewardWeights()`` | dataclass or dict |
    | ``envelope`` | ``Envelope()`` | dataclass or dict |
    | ``phi_range`` | 0.25 | action half-range of Phi |
    | ``delta_e_range_deg`` | 15.0 | action half-range of delta_e, deg |
    | ``trim_h_ft``, ``trim_V_ftps`` | 85,000, 7702.0808 | trim condition |
    | ``render_mode`` | ``None`` | ``"rgb_array"``: strip chart of h, V, inputs and fault onsets |

    ``reset(options=...)`` accepts ``scenario``, ``faults``, ``command``, ``disturbance`` and
    ``episode_s`` for that episode only.

    ## Version History

    * v0: initial release. Before the first tagged release the ``last_action`` entries reported
      the action of the step before the previous one (fixed; the zoo agents trained with that
      lag were re-evaluated with the fix).

    ## Example

    >>> import gymnasium as gym
    >>> import hv_envs
    >>> env = gym.make("HypersonicSensorFault-v0")
    >>> obs, info = env.reset(seed=123)
    >>> obs
    array([0., 0., 0., 0., 0., 0., 0., 0.], dtype=float32)
    >>> env.unwrapped.observation_names
    ('meas_h', 'meas_V', 'ref_h', 'ref_V', 'err_h', 'err_V', 'int_err_h', 'int_err_V')
    >>> obs, reward, terminated, truncated, info = env.step([0.0, 0.0])
    >>> round(float(info["reference"][0]), 4), info["faults"][0]["value"], info["termination"]
    (0.0011, 0.5, None)
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        vehicle: str = "crm_rigid",
        scenario: str | Scenario | dict[str, Any] = "nominal",
        faults: Sequence[FaultSpec | dict[str, Any]] | None = None,
        command: Command | dict[str, Any] | None = None,
        disturbance: Disturbance | dict[str, Any] | str | None = None,
        episode_s: float | None = None,
        control_dt: float = 0.05,
        sim_dt: float | None = None,
        observation: str = "outputs",
        integral: str = "measured",
        include_last_action: bool = False,
        plant: str = "nonlinear",
        reward_weights: RewardWeights | dict[str, float] | None = None,
        envelope: Envelope | dict[str, Any] | None = None,
        phi_range: float = 0.25,
        delta_e_range_deg: float = 15.0,
        trim_h_ft: float = CRM_TRIM_H_FT,
        trim_V_ftps: float = CRM_TRIM_V_FTPS,
        render_mode: str | None = None,
        **unknown: Any,
    ) -> None:
        if unknown:
            import inspect

            allowed = [p for p in inspect.signature(HypersonicEnv.__init__).parameters if p not in ("self", "unknown")]
            raise ValueError(f"unknown keyword arguments {sorted(unknown)}; allowed: {allowed}")
        self.vehicle: Vehicle = make_vehicle(vehicle)
        self.control_dt = _positive("control_dt", control_dt)
        sim_dt = min(self.vehicle.default_sim_dt, self.control_dt) if sim_dt is None else _positive("sim_dt", sim_dt)
        self.n_substeps = round(self.control_dt / sim_dt)
        if self.n_substeps < 1 or not math.isclose(self.n_substeps * sim_dt, self.control_dt, rel_tol=1e-9):
            raise ValueError(
                f"sim_dt={sim_dt!r} must divide control_dt={self.control_dt!r} into a whole number of steps"
            )
        self.sim_dt = self.control_dt / self.n_substeps
        for name, value, allowed in (
            ("observation", observation, _OBSERVATION_MODES),
            ("integral", integral, _INTEGRAL_MODES),
            ("plant", plant, _PLANTS),
        ):
            if value not in allowed:
                raise ValueError(f"{name}={value!r} is not allowed; allowed: {allowed}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode={render_mode!r} is not allowed; allowed: {self.metadata['render_modes']}")
        self.observation_mode = observation
        self.integral_mode = integral
        self.include_last_action = bool(include_last_action)
        self.plant = plant
        self.render_mode = render_mode
        self.reward_weights: RewardWeights = _dataclass_from(RewardWeights, reward_weights, "reward_weights")
        self.envelope: Envelope = _dataclass_from(Envelope, envelope, "envelope")

        self.trim_point: TrimPoint = self.vehicle.trim(
            _positive("trim_h_ft", trim_h_ft), _positive("trim_V_ftps", trim_V_ftps)
        )
        self.linear_model: LinearModel = self.vehicle.linearize(self.trim_point)
        self.action_half_range = np.array(
            [_positive("phi_range", phi_range), math.radians(_positive("delta_e_range_deg", delta_e_range_deg))]
        )
        self._packed = self.vehicle.params.packed
        self._u_trim = tuple(float(v) for v in self.trim_point.u)
        self._half_range = tuple(float(v) for v in self.action_half_range)
        self._u_limits = (tuple(self.vehicle.input_lower), tuple(self.vehicle.input_upper))

        self._base = self._resolve(scenario, faults, command, disturbance, episode_s)
        self._episode = self._base

        scales = np.asarray(self.vehicle.state_scales)
        self._measured_idx = (
            np.asarray(self.vehicle.output_states) if observation == "outputs" else np.arange(self.vehicle.n_states)
        )
        # h, V (outputs) or every state: contiguous from 0 for every vehicle here, so a slice
        first, count = int(self._measured_idx[0]), len(self._measured_idx)
        if not np.array_equal(self._measured_idx, np.arange(first, first + count)):
            raise ValueError(f"measured states must be contiguous, got {self._measured_idx}")
        self._measured_slice = slice(first, first + count)
        self._output_idx = np.asarray(self.vehicle.output_states)
        self._output_scales = scales[self._output_idx]
        self._output_idx_list = tuple(int(i) for i in self._output_idx)
        self._output_trim = tuple(float(self.trim_point.x[i]) for i in self._output_idx)
        self._output_scale_list = tuple(float(v) for v in self._output_scales)
        blocks = [(f"meas_{self.vehicle.state_names[i]}", scales[i]) for i in self._measured_idx]
        blocks += [(f"ref_{self.vehicle.state_names[i]}", scales[i]) for i in self._output_idx]
        blocks += [(f"err_{self.vehicle.state_names[i]}", scales[i]) for i in self._output_idx]
        if integral != "none":
            blocks += [
                (f"int_err_{self.vehicle.state_names[i]}", INTEGRAL_SCALE_S * scales[i]) for i in self._output_idx
            ]
        if self.include_last_action:
            blocks += [(f"last_action_{n}", 1.0) for n in self.vehicle.input_names]
        self.observation_names = tuple(name for name, _ in blocks)
        self._obs_scales = np.array([s for _, s in blocks])
        self._obs_inv_scales = 1.0 / self._obs_scales
        self._obs_buffer = np.zeros(len(blocks))
        self._measured_scales = scales[self._measured_idx]
        self.observation_space = spaces.Box(-OBS_LIMIT, OBS_LIMIT, (len(blocks),), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (len(self.vehicle.input_names),), np.float32)

        self._x = self.trim_point.x.copy()
        self._t = 0.0
        self._step_count = 0
        self._chart: Any = None

    # ------------------------------------------------------------------ configuration

    def _resolve(
        self,
        scenario: Any,
        faults: Any = None,
        command: Any = None,
        disturbance: Any = None,
        episode_s: Any = None,
    ) -> Scenario:
        base = get_scenario(scenario)
        changes: dict[str, Any] = {}
        if faults is not None:
            if isinstance(faults, (FaultSpec, dict)) or not isinstance(faults, Sequence):
                raise ValueError(f"faults must be a list of FaultSpec or dicts, got {type(faults).__name__}")
            changes["faults"] = tuple(FaultSpec.coerce(f) for f in faults)
        if command is not None:
            changes["command"] = (
                command if isinstance(command, Command) else Command.from_dict(_as_dict("command", command))
            )
        if disturbance is not None:
            if isinstance(disturbance, str):
                if disturbance not in DISTURBANCE_PRESETS:
                    raise ValueError(
                        f"disturbance={disturbance!r} is not a preset; allowed: {sorted(DISTURBANCE_PRESETS)}"
                    )
                disturbance = DISTURBANCE_PRESETS[disturbance]
            elif not isinstance(disturbance, Disturbance):
                disturbance = Disturbance.from_dict(_as_dict("disturbance", disturbance))
            changes["disturbance"] = disturbance
        if episode_s is not None:
            changes["duration_s"] = _positive("episode_s", episode_s)
        resolved = replace(base, **changes) if changes else base
        self._expand_faults(resolved.faults)  # validates channels against this vehicle
        return resolved

    def _expand_faults(self, specs: Sequence[FaultSpec]) -> list[Fault]:
        out: list[Fault] = []
        for spec in specs:
            names = self.vehicle.state_names if spec.target == "sensor" else self.vehicle.input_names
            channels = names if spec.channel == "all" else (spec.channel,)
            for channel in channels:
                if channel not in names:
                    raise ValueError(
                        f"fault channel={channel!r} is not a {spec.target} channel of vehicle "
                        f"{self.vehicle.name!r}; allowed: {('all', *names)}"
                    )
                index = names.index(channel)
                if spec.target == "sensor":
                    nominal, half = self.trim_point.x[index], math.inf
                else:
                    nominal, half = self.trim_point.u[index], self.action_half_range[index]
                out.append(build_fault(replace(spec, channel=channel), index, nominal, half))
        return out

    # ------------------------------------------------------------------ model access

    def action_to_input(self, action: np.ndarray) -> np.ndarray:
        """Commanded physical input ``[Phi, delta_e rad]`` for a normalized action (clipped)."""
        return self.trim_point.u + np.clip(action, -1.0, 1.0) * self.action_half_range

    def input_to_action(self, u: np.ndarray) -> np.ndarray:
        """Normalized action for a physical input ``[Phi, delta_e rad]`` (clipped to [-1, 1])."""
        return np.clip((np.asarray(u) - self.trim_point.u) / self.action_half_range, -1.0, 1.0).astype(np.float32)

    @property
    def observation_scales(self) -> np.ndarray:
        """Scale of each observation entry: ``obs = value / scale`` (before clipping)."""
        return self._obs_scales.copy()

    @property
    def measured_channels(self) -> tuple[str, ...]:
        """Names of the states the sensors report, in observation order."""
        return tuple(self.vehicle.state_names[i] for i in self._measured_idx)

    @property
    def scenario(self) -> Scenario:
        """The scenario of the current episode (after overrides)."""
        return self._episode

    # ------------------------------------------------------------------ gymnasium API

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if options:
            unknown = sorted(set(options) - set(_RESET_OPTIONS))
            if unknown:
                raise ValueError(f"reset options {unknown} are not allowed; allowed: {list(_RESET_OPTIONS)}")
            self._episode = self._resolve(
                options.get("scenario", self._base),
                options.get("faults"),
                options.get("command"),
                options.get("disturbance"),
                options.get("episode_s"),
            )
        else:
            self._episode = self._base
        ep = self._episode
        # One root seed per purpose, drawn in a fixed order: adding a fault changes no other draw.
        fault_root, command_root = (int(s) for s in self.np_random.integers(0, 2**63 - 1, size=2))
        self._faults = self._expand_faults(ep.faults)
        for i, fault in enumerate(self._faults):
            fault.reset(np.random.default_rng([fault_root, i]))
        self._sensor_faults = [f for f in self._faults if f.spec.target == "sensor"]
        self._actuator_faults = [f for f in self._faults if f.spec.target == "actuator"]
        self._levels = ep.command.levels(np.random.default_rng(command_root))
        self._level_times = tuple(ep.command.times_s)
        self._level_index = 0
        self._zero_level = np.zeros(2)
        self._prefilter = Prefilter(ep.command.zeta, ep.command.omega_n, self.control_dt)
        self._disturbance = ep.disturbance if ep.disturbance.active else None
        self._dist_args = disturbance_args(ep.disturbance, float(self.trim_point.x[RigidState.V]))
        self._max_steps = max(1, round(ep.duration_s / self.control_dt))

        self._x = self.trim_point.x.copy()
        self._t = 0.0
        self._step_count = 0
        self._integral = np.zeros(len(self._output_idx))
        self._last_action = (0.0, 0.0)
        self._u_cmd = self.trim_point.u.copy()
        self._u_applied = self.trim_point.u.copy()
        self._level = self._level_at(0.0)
        self._measured = self._measure(self._x, self._t)
        terms = {"tracking_h": 0.0, "tracking_V": 0.0, "effort": 0.0, "departure": 0.0}
        obs = self._observation()
        self._last_obs = obs
        if self.render_mode is not None:
            from hv_envs.rendering import StripChart

            self._chart = StripChart(self.vehicle, self.trim_point, ep)
            self._record()
        return obs, self._info(terms, None)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        a = np.asarray(action, dtype=float)
        if a.shape != self.action_space.shape:
            raise ValueError(f"action must be a finite array of shape {self.action_space.shape}, got {a!r}")
        a0, a1 = a.tolist()
        if not (math.isfinite(a0) and math.isfinite(a1)):
            raise ValueError(f"action must be a finite array of shape {self.action_space.shape}, got {a!r}")
        # clipping to [-1, 1] is documented; scalar arithmetic keeps this hot path cheap
        a0 = -1.0 if a0 < -1.0 else 1.0 if a0 > 1.0 else a0
        a1 = -1.0 if a1 < -1.0 else 1.0 if a1 > 1.0 else a1
        t0 = self._t
        (u0, u1), (r0, r1) = self._u_trim, self._half_range
        cmd = [u0 + a0 * r0, u1 + a1 * r1]
        applied = list(cmd)
        for fault in self._actuator_faults:
            applied[fault.index] = fault.apply(t0, applied[fault.index])
        (lo0, lo1), (hi0, hi1) = self._u_limits
        applied[0] = lo0 if applied[0] < lo0 else hi0 if applied[0] > hi0 else applied[0]
        applied[1] = lo1 if applied[1] < lo1 else hi1 if applied[1] > hi1 else applied[1]
        self._u_cmd = np.array(cmd)
        u = self._u_applied = np.array(applied)

        if self.plant == "nonlinear":  # compiled: an overflow gives inf/nan without numpy warnings
            x = kernels.integrate_one(self._x, u, self._packed, t0, self.sim_dt, self.n_substeps, self._dist_args)
        else:
            x, rhs = self._x, self._linear_rhs(u)
            with np.errstate(all="ignore"):
                for k in range(self.n_substeps):
                    x = rk4_step(rhs, t0 + k * self.sim_dt, x, self.sim_dt)
        self._step_count += 1
        self._t = self._step_count * self.control_dt
        self._x = x
        for fault in self._faults:
            fault.advance(self.control_dt)
        self._level = self._level_at(t0)
        self._prefilter.step(self._level)

        termination = self._departure(x)
        self._last_action = (a0, a1)  # before the observation, which reports the action just applied
        weights = self.reward_weights
        ref_h, ref_v = self._prefilter.y
        (ih, iv), (xh, xv), (sh, sv) = self._output_idx_list, self._output_trim, self._output_scale_list
        e_h = (float(x[ih]) - xh - ref_h) / sh
        e_v = (float(x[iv]) - xv - ref_v) / sv
        if termination is None:
            self._measured = self._measure(x, self._t)
            self._integrate_error(x)
            obs = self._observation()
            self._last_obs = obs
            departure = 0.0
        else:
            obs = self._last_obs.copy()
            e_h = e_h if math.isfinite(e_h) else OBS_LIMIT
            e_v = e_v if math.isfinite(e_v) else OBS_LIMIT
            departure = -weights.departure_per_step * (self._max_steps - self._step_count)
        limit = OBS_LIMIT * OBS_LIMIT
        terms = {
            "tracking_h": -weights.h * min(e_h * e_h, limit),
            "tracking_V": -weights.V * min(e_v * e_v, limit),
            "effort": -weights.effort * (a0 * a0 + a1 * a1),
            "departure": departure,
        }
        reward = terms["tracking_h"] + terms["tracking_V"] + terms["effort"] + departure
        truncated = termination is None and self._step_count >= self._max_steps
        if self.render_mode is not None and termination is None:
            self._record()
        return obs, reward, termination is not None, truncated, self._info(terms, termination)

    # ------------------------------------------------------------------ internals

    def _linear_rhs(self, u: np.ndarray):
        """``xdot = A (x - x*) + B (u - u*) + d(t)``: the trim linearization (seed 000's setting)."""
        lm, x_trim = self.linear_model, self.trim_point.x
        bu = lm.B @ (u - self.trim_point.u)
        disturbance = self._disturbance
        if disturbance is None:
            return lambda t, x: lm.A @ (x - x_trim) + bu
        v_trim, n = float(x_trim[RigidState.V]), self.vehicle.n_states
        return lambda t, x: lm.A @ (x - x_trim) + bu + disturbance_derivative(disturbance, t, v_trim, n)

    def _level_at(self, t: float) -> np.ndarray:
        """Command level in force at time ``t`` (times only move forward within an episode)."""
        times, k = self._level_times, self._level_index
        tol = 1e-9 * self.control_dt
        while k + 1 < len(times) and t + tol >= times[k + 1]:
            k += 1
        self._level_index = k
        return self._levels[k] if t + tol >= times[k] else self._zero_level

    def _measure(self, x: np.ndarray, t: float) -> np.ndarray:
        if not self._sensor_faults:
            return x
        y = x.copy()
        for fault in self._sensor_faults:
            y[fault.index] = fault.apply(t, y[fault.index])
        return y

    def _observation(self) -> np.ndarray:
        buf = self._obs_buffer
        ref = self._prefilter.y
        measured_dev = self._measured - self.trim_point.x
        n_meas = len(self._measured_idx)
        buf[:n_meas] = measured_dev[self._measured_slice]
        k = n_meas
        buf[k], buf[k + 1] = ref
        (ih, iv) = self._output_idx_list
        buf[k + 2] = measured_dev[ih] - ref[0]
        buf[k + 3] = measured_dev[iv] - ref[1]
        k += 4
        if self.integral_mode == "measured":
            buf[k : k + 2] = self._integral
            k += 2
        elif self.integral_mode == "true_sensed":
            buf[k : k + 2] = self._sensed_integral()
            k += 2
        if self.include_last_action:
            buf[k : k + 2] = self._last_action
        obs = buf * self._obs_inv_scales
        np.minimum(np.maximum(obs, -OBS_LIMIT, out=obs), OBS_LIMIT, out=obs)
        return obs.astype(np.float32)

    def _integrate_error(self, x: np.ndarray) -> None:
        """Rectangle rule over the control period, on the error at its end."""
        if self.integral_mode == "none":
            return
        y = self._measured if self.integral_mode == "measured" else x
        (ih, iv), (xh, xv) = self._output_idx_list, self._output_trim
        ref_h, ref_v = self._prefilter.y
        self._integral[0] += self.control_dt * (y[ih] - xh - ref_h)
        self._integral[1] += self.control_dt * (y[iv] - xv - ref_v)

    def _sensed_integral(self) -> np.ndarray:
        sensed = self._integral.copy()
        for fault in self._sensor_faults:
            if fault.spec.kind == "gain" and fault.index in self._output_idx:
                j = int(np.flatnonzero(self._output_idx == fault.index)[0])
                s = fault.severity(self._t)
                sensed[j] *= 1.0 + s * (fault.value - 1.0)
        return sensed

    def _departure(self, x: np.ndarray) -> str | None:
        if not math.isfinite(float(x.sum())):
            return "non_finite_state"
        env = self.envelope
        alpha_deg = math.degrees(x[RigidState.ALPHA])
        if not env.alpha_deg[0] <= alpha_deg <= env.alpha_deg[1]:
            return "alpha_out_of_envelope"
        h, v = x[RigidState.H], x[RigidState.V]
        if not env.h_ft[0] <= h <= env.h_ft[1]:
            return "altitude_out_of_envelope"
        if not env.V_ftps[0] <= v <= env.V_ftps[1]:
            return "airspeed_out_of_envelope"
        if not env.q_bar_psf[0] <= self._q_bar(x) <= env.q_bar_psf[1]:
            return "dynamic_pressure_out_of_envelope"
        return None

    def _q_bar(self, x: np.ndarray) -> float:
        return float(dynamic_pressure(x[RigidState.H], x[RigidState.V], self.vehicle.params))

    def _info(self, terms: dict[str, float], termination: str | None) -> dict[str, Any]:
        # every array is fresh: the env keeps no reference to what it hands out (u_commanded
        # and u_applied are rebuilt each step and never written in place)
        return {
            "time_s": self._t,
            "state": self._x.copy(),
            "measurement": self._measured[self._measured_slice].copy(),
            "command": self._level.copy(),
            "reference": self._prefilter.reference,
            "reference_rate": self._prefilter.reference_rate,
            "u_commanded": self._u_cmd,
            "u_applied": self._u_applied,
            "faults": [f.info(self._t) for f in self._faults],
            "reward_terms": terms,
            "termination": termination,
        }

    def _record(self) -> None:
        self._chart.append(self._t, self._x, self._measured, self._prefilter.reference, self._u_applied)

    def render(self) -> np.ndarray | None:
        """Strip chart of h and V against the reference, the inputs and the fault onsets."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' to gym.make")
            return None
        return self._chart.frame()

    def config(self) -> dict[str, Any]:
        """The resolved configuration of this env, as plain data (for logs and results)."""
        return {
            "vehicle": self.vehicle.name,
            "scenario": self._base.to_dict(),
            "control_dt": self.control_dt,
            "sim_dt": self.sim_dt,
            "observation": self.observation_mode,
            "integral": self.integral_mode,
            "include_last_action": self.include_last_action,
            "plant": self.plant,
            "reward_weights": asdict(self.reward_weights),
            "envelope": asdict(self.envelope),
            "action_half_range": self.action_half_range.tolist(),
            "trim_state": self.trim_point.x.tolist(),
            "trim_input": self.trim_point.u.tolist(),
        }


def _as_dict(name: str, value: Any) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ValueError(f"{name} must be a dataclass or a dict, got {type(value).__name__}")
    return value
