"""What the single and the vector env share: read-only views of their ``TaskConfig``, the actions' type check."""

from __future__ import annotations

from typing import Any

import numpy as np

from hv_envs.core import TaskConfig
from hv_envs.models import LinearModel, TrimPoint, Vehicle

__all__ = ["TaskView", "real_array"]

_NOT_REAL = np.empty(0, dtype=object)


def real_array(value: Any) -> np.ndarray:
    """``value`` as an array if it holds real numbers (bool, integer, float), else an empty object array.

    Strings and complex numbers would otherwise convert silently into the float64 actions.
    """
    try:
        array = np.asarray(value)
    except (TypeError, ValueError):  # ragged nesting
        return _NOT_REAL
    return array if array.dtype.kind in "biuf" else _NOT_REAL


class TaskView:
    """Mixin: model access and observation layout, read from ``self.task`` (a :class:`TaskConfig`)."""

    task: TaskConfig

    @property
    def vehicle(self) -> Vehicle:
        """The simulated vehicle (pure dynamics, trim, linearization)."""
        return self.task.vehicle

    @property
    def trim_point(self) -> TrimPoint:
        """The trim point the episode starts from and the deviations are taken about."""
        return self.task.trim_point

    @property
    def linear_model(self) -> LinearModel:
        """The vehicle's linearization at :attr:`trim_point`."""
        return self.task.linear_model

    @property
    def control_dt(self) -> float:
        """Control period, s."""
        return self.task.control_dt

    @property
    def sim_dt(self) -> float:
        """RK4 sub-step, s."""
        return self.task.sim_dt

    @property
    def observation_mode(self) -> str:
        """``"outputs"`` (h, V measured) or ``"full"`` (every state measured)."""
        return self.task.observation

    @property
    def integral_mode(self) -> str:
        """``"measured"``, ``"true_sensed"`` or ``"none"``."""
        return self.task.integral

    @property
    def action_half_range(self) -> np.ndarray:
        """``[Phi, delta_e rad]`` deviation from trim at ``|action| = 1``."""
        return self.task.action_half_range

    @property
    def observation_names(self) -> tuple[str, ...]:
        """Name of each observation entry."""
        return self.task.layout.names

    @property
    def observation_scales(self) -> np.ndarray:
        """Scale of each observation entry: ``obs = value / scale`` (before clipping)."""
        return np.array(self.task.layout.scales)

    @property
    def measured_channels(self) -> tuple[str, ...]:
        """Names of the states the sensors report, in observation order."""
        return tuple(self.vehicle.state_names[i] for i in self.task.layout.measured_states)
