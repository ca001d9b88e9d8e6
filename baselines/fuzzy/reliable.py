r"""Seed 001's fuzzy reliable tracking controllers (Hu, Gao, Karimi, Wu, Hu): Theorems 1 and 2.

Augmented rule models (3): ``zeta = [z; d]`` with ``d = int (y - y_com) dt`` (scaled by
:data:`INTEGRAL_SCALE_S` x the output scales), ``zeta_dot = A_i zeta + B_i u + G_i w``,

    A_i = [[A_i, 0], [C, 0]],  B_i = [[B_i], [0]],  G_i = [[D, 0], [0, -I]],  w = [f; y_com]

with ``D`` selecting the rigid states (``f`` lumps the T-S approximation error and the
disturbance, as seed 000's ``omega`` does; seed 001 leaves ``D_i`` unspecified), and the
performance output ``y = [h, V]``, eq. (11): ``int y' Omega y <= rho^2 int w' w``.
PDC law (4): ``u = sum_i h_i K_i zeta``.

Theorem 1 (actuator faults, ``u^F = F_a u``, ``F_a = F_a0 (I + L_a)``, ``|L_a| <= J_a``):
with ``X = P^-1``, ``Y_j`` and a scalar ``eps`` (all decision variables), for every rule pair

    Theta_ij = [[sym(A_i X + B_i Y_j) + eps B_i J_a B_i^T, Y_j^T J_a, G_i, X C^T],
                [*, -eps J_a, 0, 0], [*, *, -rho^2 I, 0], [*, *, *, -Omega^-1]]

and ``K_ai = F_a0^-1 Y_i X^-1`` (14). Re-derived from the proof (15)–(18): it is (13) with
``G_h`` read as ``G_i``; the ``eps B_i J_a B_i^T`` block bounds ``eps B_h J_a B_h^T`` by
convexity, so using ``B_i`` on both sides is valid.

Theorem 2 (sensor faults, ``u = K_sh F_s zeta``, ``F_s = F_s0 (I + L_s)``): ``X > 0``,
``Y_j``, ``V_j`` and ``eps`` with

    Theta_ij = [[sym(A_i X + B_i Y_j) + eps B_i V_j B_i^T, X, G_i, X C^T],
                [*, -eps J_s^-1, 0, 0], [*, *, -rho^2 I, 0], [*, *, *, -Omega^-1]]

    J_s - X <= 0 (22),   [[-V_j, Y_j], [Y_j^T, -X]] < 0 for every j (23, per rule: sufficient)

and ``K_si = Y_i X^-1 F_s0^-1`` (24). Corrections: (21)'s second block is ``-eps J_s^-1``
(the Schur complement of ``eps^-1 X J_s X``); ``eps B_i V_j B_i^T`` is bilinear in ``eps`` and
``V_j``, so ``eps`` is fixed and searched on a grid (the paper calls these LMIs as printed).

Both relax the double sum with Lemma 3 (Tuan et al. 2001): ``Theta_ii < 0`` and
``2/(r - 1) Theta_ii + Theta_ij + Theta_ji < 0`` for ``i != j``, ``r = 9`` rules (the printed
factor of (12)/(20) is garbled; this is Tuan's). The nominal controller solves Theorem 1 with
``F_a = I`` (``J_a = 0``): the fault-free design seed 001 compares with.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations, product
from typing import Any

import cvxpy as cp
import numpy as np

from baselines.exceptions import SynthesisInfeasible
from baselines.fuzzy.takagi_sugeno import TSModel
from baselines.lmi import LMISolver, SynthesisResult, min_eig, symmetric_bmat

__all__ = [
    "INTEGRAL_SCALE_S",
    "FuzzyDesign",
    "augmented",
    "bounded_synthesis",
    "closed_loop_check",
    "factors",
    "sampled_loop",
    "sampled_model",
    "synthesize",
]

#: The integral states are scaled by this time x the output scales (as the env's observation).
INTEGRAL_SCALE_S = 10.0

CITATION = "Hu, Gao, Karimi, Wu, Hu (seed 001), eqs. (3)-(4), (11)-(14), (20)-(24), Lemma 3"


def factors(bounds: tuple[float, float], n: int) -> tuple[np.ndarray, np.ndarray]:
    """``F0 = diag((lo + hi)/2)`` and ``J = diag((hi - lo)/(hi + lo))`` for ``n`` channels."""
    lo, hi = bounds
    return np.eye(n) * (lo + hi) / 2.0, np.eye(n) * (hi - lo) / (hi + lo)


def augmented(ts: TSModel) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Augmented rule matrices ``(A, B, G, C)``, shapes (9, na, na), (9, na, m), (9, na, nw), (p, na)."""
    n, m = ts.B.shape[1:]
    outputs = list(ts.vehicle.output_states)
    p = len(outputs)
    c = np.zeros((p, n))
    c[np.arange(p), outputs] = 1.0
    # d is scaled by INTEGRAL_SCALE_S x the output scale: d_s' = c z / INTEGRAL_SCALE_S
    a = np.array([np.block([[ai, np.zeros((n, p))], [c / INTEGRAL_SCALE_S, np.zeros((p, p))]]) for ai in ts.A])
    b = np.array([np.vstack([bi, np.zeros((p, m))]) for bi in ts.B])
    d = np.zeros((n, 5))
    d[:5, :5] = np.eye(5)
    g = np.block([[d, np.zeros((n, p))], [np.zeros((p, 5)), -np.eye(p) / INTEGRAL_SCALE_S]])
    g = np.repeat(g[None], len(ts.A), axis=0)
    c_perf = np.hstack([c, np.zeros((p, p))])
    return a, b, g, c_perf


@dataclass(frozen=True, eq=False)
class FuzzyDesign:
    """Gains ``K_i`` (scaled: ``v = K_i zeta``) and the synthesis record."""

    ts: TSModel
    K: np.ndarray
    result: SynthesisResult
    case: str
    bounds: tuple[float, float]


def _tuan(theta: dict[tuple[int, int], cp.Expression], r: int) -> list[cp.Expression]:
    """The matrices Lemma 3 requires negative definite."""
    out = [theta[(i, i)] for i in range(r)]
    for i, j in combinations(range(r), 2):
        out.append(2.0 / (r - 1) * theta[(i, i)] + theta[(i, j)] + theta[(j, i)])
        out.append(2.0 / (r - 1) * theta[(j, j)] + theta[(i, j)] + theta[(j, i)])
    return out


def synthesize(
    ts: TSModel,
    case: str = "actuator",
    bounds: tuple[float, float] | None = None,
    rho: float | None = None,
    omega: float | None = None,
    eps_grid: tuple[float, ...] = (0.1, 1.0, 10.0),
    decay_rate: float = 0.0,
    input_bound: float | None = None,
    pole_disk: float | None = None,
    sampling_period: float | None = None,
    solver: LMISolver | None = None,
) -> FuzzyDesign:
    r"""Solve Theorem 1 (``case="actuator"``), Theorem 2 (``"sensor"``) or the nominal design.

    With the defaults this is the paper's LMI set exactly. Three standard constraints (none in
    seed 001) bound the gains:

    * ``decay_rate`` ``a``: ``sym(A_i X + B_i Y_j) + 2 a X`` in the (1, 1) block of every
      ``Theta_ij``, so ``V = zeta' X^-1 zeta`` decays at least as ``exp(-2 a t)`` (robustly: the
      fault uncertainty is inside ``Theta_ij``).
    * ``input_bound`` ``u_max`` (scaled action units): ``X >= I`` and, for every rule ``i`` and
      input ``k``, ``[[u_max^2, e_k' G Y_i], [*, X]] >= 0`` with ``G`` the map from ``Y_i`` to the
      commanded gain (``F_a0^-1`` for Theorem 1, ``I`` otherwise, ``F_s0^-1`` on the right for
      Theorem 2). Then ``|u_k| <= u_max`` on the ellipsoid ``zeta' X^-1 zeta <= 1``, which
      contains the unit ball of the scaled augmented state, so ``|e_k' K_i|_2 <= u_max``.
    * ``pole_disk`` ``r`` (rad/s): ``[[-r X, A_i X + B_i F G Y_j], [*, -r X]] < 0`` for the
      fault vertices ``F`` (Chilali & Gahinet 1996), relaxed by Lemma 3 as ``Theta_ij``: every
      local closed-loop pole in ``|s| < r``. Only meaningful where the disk contains the
      open-loop elastic poles.
    * ``sampling_period`` ``T`` (s): the same region in the z-plane for the loop as the policy
      runs it (:func:`sampled_model`: zero-order hold, rectangle-rule integrators),
      ``[[-X, Phi_i X + Gamma_i F G Y_j], [*, -X]] < 0`` per fault vertex, relaxed by Lemma 3:
      every sampled local loop has spectral radius below 1. The sampled open-loop elastic
      poles lie inside this region, so it constrains only what the controller adds.

    Parameters
    ----------
    ts : TSModel
    case : {"actuator", "sensor", "nominal"}
    bounds : (float, float) or None
        Fault factor bounds; defaults: seed 001's [0.6, 1] (actuator) and [0.4, 1] (sensor).
    rho : float or None
        Attenuation level; defaults: 2 (actuator, nominal) and 2.5 (sensor). ``rho=0``
        minimizes it.
    omega : float or None
        ``Omega = omega I``; defaults 1e-4 (actuator, nominal) and 1e-6 (sensor).
    eps_grid : tuple of float
        Values of ``eps`` tried for Theorem 2 (bilinear otherwise).
    decay_rate : float, 1/s
        Guaranteed decay rate ``a >= 0`` (0: the paper's LMIs).
    input_bound : float or None
        ``u_max > 0`` in scaled action units (1 = the action range); ``0`` minimizes it (with
        ``rho`` fixed); ``None``: unbounded (paper).
    pole_disk : float or None, rad/s
        Radius of the pole disk; ``None``: none (paper).
    sampling_period : float or None, s
        Control period of the sampled-loop region; ``None``: none (paper).

    Raises
    ------
    SynthesisInfeasible
        If the LMIs have no solution (every ``eps`` of the grid for Theorem 2).
    ValueError
        For a bad ``case``, ``decay_rate``, ``input_bound``, ``pole_disk`` or ``sampling_period``,
        or ``rho=0`` with ``input_bound=0``.
    """
    if case not in ("actuator", "sensor", "nominal"):
        raise ValueError(f"case={case!r} is not allowed; allowed: ('actuator', 'sensor', 'nominal')")
    _check_bound_options(decay_rate, input_bound, pole_disk, sampling_period)
    if rho == 0 and input_bound == 0:
        raise ValueError("rho=0 and input_bound=0 both ask for a minimum; fix one of them")
    solver = solver or LMISolver()
    defaults = {
        "actuator": ((0.6, 1.0), 2.0, 1e-4),
        "sensor": ((0.4, 1.0), 2.5, 1e-6),
        "nominal": ((1.0, 1.0), 2.0, 1e-4),
    }
    d_bounds, d_rho, d_omega = defaults[case]
    bounds = bounds or d_bounds
    rho = d_rho if rho is None else rho
    omega = d_omega if omega is None else omega
    a, b, g, c = augmented(ts)
    r, na, m = b.shape
    nw, p = g.shape[2], c.shape[0]
    errors = []
    for eps_value in eps_grid if case == "sensor" else (None,):
        x = cp.Variable((na, na), symmetric=True, name="X")
        y = [cp.Variable((m, na), name=f"Y{j + 1}") for j in range(r)]
        rho_sq = cp.Variable(nonneg=True, name="rho_sq") if rho == 0 else rho**2
        cons = [solver.positive_definite(x)]
        if case == "sensor":
            f0, j_mat = factors(bounds, na)
            v = [cp.Variable((m, m), symmetric=True, name=f"V{j + 1}") for j in range(r)]
            eps = float(eps_value)
            cons.append(j_mat - x << 0)
            cons += [solver.negative_definite(symmetric_bmat([[-v[j], y[j]], [None, -x]])) for j in range(r)]
            # K_j X = Y_j X^-1 F_s0^-1 X = Y_j F_s0^-1, eq. (24): F_s0 is a multiple of I
            commanded = [y[j] @ np.linalg.inv(f0) for j in range(r)]
        else:
            f0, j_mat = factors(bounds, m)
            eps = cp.Variable(nonneg=True, name="eps") if case == "actuator" else 0.0
            commanded = [np.linalg.inv(f0) @ y[j] for j in range(r)]  # K_j X, eq. (14)
        theta = {}
        for i in range(r):
            for j in range(r):
                sym = a[i] @ x + b[i] @ y[j]
                sym = sym + sym.T + 2.0 * decay_rate * x
                # the Omega block scaled by a congruence: [X C^T sqrt(Omega); -I] instead of
                # [X C^T; -Omega^-1] (Omega = 1e-6 I would put 1e6 on the diagonal)
                tail = [g[i], np.sqrt(omega) * x @ c.T]
                if case == "actuator":
                    head = [[sym + eps * b[i] @ j_mat @ b[i].T, y[j].T @ j_mat], [None, -eps * j_mat]]
                elif case == "sensor":
                    # congruence diag(I, J_s^1/2) on [X; -eps J_s^-1]: a narrow fault interval puts
                    # 1/J_s (200 for [0.99, 1]) on the diagonal, and Clarabel then fails numerically
                    head = [[sym + eps * b[i] @ v[j] @ b[i].T, x @ np.sqrt(j_mat)], [None, -eps * np.eye(na)]]
                else:
                    head = [[sym]]
                k = len(head)
                blocks = [list(row) + [0] * (2) for row in head]
                blocks[0][k:] = tail
                for row in blocks[1:]:
                    row[k:] = [0, 0]
                blocks.append([None] * k + [-rho_sq * np.eye(nw), 0])
                blocks.append([None] * (k + 1) + [-np.eye(p)])
                theta[(i, j)] = symmetric_bmat(blocks)
        relaxed = _tuan(theta, r)
        cons += [solver.negative_definite(mat) for mat in relaxed]
        u_max_sq = cp.Variable(nonneg=True, name="u_max_sq") if input_bound == 0 else (input_bound or 0.0) ** 2
        if input_bound is not None:
            cons.append(x >> np.eye(na))
            cons += [
                symmetric_bmat([[cp.reshape(u_max_sq, (1, 1), order="C"), commanded[i][kk : kk + 1]], [None, x]]) >> 0
                for i in range(r)
                for kk in range(m)
            ]
        vertices = _fault_vertices(case, bounds, m)
        if pole_disk is not None:
            cons += [solver.negative_definite(mat) for mat in _disk_relaxation(a, b, x, commanded, vertices, pole_disk)]
        if sampling_period is not None:
            phi, gamma = zip(*(sampled_model(a[i], b[i], sampling_period, p) for i in range(r)), strict=True)
            disk = _disk_relaxation(np.array(phi), np.array(gamma), x, commanded, vertices, 1.0)
            cons += [solver.negative_definite(mat) for mat in disk]
        objective = cp.Minimize(rho_sq if rho == 0 else u_max_sq if input_bound == 0 else 0)
        problem = cp.Problem(objective, cons)
        what = f"seed 001 {'Theorem 1' if case == 'actuator' else 'Theorem 2' if case == 'sensor' else 'nominal'}"
        try:
            # a minimized input bound is a level for bounded_synthesis, not a certificate: accept inaccurate
            compile_time, solve_time, status = solver.solve(
                problem, f"{what} (eps={eps_value})", accept_inaccurate=input_bound == 0
            )
        except SynthesisInfeasible as err:
            errors.append(err)
            continue
        xv = x.value
        x_inv = np.linalg.inv(xv)
        k_gains = np.array([np.asarray(cj.value) @ x_inv for cj in commanded])
        lmi_max = max(float(np.max(np.linalg.eigvalsh(mat.value))) for mat in relaxed)
        rho_value = float(np.sqrt(rho_sq.value)) if rho == 0 else float(rho)
        verification = {"lemma3_max_eig": lmi_max, "X_min_eig": min_eig(xv)}
        u_max = float(np.sqrt(u_max_sq.value)) if input_bound == 0 else input_bound
        if input_bound is not None:
            verification["max_row_gain_norm"] = float(max(np.linalg.norm(kk, axis=1).max() for kk in k_gains))
        result = SynthesisResult(
            method=f"fuzzy_{case}",
            gains={"K": k_gains, "F0": f0, "J": j_mat, "X": xv},
            certificate={"rho": rho_value} | ({} if u_max is None else {"input_bound": u_max}),
            verification=verification,
            status=status,
            compile_time_s=compile_time,
            solve_time_s=solve_time,
            scaling={"Tx": ts.Tx, "Tu": ts.Tu},
            citation=CITATION,
            notes=(
                f"bounds={bounds}",
                f"Omega={omega} I",
                f"eps={'optimized' if eps_value is None else eps_value}",
                f"decay_rate={decay_rate}",
                f"input_bound={u_max}",
                f"pole_disk={pole_disk}",
                f"sampling_period={sampling_period}",
            ),
        )
        return FuzzyDesign(ts, k_gains, result, case, bounds)
    raise SynthesisInfeasible(errors[-1].status, "; ".join(e.detail for e in errors))


#: The bounded design's rule (see :func:`bounded_synthesis`): decay rate = the natural frequency of seed
#: 001's command prefilter (the loop's slowest mode no slower than the reference it follows), 1/s.
BOUNDED_DECAY_RATE = 0.1
#: Control period the bounded design is verified and constrained for, s (the env's default).
BOUNDED_SAMPLING_PERIOD = 0.05
#: Margin of the input bound over the smallest one the LMIs admit.
BOUNDED_INPUT_MARGIN = 2.0


def bounded_synthesis(
    ts: TSModel,
    case: str = "actuator",
    decay_rate: float = BOUNDED_DECAY_RATE,
    sampling_period: float = BOUNDED_SAMPLING_PERIOD,
    input_margin: float = BOUNDED_INPUT_MARGIN,
    solver: LMISolver | None = None,
    **kwargs: Any,
) -> FuzzyDesign:
    """Theorem 1/2 with a decay rate, the sampled-loop region and an input bound chosen by a fixed rule.

    The rule uses no flight: (1) solve with ``input_bound=0`` (the smallest ``u_max`` the LMIs
    admit with this decay rate and sampling period; a level, not a certificate), (2) solve
    again with ``u_max = input_margin x`` that minimum, which is the design (status must be
    optimal). The margin keeps the solution off the feasibility boundary, where Clarabel's
    accuracy degrades. ``kwargs`` go to :func:`synthesize` (bounds, rho, omega, eps_grid).

    Raises
    ------
    SynthesisInfeasible
        If either step has no solution.
    """
    common = dict(kwargs, decay_rate=decay_rate, sampling_period=sampling_period, solver=solver)
    tightest = synthesize(ts, case, input_bound=0, **common).result.certificate["input_bound"]
    return synthesize(ts, case, input_bound=input_margin * tightest, **common)


def _check_bound_options(
    decay_rate: float, input_bound: float | None, pole_disk: float | None, sampling_period: float | None
) -> None:
    if not (np.isfinite(decay_rate) and decay_rate >= 0):
        raise ValueError(f"decay_rate={decay_rate!r} is not allowed; allowed: a finite number >= 0 (1/s)")
    if input_bound is not None and not (np.isfinite(input_bound) and input_bound >= 0):
        raise ValueError(f"input_bound={input_bound!r} is not allowed; allowed: None, 0 (minimize) or a number > 0")
    if pole_disk is not None and not (np.isfinite(pole_disk) and pole_disk > decay_rate):
        raise ValueError(f"pole_disk={pole_disk!r} is not allowed; allowed: None or a finite radius > decay_rate")
    if sampling_period is not None and not (np.isfinite(sampling_period) and sampling_period > 0):
        raise ValueError(f"sampling_period={sampling_period!r} is not allowed; allowed: None or a period > 0 (s)")


def _fault_vertices(case: str, bounds: tuple[float, float], m: int) -> list[np.ndarray]:
    """Actuator fault matrices at the corners of the box (identity for the other cases)."""
    if case != "actuator":
        return [np.eye(m)]
    return [np.diag(corner) for corner in product(bounds, repeat=m)]


def _disk_relaxation(
    a: np.ndarray,
    b: np.ndarray,
    x: cp.Variable,
    commanded: list[cp.Expression],
    vertices: list[np.ndarray],
    radius: float,
) -> list[cp.Expression]:
    """Lemma 3 applied to ``[[-r X, A_i X + B_i F K_j X], [*, -r X]]`` for every fault vertex ``F``."""
    r = len(a)
    out = []
    for fault in vertices:
        disk = {
            (i, j): symmetric_bmat([[-radius * x, a[i] @ x + b[i] @ fault @ commanded[j]], [None, -radius * x]])
            for i in range(r)
            for j in range(r)
        }
        out += _tuan(disk, r)
    return out


def closed_loop_check(
    design: FuzzyDesign, n_grid: int = 7, fault_values: tuple[float, ...] | None = None, dt: float = 0.05
) -> dict[str, Any]:
    """Frozen-time stability of the closed loop, continuous and sampled, over the premise box and the faults.

    Checks every local loop ``A_i + B_i F K_j`` and the blended ``A_h + B_h F K_h`` on an
    ``n_grid x n_grid`` grid of (V, alpha) and the given fault factors (default: the bounds'
    ends and middle; actuator faults: every combination per channel; sensor faults: one factor
    on all channels), and the same loops as :class:`FuzzyPDCPolicy` runs
    them at the control period ``dt``: plant held by a zero-order hold, integral states by the
    rectangle rule (:func:`sampled_loop`).

    Returns
    -------
    dict
        ``local_max_real`` and ``blended_max_real`` (1/s), ``sampled_spectral_radius`` (largest
        over the local loops ``i = j`` and the blended grid), ``fastest_local_pole`` (largest
        ``|s|`` of a local loop, rad/s), ``gain_norm_min``/``gain_norm_max`` (``|K_i|_2``),
        ``stable`` (continuous and sampled) and ``fault_values``.
    """
    from baselines.fuzzy.takagi_sugeno import ALPHA_BOUNDS_DEG, V_BOUNDS_FTPS

    a, b, _, _ = augmented(design.ts)
    lo, hi = design.bounds
    fault_values = fault_values or tuple(sorted({lo, (lo + hi) / 2, hi}))
    m, na = b.shape[2], a.shape[1]
    n_out = len(design.ts.vehicle.output_states)
    worst_local, worst_blend, worst_sampled, fastest = -np.inf, -np.inf, 0.0, 0.0
    # actuator faults per channel on the grid's corners and centre; sensor faults all channels alike
    grid = product(fault_values, repeat=m) if design.case == "actuator" else ((f,) for f in fault_values)
    for f in grid:
        fa = np.diag(f) if design.case == "actuator" else np.eye(m)
        fs = f[0] * np.eye(na) if design.case == "sensor" else np.eye(na)
        for i in range(len(a)):
            for j in range(len(a)):
                eig = np.linalg.eigvals(a[i] + b[i] @ fa @ design.K[j] @ fs)
                worst_local = max(worst_local, np.max(eig.real))
                fastest = max(fastest, np.max(np.abs(eig)))
            phi = sampled_loop(a[i], b[i], fa @ design.K[i] @ fs, dt, n_out)
            worst_sampled = max(worst_sampled, np.max(np.abs(np.linalg.eigvals(phi))))
        for v in np.linspace(*V_BOUNDS_FTPS, n_grid):
            for al in np.radians(np.linspace(*ALPHA_BOUNDS_DEG, n_grid)):
                h = design.ts.weights(v, al)
                a_h = np.tensordot(h, a, axes=1)
                b_h = np.tensordot(h, b, axes=1)
                k_h = fa @ np.tensordot(h, design.K, axes=1) @ fs
                worst_blend = max(worst_blend, np.max(np.linalg.eigvals(a_h + b_h @ k_h).real))
                worst_sampled = max(
                    worst_sampled, np.max(np.abs(np.linalg.eigvals(sampled_loop(a_h, b_h, k_h, dt, n_out))))
                )
    norms = [np.linalg.norm(k, 2) for k in design.K]
    return {
        "local_max_real": float(worst_local),
        "blended_max_real": float(worst_blend),
        "sampled_spectral_radius": float(worst_sampled),
        "fastest_local_pole": float(fastest),
        "gain_norm_min": float(min(norms)),
        "gain_norm_max": float(max(norms)),
        "stable": bool(worst_local < 0 and worst_blend < 0 and worst_sampled < 1),
        "fault_values": fault_values,
    }


def sampled_model(a_aug: np.ndarray, b_aug: np.ndarray, dt: float, n_integral: int) -> tuple[np.ndarray, np.ndarray]:
    """``(Phi, Gamma)`` of an augmented model sampled at ``dt`` as the policy runs it: ``zeta+ = Phi zeta + Gamma u``.

    The plant rows (all but the last ``n_integral``) are discretized with a zero-order hold
    (the env holds the action over the step); the integral rows ``d' = c z`` by the rectangle
    rule ``d+ = d + dt c z``, as :class:`~baselines.fuzzy.policy.FuzzyPDCPolicy` integrates.
    """
    from scipy.linalg import expm

    na, m = b_aug.shape
    n = na - n_integral
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = a_aug[:n, :n], b_aug[:n]
    exp = expm(block * dt)
    phi = np.zeros((na, na))
    phi[:n, :n] = exp[:n, :n]
    phi[n:, :n] = dt * a_aug[n:, :n]
    phi[n:, n:] = np.eye(n_integral)
    return phi, np.vstack([exp[:n, n:], np.zeros((n_integral, m))])


def sampled_loop(a_aug: np.ndarray, b_aug: np.ndarray, k: np.ndarray, dt: float, n_integral: int = 2) -> np.ndarray:
    """Transition matrix ``Phi + Gamma k`` of the loop ``u = k zeta`` sampled at ``dt`` (:func:`sampled_model`)."""
    phi, gamma = sampled_model(a_aug, b_aug, dt, n_integral)
    return phi + gamma @ k
