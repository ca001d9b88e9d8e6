"""Flexible CRM: the Parker et al. (2007) vehicle with two (optionally three) elastic modes.

**CRM flexible (calibrated; the published coupling table is not reproduced).** The rigid
coefficients are those of :class:`~hv_envs.models.crm.CRMParams` (one source, no copy). The
flexible-coupling coefficients of Parker et al. 2007 / Fiorentini et al. 2009 Table 1 could not
be found in any reachable source (``docs/flexible_coefficients.md``), so the
default coefficients are produced by :func:`calibrate` from stated targets. A user holding the
published table can put it into :class:`FlexibleCRMParams` and :func:`trim` at the published
point tells whether the transcription is right (flexible_coefficients.md §4).

Equations (structure of flexible_coefficients.md §3, seed 001's eq. (1))::

    C_L = C_L,rigid(alpha, delta_e) + sum_i CL_eta[i] eta_i        (likewise C_D, C_M)
    T   = T_rigid(alpha, Phi)       + sum_i CT_eta[i] eta_i        (lbf/ft, no q_bar factor)
    eta_i'' = -2 zeta_i omega_i eta_i' - omega_i^2 eta_i + N_i
    N_i = s(q_bar) (N_alpha2[i] alpha^2 + N_alpha[i] alpha + N_de[i] delta_e + N_0[i]
                    + sum_j N_eta[i, j] eta_j)

with ``s = q_bar / q_bar_ref`` when ``n_scales_with_q_bar`` is set and ``s = 1`` otherwise
(whether the published N_i fits carry q_bar is not settled; the flag lets one transcription be
tried both ways). Only the displacements ``eta_i`` enter the forces; there is no inertial
rigid–elastic coupling in the CRM. State ``[h, V, alpha, theta, q, eta1, eta1_dot, eta2,
eta2_dot(, eta3, eta3_dot)]`` (seed 001's ordering); ``eta`` is a generalized coordinate
normalized here to a unit nose-tip deflection, so it reads in ft.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from enum import IntEnum

import numpy as np
from scipy.optimize import brentq

from hv_envs.models import crm, kernels
from hv_envs.models.linearize import linearize
from hv_envs.models.trim import TrimPoint, solve_trim

__all__ = [
    "PUBLISHED_TRIM",
    "FlexibleCRMParams",
    "FlexibleCalibration",
    "FlexibleState",
    "FlexibleState3",
    "calibrate",
    "dynamics",
    "trim",
]

_DEG = np.pi / 180.0

#: Published trim of the flexible CRM (flexible_coefficients.md §4, source [C1]):
#: h ft, V ft/s, alpha = theta rad, Phi, delta_e rad.
PUBLISHED_TRIM = {
    "h": 85_000.0,
    "V": 7702.0808,
    "alpha": 1.5153 * _DEG,
    "Phi": 0.2514,
    "delta_e": 11.4635 * _DEG,
}


class FlexibleState(IntEnum):
    """State layout with two elastic modes (seed 001's ordering)."""

    H = 0  #: altitude, ft
    V = 1  #: airspeed, ft/s
    ALPHA = 2  #: angle of attack, rad
    THETA = 3  #: pitch attitude, rad
    Q = 4  #: pitch rate, rad/s
    ETA1 = 5  #: first bending mode generalized coordinate, ft (unit nose-tip deflection)
    ETA1_DOT = 6  #: its rate, ft/s
    ETA2 = 7  #: second bending mode, ft
    ETA2_DOT = 8  #: its rate, ft/s


class FlexibleState3(IntEnum):
    """State layout with three elastic modes (Parker / Fiorentini)."""

    H = 0
    V = 1
    ALPHA = 2
    THETA = 3
    Q = 4
    ETA1 = 5
    ETA1_DOT = 6
    ETA2 = 7
    ETA2_DOT = 8
    ETA3 = 9
    ETA3_DOT = 10


def _zeros(n: int) -> tuple[float, ...]:
    return (0.0,) * n


@dataclass(frozen=True)
class FlexibleCRMParams:
    """Parameters of the flexible CRM; coupling vectors have one entry per mode.

    The default instance holds no coupling (all zeros): use :func:`calibrate` (what the env
    uses) or a transcription of the published table.
    """

    rigid: crm.CRMParams = field(default_factory=crm.CRMParams)
    omega: tuple[float, ...] = (21.17, 53.92)  # rad/s; UNVERIFIED recollection of Fiorentini 2009 (3rd: 109.1)
    zeta: tuple[float, ...] = (0.02, 0.02)  # -; UNVERIFIED recollection of Parker 2007 / Fiorentini 2009
    CL_eta: tuple[float, ...] = (0.0, 0.0)  # 1/ft, lift coefficient per unit eta_i
    CD_eta: tuple[float, ...] = (0.0, 0.0)  # 1/ft, drag coefficient per unit eta_i
    CM_eta: tuple[float, ...] = (0.0, 0.0)  # 1/ft, pitching-moment coefficient per unit eta_i
    CT_eta: tuple[float, ...] = (0.0, 0.0)  # lbf/ft per ft, thrust per unit eta_i
    N_alpha2: tuple[float, ...] = (0.0, 0.0)  # ft/s^2/rad^2, generalized force per alpha^2
    N_alpha: tuple[float, ...] = (0.0, 0.0)  # ft/s^2/rad
    N_de: tuple[float, ...] = (0.0, 0.0)  # ft/s^2/rad
    N_0: tuple[float, ...] = (0.0, 0.0)  # ft/s^2
    N_eta: tuple[tuple[float, ...], ...] = ((0.0, 0.0), (0.0, 0.0))  # 1/s^2, N_i per unit eta_j
    n_scales_with_q_bar: bool = False  # N_i multiplied by q_bar / q_bar_ref if True
    q_bar_ref: float = 2000.0  # lbf/ft^2, dynamic pressure at which the N_i fits hold

    def __post_init__(self) -> None:
        n = len(self.omega)
        if n not in (2, 3):
            raise ValueError(f"FlexibleCRMParams.omega must have 2 or 3 modes, got {n}")
        for f in fields(self):
            if f.name in ("rigid", "n_scales_with_q_bar", "q_bar_ref"):
                continue
            value = getattr(self, f.name)
            if f.name == "N_eta":
                value = tuple(tuple(float(v) for v in row) for row in value)
                ok = len(value) == n and all(len(row) == n for row in value)
            else:
                value = tuple(float(v) for v in value)
                ok = len(value) == n
            if not ok or not np.all(np.isfinite(np.asarray(value, dtype=float))):
                raise ValueError(f"FlexibleCRMParams.{f.name} must be finite with {n} entries per mode, got {value!r}")
            object.__setattr__(self, f.name, value)
        if any(w <= 0 for w in self.omega) or any(z < 0 for z in self.zeta):
            raise ValueError(f"FlexibleCRMParams needs omega > 0 and zeta >= 0, got {self.omega}, {self.zeta}")
        arrays = {
            name: np.asarray(getattr(self, name), dtype=float)
            for name in ("omega", "zeta", "CL_eta", "CD_eta", "CM_eta", "CT_eta", "N_alpha2", "N_alpha", "N_de", "N_0")
        }
        arrays["N_eta"] = np.asarray(self.N_eta, dtype=float)
        object.__setattr__(self, "_arrays", arrays)
        object.__setattr__(self, "_packed", kernels.pack(self))

    @property
    def packed(self) -> np.ndarray:
        """The parameters as the compiled kernels take them (:func:`kernels.pack`)."""
        return self._packed

    @property
    def n_modes(self) -> int:
        """Number of elastic modes."""
        return len(self.omega)

    def array(self, name: str) -> np.ndarray:
        """A coefficient as a read-only-by-convention numpy array."""
        return self._arrays[name]

    def without_coupling(self) -> FlexibleCRMParams:
        """The same modes with every coupling coefficient zero (rigid forces, free modes)."""
        n = self.n_modes
        zeros = _zeros(n)
        return replace(
            self,
            CL_eta=zeros,
            CD_eta=zeros,
            CM_eta=zeros,
            CT_eta=zeros,
            N_alpha2=zeros,
            N_alpha=zeros,
            N_de=zeros,
            N_0=zeros,
            N_eta=tuple(zeros for _ in range(n)),
        )

    def __reduce__(self):  # the cached arrays are rebuilt from the fields
        return (_rebuild_params, (tuple((f.name, getattr(self, f.name)) for f in fields(self)),))


def _rebuild_params(items: tuple) -> FlexibleCRMParams:
    return FlexibleCRMParams(**dict(items))


def dynamics(x: np.ndarray, u: np.ndarray, p: FlexibleCRMParams) -> np.ndarray:
    """State derivative of the flexible CRM (compiled kernel, see :mod:`hv_envs.models.kernels`).

    Parameters
    ----------
    x : ndarray, shape (5 + 2 n_modes,) or (N, 5 + 2 n_modes)
        ``[h ft, V ft/s, alpha rad, theta rad, q rad/s, eta1 ft, eta1_dot ft/s, ...]``.
    u : ndarray, shape (2,) or (N, 2)
        ``[Phi, delta_e rad]``.
    p : FlexibleCRMParams

    Returns
    -------
    ndarray, shape like ``x``
    """
    x = np.asarray(x, dtype=float)
    return kernels.evaluate(kernels.crm_derivatives, x, u, p.packed, x.shape[-1])


def generalized_forces(x: np.ndarray, u: np.ndarray, p: FlexibleCRMParams) -> np.ndarray:
    """Generalized elastic forces ``N_i`` (ft/s^2) at ``x``: ``eta_ddot + 2 zeta omega eta_dot + omega^2 eta``."""
    x = np.asarray(x, dtype=float)
    omega, zeta = p.array("omega"), p.array("zeta")
    xdot = dynamics(x, u, p)
    return xdot[..., 6::2] + 2.0 * zeta * omega * x[..., 6::2] + omega**2 * x[..., 5::2]


def state_vector(h: float, v: float, alpha: float, eta: np.ndarray) -> np.ndarray:
    """Level-flight state (gamma = 0, q = 0, eta_dot = 0) with the given static ``eta``."""
    elastic = np.zeros(2 * len(eta))
    elastic[0::2] = eta
    return np.concatenate(([h, v, alpha, alpha, 0.0], elastic))


def trim(
    h: float,
    v: float,
    p: FlexibleCRMParams,
    guess: tuple[float, float, float] = (0.027, 0.25, 0.2),
) -> TrimPoint:
    """Level-flight trim: solve for ``(alpha, Phi, delta_e)`` and the static ``eta_i``.

    Residuals ``V_dot / g``, ``alpha_dot``, ``q_dot`` and ``eta_i'' / omega_i^2`` (so that the
    static deflection is ``eta_i = N_i / omega_i^2``) are driven below 1e-9.

    Raises
    ------
    TrimError
        If the solver does not converge.
    """
    n = p.n_modes
    omega2 = p.array("omega") ** 2

    def residual(z: np.ndarray) -> np.ndarray:
        x = state_vector(h, v, z[0], z[3:])
        xdot = dynamics(x, z[1:3], p)
        return np.concatenate(
            (
                [xdot[crm.RigidState.V] / p.rigid.g, xdot[crm.RigidState.ALPHA], xdot[crm.RigidState.Q]],
                xdot[6::2] / omega2,
            )
        )

    z = solve_trim(residual, (*guess, *np.zeros(n)), what=f"flexible CRM trim at h={h!r} ft, V={v!r} ft/s")
    return TrimPoint(state_vector(h, v, z[0], z[3:]), np.array(z[1:3]), float(np.max(np.abs(residual(z)))))


@dataclass(frozen=True)
class FlexibleCalibration:
    """Targets from which :func:`calibrate` derives the coupling coefficients.

    Structure (the choices): the elastic deflections act as changes of the local turning
    angles. A forebody deflection changes the angle the forebody and the inlet see (an
    equivalent alpha increment on the aerodynamics and a thrust increment through the inlet);
    an aftbody deflection changes the effective elevator angle. The generalized forces come
    from the same pressure loads: ``N_i`` is affine in the lift-producing angles with
    ``N_alpha : N_de = C_L^alpha : C_L^de``.

    Attributes
    ----------
    n_modes : int
        2 (seed 001) or 3 (Parker / Fiorentini).
    static_eta : tuple of float, ft
        Static deflection of each mode at the published trim (plausible size: inches).
    modal_share : tuple of float
        Share of the static equivalent angle and thrust increments each mode carries (sums to 1).
    short_period_shift : float
        Target relative change of the unstable short-period pole of the flexible linearization
        at the published trim, against the rigid model's at its own trim ("visibly moved, a few
        percent"); fixes the scale of ``N_alpha, N_de``. Negative (default -3 %): the pole
        moves toward the origin, the static aeroelastic relief of a load proportional to lift.
    omega, zeta : tuple of float
        Modal frequencies (rad/s) and damping; UNVERIFIED literature values.
    """

    n_modes: int = 2
    static_eta: tuple[float, ...] = (0.2, 0.05)
    modal_share: tuple[float, ...] = (0.8, 0.2)
    short_period_shift: float = -0.03
    omega: tuple[float, ...] = (21.17, 53.92)
    zeta: tuple[float, ...] = (0.02, 0.02)

    @classmethod
    def three_modes(cls) -> FlexibleCalibration:
        """Default targets with the third mode (omega_3 = 109.1 rad/s, UNVERIFIED)."""
        return cls(
            n_modes=3,
            static_eta=(0.2, 0.05, 0.02),
            modal_share=(0.7, 0.2, 0.1),
            omega=(21.17, 53.92, 109.1),
            zeta=(0.02, 0.02, 0.02),
        )


def required_increments(rigid: crm.CRMParams | None = None) -> dict[str, float]:
    """What the elastic terms must supply at the published trim (flexible_coefficients.md §4).

    Returns
    -------
    dict
        ``normal`` = m g - (L + T sin alpha) (lbf/ft), ``axial`` = -(T cos alpha - D) (lbf/ft)
        and ``pitch`` = -M (ft*lbf/ft), from the rigid forces at the published point.
    """
    rigid = crm.CRMParams() if rigid is None else rigid
    x = state_vector(PUBLISHED_TRIM["h"], PUBLISHED_TRIM["V"], PUBLISHED_TRIM["alpha"], np.zeros(0))
    u = np.array([PUBLISHED_TRIM["Phi"], PUBLISHED_TRIM["delta_e"]])
    f = crm.forces(x, u, rigid)
    alpha = PUBLISHED_TRIM["alpha"]
    return {
        "normal": rigid.mass * rigid.g - (f["lift"] + f["thrust"] * np.sin(alpha)),
        "axial": -(f["thrust"] * np.cos(alpha) - f["drag"]),
        "pitch": -f["moment"],
        "q_bar": float(f["q_bar"]),
    }


def equivalent_increments(rigid: crm.CRMParams | None = None) -> dict[str, float]:
    """Solve the turning-angle structure for the static increments at the published trim.

    Three unknowns — the equivalent forebody alpha increment ``d_alpha`` (rad), the effective
    elevator increment ``d_delta_e`` (rad) and the inlet thrust increment ``d_thrust`` (lbf/ft)
    — from the three balances of :func:`required_increments`, with the aerodynamic derivatives
    at the published point.
    """
    rigid = crm.CRMParams() if rigid is None else rigid
    req = required_increments(rigid)
    alpha, de = PUBLISHED_TRIM["alpha"], PUBLISHED_TRIM["delta_e"]
    qs = req["q_bar"] * rigid.S
    cl_a, cl_d = rigid.CL_alpha, rigid.CL_de
    cd_a, cd_d = 2 * rigid.CD_alpha2 * alpha + rigid.CD_alpha, 2 * rigid.CD_de2 * de + rigid.CD_de
    cm_a, cm_d = 2 * rigid.CM_alpha2 * alpha + rigid.CM_alpha, rigid.c_e
    system = np.array(
        [
            [qs * cl_a, qs * cl_d, np.sin(alpha)],
            [-qs * cd_a, -qs * cd_d, np.cos(alpha)],
            [qs * rigid.c_bar * cm_a, qs * rigid.c_bar * cm_d, rigid.z_T],
        ]
    )
    d_alpha, d_de, d_thrust = np.linalg.solve(system, [req["normal"], req["axial"], req["pitch"]])
    return {
        "d_alpha": float(d_alpha),
        "d_delta_e": float(d_de),
        "d_thrust": float(d_thrust),
        "derivatives": {"CL": (cl_a, cl_d), "CD": (cd_a, cd_d), "CM": (cm_a, cm_d)},
    }


def _coefficients(target: FlexibleCalibration, rigid: crm.CRMParams, scale: float) -> FlexibleCRMParams:
    inc = equivalent_increments(rigid)
    share = np.asarray(target.modal_share, dtype=float)
    eta = np.asarray(target.static_eta, dtype=float)
    per_eta = share / eta
    der = inc["derivatives"]

    def coupling(key: str) -> tuple[float, ...]:
        d_a, d_d = der[key]
        return tuple((d_a * inc["d_alpha"] + d_d * inc["d_delta_e"]) * per_eta)

    omega = np.asarray(target.omega, dtype=float)
    alpha, de = PUBLISHED_TRIM["alpha"], PUBLISHED_TRIM["delta_e"]
    # Same pressure loads: N_alpha : N_de = C_L^alpha : C_L^de, one overall scale per mode share.
    n_alpha = scale * share * rigid.CL_alpha
    n_de = scale * share * rigid.CL_de
    # Static balance at the published trim: omega_i^2 eta_i* = N_i(alpha*, delta_e*).
    n_0 = omega**2 * eta - n_alpha * alpha - n_de * de
    n = target.n_modes
    return FlexibleCRMParams(
        rigid=rigid,
        omega=tuple(omega),
        zeta=tuple(target.zeta),
        CL_eta=coupling("CL"),
        CD_eta=coupling("CD"),
        CM_eta=coupling("CM"),
        CT_eta=tuple(inc["d_thrust"] * per_eta),
        N_alpha2=_zeros(n),
        N_alpha=tuple(n_alpha),
        N_de=tuple(n_de),
        N_0=tuple(n_0),
        N_eta=tuple(_zeros(n) for _ in range(n)),
        n_scales_with_q_bar=False,
        q_bar_ref=required_increments(rigid)["q_bar"],
    )


def _unstable_short_period(p: FlexibleCRMParams) -> float:
    x = state_vector(PUBLISHED_TRIM["h"], PUBLISHED_TRIM["V"], PUBLISHED_TRIM["alpha"], np.zeros(p.n_modes))
    u = np.array([PUBLISHED_TRIM["Phi"], PUBLISHED_TRIM["delta_e"]])
    # static eta at the published trim by construction of N_0 (no N_eta, no q_bar scaling here)
    x[5::2] = generalized_forces(x, u, p) / p.array("omega") ** 2
    a, _ = linearize(dynamics, x, u, p)
    eig = np.linalg.eigvals(a)
    return float(np.max(eig.real[np.abs(eig.imag) < 1e-9]))


def _rigid_short_period(rigid: crm.CRMParams) -> float:
    t = crm.trim(PUBLISHED_TRIM["h"], PUBLISHED_TRIM["V"], rigid)
    a, _ = linearize(crm.dynamics, t.x, t.u, rigid)
    eig = np.linalg.eigvals(a)
    return float(np.max(eig.real[np.abs(eig.imag) < 1e-9]))


def calibrate(target: FlexibleCalibration | None = None, rigid: crm.CRMParams | None = None) -> FlexibleCRMParams:
    """Derive the coupling coefficients from the targets of :class:`FlexibleCalibration`.

    Steps: (1) :func:`equivalent_increments` gives the static turning-angle and thrust increments
    that make the published point an equilibrium; (2) each mode carries ``modal_share`` of them
    at its ``static_eta``, which fixes ``CL_eta, CD_eta, CM_eta, CT_eta``; (3) the scale of the
    generalized forces ``N_alpha, N_de`` is found by root-finding so that the unstable
    short-period pole moves by ``short_period_shift`` from the rigid model's, and ``N_0`` closes
    the static balance ``omega_i^2 eta_i* = N_i``.

    Raises
    ------
    ValueError
        If the targets are inconsistent (lengths, shares) or the shift cannot be reached.
    """
    target = FlexibleCalibration() if target is None else target
    rigid = crm.CRMParams() if rigid is None else rigid
    n = target.n_modes
    for name in ("static_eta", "modal_share", "omega", "zeta"):
        if len(getattr(target, name)) != n:
            raise ValueError(f"FlexibleCalibration.{name} must have n_modes={n} entries, got {getattr(target, name)}")
    if not np.isclose(sum(target.modal_share), 1.0) or any(e <= 0 for e in target.static_eta):
        raise ValueError("FlexibleCalibration needs modal_share summing to 1 and static_eta > 0")
    rigid_pole = _rigid_short_period(rigid)

    def shift(scale: float) -> float:
        return (
            _unstable_short_period(_coefficients(target, rigid, scale)) / rigid_pole - 1.0 - target.short_period_shift
        )

    # Scale of N_alpha, N_de (ft/s^2 per unit of C_L-weighted angle): bracket a sign change,
    # positive scales first (loads proportional to lift deflect the structure the way the
    # trim load does), then negative ones.
    start = shift(0.0)
    for direction in (1.0, -1.0):
        lo, hi = 0.0, direction
        while abs(hi) <= 1e6 and np.sign(shift(hi)) == np.sign(start):
            lo, hi = hi, 2.0 * hi
        if abs(hi) <= 1e6:
            break
    else:
        raise ValueError(f"short_period_shift={target.short_period_shift} cannot be reached")
    lo, hi = min(lo, hi), max(lo, hi)
    return _coefficients(target, rigid, brentq(shift, lo, hi, xtol=1e-12))
