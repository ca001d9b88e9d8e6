"""Runtime fault objects built from :class:`FaultSpec` by the :data:`FAULT_TYPES` registry.

Each fault acts on one channel of a vector (a measured state or an applied input) and has one
life-cycle: ``reset(rng)`` at episode start (draws its factor from its own generator),
``advance(dt)`` once per control period (random walks), ``apply(t, value)`` to corrupt a value,
and ``info(t)`` for the ground truth the env reports in ``info["faults"]``.

Time profile: the fault's *severity* ``s(t)`` is 0 before ``onset_s``, rises linearly to 1 over
``ramp_s``, and returns to 0 after ``onset_s + duration_s``. A gain ``f`` acts as
``1 + s (f - 1)``; a bias ``b`` as ``s b``; a drift rate ``r`` as ``s r (t - onset)``; noise of
standard deviation ``sigma`` as ``s sigma N(0, 1)``.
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
        self._end = math.inf if spec.duration_s is None else spec.onset_s + spec.duration_s

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode: take the fault's own generator and draw its factor if bounded."""
        self._rng = rng
        if self.spec.bounds is not None:
            lo, hi = self.spec.bounds
            self.value = float(rng.uniform(lo, hi))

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
        spec = self.spec
        if t < spec.onset_s or t >= self._end:
            return 0.0
        if spec.ramp_s > 0:
            return min(1.0, (t - spec.onset_s) / spec.ramp_s)
        return 1.0

    def apply(self, t: float, value: float) -> float:
        """Return the corrupted ``value`` at time ``t`` (s)."""
        raise NotImplementedError

    def info(self, t: float) -> dict[str, Any]:
        """Ground truth at time ``t``: what, where, whether active, and the current factor."""
        s = self.severity(t)
        return {
            "target": self.spec.target,
            "channel": self.spec.channel,
            "kind": self.spec.kind,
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
        return value + s * self.value * (t - self.spec.onset_s) if s > 0 else value


class Noise(Fault):
    """Additive white noise of standard deviation ``sigma``, from the fault's own generator."""

    def apply(self, t: float, value: float) -> float:
        s = self.severity(t)
        return value + s * self.value * float(self._rng.standard_normal()) if s > 0 else value


class Hold(Fault):
    """Frozen sensor / stuck actuator: hold the value the channel had at onset."""

    def reset(self, rng: np.random.Generator) -> None:
        super().reset(rng)
        self.value = math.nan

    def apply(self, t: float, value: float) -> float:
        if self.severity(t) == 0.0:
            return value
        if math.isnan(self.value):
            self.value = value
        return self.value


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
    ("actuator", "limit"): Limit,
}


def build_fault(spec: FaultSpec, index: int, nominal: float, half_range: float = math.inf) -> Fault:
    """Build the runtime fault for ``spec`` (channel already resolved to ``index``)."""
    return FAULT_TYPES[(spec.target, spec.kind)](spec, index, nominal, half_range)
