"""Vehicle descriptors: one object that bundles a model's pure functions for the env and designs."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from enum import IntEnum
from functools import cache
from typing import Any

import numpy as np

from hv_envs.models import crm, crm_flexible
from hv_envs.models.linearize import linearize
from hv_envs.models.trim import TrimPoint

__all__ = ["VEHICLES", "LinearModel", "Vehicle", "make_vehicle"]

#: Published CRM design point (models.md §2.4): q_bar = 2000 lbf/ft^2.
CRM_TRIM_H_FT = 85_000.0
CRM_TRIM_V_FTPS = 7702.0808
#: Typical deviation of each rigid state, used to scale observations:
#: h 1000 ft, V 100 ft/s, alpha 1 deg, theta 1 deg, q 1 deg/s.
RIGID_STATE_SCALES = (1000.0, 100.0, float(np.deg2rad(1.0)), float(np.deg2rad(1.0)), float(np.deg2rad(1.0)))
#: Typical deviation of each elastic mode (eta ft, eta_dot ft/s), about 1/20 of the static
#: deflection's order and omega_1 times that for the rate.
FLEXIBLE_MODE_SCALES = (0.1, 2.0)


@dataclass(frozen=True, eq=False)
class LinearModel:
    """Linearization ``xdot = A dx + B du``, ``y = C dx`` about a trim point (deviations)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    trim: TrimPoint


@dataclass(frozen=True)
class Vehicle:
    """A vehicle model: pure dynamics plus trim, linearization, layouts and actuator range.

    Attributes
    ----------
    name : str
        Registry key, e.g. ``"crm_rigid"``.
    label : str
        Human-readable name used in docs and the leaderboard.
    params : object
        Frozen parameter dataclass passed to ``dynamics``.
    dynamics : callable
        ``dynamics(x, u, params) -> xdot``; accepts ``(n_x,)`` or batched ``(N, n_x)`` arrays.
    trim_fn : callable
        ``trim_fn(h, V, params) -> TrimPoint``.
    state_layout : IntEnum subclass
        Names and order of the state vector.
    input_lower, input_upper : tuple of float
        Physical input range ``[Phi, delta_e rad]``: Phi in [0.05, 1.2] (upper from [S8], lower
        from the FAHV literature, models.md §3), delta_e in [-30, 30] deg ([S8]).
    default_sim_dt : float, s
        Integration step that resolves the fastest mode.
    output_states : tuple of int
        Indices of the tracked outputs ``[h, V]``.
    state_scales : tuple of float
        Typical deviation of each state (observation scaling), state units.
    """

    name: str
    label: str
    params: Any
    dynamics: Callable[[np.ndarray, np.ndarray, Any], np.ndarray]
    trim_fn: Callable[[float, float, Any], TrimPoint]
    state_layout: type[IntEnum]
    default_sim_dt: float
    input_layout: type[IntEnum] = crm.Input
    input_lower: tuple[float, float] = (0.05, float(np.deg2rad(-30.0)))
    input_upper: tuple[float, float] = (1.2, float(np.deg2rad(30.0)))
    output_states: tuple[int, ...] = field(default=(crm.RigidState.H, crm.RigidState.V))
    state_scales: tuple[float, ...] = RIGID_STATE_SCALES

    @property
    def n_states(self) -> int:
        """Number of states."""
        return len(self.state_layout)

    @property
    def state_names(self) -> tuple[str, ...]:
        """State names in layout order, lower case (``"h"``, ``"V"``, ``"alpha"``, ...)."""
        return tuple(_channel_name(m) for m in self.state_layout)

    @property
    def input_names(self) -> tuple[str, ...]:
        """Input names in layout order (``"Phi"``, ``"delta_e"``)."""
        return tuple(_channel_name(m) for m in self.input_layout)

    def f(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Evaluate the dynamics with this vehicle's parameters."""
        return self.dynamics(x, u, self.params)

    def trim(self, h: float = CRM_TRIM_H_FT, v: float = CRM_TRIM_V_FTPS) -> TrimPoint:
        """Level-flight trim at altitude ``h`` (ft) and airspeed ``v`` (ft/s)."""
        return self.trim_fn(h, v, self.params)

    def linearize(self, trim: TrimPoint) -> LinearModel:
        """Linearize about ``trim``; ``C`` selects the tracked outputs ``[h, V]``."""
        a, b = linearize(self.dynamics, trim.x, trim.u, self.params)
        c = np.zeros((len(self.output_states), self.n_states))
        c[np.arange(len(self.output_states)), list(self.output_states)] = 1.0
        return LinearModel(a, b, c, trim)

    def with_params(self, **changes: Any) -> Vehicle:
        """A copy with some parameter fields replaced."""
        return replace(self, params=replace(self.params, **changes))


_NAMES = {"H": "h", "V": "V", "PHI": "Phi"}


def _channel_name(member: IntEnum) -> str:
    return _NAMES.get(member.name, member.name.lower())


def _crm_rigid() -> Vehicle:
    return Vehicle(
        name="crm_rigid",
        label="CRM rigid (Parker et al. 2007, elastic states removed)",
        params=crm.CRMParams(),
        dynamics=crm.dynamics,
        trim_fn=crm.trim,
        state_layout=crm.RigidState,
        default_sim_dt=0.05,
    )


#: Label that must accompany the flexible vehicle wherever it appears.
FLEXIBLE_LABEL = "CRM flexible (calibrated; the published coupling table is not reproduced)"


@cache
def _calibrated(n_modes: int) -> crm_flexible.FlexibleCRMParams:
    target = crm_flexible.FlexibleCalibration() if n_modes == 2 else crm_flexible.FlexibleCalibration.three_modes()
    return crm_flexible.calibrate(target)


def _crm_flexible(n_modes: int = 2) -> Vehicle:
    layout = crm_flexible.FlexibleState if n_modes == 2 else crm_flexible.FlexibleState3
    return Vehicle(
        name="crm_flexible" if n_modes == 2 else "crm_flexible_3mode",
        label=FLEXIBLE_LABEL if n_modes == 2 else FLEXIBLE_LABEL.replace("flexible", "flexible, 3 modes", 1),
        params=_calibrated(n_modes),
        dynamics=crm_flexible.dynamics,
        trim_fn=crm_flexible.trim,
        state_layout=layout,
        # RK4 error against solve_ivp (rtol 1e-10) over 10 s of closed-loop flight with a
        # varying input: 2.2e-7 (2 modes, 0.005 s) and 5.3e-8 (3 modes, 0.0025 s) of each state's
        # size or typical deviation, whichever is larger (tests/hv_envs/test_flexible.py).
        default_sim_dt=0.005 if n_modes == 2 else 0.0025,
        state_scales=RIGID_STATE_SCALES + n_modes * FLEXIBLE_MODE_SCALES,
    )


#: Vehicle factories by name.
VEHICLES: dict[str, Callable[[], Vehicle]] = {
    "crm_rigid": _crm_rigid,
    "crm_flexible": _crm_flexible,
    "crm_flexible_3mode": lambda: _crm_flexible(3),
}


def make_vehicle(name: str) -> Vehicle:
    """Build a registered vehicle by name.

    Raises
    ------
    ValueError
        If ``name`` is not in :data:`VEHICLES`.
    """
    if name not in VEHICLES:
        raise ValueError(f"vehicle={name!r} is not registered; allowed: {sorted(VEHICLES)}")
    return VEHICLES[name]()
