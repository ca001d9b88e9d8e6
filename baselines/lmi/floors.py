r"""Lower bounds on the H-infinity norm any controller can reach, by the Riccati (DGKF) test, without LMIs.

For ``x' = A x + B1 w + B2 u``, ``z = C1 x``, ``y = C2 x`` (no input in ``z``, no noise in
``y``: a singular problem) the problem is regularized to ``z = [C1 x; eps u]`` and
``y = C2 x + eps v`` (``v`` joins ``w``). By Doyle, Glover, Khargonekar & Francis (1989), a
controller with ``|T_zw|_inf < gamma`` exists iff the Riccati equations

    A' X + X A + C1' C1 + X (B1 B1' / gamma^2 - B2 B2' / eps^2) X = 0
    A Y + Y A' + B1 B1' + Y (C1' C1 / gamma^2 - C2' C2 / eps^2) Y = 0

have stabilizing solutions ``X, Y >= 0`` with ``rho(X Y) < gamma^2``; bisection on ``gamma``
gives the optimum ``gamma_opt(eps)``, which decreases to the singular problem's infimum as
``eps -> 0``: every controller on ``y`` has a norm of at least ``gamma_opt(eps)`` minus what
the regularization adds, and the values at decreasing ``eps`` show the limit. The filtering
problem (estimate ``C1 x`` from ``y`` with an observer gain, any ``L``) keeps only the ``Y``
condition.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import schur

__all__ = ["hinf_filter_floor", "hinf_output_feedback_floor", "stabilizing_riccati"]


def stabilizing_riccati(a: np.ndarray, r: np.ndarray, q: np.ndarray) -> np.ndarray | None:
    """Stabilizing solution of ``A' X + X A + X R X + Q = 0`` (``R``, ``Q`` symmetric), or None.

    From the stable invariant subspace of ``[[A, R], [-Q, -A']]`` (ordered real Schur form);
    None when the Hamiltonian has eigenvalues on (or numerically near) the imaginary axis or
    the subspace is not a graph.
    """
    n = a.shape[0]
    h = np.block([[a, r], [-q, -a.T]])
    eig = np.linalg.eigvals(h)
    if np.min(np.abs(eig.real)) < 1e-9 * max(1.0, float(np.max(np.abs(eig)))):
        return None
    t, z, sdim = schur(h, sort="lhp")
    if sdim != n:
        return None
    u1, u2 = z[:n, :n], z[n:, :n]
    if np.linalg.cond(u1) > 1e12:
        return None
    x = np.linalg.solve(u1.T, u2.T).T
    return 0.5 * (x + x.T)


def _psd(m: np.ndarray | None) -> bool:
    return m is not None and float(np.min(np.linalg.eigvalsh(m))) > -1e-9 * max(1.0, float(np.max(np.abs(m))))


def _bisect(feasible, lo: float, hi: float, rtol: float) -> float:
    while not feasible(hi):
        lo, hi = hi, 2.0 * hi
        if hi > 1e12:
            return float("inf")
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if feasible(mid) else (mid, hi)
    return hi


def hinf_output_feedback_floor(
    a: np.ndarray, b1: np.ndarray, b2: np.ndarray, c1: np.ndarray, c2: np.ndarray, eps: float, rtol: float = 1e-4
) -> float:
    """``gamma_opt(eps)`` of the regularized output-feedback problem (module docstring)."""
    b1v = np.hstack([b1, np.zeros((a.shape[0], c2.shape[0]))])  # w and the regularizing noise v

    def feasible(gamma: float) -> bool:
        x = stabilizing_riccati(a, b1v @ b1v.T / gamma**2 - b2 @ b2.T / eps**2, c1.T @ c1)
        y = stabilizing_riccati(a.T, c1.T @ c1 / gamma**2 - c2.T @ c2 / eps**2, b1 @ b1.T)
        return _psd(x) and _psd(y) and float(np.max(np.abs(np.linalg.eigvals(x @ y)))) < gamma**2

    return _bisect(feasible, 0.0, 1.0, rtol)


def hinf_filter_floor(
    a: np.ndarray, b1: np.ndarray, c1: np.ndarray, c2: np.ndarray, eps: float, rtol: float = 1e-4
) -> float:
    """Smallest ``gamma`` for which an observer estimates ``C1 x`` from ``y = C2 x + eps v`` to within ``gamma``."""

    def feasible(gamma: float) -> bool:
        return _psd(stabilizing_riccati(a.T, c1.T @ c1 / gamma**2 - c2.T @ c2 / eps**2, b1 @ b1.T))

    return _bisect(feasible, 0.0, 1.0, rtol)


def hinf_central_controller(
    a: np.ndarray, b1: np.ndarray, b2: np.ndarray, c1: np.ndarray, c2: np.ndarray, gamma: float, eps: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """DGKF central controller ``xi' = Ak xi + Bk y``, ``u = Ck xi`` for the problem with ``y = C2 x + w_y``.

    The plant is ``x' = A x + B1 w_x + B2 u``, ``z = [C1 x; eps u]``, ``y = C2 x + w_y`` with
    ``w = [w_x; w_y]`` (``D21 = [0, I]``: the measurement channel is itself an input, as a
    multiplicative sensor uncertainty is). Zhou, Doyle & Glover (1996), Theorem 16.4, after
    ``u' = eps u``. Returns None when ``gamma`` is not achievable.
    """
    b2s = b2 / eps
    x = stabilizing_riccati(a, b1 @ b1.T / gamma**2 - b2s @ b2s.T, c1.T @ c1)
    y = stabilizing_riccati(a.T, c1.T @ c1 / gamma**2 - c2.T @ c2, b1 @ b1.T)
    if not (_psd(x) and _psd(y)) or float(np.max(np.abs(np.linalg.eigvals(x @ y)))) >= gamma**2:
        return None
    f = -b2s.T @ x
    l = -y @ c2.T
    z = np.linalg.inv(np.eye(a.shape[0]) - y @ x / gamma**2)
    ak = a + b1 @ b1.T @ x / gamma**2 + b2s @ f + z @ l @ c2
    return ak, -z @ l, f / eps
