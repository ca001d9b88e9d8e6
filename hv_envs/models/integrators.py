"""Fixed-step integrators (no adaptive stepping: the env step cost is then constant)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.linalg import expm

__all__ = ["ETD_STEP_RATIO", "INTEGRATORS", "default_sim_dt", "etdrk4_coefficients", "modal_matrix", "rk4_step"]

#: Integrators of the env's compiled step: classical RK4, and ETDRK4 for vehicles with elastic modes.
INTEGRATORS = ("rk4", "etdrk4")
#: ETDRK4 steps are this many times the vehicle's RK4 ``default_sim_dt``: the modes' linear part is
#: exact, and one such step is as accurate as the RK4 sub-steps it replaces (docs/flexible_model.md).
ETD_STEP_RATIO = 10


def default_sim_dt(vehicle: Any, integrator: str) -> float:
    """The integration step of ``integrator`` on ``vehicle`` unless ``sim_dt`` is given, s."""
    return vehicle.default_sim_dt * (ETD_STEP_RATIO if integrator == "etdrk4" else 1)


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


def modal_matrix(omega: tuple[float, ...], zeta: tuple[float, ...]) -> np.ndarray:
    """The elastic modes' own linear dynamics ``L`` on ``[eta_1, eta_1_dot, ...]``, shape (2m, 2m).

    Each mode ``eta_ddot = -2 zeta omega eta_dot - omega^2 eta + N`` (seed 001, eq. (1)); the
    generalized force ``N`` is left to the nonlinear part.
    """
    m = len(omega)
    out = np.zeros((2 * m, 2 * m))
    for i, (w, z) in enumerate(zip(omega, zeta, strict=True)):
        out[2 * i, 2 * i + 1] = 1.0
        out[2 * i + 1, 2 * i] = -w * w
        out[2 * i + 1, 2 * i + 1] = -2.0 * z * w
    return out


def _phi(m: np.ndarray) -> list[np.ndarray]:
    """``phi_0 .. phi_3`` of a matrix (``phi_0 = e^M``, ``phi_k(M) = (phi_{k-1}(M) - I/(k-1)!) M^-1``).

    From one exponential of the augmented block matrix (Higham, "Functions of Matrices", 2008,
    §10.7.4), so no inverse of ``M`` is formed.
    """
    n = m.shape[0]
    block = np.zeros((4 * n, 4 * n))
    block[:n, :n] = m
    for k in range(3):
        block[k * n : (k + 1) * n, (k + 1) * n : (k + 2) * n] = np.eye(n)
    e = expm(block)
    return [e[:n, k * n : (k + 1) * n] for k in range(4)]


def etdrk4_coefficients(linear: np.ndarray, h: float) -> np.ndarray:
    """The matrices of one ETDRK4 step (Cox and Matthews, J. Comput. Phys. 176, 2002) of size ``h``.

    For ``x' = L x + N(x, t)``: ``a = E2 x + Q N(x)``, ``b = E2 x + Q N(a)``,
    ``c = E2 a + Q (2 N(b) - N(x))``, ``x+ = E x + F1 N(x) + 2 F2 (N(a) + N(b)) + F3 N(c)``, with
    ``E = e^{Lh}``, ``E2 = e^{Lh/2}``, ``Q = h/2 phi_1(Lh/2)``, ``F1 = h (phi_1 - 3 phi_2 + 4 phi_3)``,
    ``F2 = h (phi_2 - 2 phi_3)``, ``F3 = h (-phi_2 + 4 phi_3)`` at ``Lh``. With ``L = 0`` it is
    classical RK4. Returns ``[E, E2, Q, F1, F2, F3]`` stacked, shape (6, n, n).
    """
    p0, p1, p2, p3 = _phi(linear * h)
    q0, q1, _, _ = _phi(linear * (h / 2.0))
    return np.stack([p0, q0, 0.5 * h * q1, h * (p1 - 3.0 * p2 + 4.0 * p3), h * (p2 - 2.0 * p3), h * (4.0 * p3 - p2)])
