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
    Faults no design assumed: sensor bias, drift, noise and freeze; actuator loss of
    effectiveness, range and rate limits, stuck and jammed elevator; a mid-flight onset; a
    combination. Each draws its fault size in its tier's band, its onset in a window and the
    command's size and sign (:data:`HELD_OUT_COMMAND`), so seeds are replicates. Tiers are
    calibrated by effect on the fault-unaware ``lqr_integral``: ``easy`` >= 1.2x its fault-free
    score, ``medium`` >= 2x, ``hard`` >= 5x or a departure (``python -m train.papers.calibrate``).
``validation``
    Held-out-like scenarios for choosing checkpoints and gains; the leaderboard never flies them.
"""

from __future__ import annotations

import json
import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hv_envs.faults.spec import FaultSpec
from hv_envs.tasks import DISTURBANCE_PRESETS, Command, Disturbance, from_mapping

__all__ = [
    "HELD_OUT_COMMAND",
    "SCENARIOS",
    "SEED000_COMMAND",
    "SEED001_COMMAND",
    "SEVERITIES",
    "Scenario",
    "get_scenario",
]

#: Seed 001's climbing manoeuvre: +1000 ft and +100 ft/s through zeta = 0.9, wn = 0.1 rad/s.
SEED001_COMMAND = Command(times_s=(0.0,), h_ft=(1000.0,), V_ftps=(100.0,), zeta=0.9, omega_n=0.1)

#: Seed 000's step-and-switch (40 km -> 20 km and 3500 -> 1500 m/s at 250 s, non-physical for
#: this trim; models.md §5.4) scaled to +/-1000 ft and +/-100 ft/s about trim, switched at 250 s,
#: through seed 000's prefilter zeta = 0.95, wn = 0.03 rad/s.
SEED000_COMMAND = Command(times_s=(0.0, 250.0), h_ft=(1000.0, -1000.0), V_ftps=(100.0, -100.0), zeta=0.95, omega_n=0.03)

#: The validation set's switched command (seed 000's form with other levels and switch time).
VALIDATION_SWITCH_COMMAND = Command(
    times_s=(0.0, 100.0), h_ft=(-800.0, 800.0), V_ftps=(-80.0, 80.0), zeta=0.95, omega_n=0.03
)
#: The long validation command: seed 000's horizon (a level held for minutes, then reversed) at other
#: levels and switch time, for policies that depart only after the 100-200 s of the other scenarios.
VALIDATION_LONG_SWITCH_COMMAND = Command(
    times_s=(0.0, 240.0), h_ft=(-900.0, 900.0), V_ftps=(-90.0, 90.0), zeta=0.95, omega_n=0.03
)

FAMILIES = ("nominal", "design", "held_out", "validation")
SEVERITIES = ("easy", "medium", "hard")

#: The held-out command: a climb or descent of 800-1200 ft and a speed change of 80-120 ft/s,
#: size and sign drawn per episode, through seed 001's prefilter.
HELD_OUT_COMMAND = Command(h_range_ft=(800.0, 1200.0), V_range_ftps=(80.0, 120.0), random_sign=True)
#: Onset window of the held-out faults that start during the climb, s.
ONSET_WINDOW_S = (10.0, 30.0)
#: Onset window of the permanent elevator jams: after the climb transients, s.
LATE_ONSET_WINDOW_S = (60.0, 80.0)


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
        return from_mapping(cls, data, required=("name", "description", "family"))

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
    out += _held_out() + _validation()
    return {s.name: s for s in out}


def _deg(*values: float) -> tuple[float, ...]:
    return tuple(float(np.radians(v)) for v in values)


def _tiered(
    base: str,
    text: str,
    make: Callable[[tuple[float, float]], tuple[FaultSpec, ...]],
    bands: dict[str, tuple],
    **kw: Any,
) -> list[Scenario]:
    """One held-out scenario per tier; ``make(band)`` gives the faults, ``text`` takes ``{lo}``/``{hi}``."""
    return [
        Scenario(
            f"{base}_{tier}",
            text.format(lo=band[0], hi=band[1]),
            "held_out",
            faults=make(band),
            command=HELD_OUT_COMMAND,
            severity=tier,
        )
        for tier, band in bands.items()
    ]


def _held_out() -> list[Scenario]:
    """The held-out suite, calibrated by effect on the fault-unaware ``lqr_integral`` (``train.papers.calibrate``).

    Bands are the ranges each tier draws its magnitude from (per episode, per channel); onsets
    are drawn in :data:`ONSET_WINDOW_S` (or :data:`LATE_ONSET_WINDOW_S`) and the command's size
    and sign in :data:`HELD_OUT_COMMAND`. Kinds whose effect on the reference jumps from nothing
    to a departure (every elevator fault: the airframe is pitch-unstable and the reference flies
    the climb on Phi) have one tier only, the one their effect reaches while the vehicle is still
    recoverable in principle; ``train.papers.calibrate`` shows a fault-aware design flying them where one
    exists. Single tiers and why:

    * elevator stuck (at its position, or jammed at an offset) for the rest of the flight, range
      limit, rate limit, and a frozen altitude sensor: the reference is unaffected by short or small
      faults and departs just beyond (``python -m train.papers.calibrate --probes``: stuck 3 s, range
      +/-1.8 deg, rate 0.15 deg/s: 1.00x; frozen 15 s: 1.4x); only ``hard``. A fault-aware LQR
      flies each (Phi-only design for the stuck elevator, slower integral action for the others).
    * ``midflight_actuator_loss``: a loss to 0.45 departs (Phi can no longer give the trim thrust,
      ``f Phi_max < Phi_trim`` below about 0.52, uncontrollable for any controller); the largest
      recoverable loss degrades the reference < 2x, so ``easy`` only.
    * ``sensor_bias_alpha`` and ``sensor_frozen_q`` (full observation): an alpha bias up to 1 deg or a
      frozen alpha sensor leave the reference within 1.12x (its integrators absorb them), 2.5 deg
      departs; a frozen q departs. A q bias up to 2.5 deg/s stays within 1.10x and is not in the
      suite, nor is a frozen alpha. Sensor faults leave the vehicle itself unchanged, so a
      controller that knows them (subtracts the bias, stops using the frozen channel) flies the
      fault-free episode: each is recoverable in principle; ``hard`` only.
    * ``actuator_rate_Phi``: the effect is not monotonic in the rate and jumps with the command's
      direction (0.015/s: 1.35x, 0.002/s: 3.9x on the mean, never 5x); the band that bites on every
      vehicle is ``medium``.
    """
    window = {"onset_range_s": ONSET_WINDOW_S}
    out = _tiered(
        "sensor_bias_h",
        "Altitude sensor bias drawn in [{lo:g}, {hi:g}] ft from an onset drawn in 10-30 s",
        lambda b: (_sensor("h", "bias", bounds=b, **window),),
        {"easy": (150.0, 200.0), "medium": (400.0, 500.0), "hard": (1300.0, 1600.0)},
    )
    out += _tiered(
        "sensor_drift_V",
        "Airspeed sensor drift drawn in [{lo:g}, {hi:g}] ft/s per s from an onset drawn in 10-30 s",
        lambda b: (_sensor("V", "drift", bounds=b, **window),),
        {"easy": (0.2, 0.3), "medium": (0.9, 1.1), "hard": (3.0, 4.0)},
    )
    out += _tiered(
        "sensor_noise_h",
        "Altitude sensor white noise, standard deviation drawn in [{lo:g}, {hi:g}] ft",
        lambda b: (_sensor("h", "noise", bounds=b),),
        {"easy": (60.0, 70.0), "medium": (90.0, 110.0), "hard": (250.0, 300.0)},
    )
    out += _tiered(
        "sensor_noise_V",
        "Airspeed sensor white noise, standard deviation drawn in [{lo:g}, {hi:g}] ft/s",
        lambda b: (_sensor("V", "noise", bounds=b),),
        {"easy": (18.0, 22.0), "medium": (30.0, 35.0), "hard": (80.0, 100.0)},
    )
    out += _tiered(
        "sensor_noise_alpha_q",
        "alpha and q sensor white noise (full observation), standard deviation drawn in "
        "[{lo:.2g}, {hi:.2g}] rad, rad/s",
        lambda b: (_sensor("alpha", "noise", bounds=b), _sensor("q", "noise", bounds=b)),
        {"easy": _deg(0.1, 0.12), "medium": _deg(0.2, 0.25), "hard": _deg(0.6, 0.8)},
    )
    out += _tiered(
        "sensor_drift_alpha",
        "Angle-of-attack sensor drift (full observation) drawn in [{lo:.2g}, {hi:.2g}] rad/s from an onset "
        "drawn in 10-30 s",
        lambda b: (_sensor("alpha", "drift", bounds=b, **window),),
        {"easy": _deg(0.03, 0.04), "medium": _deg(0.08, 0.1), "hard": _deg(0.3, 0.4)},
    )
    out += _tiered(
        "sensor_drift_q",
        "Pitch-rate sensor drift (full observation) drawn in [{lo:.2g}, {hi:.2g}] rad/s per s from an onset "
        "drawn in 10-30 s",
        lambda b: (_sensor("q", "drift", bounds=b, **window),),
        {"easy": _deg(0.1, 0.12), "medium": _deg(0.35, 0.45), "hard": _deg(1.5, 2.0)},
    )
    out += _tiered(
        "actuator_gain",
        "Phi and elevator effectiveness, each drawn in [{lo:g}, {hi:g}], of the total input (about zero)",
        lambda b: (_actuator("all", "gain", bounds=b, about="zero"),),
        {"easy": (0.70, 0.74), "medium": (0.62, 0.66), "hard": (0.53, 0.56)},
    )
    out += _tiered(
        "actuator_limit_Phi",
        "Phi (engine) range reduced to a fraction drawn in [{lo:g}, {hi:g}] of its deviation range about trim",
        lambda b: (_actuator("Phi", "limit", bounds=b),),
        {"easy": (0.38, 0.45), "medium": (0.25, 0.3), "hard": (0.05, 0.08)},
    )
    for tier, phi, bias in (
        ("easy", (0.85, 0.9), (50.0, 80.0)),
        ("medium", (0.75, 0.8), (150.0, 200.0)),
        ("hard", (0.6, 0.65), (500.0, 700.0)),
    ):
        out.append(
            Scenario(
                f"combined_{tier}",
                f"Phi effectiveness in [{phi[0]:g}, {phi[1]:g}] (about zero), h and V sensor gains 0.9, an altitude "
                f"bias in [{bias[0]:g}, {bias[1]:g}] ft from an onset in 10-30 s, a gust",
                "held_out",
                faults=(
                    _actuator("Phi", "gain", bounds=phi, about="zero"),
                    _sensor("h", "gain", magnitude=0.9),
                    _sensor("V", "gain", magnitude=0.9),
                    _sensor("h", "bias", bounds=bias, **window),
                ),
                command=HELD_OUT_COMMAND,
                disturbance=Disturbance("gust"),
                severity=tier,
            )
        )
    late = {"onset_range_s": LATE_ONSET_WINDOW_S}
    single = [
        (
            "actuator_rate_Phi",
            "medium",
            "Phi (engine) slew rate limited to a rate drawn in [0.008, 0.011] per s",
            (_actuator("Phi", "rate_limit", bounds=(0.008, 0.011)),),
        ),
        (
            "actuator_stuck_elevator",
            "hard",
            "Elevator stuck for the rest of the flight at its position at an onset drawn in 60-80 s",
            (_actuator("delta_e", "stuck", **late),),
        ),
        (
            "actuator_stuck_offset_elevator",
            "hard",
            "Elevator jams for the rest of the flight at its position plus an offset drawn in [0.1, 0.3] deg, "
            "at an onset drawn in 60-80 s",
            (_actuator("delta_e", "stuck_offset", bounds=_deg(0.1, 0.3), **late),),
        ),
        (
            "actuator_limit_elevator",
            "hard",
            "Elevator range reduced to a fraction drawn in [0.06, 0.07] of its deviation range about trim "
            "(+/-0.9 to 1.05 deg)",
            (_actuator("delta_e", "limit", bounds=(0.06, 0.07)),),
        ),
        (
            "actuator_rate_elevator",
            "hard",
            "Elevator slew rate limited to a rate drawn in [0.08, 0.1] deg/s",
            (_actuator("delta_e", "rate_limit", bounds=_deg(0.08, 0.1)),),
        ),
        (
            "sensor_frozen_h",
            "hard",
            "Altitude sensor frozen for the rest of the flight from an onset drawn in 20-40 s",
            (_sensor("h", "frozen", onset_range_s=(20.0, 40.0)),),
        ),
        (
            "sensor_bias_alpha",
            "hard",
            "Angle-of-attack sensor bias (full observation) drawn in [2.5, 3] deg from an onset drawn in 10-30 s",
            (_sensor("alpha", "bias", bounds=_deg(2.5, 3.0), onset_range_s=ONSET_WINDOW_S),),
        ),
        (
            "sensor_frozen_q",
            "hard",
            "Pitch-rate sensor frozen for the rest of the flight (full observation) from an onset drawn in 20-40 s",
            (_sensor("q", "frozen", onset_range_s=(20.0, 40.0)),),
        ),
        (
            "midflight_actuator_loss",
            "easy",
            "Mid-flight loss of Phi and elevator effectiveness (about zero) ramping over 5 s from an onset drawn "
            "in 20-40 s to factors drawn in [0.53, 0.56]",
            (_actuator("all", "gain", bounds=(0.53, 0.56), about="zero", onset_range_s=(20.0, 40.0), ramp_s=5.0),),
        ),
    ]
    out += [
        Scenario(name, text, "held_out", faults=faults, command=HELD_OUT_COMMAND, severity=tier)
        for name, tier, text, faults in single
    ]
    return out


def _validation() -> list[Scenario]:
    """Scenarios for choosing checkpoints and gains, never flown by the leaderboard.

    Same kinds as held-out bases (or a design scenario's) but other sizes and onsets, so that a
    choice made on them is not a choice made on the test set.
    """
    hv_gains = (_sensor("h", "gain", bounds=(0.42, 0.58)), _sensor("V", "gain", bounds=(0.42, 0.58)))
    return [
        Scenario(
            "validation_nominal",
            "Validation: no fault; a climb or descent of 800-1200 ft and 80-120 ft/s, size and sign drawn",
            "validation",
            command=HELD_OUT_COMMAND,
        ),
        Scenario(
            "validation_sensor_gain",
            "Validation: h and V sensor gains drawn in [0.42, 0.58], a descent-then-climb switched at 100 s "
            "through seed 000's prefilter, omega(t) disturbance",
            "validation",
            faults=hv_gains,
            command=VALIDATION_SWITCH_COMMAND,
            disturbance=Disturbance("seed000"),
            duration_s=200.0,
        ),
        Scenario(
            "validation_sensor_gain_long",
            "Validation: h and V sensor gains drawn in [0.42, 0.58], a descent-then-climb of 900 ft and 90 ft/s "
            "switched at 240 s through seed 000's prefilter, omega(t) disturbance, 480 s",
            "validation",
            faults=hv_gains,
            command=VALIDATION_LONG_SWITCH_COMMAND,
            disturbance=Disturbance("seed000"),
            duration_s=480.0,
        ),
        Scenario(
            "validation_sensor_gain_calm",
            "Validation: validation_sensor_gain without the omega(t) disturbance",
            "validation",
            faults=hv_gains,
            command=VALIDATION_SWITCH_COMMAND,
            duration_s=200.0,
        ),
        Scenario(
            "validation_sensor_bias_h",
            "Validation: altitude sensor bias drawn in [200, 300] ft from an onset drawn in 40-60 s",
            "validation",
            faults=(_sensor("h", "bias", bounds=(200.0, 300.0), onset_range_s=(40.0, 60.0)),),
            command=HELD_OUT_COMMAND,
        ),
        *_sensor_validation(),
        Scenario(
            "validation_sensor_gain_all",
            "Validation: every measured channel's gain drawn in [0.5, 0.95] (seed 001's sensor fault, inside "
            "its bounds), a climb or descent of 800-1200 ft and 80-120 ft/s",
            "validation",
            faults=(_sensor("all", "gain", bounds=(0.5, 0.95)),),
            command=HELD_OUT_COMMAND,
        ),
        Scenario(
            "validation_actuator_gain",
            "Validation: Phi and elevator effectiveness drawn in [0.6, 0.64] (about zero)",
            "validation",
            faults=(_actuator("all", "gain", bounds=(0.6, 0.64), about="zero"),),
            command=HELD_OUT_COMMAND,
        ),
        *_actuator_validation(),
    ]


def _sensor_validation() -> list[Scenario]:
    """One sensor fault each, at sizes between the held-out tiers' and other onsets."""
    specs = [
        (
            "validation_sensor_drift_alpha",
            "Validation: angle-of-attack sensor drift (full observation) drawn in [0.05, 0.065] deg/s from an onset "
            "drawn in 40-60 s",
            (_sensor("alpha", "drift", bounds=_deg(0.05, 0.065), onset_range_s=(40.0, 60.0)),),
        ),
        (
            "validation_sensor_noise_h",
            "Validation: altitude sensor white noise, standard deviation drawn in [75, 85] ft",
            (_sensor("h", "noise", bounds=(75.0, 85.0)),),
        ),
        (
            "validation_sensor_noise_V",
            "Validation: airspeed sensor white noise, standard deviation drawn in [24, 28] ft/s",
            (_sensor("V", "noise", bounds=(24.0, 28.0)),),
        ),
    ]
    return [Scenario(name, text, "validation", faults=faults, command=HELD_OUT_COMMAND) for name, text, faults in specs]


def _actuator_validation() -> list[Scenario]:
    """The elevator faults and a Phi loss at other sizes and onsets than the held-out tiers.

    What the actuator FTC's detection thresholds and reconfiguration, and the oracle's
    designs, are chosen on (``baselines.active_actuator``, ``baselines.oracle``).
    """
    specs = [
        (
            "validation_actuator_stuck_elevator",
            "Validation: elevator stuck for the rest of the flight at its position from an onset drawn in 35-55 s",
            (_actuator("delta_e", "stuck", onset_range_s=(35.0, 55.0)),),
        ),
        (
            "validation_actuator_jam_elevator",
            "Validation: elevator jams at its position plus an offset drawn in [0.3, 0.45] deg from an onset drawn "
            "in 40-55 s",
            (_actuator("delta_e", "stuck_offset", bounds=_deg(0.3, 0.45), onset_range_s=(40.0, 55.0)),),
        ),
        (
            "validation_actuator_limit_elevator",
            "Validation: elevator range reduced to a fraction drawn in [0.075, 0.085] of its deviation range "
            "(+/-1.1 to 1.3 deg)",
            (_actuator("delta_e", "limit", bounds=(0.075, 0.085)),),
        ),
        (
            "validation_actuator_rate_elevator",
            "Validation: elevator slew rate limited to a rate drawn in [0.11, 0.13] deg/s",
            (_actuator("delta_e", "rate_limit", bounds=_deg(0.11, 0.13)),),
        ),
        (
            "validation_actuator_limit_Phi",
            "Validation: Phi (engine) range reduced to a fraction drawn in [0.32, 0.36] of its deviation range",
            (_actuator("Phi", "limit", bounds=(0.32, 0.36)),),
        ),
        (
            "validation_actuator_rate_Phi",
            "Validation: Phi (engine) slew rate limited to a rate drawn in [0.013, 0.016] per s",
            (_actuator("Phi", "rate_limit", bounds=(0.013, 0.016)),),
        ),
        (
            "validation_actuator_loss_Phi",
            "Validation: Phi effectiveness (about zero) ramping over 3 s to a factor drawn in [0.6, 0.65] from an "
            "onset drawn in 15-35 s",
            (_actuator("Phi", "gain", bounds=(0.6, 0.65), about="zero", onset_range_s=(15.0, 35.0), ramp_s=3.0),),
        ),
        (
            "validation_actuator_loss_all",
            "Validation: Phi and elevator effectiveness (about zero) ramping over 4 s to factors drawn in [0.6, 0.66] "
            "from an onset drawn in 30-50 s",
            (_actuator("all", "gain", bounds=(0.6, 0.66), about="zero", onset_range_s=(30.0, 50.0), ramp_s=4.0),),
        ),
    ]
    return [Scenario(name, text, "validation", faults=faults, command=HELD_OUT_COMMAND) for name, text, faults in specs]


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
