r"""Seed 000: observer-based robust fault-tolerant tracking control (Gao, Lin, Cao).

Plant (9)–(10) ``xdot = A x + B u + omega``, ``y_F = F C x``; reference model (11)–(12)
``xm_dot = Am xm + Bm delta``, ``ym = C xm``; observer (14)–(15)
``xhat_dot = A xhat + B u + L (y_F - C xhat)``; law (16) ``u = -K (xm - xhat)``. With
``e0 = x - xhat`` and ``ep = x - xm`` the closed loop (19) is
``xt_dot = At xt + Bt varpi``, ``xt = [e0, ep, xm]``, ``varpi = [omega, delta]``::

    At = [[A - L C, L (I - F) C, L (I - F) C],      Bt = [[I,   0  ],
          [-B K,    A + B K,     A - Am     ],            [I, -Bm  ],
          [0,       0,           Am         ]]            [0,  Bm  ]]

(re-derived from (14)–(18): the printed (17)–(19) are right). Performance (20):
``int xt' xt <= eta^2 int varpi' varpi``; Theorem 1, eq. (21), is the bounded-real lemma on
(19). All matrices here are in scaled coordinates (``x = Tx x_s``, ``u = Tu u_s``,
``y = Ty y_s``) because the raw entries span 1e-7 to 1e4.

Corrections to the printed Theorem 2 (derived again from its proof with
``P~ = diag(P1, P2, P3)``, ``Z = P1 L``, ``N = P2^-1``, ``Y = K N``):

1. The proof's first matrix drops the identity of (21) from the ``e0`` and ``xm`` diagonal
   blocks (and writes ``(A - LC) P1`` for ``(A - LC)^T P1``). With the identity on every block
   the certificate is for (20); without it, for (13) (``e_p`` only). Both are offered:
   ``performance="x_tilde"`` (default, eq. (20)) or ``"e_p"`` (eq. (13)).
2. In ``Gamma^1`` the ``(xm, delta)`` block is ``1/2 P3 Bm``, not ``1/2 P3 Am``, and both
   ``eta^2`` blocks are ``-1/2 eta^2 I`` (the printed ``+1/2 eta^2 I`` is not negative).
3. In (29)–(30) ``AN + BK`` must read ``AN + BY``, and the Schur complement of
   ``1/2 N N + N C^T (I-F)^2 C N`` sits on the ``e_p`` row (blocks ``-2I`` and ``-I``); the
   ``e0`` row carries ``Z`` for ``Z Z^T`` with ``-I``.
4. In (32)–(35) the Schur complement of ``1/2 N N`` belongs to the ``e_p`` row (the printed
   (35) puts ``N^T`` on the ``e0`` row), and ``(P1 A - ZC)`` must be read with the
   identity of correction 1 inside Lemma 2's ``Omega``.
5. ``P1 (A - LC) + (A - LC)^T P1 = P1 A - Z C + (P1 A - Z C)^T`` (the printed
   ``Gamma_11`` omits the transpose).

Observation from (20): ``xt`` contains ``xm``, and a reference model with unit DC gain from
``delta`` to ``C xm`` has ``||T_delta->xm||_inf >= 1``, so no design certifies (20) with
seed 000's ``eta = 0.8``; (13) has no such floor.

Reference model: seed 000's printed ``Am`` is not Hurwitz (eigenvalues include +133.8 and
+5.4). Ours is the plant under an LQR state feedback, ``Am = A - B Km`` (scaled, ``Q = I``,
``R = I``), and ``Bm = B Nm`` with ``Nm = -(C Am^-1 B)^-1`` for unit DC gain from ``delta``
to ``ym``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cvxpy as cp
import numpy as np

from baselines.exceptions import SynthesisInfeasible
from baselines.linear import ScaledPlant, balancing_transform, lqr_gain
from baselines.lmi import LMISolver, SynthesisResult, hinf_norm, is_hurwitz, min_eig, symmetric_bmat
from baselines.policy import ClassicalPolicy, ObservationReader, rows_matvec

__all__ = [
    "ObserverFTCDesign",
    "ObserverFTCPolicy",
    "closed_loop",
    "design_observer_ftc",
    "fixed_k_synthesis",
    "reference_model",
    "stability_range",
    "theorem1",
    "theorem2",
]

CITATION = "Gao, Lin, Cao (seed 000), eqs. (14)-(21), Theorems 1-2"


def reference_model(plant: ScaledPlant, q: float = 1.0, r: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Hurwitz reference model from the plant: ``Am = A - B Km``, ``Bm = B Nm`` (unit DC gain)."""
    n, m = plant.B.shape
    km = lqr_gain(plant.A, plant.B, q * np.eye(n), r * np.eye(m))
    am = plant.A - plant.B @ km
    nm = -np.linalg.inv(plant.C @ np.linalg.solve(am, plant.B))
    return am, plant.B @ nm


def closed_loop(
    plant: ScaledPlant,
    am: np.ndarray,
    bm: np.ndarray,
    f: np.ndarray,
    k: np.ndarray,
    l: np.ndarray,
    f_design: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The closed loop (19): ``(At, Bt)`` for state ``[e0, ep, xm]`` and input ``[omega, delta]``.

    ``f`` is the true sensor fault. ``f_design=None`` is seed 000's observer (15),
    ``yhat = C xhat``; a matrix gives the fault-aware observer ``yhat = F_d C xhat``, for
    which ``L (I - F) C`` becomes ``L (F_d - F) C`` and ``A - L C`` becomes ``A - L F_d C``.
    """
    a, b, c = plant.A, plant.B, plant.C
    n, p = a.shape[0], c.shape[0]
    fd = np.eye(p) if f_design is None else f_design
    lfc = l @ (fd - f) @ c
    zero = np.zeros((n, n))
    at = np.block([[a - l @ fd @ c, lfc, lfc], [-b @ k, a + b @ k, a - am], [zero, zero, am]])
    m = bm.shape[1]
    bt = np.block([[np.eye(n), np.zeros((n, m))], [np.eye(n), -bm], [zero, bm]])
    return at, bt


#: Seed 000's disturbance amplitudes (Section 4, omega(t) = [2 sin t, 3 cos t, 0.3 sin t, 0.3 sin t, 0.5 sin t]),
#: physical units ft/s, ft/s^2, deg/s, deg/s, deg/s^2 read as the env does (``Disturbance(angles_in_deg=True)``),
#: converted to rad: the weight of the physically weighted design (:func:`disturbance_weight`).
SEED000_OMEGA_AMPLITUDES = np.array([2.0, 3.0, np.radians(0.3), np.radians(0.3), np.radians(0.5)])

PERFORMANCE_OUTPUTS = ("x_tilde", "e_p", "tracking")

#: Output weight ``q`` of the weighted design's LQR (``Q = I + q C' C``): the smallest power of 10 for which
#: the weighted certificate drops below 10 at F = diag(0.5, 0.5) (q = 0, 1, 10 give eta = 27.2, 19.6, 8.7:
#: law (16) has no integral action, so the constant part of the weighted omega sets a floor that only a
#: stiffer output loop lowers). Checked in the tests.
WEIGHTED_LQR_Q_OUTPUT = 10.0


def disturbance_weight(plant: ScaledPlant, amplitudes: np.ndarray = SEED000_OMEGA_AMPLITUDES) -> np.ndarray:
    """``W = diag(Tx^-1 a)``: a unit-amplitude scaled input ``omega_s`` maps to seed 000's physical omega.

    With ``varpi = [W omega_s, delta]`` the H-infinity norm weighs each disturbance channel by
    the amplitude seed 000 applies, instead of 1 scaled unit per channel (1000 ft/s on h_dot).
    """
    return np.diag(np.asarray(amplitudes, dtype=float) / np.diag(plant.Tx))


def _performance_output(n: int, performance: str, c: np.ndarray | None = None) -> np.ndarray:
    """``C~`` of ``z = C~ x~``: all of ``x~`` (20), ``e_p`` (13), or ``C e_p`` (the h and V tracking errors)."""
    if performance == "x_tilde":
        return np.eye(3 * n)
    if performance == "e_p":
        return np.hstack([np.zeros((n, n)), np.eye(n), np.zeros((n, n))])
    if performance == "tracking" and c is not None:
        return np.hstack([np.zeros((c.shape[0], n)), c, np.zeros((c.shape[0], n))])
    raise ValueError(f"performance={performance!r} is not allowed; allowed: {PERFORMANCE_OUTPUTS}")


def _verify(at: np.ndarray, bt: np.ndarray, ct: np.ndarray, certified_eta: float) -> dict[str, Any]:
    eig = np.linalg.eigvals(at)
    out: dict[str, Any] = {"closed_loop_max_real": float(np.max(eig.real)), "closed_loop_hurwitz": is_hurwitz(at)}
    if out["closed_loop_hurwitz"]:
        norm, w = hinf_norm(at, bt, ct)
        out.update(hinf_norm=norm, hinf_peak_rad_s=w, hinf_below_certificate=bool(norm <= certified_eta * (1 + 1e-6)))
    return out


def theorem1(
    at: np.ndarray, bt: np.ndarray, ct: np.ndarray, solver: LMISolver | None = None
) -> tuple[float, float, float, float]:
    """Theorem 1, eq. (21), as analysis: the smallest certified ``eta`` with a full ``P~``.

    Returns ``(eta, lmi_max_eig_relative, compile_time_s, solve_time_s)``: the largest
    eigenvalue of the LMI matrix at the solution divided by its spectral norm (negative, or
    at round-off level, for a valid certificate).

    Raises
    ------
    SynthesisInfeasible
        If (21) has no solution (for instance ``At`` not Hurwitz).
    """
    solver = solver or LMISolver()
    n, m = at.shape[0], bt.shape[1]
    p = cp.Variable((n, n), symmetric=True, name="P_tilde")
    gamma = cp.Variable(nonneg=True, name="eta_sq")
    lmi = symmetric_bmat([[p @ at + at.T @ p + ct.T @ ct, p @ bt], [None, -gamma * np.eye(m)]])
    problem = cp.Problem(cp.Minimize(gamma), [solver.positive_definite(p), solver.negative_definite(lmi)])
    compile_time, solve_time, _ = solver.solve(problem, "Theorem 1 (21)")
    pv = p.value
    value = np.block([[pv @ at + at.T @ pv + ct.T @ ct, pv @ bt], [bt.T @ pv, -gamma.value * np.eye(m)]])
    return float(np.sqrt(gamma.value)), _relative_max_eig(value), compile_time, solve_time


#: A certificate is accepted when the LMI's largest eigenvalue at the solution is below this
#: fraction of its spectral norm (round-off of a solver run at tol 1e-8) and the independent
#: H-infinity norm does not exceed the certified eta.
CERTIFICATE_REL_TOL = 1e-9


def _relative_max_eig(value: np.ndarray) -> float:
    value = 0.5 * (value + value.T)
    eig = np.linalg.eigvalsh(value)
    return float(eig[-1] / max(abs(eig[0]), abs(eig[-1])))


def theorem2(
    plant: ScaledPlant,
    am: np.ndarray,
    bm: np.ndarray,
    f: np.ndarray,
    eta: float | None = None,
    performance: str = "x_tilde",
    solver: LMISolver | None = None,
    young: tuple[float, float] = (1.0, 1.0),
) -> SynthesisResult:
    """Theorem 2 (corrected, see the module docstring): LMIs (30) and (35) for ``K`` and ``L``.

    Parameters
    ----------
    plant : ScaledPlant
    am, bm : ndarray
        Reference model (11), scaled.
    f : ndarray, shape (p, p)
        The design sensor fault ``F`` (8).
    eta : float or None
        Fixed attenuation level (seed 000: 0.8), or ``None`` to minimize it.
    performance : {"x_tilde", "e_p"}
        Output of the certificate: eq. (20) or eq. (13).
    solver : LMISolver
    young : (float, float)
        The constants ``(eps1, eps2)`` of Lemma 1, ``X^T Y + Y^T X <= eps X^T X + Y^T Y / eps``,
        in the two bounding steps (``Gamma^1``: ``eps1 Z Z^T`` and ``C^T (I-F)^2 C / eps1``;
        ``Gamma^2``: ``eps2 K^T K`` and ``P2 B B^T P2 / eps2``). The paper uses ``(1, 1)``.

    Raises
    ------
    SynthesisInfeasible
        If the LMIs have no solution, or the solution fails the independent check.
    """
    solver = solver or LMISolver()
    a, b, c = plant.A, plant.B, plant.C
    n, m = b.shape
    p_out = c.shape[0]
    c_diag = 0.5 if performance == "x_tilde" else 0.0
    _performance_output(n, performance)
    eps1, eps2 = (float(e) for e in young)
    i_n, i_m = np.eye(n), np.eye(m)
    i_f = np.eye(p_out) - f
    p1 = cp.Variable((n, n), symmetric=True, name="P1")
    p3 = cp.Variable((n, n), symmetric=True, name="P3")
    nn = cp.Variable((n, n), symmetric=True, name="N")
    y = cp.Variable((m, n), name="Y")
    z = cp.Variable((n, p_out), name="Z")
    gamma = cp.Variable(nonneg=True, name="eta_sq") if eta is None else float(eta) ** 2
    he = lambda x: x + x.T  # noqa: E731
    omega = 0.5 * he(p1 @ a - z @ c) + c_diag * i_n
    x_m_block = 0.5 * he(p3 @ am) + c_diag * i_n
    an_by = a @ nn + b @ y
    zc = z @ i_f @ c
    o = 0
    mb = bm.shape[1]
    g1 = symmetric_bmat(
        [
            [omega, o, zc, p1, np.zeros((n, mb)), z, np.zeros((n, n)), np.zeros((n, p_out))],
            [
                None,
                0.5 * he(an_by),
                np.zeros((n, n)),
                np.zeros((n, n)),
                np.zeros((n, mb)),
                np.zeros((n, p_out)),
                nn,
                nn @ c.T @ i_f.T,
            ],
            [
                None,
                None,
                x_m_block,
                np.zeros((n, n)),
                0.5 * p3 @ bm,
                np.zeros((n, p_out)),
                np.zeros((n, n)),
                np.zeros((n, p_out)),
            ],
            [
                None,
                None,
                None,
                -0.5 * gamma * i_n,
                np.zeros((n, mb)),
                np.zeros((n, p_out)),
                np.zeros((n, n)),
                np.zeros((n, p_out)),
            ],
            [
                None,
                None,
                None,
                None,
                -0.5 * gamma * np.eye(mb),
                np.zeros((mb, p_out)),
                np.zeros((mb, n)),
                np.zeros((mb, p_out)),
            ],
            [None, None, None, None, None, -np.eye(p_out) / eps1, np.zeros((p_out, n)), np.zeros((p_out, p_out))],
            [None, None, None, None, None, None, -2.0 * i_n, np.zeros((n, p_out))],
            [None, None, None, None, None, None, None, -eps1 * np.eye(p_out)],
        ]
    )
    zn = np.zeros((n, n))
    g2 = symmetric_bmat(
        [
            [omega, i_n, zn, zn, zn, np.zeros((n, mb)), zn, np.zeros((n, m))],
            [None, -2.0 * nn, zn, zn, zn, np.zeros((n, mb)), zn, y.T],
            [None, None, 0.5 * he(an_by) + b @ b.T / eps2, a - am, i_n, -bm, nn, np.zeros((n, m))],
            [None, None, None, x_m_block, zn, 0.5 * p3 @ bm, zn, np.zeros((n, m))],
            [None, None, None, None, -0.5 * gamma * i_n, np.zeros((n, mb)), zn, np.zeros((n, m))],
            [None, None, None, None, None, -0.5 * gamma * np.eye(mb), np.zeros((mb, n)), np.zeros((mb, m))],
            [None, None, None, None, None, None, -2.0 * i_n, np.zeros((n, m))],
            [None, None, None, None, None, None, None, -i_m / eps2],
        ]
    )
    constraints = [
        solver.positive_definite(p1),
        solver.positive_definite(p3),
        solver.positive_definite(nn),
        solver.negative_definite(g1),
        solver.negative_definite(g2),
    ]
    objective = cp.Minimize(gamma) if eta is None else cp.Minimize(0)
    problem = cp.Problem(objective, constraints)
    what = f"seed 000 Theorem 2 (corrected), performance={performance}, eta={'min' if eta is None else eta}"
    compile_time, solve_time, status = solver.solve(problem, what)
    nv = nn.value
    k = y.value @ np.linalg.inv(nv)
    l = np.linalg.solve(p1.value, z.value)
    eta_cert = float(np.sqrt(gamma.value if eta is None else gamma))
    at, bt = closed_loop(plant, am, bm, f, k, l)
    ct = _performance_output(n, performance)
    verification = _verify(at, bt, ct, eta_cert)
    verification.update(
        lmi30_max_eig=float(np.max(np.linalg.eigvalsh(g1.value))),
        lmi35_max_eig=float(np.max(np.linalg.eigvalsh(g2.value))),
        P1_min_eig=min_eig(p1.value),
        P3_min_eig=min_eig(p3.value),
        N_min_eig=min_eig(nv),
    )
    if not verification["closed_loop_hurwitz"] or not verification.get("hinf_below_certificate", False):
        raise SynthesisInfeasible("verification", f"{what}: the solution fails the independent check {verification}")
    return SynthesisResult(
        method="theorem2",
        gains={"K": k, "L": l, "Am": am, "Bm": bm, "F": f},
        certificate={"eta": eta_cert},
        verification=verification,
        status=status,
        compile_time_s=compile_time,
        solve_time_s=solve_time,
        scaling=plant.scaling,
        citation=CITATION + ", Theorem 2 corrected",
        notes=(f"performance={performance}",),
    )


def theorem1_certificate(
    at: np.ndarray, bt: np.ndarray, ct: np.ndarray, solver: LMISolver | None = None
) -> dict[str, float]:
    """Theorem 1 (21) with a full ``P~`` on the balanced closed loop, next to the independent norm."""
    t = balancing_transform(at, bt, ct)
    t_inv = np.linalg.inv(t)
    eta, lmi_max, compile_time, solve_time = theorem1(t_inv @ at @ t, t_inv @ bt, ct @ t, solver)
    norm, peak = hinf_norm(at, bt, ct)
    return {
        "theorem1_eta": eta,
        "theorem1_lmi_max_eig_rel": lmi_max,
        "theorem1_compile_time_s": compile_time,
        "theorem1_solve_time_s": solve_time,
        "hinf_norm": norm,
        "hinf_peak_rad_s": peak,
    }


def fixed_k_synthesis(
    plant: ScaledPlant,
    am: np.ndarray,
    bm: np.ndarray,
    f: np.ndarray,
    k: np.ndarray,
    performance: str = "x_tilde",
    solver: LMISolver | None = None,
    fault_aware: bool = False,
    observer_radius: float | None = 10.0,
    omega_weight: np.ndarray | None = None,
) -> SynthesisResult:
    """Second route: ``K`` fixed, Theorem 1 (21) with ``P~ = diag(P1, P2, P3)`` is an LMI.

    With ``K`` given, every product in (21) is linear in ``(P1, Z = P1 L, P2, P3, eta^2)``;
    ``eta^2`` is minimized. No bounding step (Lemmas 1–2) is needed, so this is less
    conservative than Theorem 2 for the same ``K``. With ``fault_aware=True`` the observer
    compares ``y_F`` with ``F C xhat`` (``f`` is then the design fault ``F_d``; see
    :func:`closed_loop`), which decouples ``e0`` from ``ep`` at ``F = F_d``.

    The LMI is written in block-wise balanced coordinates ``x~ = diag(T1, T2, T3) z`` (a
    similarity that keeps ``P~`` block-diagonal): ``T1`` balances the observer error loop
    with a preliminary Kalman-type gain, ``T2`` the state-feedback loop ``A + B K``, ``T3``
    the reference model.

    ``observer_radius`` (rad/s) adds the LMI region ``[[-r P1, P1 A - Z C], [*, -r P1]] < 0``
    (Chilali–Gahinet), which keeps the observer poles in the disk ``|s| < r``: minimizing
    ``eta`` alone drives ``L`` to 1e11 (an observer no sampled controller can run). The
    default 10 rad/s is half the Nyquist rate of the 0.05 s control period divided by pi.
    ``None`` drops the region.

    ``performance="tracking"`` with ``omega_weight=W`` (:func:`disturbance_weight`) is the
    physically weighted variant (not in seed 000): input ``[W^-1 omega, delta]``, output the h
    and V tracking errors ``C e_p``; eq. (21) with ``Bt diag(W, I)`` and ``C~ = [0, C, 0]``.

    Raises
    ------
    SynthesisInfeasible
        If no block-diagonal certificate exists for this ``K``.
    """
    solver = solver or LMISolver()
    a, b, c = plant.A, plant.B, plant.C
    n, m = b.shape
    p_out = c.shape[0]
    mb = bm.shape[1]
    ct = _performance_output(n, performance, c)
    c_diag = 1.0 if performance == "x_tilde" else 0.0
    q_ep = c.T @ c if performance == "tracking" else np.eye(n)  # C~' C~ on the e_p block
    w = np.eye(n) if omega_weight is None else np.asarray(omega_weight, dtype=float)
    i_n = np.eye(n)
    f_obs = f if fault_aware else np.eye(p_out)
    c_obs = f_obs @ c
    coupling = (f_obs - f) @ c  # L (F_obs - F) C: zero for the fault-aware observer at F = F_d
    acl = a + b @ k
    if not is_hurwitz(acl) or not is_hurwitz(am):
        raise SynthesisInfeasible("not_hurwitz", "A + B K and Am must be Hurwitz for a block-diagonal certificate")
    l0 = lqr_gain(a.T, c_obs.T, i_n, np.eye(p_out)).T
    t1 = balancing_transform(a - l0 @ c_obs, i_n, i_n)
    t2 = balancing_transform(acl, i_n, i_n)
    t3 = balancing_transform(am, np.hstack([i_n, bm]), i_n)
    t1i, t2i, t3i = (np.linalg.inv(t) for t in (t1, t2, t3))
    p1 = cp.Variable((n, n), symmetric=True, name="P1")
    p2 = cp.Variable((n, n), symmetric=True, name="P2")
    p3 = cp.Variable((n, n), symmetric=True, name="P3")
    z = cp.Variable((n, p_out), name="Z")  # Z = P1 T1^-1 L
    gamma = cp.Variable(nonneg=True, name="eta_sq")
    he = lambda x: x + x.T  # noqa: E731
    k1, b2 = k @ t1, t2i @ b
    lmi = symmetric_bmat(
        [
            [
                he(p1 @ t1i @ a @ t1 - z @ c_obs @ t1) + c_diag * t1.T @ t1,
                z @ coupling @ t2 - k1.T @ b2.T @ p2,
                z @ coupling @ t3,
                p1 @ t1i @ w,
                np.zeros((n, mb)),
            ],
            [None, he(p2 @ t2i @ acl @ t2) + t2.T @ q_ep @ t2, p2 @ t2i @ (a - am) @ t3, p2 @ t2i @ w, -p2 @ t2i @ bm],
            [None, None, he(p3 @ t3i @ am @ t3) + c_diag * t3.T @ t3, np.zeros((n, n)), p3 @ t3i @ bm],
            [None, None, None, -gamma * i_n, np.zeros((n, mb))],
            [None, None, None, None, -gamma * np.eye(mb)],
        ]
    )
    constraints = [solver.positive_definite(x) for x in (p1, p2, p3)] + [solver.negative_definite(lmi)]
    if observer_radius is not None:
        a_obs = p1 @ t1i @ a @ t1 - z @ c_obs @ t1
        region = symmetric_bmat([[-observer_radius * p1, a_obs], [None, -observer_radius * p1]])
        constraints.append(solver.negative_definite(region))
    problem = cp.Problem(cp.Minimize(gamma), constraints)
    what = f"seed 000 Theorem 1 (21), block-diagonal P, fixed K, performance={performance}, fault_aware={fault_aware}"
    compile_time, solve_time, status = solver.solve(problem, what, accept_inaccurate=True)
    l = t1 @ np.linalg.solve(p1.value, z.value)
    eta_cert = float(np.sqrt(gamma.value))
    at, bt = closed_loop(plant, am, bm, f, k, l, f_design=f if fault_aware else None)
    bt = bt @ np.block([[w, np.zeros((n, mb))], [np.zeros((mb, n)), np.eye(mb)]])
    verification = _verify(at, bt, ct, eta_cert)
    verification.update(
        lmi21_max_eig_rel=_relative_max_eig(lmi.value),
        P_min_eig=min(min_eig(x.value) for x in (p1, p2, p3)),
    )
    verification["observer_poles_max_abs"] = float(np.max(np.abs(np.linalg.eigvals(a - l @ c_obs))))
    block_certified = verification["lmi21_max_eig_rel"] < CERTIFICATE_REL_TOL and verification["P_min_eig"] > 0
    notes = [f"performance={performance}", f"fault_aware={fault_aware}", f"omega_weight={np.diag(w).tolist()}"]
    if not verification["closed_loop_hurwitz"]:
        raise SynthesisInfeasible("verification", f"{what}: the closed loop (19) is not Hurwitz {verification}")
    # Certify the gains with Theorem 1 (21), full P~, on the balanced loop; when the
    # block-diagonal solve was inaccurate (LMI slightly violated at the returned point) this
    # analysis is the certificate.
    analysis = theorem1_certificate(at, bt, ct, solver)
    verification.update(analysis)
    if block_certified and verification["hinf_below_certificate"]:
        certificate = {"eta": eta_cert, "eta_theorem1_full_P": analysis["theorem1_eta"]}
    else:
        notes.append(
            f"block-diagonal LMI {status} (relative max eig {verification['lmi21_max_eig_rel']:.2e} "
            "at the returned point): gains certified by Theorem 1 with a full P instead"
        )
        certificate = {"eta": analysis["theorem1_eta"]}
    if not (
        analysis["theorem1_lmi_max_eig_rel"] < CERTIFICATE_REL_TOL
        and analysis["hinf_norm"] <= certificate["eta"] * (1 + 1e-6)
    ):
        raise SynthesisInfeasible("verification", f"{what}: no certificate passes the independent check {verification}")
    return SynthesisResult(
        method="theorem1_fixed_k_fault_aware" if fault_aware else "theorem1_fixed_k",
        gains={"K": k, "L": l, "Am": am, "Bm": bm, "F": f, "F_obs": f_obs},
        certificate=certificate,
        verification=verification,
        status=status,
        compile_time_s=compile_time,
        solve_time_s=solve_time,
        scaling=plant.scaling,
        citation=CITATION + ", Theorem 1 with K fixed (LQR) and block-diagonal P",
        notes=tuple(notes),
    )


def stability_range(plant: ScaledPlant, result: SynthesisResult, factors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Spectral abscissa of (19) over a grid of true sensor gains ``f_h x f_V``.

    Returns ``(max_real, hurwitz)``, arrays of shape ``(len(factors), len(factors))``.
    """
    g = result.gains
    out = np.empty((len(factors), len(factors)))
    for i, fh in enumerate(factors):
        for j, fv in enumerate(factors):
            at, _ = closed_loop(plant, g["Am"], g["Bm"], np.diag([fh, fv]), g["K"], g["L"], f_design=g["F_obs"])
            out[i, j] = np.max(np.linalg.eigvals(at).real)
    return out, out < 0


@dataclass(frozen=True, eq=False)
class ObserverFTCDesign:
    """Everything a policy needs: the plant, the certified gains and what was tried."""

    plant: ScaledPlant
    result: SynthesisResult
    theorem2_failure: str | None
    km: np.ndarray
    nm: np.ndarray


def design_observer_ftc(
    env: Any,
    f_design: tuple[float, float] = (0.5, 0.5),
    fault_aware: bool = True,
    performance: str = "x_tilde",
    lqr_r: float = 1.0,
    observer_radius: float = 10.0,
    weighted: bool = False,
    lqr_q_output: float = 0.0,
    solver: LMISolver | None = None,
) -> ObserverFTCDesign:
    """Design seed 000's controller from the env's own linearization.

    ``weighted=True`` is the physically weighted variant (not in seed 000): ``omega`` weighted
    by seed 000's amplitudes (:func:`disturbance_weight`) and the h, V tracking errors as the
    performance output (``performance`` is then ignored); Theorem 2 is not formulated for it,
    so only the second route runs. ``lqr_q_output`` adds ``q C' C`` to the LQR's ``Q = I``:
    with the tracking errors as the performance output, the state feedback weights them too.

    1. Theorem 2 (corrected) at ``F = diag(f_design)`` with eta minimized; on our vehicle it is
       infeasible and the :class:`SynthesisInfeasible` message is kept in the design.
    2. The second route: ``K = -Km``, minus the LQR gain of the scaled plant (``Q = I``,
       ``R = lqr_r I``; the reference model is ``Am = A - B Km``), then Theorem 1 with a
       block-diagonal ``P~`` for ``L`` (:func:`fixed_k_synthesis`, observer poles in
       ``|s| < observer_radius``). With ``fault_aware=False`` (seed 000's observer,
       ``yhat = C xhat``) this is infeasible at ``F = diag(0.5, 0.5)``; ``fault_aware=True``
       uses ``yhat = F_d C xhat``.

    The design is continuous (as the paper's); the policy runs it at the 0.05 s control period
    by the bilinear transform, for which the sampled loop of the defaults (``lqr_r = 1``, a
    -22.5 rad/s state-feedback pole; observer radius 10 rad/s) has spectral radius 0.9973.
    Without the radius the minimized ``eta`` drives ``L`` to 1e11, and a zero-order-hold
    discretization of the radius-10 design gives a sampled loop with spectral radius 4.5.
    """
    plant = ScaledPlant.from_env(env)
    n, m = plant.B.shape
    q = np.eye(n) + lqr_q_output * plant.C.T @ plant.C
    km = lqr_gain(plant.A, plant.B, q, lqr_r * np.eye(m))
    am = plant.A - plant.B @ km
    nm = -np.linalg.inv(plant.C @ np.linalg.solve(am, plant.B))
    bm = plant.B @ nm
    f = np.diag(np.asarray(f_design, dtype=float))
    if weighted:
        performance, failure = "tracking", "Theorem 2 is not formulated for the weighted tracking output"
    else:
        try:
            result = theorem2(plant, am, bm, f, performance=performance, solver=solver)
            return ObserverFTCDesign(plant, result, None, km, nm)
        except SynthesisInfeasible as err:
            failure = str(err)
    result = fixed_k_synthesis(
        plant,
        am,
        bm,
        f,
        -km,
        performance=performance,
        solver=solver,
        fault_aware=fault_aware,
        observer_radius=observer_radius,
        omega_weight=disturbance_weight(plant) if weighted else None,
    )
    return ObserverFTCDesign(plant, result, failure, km, nm)


class ObserverFTCPolicy(ClassicalPolicy):
    """Seed 000's observer (14)–(15), reference model (11)–(12) and law (16) as a policy.

    The controller — observer and reference model, with inputs ``[y_F, delta]`` and output
    ``u`` — is discretized at the env's ``control_dt`` by the bilinear (Tustin) transform
    (a zero-order-hold discretization adds a sample of delay that destabilizes this
    short-period loop), and fed by the measured (faulty) h and V and the prefiltered command
    ``delta = y_ref``. Its output is clipped to the action range.

    Parameters
    ----------
    env : gymnasium.Env
        The env the policy will fly (its linearization, scalings and ``control_dt``).
    design : ObserverFTCDesign
        From :func:`design_observer_ftc`.
    feedforward : bool
        Add the model-following feedforward ``u_ff = Nm delta - Km xm``, which cancels the
        ``(A - Am) xm - Bm delta`` term of (18). Not in seed 000 (law (16) has none, so the
        tracking error does not vanish in steady state); off by default.
    name : str
        Leaderboard name.
    """

    def __init__(self, env: Any, design: ObserverFTCDesign, feedforward: bool = False, name: str = "observer_ftc"):
        from scipy.signal import cont2discrete

        super().__init__()
        self.name = name
        self.design = design
        self.feedforward = feedforward
        self.reader = ObservationReader(env)
        base = env.unwrapped
        self.outputs = tuple(base.vehicle.state_names[i] for i in base.vehicle.output_states)
        p, g = design.plant, design.result.gains
        n, m = p.B.shape
        ff = 1.0 if feedforward else 0.0
        k, l_gain = g["K"], g["L"]
        a_obs = p.A - l_gain @ g["F_obs"] @ p.C
        k_m = k + ff * design.km
        a_c = np.block([[a_obs + p.B @ k, -p.B @ k_m], [np.zeros((n, n)), g["Am"]]])
        b_c = np.block([[l_gain, ff * p.B @ design.nm], [np.zeros((n, l_gain.shape[1])), g["Bm"]]])
        c_c = np.hstack([k, -k_m])
        d_c = np.hstack([np.zeros((m, l_gain.shape[1])), ff * design.nm])
        self._phi, self._gamma, self._c, self._d, _ = cont2discrete((a_c, b_c, c_c, d_c), base.control_dt, "bilinear")
        self._ty_inv = np.linalg.inv(p.Ty)
        self._n = 2 * n
        self._dt = base.control_dt

    def sampled_closed_loop(self, f: np.ndarray, input_gain: float = 1.0) -> np.ndarray:
        """Transition matrix of the linear loop as this policy flies it, for sensor fault ``f`` (p x p).

        Plant: the scaled linearization held by a zero-order hold over ``control_dt``, with its
        input scaled by ``input_gain`` (1: exact); controller: the bilinear discretization this
        policy runs, fed by ``f C x`` (and ``delta = 0``). State ``[x, xi]``.
        """
        from scipy.signal import cont2discrete

        p = self.design.plant
        n, m = p.B.shape
        phi_p, gamma_p, *_ = cont2discrete((p.A, input_gain * p.B, np.eye(n), np.zeros((n, m))), self._dt, "zoh")
        n_y = p.C.shape[0]
        meas = np.asarray(f, dtype=float) @ p.C
        d_y, gamma_y = self._d[:, :n_y], self._gamma[:, :n_y]
        return np.block([[phi_p + gamma_p @ d_y @ meas, gamma_p @ self._c], [gamma_y @ meas, self._phi]])

    def _initial_state(self, n: int) -> dict[str, np.ndarray]:
        return {"xi": np.zeros((n, self._n))}

    def _act(self, observation: np.ndarray, state: dict[str, np.ndarray]) -> np.ndarray:
        v = np.concatenate(
            [
                rows_matvec(self._ty_inv, self.reader.measured(observation, self.outputs)),
                rows_matvec(self._ty_inv, self.reader.reference(observation)),
            ],
            axis=1,
        )
        xi = state["xi"]
        u = np.clip(rows_matvec(self._c, xi) + rows_matvec(self._d, v), -1.0, 1.0)  # scaled input = normalized action
        state["xi"] = rows_matvec(self._phi, xi) + rows_matvec(self._gamma, v)
        return u
