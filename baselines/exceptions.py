"""Named errors of the baselines."""

from __future__ import annotations

__all__ = ["SynthesisInfeasible"]


class SynthesisInfeasible(ValueError):
    """An LMI synthesis found no certified solution.

    Attributes
    ----------
    status : str
        The solver status (``"infeasible"``, ``"optimal_inaccurate"``, ...) or ``"verification"``
        when the solver claimed success but the independent check failed.
    detail : str
        What failed.
    """

    def __init__(self, status: str, detail: str) -> None:
        super().__init__(f"synthesis infeasible (status {status!r}): {detail}")
        self.status = status
        self.detail = detail
