"""Solver-independent verification: H-infinity norm by the Boyd–Balakrishnan iteration."""

from __future__ import annotations

import numpy as np

__all__ = ["hinf_norm", "is_hurwitz", "sigma_max"]


def is_hurwitz(a: np.ndarray) -> bool:
    """True if every eigenvalue of ``a`` has a negative real part."""
    return bool(np.max(np.linalg.eigvals(a).real) < 0)


def sigma_max(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray, omega: float) -> float:
    """Largest singular value of ``C (j omega I - A)^-1 B + D``."""
    n = a.shape[0]
    g = c @ np.linalg.solve(1j * omega * np.eye(n) - a, b) + d
    return float(np.linalg.norm(g, 2))


def hinf_norm(
    a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray | None = None, rtol: float = 1e-9
) -> tuple[float, float]:
    r"""H-infinity norm of a stable continuous-time system, without any LMI.

    Boyd & Balakrishnan (1990) / Bruinsma & Steinbuch (1990): for ``gamma`` above the largest
    singular value of ``D``, ``gamma`` is below the norm iff the Hamiltonian

    .. math::

        H(\gamma) = \begin{bmatrix} A - B R^{-1} D^T C & -\gamma B R^{-1} B^T \\
                     \gamma C^T S^{-1} C & -(A - B R^{-1} D^T C)^T \end{bmatrix},
        \quad R = D^T D - \gamma^2 I,\; S = D D^T - \gamma^2 I

    has an eigenvalue on the imaginary axis; the lower bound is raised to the peak of
    ``sigma_max`` at the midpoints of those frequencies (quadratic convergence).

    Parameters
    ----------
    a, b, c, d : ndarray
        State-space matrices; ``a`` must be Hurwitz.
    rtol : float
        Relative gap between the returned bounds.

    Returns
    -------
    norm : float
        The lower bound reached (a value of ``sigma_max`` actually attained).
    peak_frequency : float, rad/s
        Frequency of that value.

    Raises
    ------
    ValueError
        If ``a`` is not Hurwitz (the norm is infinite).
    """
    a, b, c = (np.asarray(m, dtype=float) for m in (a, b, c))
    d = np.zeros((c.shape[0], b.shape[1])) if d is None else np.asarray(d, dtype=float)
    eig = np.linalg.eigvals(a)
    if np.max(eig.real) >= 0:
        raise ValueError(f"hinf_norm needs a Hurwitz A; largest real part {np.max(eig.real):.3e}")
    candidates = [0.0, float(np.max(np.abs(eig)))]
    weights = np.abs(eig.imag / eig.real) if np.any(eig.imag != 0) else np.zeros(1)
    if np.any(eig.imag != 0):
        candidates.append(float(abs(eig[np.argmax(weights)].imag)))
    values = [sigma_max(a, b, c, d, w) for w in candidates]
    lower = max(values + [float(np.linalg.norm(d, 2))])
    peak = candidates[int(np.argmax(values))]
    for _ in range(200):
        gamma = (1.0 + 2.0 * rtol) * lower
        r = d.T @ d - gamma**2 * np.eye(d.shape[1])
        s = d @ d.T - gamma**2 * np.eye(d.shape[0])
        r_inv = np.linalg.inv(r)
        a_h = a - b @ r_inv @ d.T @ c
        h = np.block([[a_h, -gamma * b @ r_inv @ b.T], [gamma * c.T @ np.linalg.solve(s, c), -a_h.T]])
        lam = np.linalg.eigvals(h)
        scale = max(1.0, float(np.max(np.abs(lam))))
        imag = np.sort(np.abs(lam[np.abs(lam.real) < 1e-9 * scale].imag))
        imag = np.unique(np.round(imag, 12))
        if imag.size == 0:
            return lower, peak
        mids = imag if imag.size == 1 else 0.5 * (imag[:-1] + imag[1:])
        values = [sigma_max(a, b, c, d, w) for w in mids]
        best = int(np.argmax(values))
        if values[best] <= lower:
            return lower, peak
        lower, peak = values[best], float(mids[best])
    return lower, peak
