"""Sensor and actuator faults: plain-data specs, runtime objects, named scenarios."""

from hv_envs.faults.library import FAULT_TYPES, Fault, build_fault
from hv_envs.faults.scenarios import (
    HELD_OUT_COMMAND,
    SCENARIOS,
    SEED000_COMMAND,
    SEED001_COMMAND,
    SEVERITIES,
    Scenario,
    get_scenario,
)
from hv_envs.faults.spec import ACTUATOR_CHANNELS, FAULT_KINDS, NO_RAMP_KINDS, SENSOR_CHANNELS, FaultSpec

__all__ = [
    "ACTUATOR_CHANNELS",
    "FAULT_KINDS",
    "FAULT_TYPES",
    "HELD_OUT_COMMAND",
    "NO_RAMP_KINDS",
    "SCENARIOS",
    "SEED000_COMMAND",
    "SEED001_COMMAND",
    "SENSOR_CHANNELS",
    "SEVERITIES",
    "Fault",
    "FaultSpec",
    "Scenario",
    "build_fault",
    "get_scenario",
]
