"""Vehicle models: pure numpy dynamics, trim and linearization (no gymnasium import)."""

from hv_envs.models import kernels
from hv_envs.models.crm import CRMParams, Input, RigidState
from hv_envs.models.integrators import rk4_step
from hv_envs.models.linearize import linearize
from hv_envs.models.trim import TrimError, TrimPoint
from hv_envs.models.vehicle import VEHICLES, LinearModel, Vehicle, make_vehicle

__all__ = [
    "VEHICLES",
    "CRMParams",
    "Input",
    "LinearModel",
    "RigidState",
    "TrimError",
    "TrimPoint",
    "Vehicle",
    "kernels",
    "linearize",
    "make_vehicle",
    "rk4_step",
]
