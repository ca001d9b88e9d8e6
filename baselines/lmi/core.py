"""LMI assembly and solving on cvxpy with Clarabel, plus the frozen synthesis record."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import cvxpy as cp
import numpy as np

from baselines.exceptions import SynthesisInfeasible

__all__ = ["SOLVER_TOL", "LMISolver", "SynthesisResult", "symmetric_bmat"]

#: Clarabel tolerances used by default (gap and feasibility).
SOLVER_TOL = 1e-8


def symmetric_bmat(upper: Sequence[Sequence[Any]]) -> cp.Expression:
    """Symmetric block matrix from its upper triangle; ``None`` below the diagonal is mirrored.

    ``cvxpy``'s ``X >> 0`` constrains only the symmetric part of ``X``; building the matrix
    symmetric by construction makes the constraint mean what is written.

    Parameters
    ----------
    upper : list of lists
        ``upper[i][j]`` for ``j >= i`` (expression, array or ``0``); entries with ``j < i``
        are ignored and replaced by the transpose of ``upper[j][i]``.
    """
    n = len(upper)
    sizes = []
    for i in range(n):
        block = upper[i][i]
        sizes.append(block.shape[0])
    rows = []
    for i in range(n):
        row = []
        for j in range(n):
            if j >= i:
                block = upper[i][j]
            else:
                block = upper[j][i]
                block = block.T if hasattr(block, "T") else block
            if isinstance(block, (int, float)) and block == 0:
                block = np.zeros((sizes[i], sizes[j]))
            row.append(block)
        rows.append(row)
    out = cp.bmat(rows)
    return 0.5 * (out + out.T)


@dataclass(frozen=True, eq=False)
class SynthesisResult:
    """Frozen record of one synthesis or analysis.

    Attributes
    ----------
    method : str
        What was solved (``"theorem2"``, ``"theorem1_fixed_k"``, ...).
    gains : dict of ndarray
        Controller gains in the scaled coordinates (and their meaning in ``scaling``).
    certificate : dict of float
        Certified bounds, e.g. ``{"eta": 1.9}``.
    verification : dict
        Solver-independent checks: closed-loop eigenvalues, H-infinity norm, LMI minimum
        eigenvalues at the solution.
    status : str
        Solver status.
    compile_time_s, solve_time_s : float
        cvxpy compilation and Clarabel solve times.
    scaling : dict of ndarray
        ``Tx``, ``Tu``, ``Ty``: physical = T @ scaled.
    citation : str
        Paper, theorem and equations.
    notes : tuple of str
        Corrections and choices that apply.
    """

    method: str
    gains: dict[str, np.ndarray]
    certificate: dict[str, float]
    verification: dict[str, Any]
    status: str
    compile_time_s: float
    solve_time_s: float
    scaling: dict[str, np.ndarray]
    citation: str
    notes: tuple[str, ...] = field(default=())

    def summary(self) -> str:
        """A few lines for logs and reports."""
        lines = [
            f"{self.method}: status {self.status}, compile {self.compile_time_s:.3f} s, "
            f"solve {self.solve_time_s:.3f} s ({self.citation})"
        ]
        lines += [f"  certificate {k} = {v:.6g}" for k, v in self.certificate.items()]
        for k, v in self.verification.items():
            if np.isscalar(v):
                lines.append(f"  verification {k} = {v:.6g}" if isinstance(v, float) else f"  verification {k} = {v}")
        return "\n".join(lines)


class LMISolver:
    """Solve an LMI problem with Clarabel and report times; raise on anything but optimal.

    Parameters
    ----------
    tol : float
        Clarabel ``tol_gap_abs``, ``tol_gap_rel`` and ``tol_feas``.
    margin : float or None
        Strictness margin for ``M < 0`` written as ``M << -margin I``; default 10x ``tol``.
    max_iter : int
        Clarabel iteration limit.
    """

    def __init__(self, tol: float = SOLVER_TOL, margin: float | None = None, max_iter: int = 500) -> None:
        self.tol = tol
        self.margin = 10.0 * tol if margin is None else margin
        self.max_iter = max_iter

    def negative_definite(self, m: cp.Expression) -> cp.Constraint:
        """``m < 0`` as ``m << -margin I``."""
        return m << -self.margin * np.eye(m.shape[0])

    def positive_definite(self, m: cp.Expression) -> cp.Constraint:
        """``m > 0`` as ``m >> margin I``."""
        return m >> self.margin * np.eye(m.shape[0])

    def solve(self, problem: cp.Problem, what: str, accept_inaccurate: bool = False) -> tuple[float, float, str]:
        """Solve; return ``(compile_time_s, solve_time_s, status)``.

        ``accept_inaccurate=True`` lets ``optimal_inaccurate`` through; the caller must then
        certify the point itself (LMI eigenvalues at the solution, an independent norm).

        Raises
        ------
        SynthesisInfeasible
            If the status is not ``optimal`` (or ``optimal_inaccurate`` when accepted).
        """
        start = time.perf_counter()
        try:
            problem.solve(
                solver=cp.CLARABEL,
                tol_gap_abs=self.tol,
                tol_gap_rel=self.tol,
                tol_feas=self.tol,
                max_iter=self.max_iter,
            )
        except cp.error.SolverError as err:
            raise SynthesisInfeasible("solver_error", f"{what}: {err}") from err
        total = time.perf_counter() - start
        status = problem.status
        if status != cp.OPTIMAL and not (accept_inaccurate and status == cp.OPTIMAL_INACCURATE):
            raise SynthesisInfeasible(status, f"{what} has no certified solution")
        solve = float(problem.solver_stats.solve_time or 0.0)
        compile_time = float(problem.compilation_time or max(total - solve, 0.0))
        return compile_time, solve, status


def min_eig(m: np.ndarray) -> float:
    """Smallest eigenvalue of the symmetric part of ``m``."""
    m = np.asarray(m, dtype=float)
    return float(np.min(np.linalg.eigvalsh(0.5 * (m + m.T))))
