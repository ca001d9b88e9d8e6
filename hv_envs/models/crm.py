r"""Rigid control-oriented model (CRM) of the Bolender–Doman air-breathing hypersonic vehicle.

The rigid-body part of Parker et al. (2007), exactly seed 000's equations (1)–(5) with the
``g`` that seed 000's eq. (3) dropped restored (``docs/models.md`` §2.2, pitfall
§5.1). US customary units, per unit span: ft, slug/ft, lbf/ft, s; angles in rad.

.. math::

    \dot h &= V \sin(\theta - \alpha) \\
    \dot V &= (T \cos\alpha - D)/m - g \sin(\theta - \alpha) \\
    \dot\alpha &= (-T\sin\alpha - L)/(mV) + q + (g/V)\cos(\theta - \alpha) \\
    \dot\theta &= q \\
    \dot q &= (z_T T + \bar q S \bar c C_M)/I_{yy}

with :math:`L = \bar q S C_L`, :math:`D = \bar q S C_D` and the thrust :math:`T` an absolute
force per unit span (the ``beta_k`` fit, not :math:`\bar q` times a coefficient).

Sign convention: ``delta_e`` is positive trailing-edge down (``C_L^de > 0``, ``c_e < 0``); an
aft elevator with this sign makes the elevator-to-altitude response non-minimum-phase.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from hv_envs.models import kernels
from hv_envs.models.trim import TrimPoint, solve_trim

__all__ = ["CRMParams", "Input", "RigidState", "dynamics", "forces", "trim"]


class RigidState(IntEnum):
    """Layout of the rigid state vector ``x`` (units: ft, ft/s, rad, rad, rad/s)."""

    H = 0  #: altitude h, ft
    V = 1  #: airspeed V, ft/s
    ALPHA = 2  #: angle of attack alpha, rad
    THETA = 3  #: pitch attitude theta, rad (flight-path angle gamma = theta - alpha)
    Q = 4  #: pitch rate q, rad/s


class Input(IntEnum):
    """Layout of the input vector ``u``."""

    PHI = 0  #: fuel-to-air equivalence ratio Phi, dimensionless (1 = stoichiometric)
    DELTA_E = 1  #: elevator deflection delta_e, rad, positive trailing-edge down


@dataclass(frozen=True)
class CRMParams:
    """Rigid parameters of the Parker et al. (2007) CRM, per unit span.

    Every value is from ``docs/models.md`` §2.3 and
    ``flexible_coefficients.md`` §1, where three public transcriptions agree digit for digit
    (sources [S6], [S8]). Angles in the fits are in rad.
    """

    mass: float = 300.0  # slug/ft; [S6]; [S8] writes "300 lb/ft", a unit typo (models.md §5.10)
    I_yy: float = 5.0e5  # slug*ft^2/ft; [S8]; [S6]'s 5 is a typo its own Jacobian contradicts
    S: float = 17.0  # ft^2/ft, reference area per unit span; [S6], [S8]
    c_bar: float = 17.0  # ft, mean aerodynamic chord; [S6], [S8]
    z_T: float = 8.36  # ft, thrust moment arm (nose-up positive); [S6]; [S8] 2.548 m
    g: float = 32.17405  # ft/s^2, constant gravity (flat Earth); [S6]
    rho_0: float = 6.7429e-5  # slug/ft^3, density at h_0; [S6], [S8]
    h_0: float = 85_000.0  # ft, reference altitude of the density law; [S6], [S8]
    h_s: float = 21_358.0  # ft, density scale height; [S6], [S8] (21,358.8 elsewhere: 0.004 %)
    CL_alpha: float = 4.6773  # 1/rad; [S6], [S8]
    CL_de: float = 0.76224  # 1/rad; [S6], [S8]
    CL_0: float = -1.8714e-2  # dimensionless; [S6], [S8]
    CD_alpha2: float = 5.8224  # 1/rad^2; [S6], [S8]
    CD_alpha: float = -4.5315e-2  # 1/rad; [S6], [S8]
    CD_de2: float = 0.81993  # 1/rad^2; [S6], [S8]
    CD_de: float = 2.7699e-4  # 1/rad; [S6], [S8]
    CD_0: float = 1.0131e-2  # dimensionless; [S6], [S8]
    CM_alpha2: float = 6.2926  # 1/rad^2; [S6], [S8]
    CM_alpha: float = 2.1335  # 1/rad; [S6], [S8]
    CM_0: float = 0.18979  # dimensionless; [S6], [S8] (one sloppy file has -0.18979)
    c_e: float = -1.2897  # 1/rad, elevator moment coefficient; [S6], [S8]
    beta_1: float = -3.7693e5  # lbf/ft/rad^3, Phi-slope of C_T^alpha3; [S6], [S8]
    beta_2: float = -3.7225e4  # lbf/ft/rad^3, constant of C_T^alpha3; [S6], [S8]
    beta_3: float = 2.6814e4  # lbf/ft/rad^2, Phi-slope of C_T^alpha2; [S6], [S8]
    beta_4: float = -1.7277e4  # lbf/ft/rad^2, constant of C_T^alpha2; [S6], [S8]
    beta_5: float = 3.5542e4  # lbf/ft/rad, Phi-slope of C_T^alpha; [S6], [S8]
    beta_6: float = -2.4216e3  # lbf/ft/rad, constant of C_T^alpha; [S6], [S8]
    beta_7: float = 6.3785e3  # lbf/ft, Phi-slope of C_T^0; [S6], [S8]
    beta_8: float = -1.0090e2  # lbf/ft, constant of C_T^0; [S6], [S8]

    def __post_init__(self) -> None:
        for name in ("mass", "I_yy", "S", "c_bar", "g", "rho_0", "h_s"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"CRMParams.{name} must be a finite positive number, got {value!r}")
        object.__setattr__(self, "_packed", kernels.pack(self))

    @property
    def packed(self) -> np.ndarray:
        """The parameters as the compiled kernels take them (:func:`kernels.pack`)."""
        return self._packed


def dynamics(x: np.ndarray, u: np.ndarray, p: CRMParams) -> np.ndarray:
    """State derivative of the rigid CRM, ``xdot = f(x, u)`` (compiled kernel, see :mod:`kernels`).

    Parameters
    ----------
    x : ndarray, shape (5,) or (N, 5)
        State ``[h ft, V ft/s, alpha rad, theta rad, q rad/s]`` (:class:`RigidState`).
    u : ndarray, shape (2,) or (N, 2)
        Input ``[Phi, delta_e rad]`` (:class:`Input`).
    p : CRMParams
        Vehicle parameters.

    Returns
    -------
    ndarray, shape like ``x``
        ``[h_dot ft/s, V_dot ft/s^2, alpha_dot rad/s, theta_dot rad/s, q_dot rad/s^2]``.
    """
    x = np.asarray(x, dtype=float)
    return kernels.evaluate(kernels.crm_derivatives, x, u, p.packed, x.shape[-1])


def forces(x: np.ndarray, u: np.ndarray, p: CRMParams) -> dict[str, np.ndarray]:
    """Dynamic pressure and the forces of the CRM at ``x`` (any model, elastic terms included).

    Returns
    -------
    dict
        ``q_bar`` lbf/ft^2, ``lift``, ``drag``, ``thrust`` lbf/ft, ``moment`` ft*lbf/ft.
    """
    out = kernels.evaluate(kernels.crm_forces, x, u, p.packed, 5)
    return dict(zip(("q_bar", "lift", "drag", "thrust", "moment"), np.moveaxis(out, -1, 0), strict=True))


def trim(h: float, v: float, p: CRMParams, guess: tuple[float, float, float] = (0.03, 0.25, 0.2)) -> TrimPoint:
    """Level-flight trim of the rigid CRM at altitude ``h`` (ft) and airspeed ``v`` (ft/s).

    Solves ``V_dot = alpha_dot = q_dot = 0`` for ``(alpha, Phi, delta_e)`` with ``gamma = 0``
    (``theta = alpha``) and ``q = 0``. At the published point (85,000 ft, 7702.0808 ft/s) this
    gives alpha = 1.6446 deg, Phi = 0.2681, delta_e = 12.540 deg (models.md §2.4): the published
    (1.5153 deg, 0.2514, 11.4635 deg) balances only with the elastic terms.

    Parameters
    ----------
    h : float, ft
    v : float, ft/s
    p : CRMParams
    guess : (alpha rad, Phi, delta_e rad)
        Starting point of the solver.

    Raises
    ------
    TrimError
        If the scaled residual ``max(|V_dot|/g, |alpha_dot|, |q_dot|)`` stays above 1e-9.
    """

    def state(alpha: float) -> np.ndarray:
        return np.array([h, v, alpha, alpha, 0.0])

    def residual(z: np.ndarray) -> np.ndarray:
        xdot = dynamics(state(z[0]), z[1:], p)
        return np.array([xdot[RigidState.V] / p.g, xdot[RigidState.ALPHA], xdot[RigidState.Q]])

    z = solve_trim(residual, guess, what=f"rigid CRM trim at h={h!r} ft, V={v!r} ft/s")
    return TrimPoint(state(z[0]), np.array(z[1:]), float(np.max(np.abs(residual(z)))))
