"""Numerical linearization of a vehicle model about an operating point."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["linearize"]

#: Relative central-difference step: ``delta_i = REL_STEP * max(1, |z_i|)``.
#: With O(delta^2) truncation and round-off ~ eps |f| / delta this keeps both near 1e-10
#: relative for the CRM, whose entries range from 1e-7 (h column) to 1e4 (alpha column).
REL_STEP = 1e-6


def linearize(
    dynamics: Callable[[np.ndarray, np.ndarray, Any], np.ndarray],
    x0: np.ndarray,
    u0: np.ndarray,
    params: Any,
    rel_step: float = REL_STEP,
) -> tuple[np.ndarray, np.ndarray]:
    """Jacobians ``A = df/dx`` and ``B = df/du`` by central differences.

    The operating point need not be an equilibrium (the Teixeira–Żak construction of the
    fuzzy baseline linearizes away from trim).

    Parameters
    ----------
    dynamics : callable
        ``dynamics(x, u, params) -> xdot``.
    x0 : ndarray, shape (n_x,)
        State at which to linearize (physical units).
    u0 : ndarray, shape (n_u,)
        Input at which to linearize.
    params : object
        Parameters passed through to ``dynamics``.
    rel_step : float
        Relative step; the step of component ``i`` is ``rel_step * max(1, |z_i|)``.

    Returns
    -------
    A : ndarray, shape (n_x, n_x)
    B : ndarray, shape (n_x, n_u)
    """
    x0 = np.asarray(x0, dtype=float)
    u0 = np.asarray(u0, dtype=float)

    def jacobian(point: np.ndarray, evaluate: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
        steps = rel_step * np.maximum(1.0, np.abs(point))
        plus = point + np.diag(steps)
        minus = point - np.diag(steps)
        return ((evaluate(plus) - evaluate(minus)) / (2.0 * steps[:, None])).T

    a = jacobian(x0, lambda xs: dynamics(xs, np.broadcast_to(u0, (len(xs), u0.size)), params))
    b = jacobian(u0, lambda us: dynamics(np.broadcast_to(x0, (len(us), x0.size)), us, params))
    return a, b
