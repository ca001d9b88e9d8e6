"""Linear tools every design shares: the scaled linearization and the LQR gain.

The raw linearization of the vehicle spans 1e-7 to 1e4; every design here works in scaled
coordinates ``x = Tx x_s``, ``u = Tu u_s``, ``y = Ty y_s`` (state scales and action
half-ranges of the env), in which one unit is a typical deviation of each quantity.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import solve_continuous_are

__all__ = ["ScaledPlant", "lqr_gain"]


@dataclass(frozen=True, eq=False)
class ScaledPlant:
    """Scaled linearization ``x_s' = A x_s + B u_s``, ``y_s = C x_s`` and its scalings."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    Tx: np.ndarray
    Tu: np.ndarray
    Ty: np.ndarray

    @classmethod
    def from_env(cls, env: Any) -> ScaledPlant:
        """Scale the env's own linearization by its state scales and action half-ranges."""
        base = env.unwrapped
        lm = base.linear_model
        tx = np.diag(base.vehicle.state_scales)
        tu = np.diag(base.action_half_range)
        out = list(base.vehicle.output_states)
        ty = tx[np.ix_(out, out)]
        a = np.linalg.solve(tx, lm.A @ tx)
        b = np.linalg.solve(tx, lm.B @ tu)
        c = np.linalg.solve(ty, lm.C @ tx)
        return cls(a, b, c, tx, tu, ty)

    @property
    def scaling(self) -> dict[str, np.ndarray]:
        """``Tx``, ``Tu``, ``Ty`` as a dict (physical = T @ scaled)."""
        return {"Tx": self.Tx, "Tu": self.Tu, "Ty": self.Ty}


def lqr_gain(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Continuous LQR gain ``K`` (``u = -K x``) from the Riccati equation."""
    p = solve_continuous_are(a, b, q, r)
    return np.linalg.solve(r, b.T @ p)
