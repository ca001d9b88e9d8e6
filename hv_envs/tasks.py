"""Task pieces as plain data: step commands, the reference prefilter and bounded disturbances.

A :class:`Command` is a schedule of step levels of altitude and airspeed (deviations from trim)
that passes through the second-order prefilter ``wn^2 / (s^2 + 2 zeta wn s + wn^2)`` of both
papers (seed 000: zeta = 0.95, wn = 0.03 rad/s; seed 001, eq. (27): zeta = 0.9, wn = 0.1 rad/s);
the prefilter output is the reference ``y_ref`` to track (its exact discretization is
:func:`hv_envs.core.episode.prefilter_coefficients`, stepped in the task core). A
:class:`Disturbance` is an additive term on the state derivatives, seed 000's ``omega(t)`` in
eq. (6).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

__all__ = [
    "DISTURBANCE_PRESETS",
    "Command",
    "Disturbance",
    "disturbance_args",
    "disturbance_derivative",
]


def _finite(name: str, value: Any) -> float:
    """``value`` as a finite float, or a ``ValueError`` naming ``name`` (strings and bools refused)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(float(value)):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def _sequence(name: str, value: Any) -> tuple[Any, ...]:
    if isinstance(value, (str, bytes, dict)) or not isinstance(value, (list, tuple, np.ndarray)):
        raise ValueError(f"{name} must be a list of numbers, got {value!r}")
    return tuple(value)


def from_mapping(cls: type, data: Any, required: tuple[str, ...] = ()) -> Any:
    """Build the dataclass ``cls`` from a dict of its fields.

    A non-dict, an unknown key or a missing ``required`` key is a ``ValueError`` naming it (the
    one check behind every plain-data ``from_dict`` of the package).
    """
    if not isinstance(data, dict):
        raise ValueError(f"{cls.__name__} must be a {cls.__name__} or a dict, got {type(data).__name__}: {data!r}")
    names = [f.name for f in fields(cls)]
    unknown = sorted(set(data) - set(names))
    if unknown:
        raise ValueError(f"{cls.__name__} got unknown keys {unknown}; allowed: {names}")
    missing = [name for name in required if name not in data]
    if missing:
        raise ValueError(f"{cls.__name__} is missing the required keys {missing} in {data!r}")
    return cls(**data)


@dataclass(frozen=True)
class Command:
    """Step schedule of the tracked outputs, as deviations from trim.

    Attributes
    ----------
    times_s : tuple of float, s
        Times at which each level starts, strictly increasing, the first ``>= 0``.
    h_ft : tuple of float, ft
        Altitude level from each time on (deviation from trim altitude).
    V_ftps : tuple of float, ft/s
        Airspeed level from each time on (deviation from trim airspeed).
    zeta : float
        Prefilter damping ratio, ``> 0``.
    omega_n : float, rad/s
        Prefilter natural frequency, ``> 0``.
    h_range_ft, V_range_ftps : (float, float) or None
        If given, every level of that channel is drawn per episode, uniformly in the range,
        from the env's command stream (used to randomize training and the held-out scenarios).
    random_sign : bool
        If True, each channel's schedule is multiplied by a sign drawn per episode, ``+1`` or
        ``-1`` with probability 1/2 each, after the levels (a climb or a descent, a speed-up or
        a slow-down). With ranges of positive sizes this draws the step's size and its sign.
    """

    times_s: tuple[float, ...] = (0.0,)
    h_ft: tuple[float, ...] = (1000.0,)
    V_ftps: tuple[float, ...] = (100.0,)
    zeta: float = 0.9
    omega_n: float = 0.1
    h_range_ft: tuple[float, float] | None = None
    V_range_ftps: tuple[float, float] | None = None
    random_sign: bool = False

    def __post_init__(self) -> None:
        for name in ("times_s", "h_ft", "V_ftps"):
            values = _sequence(f"Command.{name}", getattr(self, name))
            object.__setattr__(self, name, tuple(_finite(f"Command.{name}[{i}]", v) for i, v in enumerate(values)))
        n = len(self.times_s)
        if n == 0 or len(self.h_ft) != n or len(self.V_ftps) != n:
            raise ValueError(
                "Command.times_s, h_ft and V_ftps must be non-empty and of equal length, got "
                f"{len(self.times_s)}, {len(self.h_ft)}, {len(self.V_ftps)}"
            )
        if self.times_s[0] < 0 or any(b <= a for a, b in zip(self.times_s, self.times_s[1:], strict=False)):
            raise ValueError(f"Command.times_s must start at >= 0 and increase strictly, got {self.times_s}")
        for name in ("zeta", "omega_n"):
            if not _finite(f"Command.{name}", getattr(self, name)) > 0:
                raise ValueError(f"Command.{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("h_range_ft", "V_range_ftps"):
            rng = getattr(self, name)
            if rng is not None:
                values = _sequence(f"Command.{name}", rng)
                if len(values) != 2:
                    raise ValueError(f"Command.{name} must be (low, high), got {rng!r}")
                lo, hi = (_finite(f"Command.{name}[{i}]", v) for i, v in enumerate(values))
                if lo > hi:
                    raise ValueError(f"Command.{name} must be (low, high) with low <= high, got {rng}")
                object.__setattr__(self, name, (lo, hi))
        if not isinstance(self.random_sign, (bool, np.bool_)):
            raise ValueError(f"Command.random_sign must be True or False, got {self.random_sign!r}")
        object.__setattr__(self, "random_sign", bool(self.random_sign))

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (JSON-serialisable)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Command:
        """Inverse of :meth:`to_dict`; a non-dict or an unknown key raises ``ValueError`` naming it."""
        return from_mapping(cls, data)

    @property
    def random(self) -> bool:
        """Whether :meth:`levels` draws anything."""
        return self.random_sign or self.h_range_ft is not None or self.V_range_ftps is not None

    def levels(self, rng: np.random.Generator) -> np.ndarray:
        """Levels for one episode, shape ``(n_steps, 2)`` as ``[dh ft, dV ft/s]``.

        Draws from ``rng``, in this order: the h levels ``~ U[h_range_ft]`` (``n_steps`` draws)
        if ``h_range_ft`` is given, the V levels likewise, then, if ``random_sign``, the two
        signs ``1 - 2 * rng.integers(0, 2, size=2)`` for ``[h, V]``.
        """
        levels = np.column_stack((self.h_ft, self.V_ftps)).astype(float)
        for column, rng_bounds in enumerate((self.h_range_ft, self.V_range_ftps)):
            if rng_bounds is not None:
                levels[:, column] = rng.uniform(rng_bounds[0], rng_bounds[1], size=len(self.times_s))
        if self.random_sign:
            levels *= 1 - 2 * rng.integers(0, 2, size=2)
        return levels


DISTURBANCE_KINDS = ("none", "seed000", "gust")


@dataclass(frozen=True)
class Disturbance:
    """Bounded additive disturbance on the rigid state derivatives (seed 000, eq. (6)).

    Kinds
    -----
    ``"none"``
        No disturbance.
    ``"seed000"``
        Seed 000's ``omega(t) = [2 sin t, 3 cos t, 0.3 sin t, 0.3 sin t, 0.5 sin t]`` on
        ``[h_dot ft/s, V_dot ft/s^2, alpha_dot, theta_dot, q_dot]``, times ``scale``. The paper
        gives no units. With ``angles_in_deg=True`` (default) the angular entries are read as
        deg/s and deg/s^2: read as rad, the alpha_dot term alone swings alpha by +/-17 deg at
        1 rad/s, outside every envelope of this vehicle.
    ``"gust"``
        A 1-cosine vertical gust ``w(t) = (A/2)(1 - cos(2 pi (t - start)/length))`` on
        ``start <= t <= start + length``, entering as ``alpha_dot += w_dot / V_trim`` so that
        it shifts alpha by ``w / V`` while it blows. ``A = scale * 30 ft/s``.
    """

    kind: str = "none"
    scale: float = 1.0
    angles_in_deg: bool = True
    start_s: float = 20.0
    length_s: float = 4.0

    def __post_init__(self) -> None:
        if not (isinstance(self.kind, str) and self.kind in DISTURBANCE_KINDS):
            raise ValueError(f"Disturbance.kind={self.kind!r} is not allowed; allowed: {DISTURBANCE_KINDS}")
        if not (_finite("Disturbance.scale", self.scale) >= 0):
            raise ValueError(f"Disturbance.scale must be >= 0, got {self.scale!r}")
        if not (_finite("Disturbance.start_s", self.start_s) >= 0):
            raise ValueError(f"Disturbance.start_s must be >= 0, got {self.start_s!r}")
        if not (_finite("Disturbance.length_s", self.length_s) > 0):
            raise ValueError(f"Disturbance.length_s must be > 0, got {self.length_s!r}")
        if not isinstance(self.angles_in_deg, (bool, np.bool_)):
            raise ValueError(f"Disturbance.angles_in_deg must be True or False, got {self.angles_in_deg!r}")

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (JSON-serialisable)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Disturbance:
        """Inverse of :meth:`to_dict`; a non-dict or an unknown key raises ``ValueError`` naming it."""
        return from_mapping(cls, data)

    @property
    def active(self) -> bool:
        """Whether this disturbance is ever non-zero."""
        return self.kind != "none" and self.scale > 0


#: Gust amplitude at ``scale = 1``, ft/s (about 0.22 deg of alpha at V = 7700 ft/s).
GUST_AMPLITUDE_FTPS = 30.0


def disturbance_args(d: Disturbance, v_trim: float) -> np.ndarray:
    """The disturbance as the compiled integrator takes it: ``[code, scale, deg, start, length, v_trim]``."""
    from hv_envs.models.kernels import DISTURBANCE_CODES

    return np.array(
        [DISTURBANCE_CODES[d.kind] if d.active else 0, d.scale, float(d.angles_in_deg), d.start_s, d.length_s, v_trim]
    )


def disturbance_derivative(d: Disturbance, t: float, v_trim: float, n_states: int) -> np.ndarray:
    """The disturbance's contribution to ``xdot`` at time ``t``, shape ``(n_states,)``.

    Acts on the five rigid states; elastic states (if any) get zero. Evaluated by the same
    compiled function the integrator uses (:func:`hv_envs.models.kernels.disturbance_into`).
    """
    from hv_envs.models.kernels import disturbance_into

    out = np.zeros(n_states)
    args = disturbance_args(d, v_trim)
    disturbance_into(int(args[0]), args[1], bool(args[2]), args[3], args[4], t, v_trim, out)
    return out


# Named disturbance presets, so that scenarios can refer to them by name.
DISTURBANCE_PRESETS: dict[str, Disturbance] = {
    "none": Disturbance("none"),
    "seed000": Disturbance("seed000"),
    "gust": Disturbance("gust"),
}
