"""Sensor and actuator faults as plain data: specs and named scenarios.

The runtime (how each kind corrupts a signal, step by step) is one compiled table in
:mod:`hv_envs.core.faults`, shared by the single and the vector env.
"""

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
    "HELD_OUT_COMMAND",
    "NO_RAMP_KINDS",
    "SCENARIOS",
    "SEED000_COMMAND",
    "SEED001_COMMAND",
    "SENSOR_CHANNELS",
    "SEVERITIES",
    "FaultSpec",
    "Scenario",
    "get_scenario",
]
