"""Runtime fault objects built from :class:`FaultSpec` by the :data:`FAULT_TYPES` registry.

Each fault acts on one channel of a vector (a measured state or an applied input) and has one
life-cycle: ``reset(rng)`` at episode start (draws its factor from its own generator),
``advance(dt)`` once per control period (random walks), ``apply(t, value)`` to corrupt a value,
and ``info(t)`` for the ground truth the env reports in ``info["faults"]``.

Draws at ``reset``, in this order, from the fault's own generator: the magnitude
``m ~ U[lo, hi]`` if the spec has ``bounds``, then the onset ``t_on ~ U[lo, hi]`` if it has
``onset_range_s`` (otherwise ``t_on = onset_s``). Nothing else is drawn at reset; noise and
random walks draw from the same generator during the episode.

Time profile: the fault's *severity* ``s(t)`` is 0 before ``t_on``, rises linearly to 1 over
``ramp_s``, and returns to 0 from ``t_on + duration_s`` on. A gain ``f`` acts as
``1 + s (f - 1)``; a bias ``b`` as ``s b``; a drift rate ``r`` as ``s r (t - t_on)``; noise of
standard deviation ``sigma`` as ``s sigma N(0, 1)``. The holding and clipping kinds (frozen,
stuck, stuck_offset, limit with ``s = 1``, rate_limit) act whenever ``s > 0``; see each class.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from hv_envs.faults.spec import FaultSpec

__all__ = ["FAULT_TYPES", "Fault", "build_fault"]


class Fault:
    """Base class: life-cycle and time profile shared by every kind.

    Parameters
    ----------
    spec : FaultSpec
        The data this fault is built from (``channel`` already expanded, never ``"all"``).
    index : int
        Position of the channel in the vector the fault corrupts.
    nominal : float
        Trim value of the channel (reference point of ``about="trim"`` gains and of limits).
    half_range : float
        Action half-range of the channel (actuators; used by ``limit``).
    """

    def __init__(self, spec: FaultSpec, index: int, nominal: float, half_range: float = math.inf) -> None:
        self.spec = spec
        self.index = index
        self.nominal = float(nominal)
        self.half_range = float(half_range)
        self.value = math.nan if spec.magnitude is None else spec.magnitude
        self._rng: np.random.Generator | None = None
        self._set_onset(spec.onset_s)

    def _set_onset(self, onset: float) -> None:
        self.onset = float(onset)
        self._end = math.inf if self.spec.duration_s is None else self.onset + self.spec.duration_s

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode: take the fault's own generator; draw the magnitude, then the onset (if ranged)."""
        self._rng = rng
        if self.spec.bounds is not None:
            lo, hi = self.spec.bounds
            self.value = float(rng.uniform(lo, hi))
        if self.spec.onset_range_s is not None:
            lo, hi = self.spec.onset_range_s
            self._set_onset(float(rng.uniform(lo, hi)))

    def advance(self, dt: float) -> None:
        """Move a random-walk factor by one control period (reflected into the bounds)."""
        if self.spec.variation != "random_walk":
            return
        lo, hi = self.spec.bounds
        width = hi - lo
        if width == 0:
            return
        step = self.spec.walk_std * width * math.sqrt(dt) * float(self._rng.standard_normal())
        # Reflect into [lo, hi]: fold onto a period of 2 * width.
        folded = (self.value + step - lo) % (2.0 * width)
        self.value = lo + (folded if folded <= width else 2.0 * width - folded)

    def severity(self, t: float) -> float:
        """Fault severity ``s(t)`` in [0, 1]."""
        if t < self.onset or t >= self._end:
            return 0.0
        if self.spec.ramp_s > 0:
            return min(1.0, (t - self.onset) / self.spec.ramp_s)
        return 1.0

    def apply(self, t: float, value: float) -> float:
        """Return the corrupted ``value`` at time ``t`` (s)."""
        raise NotImplementedError

    def info(self, t: float) -> dict[str, Any]:
        """Ground truth at time ``t``: what, where, when it starts (s), whether active, and the current factor."""
        s = self.severity(t)
        return {
            "target": self.spec.target,
            "channel": self.spec.channel,
            "kind": self.spec.kind,
            "onset_s": self.onset,
            "active": s > 0,
            "severity": s,
            "value": self.value,
        }


class Gain(Fault):
    """Loss of accuracy (sensor) or of effectiveness (actuator): multiply by ``f``."""

    def apply(self, t: float, value: float) -> float:
        s = self.severity(t)
        if s == 0.0:
            return value
        f = 1.0 + s * (self.value - 1.0)
        if self.spec.about == "trim":
            return self.nominal + f * (value - self.nominal)
        return f * value


class Bias(Fault):
    """Constant offset ``b`` (channel units)."""

    def apply(self, t: float, value: float) -> float:
        return value + self.severity(t) * self.value


class Drift(Fault):
    """Offset growing at rate ``r`` (channel units per second) from onset."""

    def apply(self, t: float, value: float) -> float:
        s = self.severity(t)
        return value + s * self.value * (t - self.onset) if s > 0 else value


class Noise(Fault):
    """Additive white noise of standard deviation ``sigma``, from the fault's own generator."""

    def apply(self, t: float, value: float) -> float:
        s = self.severity(t)
        return value + s * self.value * float(self._rng.standard_normal()) if s > 0 else value


class Hold(Fault):
    """Frozen sensor / stuck actuator: hold the value the channel had at onset.

    ``y(t) = c(t_1)`` for every ``t`` with ``s(t) > 0``, where ``t_1`` is the first time after
    onset at which the fault is applied and ``c`` the value entering the fault; ``info["value"]``
    is the held value (NaN before onset).
    """

    def reset(self, rng: np.random.Generator) -> None:
        super().reset(rng)
        self.offset = 0.0 if math.isnan(self.value) else self.value
        self.value = math.nan

    def apply(self, t: float, value: float) -> float:
        if self.severity(t) == 0.0:
            return value
        if math.isnan(self.value):
            self.value = value + self.offset
        return self.value


class StuckOffset(Hold):
    """Actuator stuck at its onset position plus an offset ``b`` (input units, rad for the elevator).

    ``u(t) = c(t_1) + b`` while ``s(t) > 0`` (``t_1`` as in :class:`Hold`): a jam that moves the
    surface by ``b`` as it happens. ``b`` is the magnitude, or drawn in ``bounds`` at reset
    (before the onset); ``info["value"]`` is the held position once the fault has acted.
    """


class RateLimit(Fault):
    """Slew-rate limit ``r`` (input units per s): the applied input moves at most ``r`` per second.

    With ``c_k`` the value entering the fault at the apply time ``t_k`` and ``u_{k-1}``, ``t_{k-1}``
    the fault's previous output and apply time (at reset: ``u = nominal`` (trim), ``t = 0``),
    ``u_k = u_{k-1} + clip(c_k - u_{k-1}, -r (t_k - t_{k-1}), r (t_k - t_{k-1}))`` while
    ``s(t_k) > 0``, and ``u_k = c_k`` otherwise. Every call updates ``u_{k-1}, t_{k-1}``, so at
    an onset the input leaves the last passed value at the limited rate. With a control period
    ``dt`` that is ``|u_k - u_{k-1}| <= r dt``.
    """

    def reset(self, rng: np.random.Generator) -> None:
        super().reset(rng)
        self._last_u, self._last_t = self.nominal, 0.0

    def apply(self, t: float, value: float) -> float:
        if self.severity(t) > 0.0:
            step = self.value * (t - self._last_t)
            value = min(max(value, self._last_u - step), self._last_u + step)
        self._last_u, self._last_t = value, t
        return value


class Limit(Fault):
    """Reduced range: clip to ``nominal +/- m * half_range`` (``m`` = fraction kept)."""

    def apply(self, t: float, value: float) -> float:
        s = self.severity(t)
        if s == 0.0:
            return value
        width = (1.0 - s * (1.0 - self.value)) * self.half_range
        return min(max(value, self.nominal - width), self.nominal + width)


#: Fault classes by ``(target, kind)``.
FAULT_TYPES: dict[tuple[str, str], type[Fault]] = {
    ("sensor", "gain"): Gain,
    ("sensor", "bias"): Bias,
    ("sensor", "drift"): Drift,
    ("sensor", "frozen"): Hold,
    ("sensor", "noise"): Noise,
    ("actuator", "gain"): Gain,
    ("actuator", "bias"): Bias,
    ("actuator", "stuck"): Hold,
    ("actuator", "stuck_offset"): StuckOffset,
    ("actuator", "limit"): Limit,
    ("actuator", "rate_limit"): RateLimit,
}


def build_fault(spec: FaultSpec, index: int, nominal: float, half_range: float = math.inf) -> Fault:
    """Build the runtime fault for ``spec`` (channel already resolved to ``index``)."""
    return FAULT_TYPES[(spec.target, spec.kind)](spec, index, nominal, half_range)
