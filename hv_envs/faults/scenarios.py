"""Named scenarios: faults + command + disturbance + duration, as plain data.

Families
--------
``nominal``
    No fault.
``design``
    The fault sets the published designs assume: seed 000's ``F = diag(0.5, 0.5)`` on h and V,
    seed 001's sensor factors in [0.4, 1] on every measured channel and actuator factors in
    [0.6, 1] on both inputs.
``held_out``
    Faults no design assumed: bias, drift, frozen sensor, stuck and range-limited elevator, a
    mid-flight onset, a combination. Severity tiers ``easy``/``medium``/``hard`` where the
    size is a natural knob.
"""

from __future__ import annotations

import json
import math
import numbers
from dataclasses import dataclass, field, fields
from typing import Any

from hv_envs.faults.spec import FaultSpec
from hv_envs.tasks import DISTURBANCE_PRESETS, Command, Disturbance

__all__ = ["SCENARIOS", "SEED000_COMMAND", "SEED001_COMMAND", "Scenario", "get_scenario"]

#: Seed 001's climbing manoeuvre: +1000 ft and +100 ft/s through zeta = 0.9, wn = 0.1 rad/s.
SEED001_COMMAND = Command(times_s=(0.0,), h_ft=(1000.0,), V_ftps=(100.0,), zeta=0.9, omega_n=0.1)

#: Seed 000's step-and-switch (40 km -> 20 km and 3500 -> 1500 m/s at 250 s, non-physical for
#: this trim; models.md §5.4) scaled to +/-1000 ft and +/-100 ft/s about trim, switched at 250 s,
#: through seed 000's prefilter zeta = 0.95, wn = 0.03 rad/s.
SEED000_COMMAND = Command(times_s=(0.0, 250.0), h_ft=(1000.0, -1000.0), V_ftps=(100.0, -100.0), zeta=0.95, omega_n=0.03)

FAMILIES = ("nominal", "design", "held_out")
SEVERITIES = ("easy", "medium", "hard")


@dataclass(frozen=True)
class Scenario:
    """A task instance: which faults, which command, which disturbance, how long.

    Attributes
    ----------
    name : str
        Registry key.
    description : str
        One line for docs and the leaderboard.
    family : {"nominal", "design", "held_out"}
        Scenario family (leaderboard column).
    faults : tuple of FaultSpec
        Applied in order; several on one channel compose.
    command : Command
        Step schedule and prefilter.
    disturbance : Disturbance
        Additive disturbance on the state derivatives; a dict of its fields, or the name of one
        of :data:`hv_envs.tasks.DISTURBANCE_PRESETS` (``"none"``, ``"seed000"``, ``"gust"``).
    duration_s : float, s
        Episode length (truncation).
    severity : str or None
        Tier ``"easy"``, ``"medium"`` or ``"hard"`` where the scenario has tiers.
    """

    name: str
    description: str
    family: str
    faults: tuple[FaultSpec, ...] = ()
    command: Command = field(default_factory=lambda: SEED001_COMMAND)
    disturbance: Disturbance = field(default_factory=Disturbance)
    duration_s: float = 100.0
    severity: str | None = None

    def __post_init__(self) -> None:
        for name in ("name", "description"):
            if not isinstance(getattr(self, name), str):
                raise ValueError(f"Scenario.{name} must be a string, got {getattr(self, name)!r}")
        if not (isinstance(self.family, str) and self.family in FAMILIES):
            raise ValueError(f"Scenario.family={self.family!r} is not allowed; allowed: {FAMILIES}")
        if self.severity is not None and not (isinstance(self.severity, str) and self.severity in SEVERITIES):
            raise ValueError(f"Scenario.severity={self.severity!r} is not allowed; allowed: None or {SEVERITIES}")
        if isinstance(self.faults, (str, bytes, dict, FaultSpec)) or not isinstance(self.faults, (list, tuple)):
            raise ValueError(f"Scenario.faults must be a list of FaultSpec or dicts, got {self.faults!r}")
        object.__setattr__(self, "faults", tuple(FaultSpec.coerce(f) for f in self.faults))
        if not isinstance(self.command, Command):
            object.__setattr__(self, "command", Command.from_dict(self.command))
        if isinstance(self.disturbance, str):
            if self.disturbance not in DISTURBANCE_PRESETS:
                raise ValueError(
                    f"Scenario.disturbance={self.disturbance!r} is not a preset; allowed: a Disturbance, its dict, "
                    f"or one of {sorted(DISTURBANCE_PRESETS)}"
                )
            object.__setattr__(self, "disturbance", DISTURBANCE_PRESETS[self.disturbance])
        elif not isinstance(self.disturbance, Disturbance):
            object.__setattr__(self, "disturbance", Disturbance.from_dict(self.disturbance))
        duration = self.duration_s
        if (
            isinstance(duration, bool)
            or not isinstance(duration, numbers.Real)
            or not (math.isfinite(duration) and duration > 0)
        ):
            raise ValueError(f"Scenario.duration_s must be a finite number > 0 (s), got {duration!r}")
        object.__setattr__(self, "duration_s", float(duration))

    @property
    def random(self) -> bool:
        """Whether the scenario draws anything per episode (seeds then give different episodes).

        Fault magnitudes in ``bounds``, onsets in ``onset_range_s``, sensor noise, random
        walks, and the command's ranges and signs draw; nothing else does.
        """
        return self.command.random or any(
            f.draws or f.kind == "noise" or f.variation == "random_walk" for f in self.faults
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form."""
        return {
            "name": self.name,
            "description": self.description,
            "family": self.family,
            "faults": [f.to_dict() for f in self.faults],
            "command": self.command.to_dict(),
            "disturbance": self.disturbance.to_dict(),
            "duration_s": self.duration_s,
            "severity": self.severity,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Scenario:
        """Inverse of :meth:`to_dict`; unknown or missing keys raise ``ValueError`` naming them."""
        if not isinstance(data, dict):
            raise ValueError(f"a scenario must be a Scenario or a dict, got {type(data).__name__}: {data!r}")
        names = [f.name for f in fields(cls)]
        unknown = sorted(set(data) - set(names))
        if unknown:
            raise ValueError(f"Scenario got unknown keys {unknown}; allowed: {names}")
        missing = [name for name in ("name", "description", "family") if name not in data]
        if missing:
            raise ValueError(f"Scenario is missing the required keys {missing}")
        return cls(**data)

    def to_json(self) -> str:
        """JSON text of :meth:`to_dict`."""
        return json.dumps(self.to_dict(), sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> Scenario:
        """Inverse of :meth:`to_json`; text that is not JSON raises ``ValueError``."""
        try:
            data = json.loads(text)
        except (TypeError, json.JSONDecodeError) as err:
            raise ValueError(f"Scenario.from_json needs JSON text, got {text!r:.80} ({err})") from err
        return cls.from_dict(data)


def _sensor(channel: str, kind: str, **kw: Any) -> FaultSpec:
    return FaultSpec("sensor", channel, kind, **kw)


def _actuator(channel: str, kind: str, **kw: Any) -> FaultSpec:
    return FaultSpec("actuator", channel, kind, **kw)


def _presets() -> dict[str, Scenario]:
    out: list[Scenario] = [
        Scenario("nominal", "No fault; seed 001's climb command", "nominal"),
        Scenario(
            "seed000_sensor_gain",
            "Seed 000: F = diag(0.5, 0.5) on h and V, step-and-switch command, omega(t) disturbance",
            "design",
            faults=(_sensor("h", "gain", magnitude=0.5), _sensor("V", "gain", magnitude=0.5)),
            command=SEED000_COMMAND,
            disturbance=Disturbance("seed000"),
            duration_s=500.0,
        ),
        Scenario(
            "seed000_sensor_gain_calm",
            "Seed 000's sensor fault and command without the omega(t) disturbance",
            "design",
            faults=(_sensor("h", "gain", magnitude=0.5), _sensor("V", "gain", magnitude=0.5)),
            command=SEED000_COMMAND,
            duration_s=500.0,
        ),
        Scenario(
            "seed001_sensor_gain",
            "Seed 001: every measured channel's gain drawn in [0.4, 1]",
            "design",
            faults=(_sensor("all", "gain", bounds=(0.4, 1.0)),),
        ),
        Scenario(
            "seed001_actuator_gain",
            "Seed 001: Phi and delta_e effectiveness drawn in [0.6, 1]",
            "design",
            faults=(_actuator("all", "gain", bounds=(0.6, 1.0)),),
        ),
    ]
    for tier, bias_ft, drift, stuck_s, limit in (
        ("easy", 50.0, 0.2, 0.5, 0.6),
        ("medium", 200.0, 0.5, 1.0, 0.4),
        ("hard", 500.0, 2.0, 2.0, 0.2),
    ):
        out += [
            Scenario(
                f"sensor_bias_h_{tier}",
                f"Altitude sensor bias of +{bias_ft:g} ft from t = 20 s",
                "held_out",
                faults=(_sensor("h", "bias", magnitude=bias_ft, onset_s=20.0),),
                severity=tier,
            ),
            Scenario(
                f"sensor_drift_V_{tier}",
                f"Airspeed sensor drift of {drift:g} ft/s per s from t = 20 s",
                "held_out",
                faults=(_sensor("V", "drift", magnitude=drift, onset_s=20.0),),
                severity=tier,
            ),
            Scenario(
                f"actuator_stuck_elevator_{tier}",
                f"Elevator stuck at its t = 20 s position for {stuck_s:g} s",
                "held_out",
                faults=(_actuator("delta_e", "stuck", onset_s=20.0, duration_s=stuck_s),),
                severity=tier,
            ),
            Scenario(
                f"actuator_limit_elevator_{tier}",
                f"Elevator range reduced to {limit:.0%} of its deviation range about trim",
                "held_out",
                faults=(_actuator("delta_e", "limit", magnitude=limit),),
                severity=tier,
            ),
        ]
    out += [
        Scenario(
            "sensor_frozen_h",
            "Altitude sensor frozen at t = 30 s for 20 s, then recovers",
            "held_out",
            faults=(_sensor("h", "frozen", onset_s=30.0, duration_s=20.0),),
        ),
        Scenario(
            "midflight_elevator_loss",
            "Elevator effectiveness ramps from 1 to 0.5 over 5 s from t = 30 s",
            "held_out",
            faults=(_actuator("delta_e", "gain", magnitude=0.5, onset_s=30.0, ramp_s=5.0),),
        ),
        Scenario(
            "combined",
            "h, V sensor gains 0.7, elevator effectiveness 0.7, +100 ft altitude bias from t = 40 s, gust",
            "held_out",
            faults=(
                _sensor("h", "gain", magnitude=0.7),
                _sensor("V", "gain", magnitude=0.7),
                _actuator("delta_e", "gain", magnitude=0.7),
                _sensor("h", "bias", magnitude=100.0, onset_s=40.0),
            ),
            disturbance=Disturbance("gust"),
        ),
    ]
    return {s.name: s for s in out}


#: Every named scenario.
SCENARIOS: dict[str, Scenario] = _presets()


def get_scenario(name: str | Scenario | dict[str, Any]) -> Scenario:
    """Look up a scenario by name, or accept a :class:`Scenario` or its dict form.

    Raises
    ------
    ValueError
        If ``name`` is a string that names no scenario.
    """
    if isinstance(name, Scenario):
        return name
    if isinstance(name, dict):
        return Scenario.from_dict(name)
    if name not in SCENARIOS:
        raise ValueError(f"scenario={name!r} is not a named scenario; allowed: {sorted(SCENARIOS)}")
    return SCENARIOS[name]
