"""What may change per episode: the scenario and its overrides, resolved into an :class:`EpisodePlan`.

``resolve_scenario`` applies the ``gym.make`` / ``reset(options=...)`` overrides (``faults``,
``command``, ``disturbance``, ``episode_s``) to a named or given scenario;
``EpisodePlan.build`` turns a scenario into the arrays the batched core copies into a row at
reset: fault slots, the command schedule, the prefilter's discretization, the disturbance and
the episode length. Plans are cached per scenario object, so a reset without options costs a
dictionary look-up, not a discretization.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Any

import gymnasium as gym
import numpy as np
from scipy.linalg import expm

from hv_envs.core.config import TaskConfig
from hv_envs.core.faults import FaultTemplate, build_template
from hv_envs.faults import FaultSpec, Scenario, get_scenario
from hv_envs.models.crm import RigidState
from hv_envs.tasks import DISTURBANCE_PRESETS, Command, Disturbance, disturbance_args

__all__ = [
    "MAX_EPISODE_STEPS",
    "RESET_OPTIONS",
    "EpisodePlan",
    "EpisodeSampler",
    "prefilter_coefficients",
    "resolve_scenario",
]

#: Keys a ``reset(options=...)`` may carry for one episode.
RESET_OPTIONS = ("scenario", "faults", "command", "disturbance", "episode_s")

#: Longest episode, in control periods: up to 2**53 every step count is exact as a float64, so the
#: kernel's time ``steps * control_dt`` moves on at every step (and the count is an int64).
MAX_EPISODE_STEPS = 2**53

#: ``sampler(rng) -> options``: draws one episode's reset options from a numpy Generator.
EpisodeSampler = Callable[[np.random.Generator], dict[str, Any]]


@lru_cache(maxsize=64)
def prefilter_coefficients(zeta: float, omega_n: float, dt: float) -> tuple[float, ...]:
    """Exact zero-order-hold discretization of ``wn^2 / (s^2 + 2 zeta wn s + wn^2)``.

    The command level is piecewise constant over a control period, so
    ``z[k+1] = Ad z[k] + Bd r[k]`` is exact for ``z = [y, y_dot]``. Returns
    ``(Ad00, Ad01, Ad10, Ad11, Bd0, Bd1)``. Cached: it depends only on the configuration.
    """
    block = np.zeros((3, 3))
    block[:2, :2] = [[0.0, 1.0], [-(omega_n**2), -2.0 * zeta * omega_n]]
    block[1, 2] = omega_n**2
    phi = expm(block * dt)
    return (*phi[:2, :2].ravel().tolist(), *phi[:2, 2].tolist())


def _episode_steps(duration_s: float, control_dt: float) -> int:
    """The episode length in control steps: ``duration_s / control_dt`` rounded.

    Raises
    ------
    ValueError
        If ``duration_s`` is shorter than one control period, or longer than
        :data:`MAX_EPISODE_STEPS` of them.
    """
    periods = duration_s / control_dt
    if periods < 1.0 - 1e-9:  # the tolerance forgives round-off in a duration computed as a multiple of control_dt
        raise ValueError(
            f"episode_s={duration_s!r} is not allowed; allowed: at least one control period "
            f"(control_dt={control_dt!r} s)"
        )
    if periods > MAX_EPISODE_STEPS:
        raise ValueError(
            f"episode_s={duration_s!r} is not allowed; allowed: at most 2**53 control periods "
            f"({MAX_EPISODE_STEPS * control_dt:.6g} s at control_dt={control_dt!r} s), the longest episode whose "
            "step count is exact in float64 time"
        )
    return round(periods)


def _warn_unreachable_faults(faults: Sequence[FaultSpec], control_dt: float, end_s: float) -> None:
    """Warn about faults that act at no step, or at one step at most.

    A fault whose earliest onset is at or after the episode's end ``end_s`` never fires; one
    that lasts less than one control period falls between the steps, or on one of them. The
    warning is Gymnasium's (``gymnasium.logger.warn``), as the env's others: ``gym.logger.set_level``
    silences it, and it goes through :mod:`warnings`, so its filters apply.
    """
    for i, spec in enumerate(faults):
        name = f"fault {i} ({spec.target} {spec.channel} {spec.kind})"
        drawn = spec.onset_range_s is not None
        earliest = spec.onset_range_s[0] if drawn else spec.onset_s
        if earliest >= end_s:
            onset = f"onset_range_s={spec.onset_range_s!r}" if drawn else f"onset_s={spec.onset_s!r}"
            gym.logger.warn(f"{name}: {onset} is at or after the episode's end ({end_s:g} s); it never fires")
        if spec.duration_s is not None and spec.duration_s < control_dt:
            gym.logger.warn(
                f"{name}: duration_s={spec.duration_s!r} is shorter than one control period "
                f"(control_dt={control_dt!r} s); it acts at one step or at none"
            )


def _positive(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return float(value)


def _as_dict(name: str, value: Any) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ValueError(f"{name} must be a dataclass or a dict, got {type(value).__name__}")
    return value


def resolve_scenario(
    scenario: Any, faults: Any = None, command: Any = None, disturbance: Any = None, episode_s: Any = None
) -> Scenario:
    """The scenario with the given overrides applied (each ``None`` keeps the scenario's own)."""
    base = get_scenario(scenario)
    changes: dict[str, Any] = {}
    if faults is not None:
        if isinstance(faults, (FaultSpec, dict, str)) or not isinstance(faults, Sequence):
            raise ValueError(f"faults must be a list of FaultSpec or dicts, got {type(faults).__name__}")
        changes["faults"] = tuple(FaultSpec.coerce(f) for f in faults)
    if command is not None:
        if not isinstance(command, Command):
            command = Command.from_dict(_as_dict("command", command))
        changes["command"] = command
    if disturbance is not None:
        if isinstance(disturbance, str):
            if disturbance not in DISTURBANCE_PRESETS:
                raise ValueError(f"disturbance={disturbance!r} is not a preset; allowed: {sorted(DISTURBANCE_PRESETS)}")
            disturbance = DISTURBANCE_PRESETS[disturbance]
        elif not isinstance(disturbance, Disturbance):
            disturbance = Disturbance.from_dict(_as_dict("disturbance", disturbance))
        changes["disturbance"] = disturbance
    if episode_s is not None:
        changes["duration_s"] = _positive("episode_s", episode_s)
    return replace(base, **changes) if changes else base


def check_options(options: dict[str, Any], name: str = "reset options") -> None:
    """Raise ``ValueError`` for keys that are not :data:`RESET_OPTIONS`."""
    if not isinstance(options, dict):
        raise ValueError(f"{name} must be a dict, got {type(options).__name__}")
    unknown = sorted(set(options) - set(RESET_OPTIONS))
    if unknown:
        raise ValueError(f"{name} {unknown} are not allowed; allowed: {list(RESET_OPTIONS)}")


def check_sampler(value: Any) -> EpisodeSampler | None:
    """``value`` if it is ``None`` or callable, else ``ValueError``."""
    if value is not None and not callable(value):
        raise ValueError(f"episode_sampler must be None or a callable rng -> options, got {type(value).__name__}")
    return value


@dataclass(frozen=True, eq=False)
class EpisodePlan:
    """A scenario as the arrays a row of the core starts from (everything before the draws).

    Attributes
    ----------
    scenario : Scenario
    faults : FaultTemplate
    times_s : ndarray, shape (K,), s
        Start time of each command level.
    levels : ndarray, shape (K, 2) or None
        ``[dh ft, dV ft/s]`` per level; ``None`` when the command draws them per episode.
    prefilter : tuple of 8 floats
        The columns of :class:`hv_envs.core.kernel.Prefilter`: :func:`prefilter_coefficients` of
        the command, then ``wn^2`` ((rad/s)^2) and ``2 zeta wn`` (rad/s).
    disturbance : ndarray, shape (6,)
        :func:`hv_envs.tasks.disturbance_args`.
    max_steps : int
        Episode length in control steps: the duration over ``control_dt``, rounded.
    """

    scenario: Scenario
    faults: FaultTemplate
    times_s: np.ndarray
    levels: np.ndarray | None
    prefilter: tuple[float, ...]
    disturbance: np.ndarray
    max_steps: int

    @classmethod
    def build(cls, scenario: Scenario, config: TaskConfig) -> EpisodePlan:
        vehicle, trim = config.vehicle, config.trim_point
        template = build_template(
            scenario.faults, vehicle.state_names, vehicle.input_names, trim.x, trim.u, config.action_half_range,
            vehicle.name,
        )  # fmt: skip
        command = scenario.command
        max_steps = _episode_steps(scenario.duration_s, config.control_dt)
        _warn_unreachable_faults(scenario.faults, config.control_dt, max_steps * config.control_dt)
        return cls(
            scenario=scenario,
            faults=template,
            times_s=np.asarray(command.times_s, dtype=float),
            levels=None if command.random else np.column_stack((command.h_ft, command.V_ftps)).astype(float),
            prefilter=(
                *prefilter_coefficients(command.zeta, command.omega_n, config.control_dt),
                command.omega_n**2,
                2.0 * command.zeta * command.omega_n,
            ),
            disturbance=disturbance_args(scenario.disturbance, float(trim.x[RigidState.V])),
            max_steps=max_steps,
        )

    def draw_levels(self, command_seed: int) -> np.ndarray:
        """The episode's command levels (drawn from a generator seeded ``command_seed`` if random)."""
        if self.levels is not None:
            return self.levels
        return self.scenario.command.levels(np.random.default_rng(command_seed))
