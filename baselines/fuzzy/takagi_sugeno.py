"""Seed 001's T-S fuzzy model of the vehicle: memberships, the 9 rules of Table 1, local models.

Premise variables V and alpha, three levels each: S = lower bound, M = trim, B = upper bound
(seed 001, Section 4: V in [6400, 9000] ft/s, alpha in [-2, 5] deg). Memberships are
triangular: the shape Figs. 2–3 imply (one peak per level, neighbours crossing at 0.5), with
``mu_S = 1`` below the lower bound and ``mu_B = 1`` above the upper one, so that the rule
weights ``h_i = mu_V mu_alpha`` are non-negative and sum to 1 everywhere.

Local models (the "modeling technique in [32]", Teixeira & Żak 1999): in scaled deviation
coordinates ``z = Tx^-1 (x - x*)`` about the trim, with ``u`` at its trim value, the drift
``f(z)`` is matched exactly at each rule point ``z_i`` and approximated to first order nearby:
row ``k`` of ``A_i`` is

    a_k = grad f_k(z_i) + (f_k(z_i) - z_i^T grad f_k(z_i)) z_i / |z_i|^2      (z_i != 0)

so that ``A_i z_i = f(z_i)``; at the trim rule (z_i = 0) ``A_i`` is the Jacobian.
``B_i = df/du`` at the rule point (the CRM is not input-affine: drag has delta_e^2 and thrust
Phi alpha^3). The other states at a rule point are "chosen according to the flight envelope":
h at trim, level flight (theta = alpha, q = 0), and the elastic modes at their static
deflection ``eta = N(alpha, delta_e*) / omega^2`` (rate 0).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from hv_envs.models.linearize import linearize

__all__ = ["ALPHA_BOUNDS_DEG", "RULES", "V_BOUNDS_FTPS", "TSModel", "memberships", "triangular"]

#: Seed 001, Section 4.
V_BOUNDS_FTPS = (6400.0, 9000.0)
ALPHA_BOUNDS_DEG = (-2.0, 5.0)

#: Table 1: rule -> (level of V, level of alpha); 0 = S, 1 = M, 2 = B.
RULES = tuple((v, a) for v in range(3) for a in range(3))


def triangular(value: np.ndarray, low: float, mid: float, high: float) -> np.ndarray:
    """Memberships ``(mu_S, mu_M, mu_B)`` of ``value``, shape ``(..., 3)``; each row sums to 1."""
    value = np.asarray(value, dtype=float)
    left = np.clip((mid - value) / (mid - low), 0.0, 1.0)
    right = np.clip((value - mid) / (high - mid), 0.0, 1.0)
    return np.stack((left, 1.0 - left - right, right), axis=-1)


def memberships(v: np.ndarray, alpha: np.ndarray, v_trim: float, alpha_trim: float) -> np.ndarray:
    """Rule weights ``h_i``, shape ``(..., 9)``, in the order of :data:`RULES`.

    Parameters
    ----------
    v : array_like, ft/s
    alpha : array_like, rad
    v_trim : float, ft/s
        The M level of V.
    alpha_trim : float, rad
        The M level of alpha.
    """
    mu_v = triangular(v, V_BOUNDS_FTPS[0], v_trim, V_BOUNDS_FTPS[1])
    lo, hi = np.radians(ALPHA_BOUNDS_DEG)
    mu_a = triangular(alpha, lo, alpha_trim, hi)
    return np.stack([mu_v[..., i] * mu_a[..., j] for i, j in RULES], axis=-1)


@dataclass(frozen=True, eq=False)
class TSModel:
    """The 9 local models in scaled deviation coordinates, with what built them.

    Attributes
    ----------
    A, B : ndarray, shapes (9, n, n) and (9, n, m)
        Local models ``z_dot = A_i z + B_i v`` (``z = Tx^-1 (x - x*)``, ``v = Tu^-1 (u - u*)``).
    points : ndarray, shape (9, n)
        The rule points in physical units.
    Tx, Tu : ndarray
        Diagonal scalings.
    x_trim, u_trim : ndarray
        The trim point (the M levels).
    """

    A: np.ndarray
    B: np.ndarray
    points: np.ndarray
    Tx: np.ndarray
    Tu: np.ndarray
    x_trim: np.ndarray
    u_trim: np.ndarray
    vehicle: Any

    @classmethod
    def from_env(cls, env: Any) -> TSModel:
        """Build the local models from the env's own vehicle and trim point."""
        base = env.unwrapped
        vehicle, trim = base.vehicle, base.trim_point
        tx = np.diag(vehicle.state_scales)
        tu = np.diag(base.action_half_range)
        n = vehicle.n_states
        v_levels = (V_BOUNDS_FTPS[0], trim.x[1], V_BOUNDS_FTPS[1])
        a_levels = (np.radians(ALPHA_BOUNDS_DEG[0]), trim.x[2], np.radians(ALPHA_BOUNDS_DEG[1]))
        points, a_list, b_list = [], [], []
        for iv, ia in RULES:
            x = trim.x.copy()
            x[1], x[2], x[3] = v_levels[iv], a_levels[ia], a_levels[ia]
            if n > 5:
                x[5:] = _static_elastic(vehicle, x, trim.u)
            points.append(x)
            a_list.append(_teixeira_zak(vehicle, x, trim, tx))
            _, b = linearize(vehicle.dynamics, x, trim.u, vehicle.params)
            b_list.append(np.linalg.solve(tx, b @ tu))
        return cls(np.array(a_list), np.array(b_list), np.array(points), tx, tu, trim.x.copy(), trim.u.copy(), vehicle)

    @classmethod
    def linear(cls, env: Any) -> TSModel:
        """A one-rule model: the env's own linearization at trim, in the same scaled coordinates.

        Its weight is 1 everywhere, so a "PDC" design on it is a linear state feedback; used
        by the robust full-state design (:mod:`baselines.robust`).
        """
        base = env.unwrapped
        vehicle, trim, lm = base.vehicle, base.trim_point, base.linear_model
        tx = np.diag(vehicle.state_scales)
        tu = np.diag(base.action_half_range)
        a = np.linalg.solve(tx, lm.A @ tx)
        b = np.linalg.solve(tx, lm.B @ tu)
        return cls(a[None], b[None], trim.x[None].copy(), tx, tu, trim.x.copy(), trim.u.copy(), vehicle)

    def weights(self, v: np.ndarray, alpha: np.ndarray) -> np.ndarray:
        """Rule weights at airspeed ``v`` (ft/s) and angle of attack ``alpha`` (rad)."""
        if len(self.A) == 1:
            return np.ones(np.broadcast(v, alpha).shape + (1,))
        return memberships(v, alpha, self.x_trim[1], self.x_trim[2])

    def blended(self, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(A_h, B_h)`` for rule weights ``h`` (shape (9,))."""
        return np.tensordot(h, self.A, axes=1), np.tensordot(h, self.B, axes=1)

    def vector_field_error(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Scaled drift of the nonlinear model and of the blended T-S model at state ``x`` (u at trim)."""
        z = np.linalg.solve(self.Tx, x - self.x_trim)
        exact = np.linalg.solve(self.Tx, self.vehicle.f(x, self.u_trim))
        a_h, _ = self.blended(self.weights(x[1], x[2]))
        return exact, a_h @ z


def _static_elastic(vehicle: Any, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Static elastic deflection at the rigid state of ``x``: solve eta_ddot = 0 with eta_dot = 0."""
    from scipy.optimize import fsolve

    n_modes = (vehicle.n_states - 5) // 2

    def residual(eta: np.ndarray) -> np.ndarray:
        y = x.copy()
        y[5::2], y[6::2] = eta, 0.0
        return vehicle.f(y, u)[6::2]

    eta = fsolve(residual, x[5::2] if np.any(x[5::2]) else np.zeros(n_modes), xtol=1e-13)
    out = np.zeros(2 * n_modes)
    out[0::2] = eta
    return out


def _teixeira_zak(vehicle: Any, x: np.ndarray, trim: Any, tx: np.ndarray) -> np.ndarray:
    z = np.linalg.solve(tx, x - trim.x)
    a, _ = linearize(vehicle.dynamics, x, trim.u, vehicle.params)
    grad = np.linalg.solve(tx, a @ tx)  # rows: gradients of the scaled drift w.r.t. z
    norm2 = float(z @ z)
    if norm2 < 1e-18:
        return grad
    f = np.linalg.solve(tx, vehicle.f(x, trim.u))
    return grad + np.outer(f - grad @ z, z) / norm2
