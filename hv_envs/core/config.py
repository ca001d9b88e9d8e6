"""The task's configuration, validated once: vehicle, timing, observation layout, reward, envelope.

Every ``gym.make`` keyword that is fixed for the life of an env (single or batched) lands in a
frozen :class:`TaskConfig`; what may change per episode (scenario, faults, command,
disturbance, duration) lives in :mod:`hv_envs.core.episode`. Bad values raise ``ValueError``
naming the parameter, the value and what is allowed, here, at construction.
"""

from __future__ import annotations

import inspect
import math
from dataclasses import asdict, dataclass, fields
from enum import IntEnum
from functools import cache
from typing import Any

import numpy as np

from hv_envs.models import LinearModel, TrimPoint, Vehicle, make_vehicle
from hv_envs.models.integrators import INTEGRATORS, default_sim_dt, etdrk4_coefficients, modal_matrix
from hv_envs.models.vehicle import CRM_TRIM_H_FT, CRM_TRIM_V_FTPS

__all__ = [
    "INTEGRAL_SCALE_S",
    "OBS_LIMIT",
    "RATE_SCALE_S",
    "Departure",
    "Envelope",
    "ObservationLayout",
    "RewardTerm",
    "RewardWeights",
    "TaskConfig",
    "check_keywords",
]

#: Observation entries are clipped to this magnitude (scaled units) so they stay in the Box.
OBS_LIMIT = 1000.0
#: Time constant that turns an integrated error into an observation: obs = int(e) dt / (T * scale).
INTEGRAL_SCALE_S = 10.0
#: Time constant that turns a rate into an observation: obs = rate * T / scale (1000 ft -> 100 ft/s).
RATE_SCALE_S = 10.0

OBSERVATION_MODES = ("outputs", "full")
INTEGRAL_MODES = ("none", "measured", "true_sensed")  # index = the kernel's integral code
PLANTS = ("nonlinear", "linear")  # index = the kernel's plant code
REWARDS = ("tracking", "quadratic")  # index = the kernel's reward code
ACTION_MODES = ("absolute", "incremental")  # index = the kernel's action code


class Departure(IntEnum):
    """Why an episode terminated (0: it did not), in the order the kernel checks them."""

    NONE = 0
    NON_FINITE_STATE = 1
    ALPHA_OUT_OF_ENVELOPE = 2
    ALTITUDE_OUT_OF_ENVELOPE = 3
    AIRSPEED_OUT_OF_ENVELOPE = 4
    DYNAMIC_PRESSURE_OUT_OF_ENVELOPE = 5

    @property
    def reason(self) -> str | None:
        """The ``info["termination"]`` string (``None`` for no departure)."""
        return None if self is Departure.NONE else self.name.lower()


class RewardTerm(IntEnum):
    """Columns of the reward-term array, named as in ``info["reward_terms"]``."""

    TRACKING_H = 0
    TRACKING_V = 1
    EFFORT = 2
    DEPARTURE = 3
    SURVIVAL = 4
    ACTION_RATE = 5

    @property
    def key(self) -> str:
        """The ``info["reward_terms"]`` key."""
        return {"TRACKING_H": "tracking_h", "TRACKING_V": "tracking_V"}.get(self.name, self.name.lower())


def _number(name: str, value: Any, *, lower: float = -math.inf, strict: bool = False) -> float:
    """``value`` as a finite float ``>= lower`` (``> lower`` if ``strict``), else ``ValueError``."""
    allowed = f"a finite number {'>' if strict else '>='} {lower:g}" if lower > -math.inf else "a finite number"
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be {allowed}, got {value!r}")
    number = float(value)
    if not math.isfinite(number) or number < lower or (strict and number == lower):
        raise ValueError(f"{name} must be {allowed}, got {value!r}")
    return number


def _flag(name: str, value: Any) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def _choice(name: str, value: Any, allowed: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in allowed:
        raise ValueError(f"{name}={value!r} is not allowed; allowed: {allowed}")
    return value


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the reward terms (all reported in ``info["reward_terms"]``), each finite and >= 0.

    The defaults are those of ``reward="tracking"``; :meth:`for_reward` gives each reward's.
    With ``reward="tracking"`` (seed of the TU Delft clipped linear reward), per flown step::

        reward = 1 - h * min(|e_h| / 1000 ft, 1) - V * min(|e_V| / 100 ft/s, 1)
                   - action_rate * mean_i(|a_i - a_i,prev|) / 2 - effort * mean_i(a_i^2)

    so that with the default weights (their sum is 1) every flown step earns in [0, 1] and the
    return is a time-weighted, linear tracking error, like the leaderboard's nMAE. With
    ``reward="quadratic"`` (v0's reward)::

        reward = -(h (e_h / 1000 ft)^2 + V (e_V / 100 ft/s)^2) - effort |a|^2 - action_rate mean_i(|da_i|) / 2

    ``e`` are the TRUE tracking errors. On departure the episode ends, the step earns no
    survival term and ``departure_term = -(departure + departure_per_step * steps left)``: with
    ``"tracking"`` the lost future survival already makes departing the worst outcome, and the
    lump ``departure`` = 5 is five times the worst per-step cost; with ``"quadratic"``
    ``departure_per_step`` = 4 per step left, so that ending an episode early never pays.
    """

    h: float = 0.45
    V: float = 0.45
    effort: float = 0.0
    action_rate: float = 0.1
    departure: float = 5.0
    departure_per_step: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, _number(f"reward_weights.{f.name}", getattr(self, f.name), lower=0.0))

    @classmethod
    def for_reward(cls, reward: str) -> RewardWeights:
        """The default weights of ``reward`` (one of :data:`REWARDS`)."""
        if reward == "quadratic":
            return cls(h=1.0, V=1.0, effort=0.01, action_rate=0.0, departure=0.0, departure_per_step=4.0)
        return cls()


def _bounds(name: str, value: Any) -> tuple[float, float]:
    if not isinstance(value, (tuple, list, np.ndarray)) or len(value) != 2:
        raise ValueError(f"{name} must be a (low, high) pair of finite numbers, got {value!r}")
    lo, hi = (_number(name, v) for v in value)
    if not lo < hi:
        raise ValueError(f"{name} must be a (low, high) pair with low < high, got {value!r}")
    return lo, hi


@dataclass(frozen=True)
class Envelope:
    """Departure bounds (absolute values, each a ``(low, high)`` pair with ``low < high``).

    Leaving any of them terminates the episode.
    """

    alpha_deg: tuple[float, float] = (-10.0, 15.0)
    q_bar_psf: tuple[float, float] = (500.0, 5000.0)
    h_ft: tuple[float, float] = (60_000.0, 110_000.0)
    V_ftps: tuple[float, float] = (5000.0, 11_000.0)

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, _bounds(f"envelope.{f.name}", getattr(self, f.name)))

    def as_array(self) -> np.ndarray:
        """``[alpha lo, hi (deg), h lo, hi, V lo, hi, q_bar lo, hi]`` in the kernel's order of checks."""
        return np.array([*self.alpha_deg, *self.h_ft, *self.V_ftps, *self.q_bar_psf])


def _dataclass_from(cls: type, value: Any, name: str, default: Any = None) -> Any:
    """``value`` as a ``cls``: ``None`` gives ``default`` (or ``cls()``), a dict overrides its fields."""
    base = cls() if default is None else default
    if value is None:
        return base
    if isinstance(value, cls):
        return value
    if isinstance(value, dict):
        allowed = {f.name for f in fields(cls)}
        unknown = sorted(set(value) - allowed)
        if unknown:
            raise ValueError(f"{name} got unknown keys {unknown}; allowed: {sorted(allowed)}")
        return cls(**{**asdict(base), **value})
    raise ValueError(f"{name} must be a {cls.__name__} or a dict, got {type(value).__name__}")


@dataclass(frozen=True)
class ObservationLayout:
    """Names and scales of the observation entries, and where each block starts.

    Blocks, in order: ``meas_*`` (the measured states, deviations from trim), ``ref_h``,
    ``ref_V``, ``err_h``, ``err_V``, then ``int_err_h``, ``int_err_V`` unless the integral is
    ``"none"``, then ``last_action_*`` if requested (with incremental actions: the current
    normalized input), then ``ref_rate_h``, ``ref_rate_V`` (the prefilter's rates),
    ``ref_acc_h``, ``ref_acc_V`` (its accelerations) and ``meas_rate_h``, ``meas_rate_V`` (the
    measured outputs' change over the last control period / ``control_dt``) if requested.
    ``obs = value / scale``, clipped to ``+/- OBS_LIMIT``.
    """

    names: tuple[str, ...]
    scales: tuple[float, ...]
    measured_states: tuple[int, ...]

    @classmethod
    def build(
        cls,
        vehicle: Vehicle,
        observation: str,
        integral: str,
        include_last_action: bool,
        reference_rate: bool = False,
        output_rates: bool = False,
        reference_acceleration: bool = False,
    ) -> ObservationLayout:
        scales = vehicle.state_scales
        names = vehicle.state_names
        measured = tuple(vehicle.output_states) if observation == "outputs" else tuple(range(vehicle.n_states))
        if measured != tuple(range(measured[0], measured[0] + len(measured))):
            raise ValueError(f"measured states must be contiguous, got {measured}")
        outputs = vehicle.output_states
        blocks = [(f"meas_{names[i]}", scales[i]) for i in measured]
        blocks += [(f"ref_{names[i]}", scales[i]) for i in outputs]
        blocks += [(f"err_{names[i]}", scales[i]) for i in outputs]
        if integral != "none":
            blocks += [(f"int_err_{names[i]}", INTEGRAL_SCALE_S * scales[i]) for i in outputs]
        if include_last_action:
            blocks += [(f"last_action_{n}", 1.0) for n in vehicle.input_names]
        if reference_rate:
            blocks += [(f"ref_rate_{names[i]}", scales[i] / RATE_SCALE_S) for i in outputs]
        if reference_acceleration:
            blocks += [(f"ref_acc_{names[i]}", scales[i] / RATE_SCALE_S**2) for i in outputs]
        if output_rates:
            blocks += [(f"meas_rate_{names[i]}", scales[i] / RATE_SCALE_S) for i in outputs]
        return cls(tuple(n for n, _ in blocks), tuple(float(s) for _, s in blocks), measured)

    @property
    def size(self) -> int:
        """Number of entries."""
        return len(self.names)


@cache
def _trimmed(vehicle_name: str, h_ft: float, v_ftps: float) -> tuple[Vehicle, TrimPoint, LinearModel]:
    """Vehicle, trim and linearization, computed once per process for each condition."""
    vehicle = make_vehicle(vehicle_name)
    trim = vehicle.trim(h_ft, v_ftps)
    return vehicle, trim, vehicle.linearize(trim)


@dataclass(frozen=True, eq=False)
class TaskConfig:
    """Everything about the task that is fixed for the life of an env.

    Build it with :meth:`from_kwargs`, which validates every keyword. Arrays are read-only.
    """

    vehicle: Vehicle
    trim_point: TrimPoint
    linear_model: LinearModel
    control_dt: float
    sim_dt: float
    n_substeps: int
    integrator: str
    etd: np.ndarray
    observation: str
    integral: str
    include_last_action: bool
    reference_rate: bool
    output_rates: bool
    reference_acceleration: bool
    action_mode: str
    action_rate_per_s: float
    plant: str
    reward: str
    reward_weights: RewardWeights
    envelope: Envelope
    action_half_range: np.ndarray
    layout: ObservationLayout

    @classmethod
    def from_kwargs(
        cls,
        vehicle: str = "crm_rigid",
        control_dt: float = 0.05,
        sim_dt: float | None = None,
        integrator: str | None = None,
        observation: str = "outputs",
        integral: str = "measured",
        include_last_action: bool = False,
        reference_rate: bool = False,
        output_rates: bool = False,
        reference_acceleration: bool = False,
        action_mode: str = "absolute",
        action_rate_per_s: float = 2.0,
        plant: str = "nonlinear",
        reward: str = "tracking",
        reward_weights: RewardWeights | dict[str, float] | None = None,
        envelope: Envelope | dict[str, Any] | None = None,
        phi_range: float = 0.25,
        delta_e_range_deg: float = 15.0,
        trim_h_ft: float = CRM_TRIM_H_FT,
        trim_V_ftps: float = CRM_TRIM_V_FTPS,
    ) -> TaskConfig:
        """Validate the keywords and derive the trim point, linearization and layout."""
        vehicle_obj, trim, linear = _trimmed(
            _choice("vehicle", vehicle, tuple(_vehicle_names())),
            _number("trim_h_ft", trim_h_ft, lower=0.0, strict=True),
            _number("trim_V_ftps", trim_V_ftps, lower=0.0, strict=True),
        )
        control_dt = _number("control_dt", control_dt, lower=0.0, strict=True)
        modes = getattr(vehicle_obj.params, "n_modes", 0)
        plant = _choice("plant", plant, PLANTS)
        integrator = _choice(
            "integrator", integrator or ("etdrk4" if modes and plant == "nonlinear" else "rk4"), INTEGRATORS
        )
        if plant == "linear" and integrator != "rk4":
            raise ValueError(f"integrator={integrator!r} is not allowed with plant='linear'; allowed: ('rk4',)")
        if sim_dt is None:
            sim_dt = min(default_sim_dt(vehicle_obj, integrator), control_dt)
        sim_dt = _number("sim_dt", sim_dt, lower=0.0, strict=True)
        n_substeps = round(control_dt / sim_dt)
        if n_substeps < 1 or not math.isclose(n_substeps * sim_dt, control_dt, rel_tol=1e-9):
            raise ValueError(f"sim_dt={sim_dt!r} must divide control_dt={control_dt!r} into a whole number of steps")
        observation = _choice("observation", observation, OBSERVATION_MODES)
        integral = _choice("integral", integral, INTEGRAL_MODES)
        include_last_action = _flag("include_last_action", include_last_action)
        reference_rate = _flag("reference_rate", reference_rate)
        output_rates = _flag("output_rates", output_rates)
        reference_acceleration = _flag("reference_acceleration", reference_acceleration)
        action_mode = _choice("action_mode", action_mode, ACTION_MODES)
        action_rate_per_s = _number("action_rate_per_s", action_rate_per_s, lower=0.0, strict=True)
        # an incremental action moves the input: the agent must see where it is
        include_last_action = include_last_action or action_mode == "incremental"
        reward = _choice("reward", reward, REWARDS)
        half = np.array(
            [
                _number("phi_range", phi_range, lower=0.0, strict=True),
                math.radians(_number("delta_e_range_deg", delta_e_range_deg, lower=0.0, strict=True)),
            ]
        )
        half.setflags(write=False)
        sim_dt = control_dt / n_substeps
        layout = ObservationLayout.build(
            vehicle_obj, observation, integral, include_last_action, reference_rate, output_rates,
            reference_acceleration,
        )  # fmt: skip
        return cls(
            vehicle=vehicle_obj,
            trim_point=trim,
            linear_model=linear,
            control_dt=control_dt,
            sim_dt=sim_dt,
            n_substeps=n_substeps,
            integrator=integrator,
            etd=_etd(vehicle_obj, sim_dt) if integrator == "etdrk4" and modes else np.zeros((0, 0, 0)),
            observation=observation,
            integral=integral,
            include_last_action=include_last_action,
            reference_rate=reference_rate,
            output_rates=output_rates,
            reference_acceleration=reference_acceleration,
            action_mode=action_mode,
            action_rate_per_s=action_rate_per_s,
            plant=plant,
            reward=reward,
            reward_weights=_dataclass_from(
                RewardWeights, reward_weights, "reward_weights", RewardWeights.for_reward(reward)
            ),
            envelope=_dataclass_from(Envelope, envelope, "envelope"),
            action_half_range=half,
            layout=layout,
        )


@cache
def _etd_cached(name: str, omega: tuple[float, ...], zeta: tuple[float, ...], h: float) -> np.ndarray:
    coefficients = etdrk4_coefficients(modal_matrix(omega, zeta), h)
    coefficients.setflags(write=False)
    return coefficients


def _etd(vehicle: Vehicle, h: float) -> np.ndarray:
    """ETDRK4 matrices of the vehicle's elastic modes for a step ``h`` (cached per process)."""
    params = vehicle.params
    return _etd_cached(vehicle.name, tuple(params.omega), tuple(params.zeta), h)


def check_keywords(task: dict[str, Any], others: tuple[str, ...]) -> None:
    """Raise ``ValueError`` for keywords in ``task`` that :meth:`TaskConfig.from_kwargs` does not take.

    ``others`` are the caller's own keywords, listed as allowed in the message.
    """
    names = tuple(inspect.signature(TaskConfig.from_kwargs).parameters)
    unknown = sorted(set(task) - set(names))
    if unknown:
        raise ValueError(f"unknown keyword arguments {unknown}; allowed: {[*others, *names]}")


def _vehicle_names() -> list[str]:
    from hv_envs.models import VEHICLES

    return sorted(VEHICLES)
