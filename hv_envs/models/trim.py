"""Trim solving shared by the vehicle models."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import fsolve

__all__ = ["TrimError", "TrimPoint", "solve_trim"]


class TrimError(ValueError):
    """The trim equations did not converge to an equilibrium within tolerance."""


@dataclass(frozen=True, eq=False)
class TrimPoint:
    """An equilibrium ``f(x, u) = 0`` of a vehicle model.

    Attributes
    ----------
    x : ndarray, shape (n_x,)
        Trim state in the vehicle's state layout (physical units).
    u : ndarray, shape (n_u,)
        Trim input ``[Phi, delta_e rad]``.
    residual : float
        Largest scaled residual of the solved equations at ``(x, u)``.
    """

    x: np.ndarray
    u: np.ndarray
    residual: float

    def __post_init__(self) -> None:
        self.x.setflags(write=False)
        self.u.setflags(write=False)


def solve_trim(
    residual: Callable[[np.ndarray], np.ndarray],
    guess: Sequence[float],
    *,
    tol: float = 1e-9,
    what: str = "trim",
) -> np.ndarray:
    """Solve ``residual(z) = 0`` with MINPACK's hybrid method and check the answer.

    Parameters
    ----------
    residual : callable
        Maps the unknowns ``z`` (shape (k,)) to ``k`` scaled residuals.
    guess : sequence of float
        Starting point.
    tol : float
        Largest allowed ``max |residual(z)|`` at the solution.
    what : str
        Name used in the error message.

    Raises
    ------
    TrimError
        If the solver does not reach ``tol``.
    """
    z, _, status, message = fsolve(residual, np.asarray(guess, dtype=float), xtol=1e-13, full_output=True)
    worst = float(np.max(np.abs(residual(z))))
    if not np.all(np.isfinite(z)) or worst > tol:
        raise TrimError(
            f"{what} did not converge: largest scaled residual {worst:.3e} > tol={tol:.1e} "
            f"(solver status {status}: {message.strip()})"
        )
    return z
