"""Fixed-step integrators (no adaptive stepping: the env step cost is then constant)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["rk4_step"]


def rk4_step(
    rhs: Callable[[float, np.ndarray], np.ndarray],
    t: float,
    x: np.ndarray,
    dt: float,
) -> np.ndarray:
    """One classical fourth-order Runge–Kutta step of ``xdot = rhs(t, x)``.

    Parameters
    ----------
    rhs : callable
        ``rhs(t, x) -> xdot``; inputs are held by the caller (zero-order hold).
    t : float, s
        Time at the start of the step.
    x : ndarray, shape (n,) or (N, n)
        State at ``t``.
    dt : float, s
        Step size.

    Returns
    -------
    ndarray
        State at ``t + dt``.
    """
    half = 0.5 * dt
    k1 = rhs(t, x)
    k2 = rhs(t + half, x + half * k1)
    k3 = rhs(t + half, x + half * k2)
    k4 = rhs(t + dt, x + dt * k3)
    return x + (dt / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
