"""Fault specifications as plain, frozen, JSON-round-trippable data."""

from __future__ import annotations

import math
import numbers
from dataclasses import asdict, dataclass
from typing import Any

from hv_envs.tasks import from_mapping

__all__ = ["ACTUATOR_CHANNELS", "FAULT_KINDS", "NO_RAMP_KINDS", "SENSOR_CHANNELS", "FaultSpec"]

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
        "stuck_offset": (-math.inf, math.inf),  # holds the position at onset plus this offset, input units
        "limit": (0.0, 1.0),  # fraction of the deviation range about trim that remains
        "rate_limit": (0.0, math.inf),  # largest rate of the applied input, input units per s (1/s, rad/s)
    },
}

#: Kinds that take no ramp: they hold or clip from onset on, with nothing to grow.
NO_RAMP_KINDS = ("frozen", "stuck", "stuck_offset", "rate_limit")

#: Fields every fault needs.
REQUIRED_FIELDS = ("target", "channel", "kind")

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
        ``bias``, ``stuck``, ``stuck_offset``, ``limit``, ``rate_limit``. Units of the magnitude
        are listed in :data:`FAULT_KINDS`; the formulas in :mod:`hv_envs.core.faults`.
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
    onset_range_s : (float, float) or None, s
        If given, the onset is drawn per episode, ``onset ~ U[low, high]``, from the fault's
        generator after its magnitude draw (``onset_s`` must then be left at 0).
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
    onset_range_s: tuple[float, float] | None = None
    ramp_s: float = 0.0
    duration_s: float | None = None
    about: str = "trim"

    def __post_init__(self) -> None:
        self._check_choices()
        allowed = FAULT_KINDS[self.target][self.kind]
        for name in ("walk_std", "onset_s", "ramp_s"):
            value = _number(f"FaultSpec.{name}", getattr(self, name))
            if value < 0:
                raise ValueError(f"FaultSpec.{name} must be finite and >= 0, got {getattr(self, name)!r}")
            object.__setattr__(self, name, value)
        if allowed is None:
            if self.magnitude is not None or self.bounds is not None:
                raise ValueError(
                    f"FaultSpec kind={self.kind!r} takes no magnitude or bounds, got magnitude={self.magnitude!r}, "
                    f"bounds={self.bounds!r}"
                )
        else:
            if (self.magnitude is None) == (self.bounds is None):
                raise ValueError(
                    f"FaultSpec kind={self.kind!r} needs exactly one of magnitude and bounds, got "
                    f"magnitude={self.magnitude!r}, bounds={self.bounds!r}"
                )
            if self.magnitude is not None:
                object.__setattr__(self, "magnitude", self._in_range("magnitude", self.magnitude, allowed))
            else:
                lo, hi = _pair("FaultSpec.bounds", self.bounds)
                object.__setattr__(
                    self, "bounds", (self._in_range("bounds[0]", lo, allowed), self._in_range("bounds[1]", hi, allowed))
                )
        if self.kind in NO_RAMP_KINDS and self.ramp_s != 0:
            raise ValueError(f"FaultSpec.ramp_s must be 0 for kind={self.kind!r}, got {self.ramp_s!r}")
        if self.variation == "random_walk" and self.bounds is None:
            raise ValueError("FaultSpec.variation='random_walk' needs bounds")
        if self.onset_range_s is not None:
            lo, hi = _pair("FaultSpec.onset_range_s", self.onset_range_s)
            if lo < 0:
                raise ValueError(f"FaultSpec.onset_range_s must be >= 0, got {self.onset_range_s!r}")
            if self.onset_s != 0:
                raise ValueError(
                    f"FaultSpec.onset_s={self.onset_s!r} and onset_range_s={self.onset_range_s!r} are exclusive; "
                    "leave onset_s at 0 when the onset is drawn"
                )
            object.__setattr__(self, "onset_range_s", (lo, hi))
        if self.duration_s is not None:
            value = _number("FaultSpec.duration_s", self.duration_s)
            if value <= 0:
                raise ValueError(f"FaultSpec.duration_s must be None or finite and > 0, got {self.duration_s!r}")
            object.__setattr__(self, "duration_s", value)

    def _check_choices(self) -> None:
        _choice("FaultSpec.target", self.target, tuple(FAULT_KINDS))
        kinds = tuple(FAULT_KINDS[self.target])
        if not (isinstance(self.kind, str) and self.kind in kinds):
            raise ValueError(
                f"FaultSpec.kind={self.kind!r} is not allowed for target={self.target!r}; allowed: {kinds}"
            )
        channels = SENSOR_CHANNELS if self.target == "sensor" else ACTUATOR_CHANNELS
        if not (isinstance(self.channel, str) and self.channel in channels):
            raise ValueError(
                f"FaultSpec.channel={self.channel!r} is not allowed for target={self.target!r}; allowed: {channels}"
            )
        _choice("FaultSpec.variation", self.variation, _VARIATION)
        _choice("FaultSpec.about", self.about, _ABOUT)

    def _in_range(self, name: str, value: Any, allowed: tuple[float, float]) -> float:
        value = _number(f"FaultSpec.{name}", value)
        lo, hi = allowed
        if not lo <= value <= hi:
            raise ValueError(
                f"FaultSpec.{name}={value!r} is out of range for {self.target} {self.kind}; allowed: [{lo}, {hi}]"
            )
        return value

    @property
    def draws(self) -> tuple[str, ...]:
        """What this fault draws at reset from its generator, in order (per expanded channel)."""
        return (("magnitude",) if self.bounds is not None else ()) + (
            ("onset",) if self.onset_range_s is not None else ()
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form; ``FaultSpec.from_dict(spec.to_dict()) == spec``."""
        data = asdict(self)
        for key in ("bounds", "onset_range_s"):
            if data[key] is not None:
                data[key] = list(data[key])
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> FaultSpec:
        """Build from a mapping; unknown or missing keys raise ``ValueError`` naming them."""
        return from_mapping(cls, data, required=REQUIRED_FIELDS)

    @classmethod
    def coerce(cls, value: FaultSpec | dict[str, Any]) -> FaultSpec:
        """Accept a spec or its dict form."""
        if isinstance(value, FaultSpec):
            return value
        return cls.from_dict(value)


def _choice(name: str, value: Any, allowed: tuple[str, ...]) -> None:
    if not (isinstance(value, str) and value in allowed):
        raise ValueError(f"{name}={value!r} is not allowed; allowed: {allowed}")


def _number(name: str, value: Any) -> float:
    """``value`` as a finite float; a ``ValueError`` naming ``name`` otherwise (strings and bools included)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return value


def _pair(name: str, value: Any) -> tuple[float, float]:
    """``(low, high)`` as finite floats with ``low <= high``."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 2:
        raise ValueError(f"{name} must be (low, high), got {value!r}")
    lo, hi = (_number(f"{name}[{i}]", v) for i, v in enumerate(value))
    if lo > hi:
        raise ValueError(f"{name} must have low <= high, got {value!r}")
    return lo, hi
