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
from itertools import combinations
from typing import Any

import cvxpy as cp
import numpy as np

from baselines.exceptions import SynthesisInfeasible
from baselines.fuzzy.takagi_sugeno import TSModel
from baselines.lmi import LMISolver, SynthesisResult, min_eig, symmetric_bmat

__all__ = ["INTEGRAL_SCALE_S", "FuzzyDesign", "augmented", "factors", "synthesize"]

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
    solver: LMISolver | None = None,
) -> FuzzyDesign:
    """Solve Theorem 1 (``case="actuator"``), Theorem 2 (``"sensor"``) or the nominal design.

    Parameters
    ----------
    ts : TSModel
    case : {"actuator", "sensor", "nominal"}
    bounds : (float, float) or None
        Fault factor bounds; defaults: seed 001's [0.6, 1] (actuator) and [0.4, 1] (sensor).
    rho : float or None
        Attenuation level; defaults: 2 (actuator, nominal) and 2.5 (sensor). ``None`` via
        ``rho=0`` minimizes it.
    omega : float or None
        ``Omega = omega I``; defaults 1e-4 (actuator, nominal) and 1e-6 (sensor).
    eps_grid : tuple of float
        Values of ``eps`` tried for Theorem 2 (bilinear otherwise).

    Raises
    ------
    SynthesisInfeasible
        If the LMIs have no solution (every ``eps`` of the grid for Theorem 2).
    """
    if case not in ("actuator", "sensor", "nominal"):
        raise ValueError(f"case={case!r} is not allowed; allowed: ('actuator', 'sensor', 'nominal')")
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
        else:
            f0, j_mat = factors(bounds, m)
            eps = cp.Variable(nonneg=True, name="eps") if case == "actuator" else 0.0
        theta = {}
        for i in range(r):
            for j in range(r):
                sym = a[i] @ x + b[i] @ y[j]
                sym = sym + sym.T
                # the Omega block scaled by a congruence: [X C^T sqrt(Omega); -I] instead of
                # [X C^T; -Omega^-1] (Omega = 1e-6 I would put 1e6 on the diagonal)
                tail = [g[i], np.sqrt(omega) * x @ c.T]
                if case == "actuator":
                    head = [[sym + eps * b[i] @ j_mat @ b[i].T, y[j].T @ j_mat], [None, -eps * j_mat]]
                elif case == "sensor":
                    head = [[sym + eps * b[i] @ v[j] @ b[i].T, x], [None, -eps * np.linalg.inv(j_mat)]]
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
        objective = cp.Minimize(rho_sq) if rho == 0 else cp.Minimize(0)
        problem = cp.Problem(objective, cons)
        what = f"seed 001 {'Theorem 1' if case == 'actuator' else 'Theorem 2' if case == 'sensor' else 'nominal'}"
        try:
            compile_time, solve_time, status = solver.solve(problem, f"{what} (eps={eps_value})")
        except SynthesisInfeasible as err:
            errors.append(err)
            continue
        xv = x.value
        x_inv = np.linalg.inv(xv)
        if case == "actuator":
            k_gains = np.array([np.linalg.solve(f0, yj.value @ x_inv) for yj in y])
        elif case == "sensor":
            k_gains = np.array([yj.value @ x_inv @ np.linalg.inv(f0) for yj in y])
        else:
            k_gains = np.array([yj.value @ x_inv for yj in y])
        lmi_max = max(float(np.max(np.linalg.eigvalsh(mat.value))) for mat in relaxed)
        rho_value = float(np.sqrt(rho_sq.value)) if rho == 0 else float(rho)
        result = SynthesisResult(
            method=f"fuzzy_{case}",
            gains={"K": k_gains, "F0": f0, "J": j_mat, "X": xv},
            certificate={"rho": rho_value},
            verification={"lemma3_max_eig": lmi_max, "X_min_eig": min_eig(xv)},
            status=status,
            compile_time_s=compile_time,
            solve_time_s=solve_time,
            scaling={"Tx": ts.Tx, "Tu": ts.Tu},
            citation=CITATION,
            notes=(
                f"bounds={bounds}",
                f"Omega={omega} I",
                f"eps={'optimized' if eps_value is None else eps_value}",
            ),
        )
        return FuzzyDesign(ts, k_gains, result, case)
    raise SynthesisInfeasible(errors[-1].status, "; ".join(e.detail for e in errors))


def closed_loop_check(
    design: FuzzyDesign, n_grid: int = 7, fault_values: tuple[float, ...] | None = None
) -> dict[str, Any]:
    """Frozen-time stability of the blended closed loop over the premise box and the faults.

    Checks every local loop ``A_i + B_i F K_j`` and the blended ``A_h + B_h F K_h`` on an
    ``n_grid x n_grid`` grid of (V, alpha) and the given fault factors (scalar, all channels;
    default: the bounds' ends and middle). Returns the largest real part seen and a flag.
    """
    from baselines.fuzzy.takagi_sugeno import ALPHA_BOUNDS_DEG, V_BOUNDS_FTPS

    a, b, _, _ = augmented(design.ts)
    lo, hi = (0.6, 1.0) if design.case == "actuator" else (0.4, 1.0) if design.case == "sensor" else (1.0, 1.0)
    fault_values = fault_values or tuple(sorted({lo, (lo + hi) / 2, hi}))
    m, na = b.shape[2], a.shape[1]
    worst_local, worst_blend = -np.inf, -np.inf
    for f in fault_values:
        fa = f * np.eye(m) if design.case == "actuator" else np.eye(m)
        fs = f * np.eye(na) if design.case == "sensor" else np.eye(na)
        for i in range(len(a)):
            for j in range(len(a)):
                worst_local = max(worst_local, np.max(np.linalg.eigvals(a[i] + b[i] @ fa @ design.K[j] @ fs).real))
        for v in np.linspace(*V_BOUNDS_FTPS, n_grid):
            for al in np.radians(np.linspace(*ALPHA_BOUNDS_DEG, n_grid)):
                h = design.ts.weights(v, al)
                a_h = np.tensordot(h, a, axes=1)
                b_h = np.tensordot(h, b, axes=1)
                k_h = np.tensordot(h, design.K, axes=1)
                worst_blend = max(worst_blend, np.max(np.linalg.eigvals(a_h + b_h @ fa @ k_h @ fs).real))
    return {
        "local_max_real": float(worst_local),
        "blended_max_real": float(worst_blend),
        "stable": bool(worst_local < 0 and worst_blend < 0),
        "fault_values": fault_values,
    }
