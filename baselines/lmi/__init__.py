"""A small LMI toolkit on cvxpy + Clarabel, with solver-independent verification."""

from baselines.exceptions import SynthesisInfeasible
from baselines.lmi.core import SOLVER_TOL, LMISolver, SynthesisResult, min_eig, symmetric_bmat
from baselines.lmi.verify import hinf_norm, is_hurwitz, sigma_max

__all__ = [
    "SOLVER_TOL",
    "LMISolver",
    "SynthesisInfeasible",
    "SynthesisResult",
    "hinf_norm",
    "is_hurwitz",
    "min_eig",
    "sigma_max",
    "symmetric_bmat",
]
