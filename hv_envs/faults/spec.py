"""Fault specifications as plain, frozen, JSON-round-trippable data."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any

__all__ = ["ACTUATOR_CHANNELS", "FAULT_KINDS", "SENSOR_CHANNELS", "FaultSpec"]

#: Sensor channels: every state name of every vehicle, plus ``"all"`` (each state of the vehicle).
SENSOR_CHANNELS = (
    "all",
    "h",
    "V",
    "alpha",
    "theta",
    "q",
    "eta1",
    "eta1_dot",
    "eta2",
    "eta2_dot",
    "eta3",
    "eta3_dot",
)
#: Actuator channels (inputs), plus ``"all"``.
ACTUATOR_CHANNELS = ("all", "Phi", "delta_e")

#: Allowed kinds per target, with the allowed range of ``magnitude`` (and of ``bounds``).
#: ``None`` means the kind takes no magnitude.
FAULT_KINDS: dict[str, dict[str, tuple[float, float] | None]] = {
    "sensor": {
        # measured = f * true (seed 000's F = diag(f_i), eq. (8)); 0 = dead sensor, 1 = healthy,
        # above 1 = over-reading calibration error.
        "gain": (0.0, 2.0),
        "bias": (-math.inf, math.inf),  # added offset, channel units (ft, ft/s, rad, rad/s)
        "drift": (-math.inf, math.inf),  # offset growing at this rate, channel units per s
        "frozen": None,  # holds the value read at onset
        "noise": (0.0, math.inf),  # standard deviation of added white noise, channel units
    },
    "actuator": {
        # applied = f * commanded (loss of effectiveness, seed 001's F_a, Assumption 1)
        "gain": (0.0, 1.0),
        "bias": (-math.inf, math.inf),  # added offset, input units (-, rad)
        "stuck": None,  # holds the position at onset
        "limit": (0.0, 1.0),  # fraction of the deviation range about trim that remains
    },
}

_ABOUT = ("trim", "zero")
_VARIATION = ("constant", "random_walk")


@dataclass(frozen=True)
class FaultSpec:
    """One sensor or actuator fault, as data.

    Attributes
    ----------
    target : {"sensor", "actuator"}
        Sensor faults corrupt what every policy observes; actuator faults act between the
        commanded and the applied input.
    channel : str
        A state name for sensors (``"h"``, ``"V"``, ``"alpha"``, ``"theta"``, ``"q"``,
        ``"eta1"``, ...) or an input name for actuators (``"Phi"``, ``"delta_e"``); ``"all"``
        expands to every channel of the vehicle, each with an independent draw.
    kind : str
        Sensor: ``gain``, ``bias``, ``drift``, ``frozen``, ``noise``. Actuator: ``gain``,
        ``bias``, ``stuck``, ``limit``. Units of the magnitude are listed in
        :data:`FAULT_KINDS`.
    magnitude : float or None
        Fixed fault size. Exactly one of ``magnitude`` and ``bounds`` is given for kinds that
        take a size; neither for ``frozen`` and ``stuck``.
    bounds : (float, float) or None
        The unknown factor of seed 001 (Assumptions 1–2): drawn uniformly per episode from the
        env's fault stream (``variation="constant"``) or moved as a random walk reflected into
        the bounds (``"random_walk"``).
    variation : {"constant", "random_walk"}
        How a ``bounds`` fault evolves within an episode.
    walk_std : float
        Random-walk standard deviation per sqrt(second), as a fraction of ``hi - lo``.
    onset_s : float, s
        Time at which the fault starts (nothing changes before it).
    ramp_s : float, s
        Linear ramp from healthy to full size after onset (incipient fault); 0 = abrupt.
    duration_s : float or None, s
        Fault lasts this long after onset, then clears; ``None`` = permanent.
    about : {"trim", "zero"}
        Reference point of a ``gain`` fault. ``"trim"`` (default) scales the deviation from trim,
        ``y_m = y* + f (y - y*)``, the quantity the papers' linear designs measure
        (``y_F = F C x`` with ``x`` a deviation). ``"zero"`` scales the total physical signal,
        ``y_m = f y``.
    """

    target: str
    channel: str
    kind: str
    magnitude: float | None = None
    bounds: tuple[float, float] | None = None
    variation: str = "constant"
    walk_std: float = 0.0
    onset_s: float = 0.0
    ramp_s: float = 0.0
    duration_s: float | None = None
    about: str = "trim"

    def __post_init__(self) -> None:
        if self.target not in FAULT_KINDS:
            raise ValueError(f"FaultSpec.target={self.target!r} is not allowed; allowed: {tuple(FAULT_KINDS)}")
        kinds = FAULT_KINDS[self.target]
        if self.kind not in kinds:
            raise ValueError(
                f"FaultSpec.kind={self.kind!r} is not allowed for target={self.target!r}; allowed: {tuple(kinds)}"
            )
        channels = SENSOR_CHANNELS if self.target == "sensor" else ACTUATOR_CHANNELS
        if self.channel not in channels:
            raise ValueError(
                f"FaultSpec.channel={self.channel!r} is not allowed for target={self.target!r}; allowed: {channels}"
            )
        allowed = kinds[self.kind]
        if allowed is None:
            if self.magnitude is not None or self.bounds is not None:
                raise ValueError(f"FaultSpec kind={self.kind!r} takes no magnitude or bounds")
            if self.ramp_s != 0:
                raise ValueError(f"FaultSpec.ramp_s must be 0 for kind={self.kind!r}, got {self.ramp_s!r}")
        else:
            if (self.magnitude is None) == (self.bounds is None):
                raise ValueError(f"FaultSpec kind={self.kind!r} needs exactly one of magnitude and bounds")
            lo_ok, hi_ok = allowed
            if self.magnitude is not None:
                object.__setattr__(self, "magnitude", self._in_range("magnitude", self.magnitude, allowed))
            else:
                if len(self.bounds) != 2:
                    raise ValueError(f"FaultSpec.bounds must be (low, high), got {self.bounds!r}")
                lo = self._in_range("bounds[0]", self.bounds[0], allowed)
                hi = self._in_range("bounds[1]", self.bounds[1], allowed)
                if lo > hi:
                    raise ValueError(f"FaultSpec.bounds must have low <= high, got {self.bounds!r}")
                object.__setattr__(self, "bounds", (lo, hi))
        if self.variation not in _VARIATION:
            raise ValueError(f"FaultSpec.variation={self.variation!r} is not allowed; allowed: {_VARIATION}")
        if self.variation == "random_walk" and self.bounds is None:
            raise ValueError("FaultSpec.variation='random_walk' needs bounds")
        if self.about not in _ABOUT:
            raise ValueError(f"FaultSpec.about={self.about!r} is not allowed; allowed: {_ABOUT}")
        for name in ("walk_std", "onset_s", "ramp_s"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"FaultSpec.{name} must be finite and >= 0, got {getattr(self, name)!r}")
            object.__setattr__(self, name, value)
        if self.duration_s is not None:
            value = float(self.duration_s)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"FaultSpec.duration_s must be None or finite and > 0, got {self.duration_s!r}")
            object.__setattr__(self, "duration_s", value)

    def _in_range(self, name: str, value: float, allowed: tuple[float, float]) -> float:
        value = float(value)
        lo, hi = allowed
        if not (math.isfinite(value) and lo <= value <= hi):
            raise ValueError(
                f"FaultSpec.{name}={value!r} is out of range for {self.target} {self.kind}; allowed: [{lo}, {hi}]"
            )
        return value

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form; ``FaultSpec.from_dict(spec.to_dict()) == spec``."""
        data = asdict(self)
        if data["bounds"] is not None:
            data["bounds"] = list(data["bounds"])
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> FaultSpec:
        """Build from a mapping; unknown keys raise ``ValueError`` naming them."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"FaultSpec got unknown keys {unknown}; allowed: {sorted(names)}")
        data = dict(data)
        if data.get("bounds") is not None:
            data["bounds"] = tuple(data["bounds"])
        return cls(**data)

    @classmethod
    def coerce(cls, value: FaultSpec | dict[str, Any]) -> FaultSpec:
        """Accept a spec or its dict form."""
        if isinstance(value, FaultSpec):
            return value
        if isinstance(value, dict):
            return cls.from_dict(value)
        raise ValueError(f"a fault must be a FaultSpec or a dict, got {type(value).__name__}")
