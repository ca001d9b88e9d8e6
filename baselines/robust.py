r"""Robust full-state reference: one state feedback certified over the actuator fault box.

The strong classical reference for the full-observation track. It is seed 001's Theorem 1
(:func:`baselines.fuzzy.reliable.synthesize`) on a one-rule model, the env's own fault-free
linearization at trim (:meth:`~baselines.fuzzy.takagi_sugeno.TSModel.linear`), with the
bounded design's constraints (:func:`~baselines.fuzzy.reliable.bounded_synthesis`): for every
actuator effectiveness ``F_a = diag(f_Phi, f_delta_e)`` in ``[lo, hi]^2`` (default
``[0.5, 1]^2``, the norm-bounded form ``F_a = F_a0 (I + L_a)``, ``|L_a| <= J_a``, which is the
box),

* the closed loop ``A + B F_a K`` decays at least at ``BOUNDED_DECAY_RATE`` = 0.1 1/s (the LQR
  reference's slowest closed-loop mode is at -0.044 rad/s),
* the H-infinity bound ``rho`` of Theorem 1 holds from ``w = [f; y_com]`` to ``Omega^1/2 y``,
* the loop sampled at 0.05 s (zero-order hold, rectangle-rule integrators) has spectral
  radius below 1 at every fault vertex,
* ``|u_k| <= u_max`` on the ellipsoid ``zeta' X^-1 zeta <= 1``, which contains the unit ball
  of the scaled augmented state, with ``u_max`` twice the smallest the LMIs admit.

:func:`verify_robust_design` checks these without the LMI: eigenvalues and sampled spectral
radii over a grid of the fault box, and the H-infinity norm by the Hamiltonian iteration
(:func:`baselines.lmi.hinf_norm`) at each grid point against ``rho``.
"""

from __future__ import annotations

from itertools import product
from typing import Any

import numpy as np

from baselines.fuzzy.reliable import FuzzyDesign, augmented, sampled_loop
from baselines.lmi import hinf_norm

__all__ = ["ROBUST_FAULT_BOUNDS", "robust_design", "verify_robust_design"]

#: Actuator effectiveness box of the robust design (each channel).
ROBUST_FAULT_BOUNDS = (0.5, 1.0)


def robust_design(env: Any, bounds: tuple[float, float] = ROBUST_FAULT_BOUNDS) -> FuzzyDesign:
    """The robust state feedback for ``env``'s vehicle (cached on disk like the fuzzy designs)."""
    from baselines.fuzzy.policy import cached_design

    return cached_design(env, "actuator", bounded=True, linear=True, bounds=bounds)


def verify_robust_design(design: FuzzyDesign, n_grid: int = 6, dt: float = 0.05) -> dict[str, Any]:
    """Solver-independent certificate of a one-rule design over its actuator fault box.

    On an ``n_grid x n_grid`` grid of ``(f_Phi, f_delta_e)`` over ``design.bounds``: the
    largest real part of ``A + B F K`` (must be below ``-decay``), the largest spectral radius
    of the loop sampled at ``dt`` (below 1), and the largest H-infinity norm from ``w`` to
    ``Omega^1/2 y`` (at most ``rho``).

    Returns
    -------
    dict
        ``max_real`` (1/s), ``sampled_spectral_radius``, ``hinf_norm_max``, ``rho``,
        ``gain_norm`` (``|K|_2``), ``max_row_gain_norm``.
    """
    if len(design.K) != 1:
        raise ValueError(f"verify_robust_design needs a one-rule design, got {len(design.K)} rules")
    a, b, g, c = (m[0] if m.ndim == 3 else m for m in augmented(design.ts))
    k = design.K[0]
    omega = float(next(n for n in design.result.notes if n.startswith("Omega=")).split("=")[1].split()[0])
    n_out = c.shape[0]
    values = np.linspace(*design.bounds, n_grid)
    worst_real, worst_radius, worst_norm = -np.inf, 0.0, 0.0
    for f in product(values, repeat=b.shape[1]):
        a_cl = a + b @ np.diag(f) @ k
        worst_real = max(worst_real, float(np.max(np.linalg.eigvals(a_cl).real)))
        phi = sampled_loop(a, b, np.diag(f) @ k, dt, n_out)
        worst_radius = max(worst_radius, float(np.max(np.abs(np.linalg.eigvals(phi)))))
        worst_norm = max(worst_norm, hinf_norm(a_cl, g, np.sqrt(omega) * c)[0])
    return {
        "max_real": worst_real,
        "sampled_spectral_radius": worst_radius,
        "hinf_norm_max": worst_norm,
        "rho": design.result.certificate["rho"],
        "gain_norm": float(np.linalg.norm(k, 2)),
        "max_row_gain_norm": float(np.linalg.norm(k, axis=1).max()),
    }
