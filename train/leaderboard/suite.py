"""The scenario suites: which scenarios each vehicle flies, on which seeds, and the jobs a policy gets.

A job is one episode of one policy (:class:`~train.leaderboard.jobs.Job`). A policy flies every
scenario of its vehicles that its information track can observe, on the id of the scenario's
fault target (:func:`hv_envs.env_id_for`; a zoo agent on the id it was trained on). A
deterministic scenario (nothing drawn per episode) is flown on the first seed only: its other
seeds would replay it bit for bit.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from functools import cache

import hv_envs
from hv_envs.faults import SCENARIOS
from hv_envs.models.vehicle import make_vehicle
from train.leaderboard.jobs import Job
from train.leaderboard.registry import PolicySpec

__all__ = ["SUITES", "SUITE_VERSION", "Filters", "Suite", "build_jobs", "observable"]

#: Version of the scenario suite, recorded in every record and in LEADERBOARD.md. 1: fixed-size
#: held-out faults (seeds replayed one episode); 2: held-out faults calibrated by effect on
#: lqr_integral, with sizes, onsets and commands drawn per seed, information tracks; 3: ten seeds
#: per randomized scenario.
SUITE_VERSION = 3

#: Held-out scenarios of the default suite: the medium tier of every tiered kind, every single-tier
#: kind, and the three tiers of the actuator loss for the severity plot (the full suite flies all).
_DEFAULT_HELD_OUT = (
    "sensor_bias_h_medium",
    "sensor_drift_V_medium",
    "sensor_noise_h_medium",
    "sensor_noise_V_medium",
    "sensor_noise_alpha_q_medium",
    "sensor_drift_alpha_medium",
    "sensor_drift_q_medium",
    "actuator_gain_easy",
    "actuator_gain_medium",
    "actuator_gain_hard",
    "actuator_limit_Phi_medium",
    "combined_medium",
    "actuator_rate_Phi",
    "actuator_stuck_elevator",
    "actuator_stuck_offset_elevator",
    "actuator_limit_elevator",
    "actuator_rate_elevator",
    "sensor_frozen_h",
    "midflight_actuator_loss",
)
_LEADERBOARD_SCENARIOS = tuple(sorted(n for n, s in SCENARIOS.items() if s.family != "validation"))

#: The seeds of the default suite's randomized scenarios (also the zoo cards' and the calibration's).
DEFAULT_SEEDS = tuple(range(10))


@dataclass(frozen=True)
class Suite:
    """Scenarios per vehicle and the evaluation seeds."""

    name: str
    seeds: tuple[int, ...]
    scenarios: dict[str, tuple[str, ...]]

    def seeds_for(self, scenario: str) -> tuple[int, ...]:
        """Seeds flown on ``scenario``: all of them, or the first for a deterministic scenario."""
        return self.seeds if SCENARIOS[scenario].random else self.seeds[:1]


SUITES = {
    "default": Suite(
        "default",
        DEFAULT_SEEDS,
        {
            "crm_rigid": (
                "nominal",
                "seed000_sensor_gain",
                "seed000_sensor_gain_calm",
                "seed001_sensor_gain",
                "seed001_actuator_gain",
                *_DEFAULT_HELD_OUT,
            ),
            # seed 000 is a rigid-vehicle paper; its 500 s scenarios are left to --suite full here
            "crm_flexible": ("nominal", "seed001_sensor_gain", "seed001_actuator_gain", *_DEFAULT_HELD_OUT),
        },
    ),
    "full": Suite("full", DEFAULT_SEEDS, {v: _LEADERBOARD_SCENARIOS for v in ("crm_rigid", "crm_flexible")}),
    "smoke": Suite("smoke", (0,), {"crm_rigid": ("nominal", "sensor_bias_h_medium")}),
}


def target(scenario: str) -> str:
    """The fault target a scenario's id has: ``"actuator"`` if every fault is an actuator's, else ``"sensor"``."""
    faults = SCENARIOS[scenario].faults
    return "actuator" if faults and all(f.target == "actuator" for f in faults) else "sensor"


@cache
def _outputs(vehicle: str) -> frozenset[str]:
    v = make_vehicle(vehicle)
    return frozenset(v.state_names[i] for i in v.output_states)


def observable(scenario: str, track: str, vehicle: str) -> bool:
    """Whether a policy of ``track`` can see the scenario's faults at all.

    The ``outputs`` track measures h and V only: a scenario whose every fault corrupts another
    sensor (alpha, q) changes nothing it observes, so it is not flown there.
    """
    faults = SCENARIOS[scenario].faults
    if track != "outputs" or not faults:
        return True
    return any(f.target == "actuator" or f.channel in _outputs(vehicle) | {"all"} for f in faults)


@dataclass(frozen=True)
class Filters:
    """What a run flies of a suite (``None``: everything): vehicles, tracks, scenarios or families, seeds."""

    vehicles: tuple[str, ...] | None = None
    tracks: tuple[str, ...] | None = None
    scenarios: tuple[str, ...] | None = None
    seeds: tuple[int, ...] | None = None

    def keeps(self, vehicle: str, track: str, scenario: str) -> bool:
        """Whether a job of ``vehicle``, ``track`` and ``scenario`` passes (a scenario passes by name or family)."""
        sc = SCENARIOS[scenario]
        return (
            (self.vehicles is None or vehicle in self.vehicles)
            and (self.tracks is None or track in self.tracks)
            and (self.scenarios is None or scenario in self.scenarios or sc.family in self.scenarios)
        )


def build_jobs(suite: Suite, specs: Iterable[PolicySpec], filters: Filters = Filters()) -> list[Job]:
    """Every (policy, env id, scenario, seed) of the suite that the policy can fly and observe, and ``filters`` keep."""
    jobs = []
    for spec in specs:
        for vehicle, scenarios in suite.scenarios.items():
            if vehicle not in spec.vehicles:
                continue
            for scenario in scenarios:
                if not observable(scenario, spec.track, vehicle) or not filters.keeps(vehicle, spec.track, scenario):
                    continue
                env_id = hv_envs.env_id_for(vehicle, target(scenario))
                if spec.env_ids is not None and env_id not in spec.env_ids:
                    env_id = spec.env_ids[0]  # a zoo agent flies every scenario of its vehicle on its own id
                seeds = suite.seeds_for(scenario)
                if filters.seeds is not None:
                    seeds = tuple(s for s in seeds if s in filters.seeds)
                jobs.extend(
                    Job(spec.name, env_id, scenario, seed, dict(spec.env_kwargs), SUITE_VERSION) for seed in seeds
                )
    return jobs
