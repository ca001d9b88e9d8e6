"""The LMI toolkit: H-infinity norm against closed forms and the bounded-real lemma; errors."""

import cvxpy as cp
import numpy as np
import pytest

from baselines.lmi import LMISolver, SynthesisInfeasible, hinf_norm, symmetric_bmat
from baselines.observer_ftc import theorem1


@pytest.mark.parametrize("a", [0.1, 2.0, 50.0])
def test_first_order_norm_is_one_over_a(a):
    norm, w = hinf_norm(np.array([[-a]]), np.array([[1.0]]), np.array([[1.0]]))
    assert norm == pytest.approx(1.0 / a, rel=1e-9)
    assert w == 0.0


@pytest.mark.parametrize("zeta", [0.01, 0.05, 0.3])
def test_lightly_damped_second_order(zeta):
    wn = 3.0
    a = np.array([[0.0, 1.0], [-(wn**2), -2 * zeta * wn]])
    b = np.array([[0.0], [wn**2]])
    c = np.array([[1.0, 0.0]])
    norm, w = hinf_norm(a, b, c)
    assert norm == pytest.approx(1.0 / (2 * zeta * np.sqrt(1 - zeta**2)), rel=1e-8)
    assert w == pytest.approx(wn * np.sqrt(1 - 2 * zeta**2), rel=1e-4)


def test_feedthrough_and_mimo_against_bounded_real_lemma():
    rng = np.random.default_rng(0)
    a = rng.standard_normal((6, 6))
    a -= (np.max(np.linalg.eigvals(a).real) + 0.5) * np.eye(6)
    b, c = rng.standard_normal((6, 3)), rng.standard_normal((2, 6))
    norm, _ = hinf_norm(a, b, c)
    eta, rel_eig, _, _ = theorem1(a, b, c)
    assert eta == pytest.approx(norm, rel=1e-5)
    assert rel_eig < 1e-9
    d = 0.1 * rng.standard_normal((2, 3))
    norm_d, w = hinf_norm(a, b, c, d)
    grid = np.linspace(0, 20, 4001)
    sampled = max(np.linalg.norm(c @ np.linalg.solve(1j * x * np.eye(6) - a, b) + d, 2) for x in grid)
    assert norm_d >= sampled * (1 - 1e-9)
    assert norm_d == pytest.approx(sampled, rel=1e-3)


def test_unstable_system_has_no_norm():
    with pytest.raises(ValueError, match="Hurwitz"):
        hinf_norm(np.array([[1.0]]), np.array([[1.0]]), np.array([[1.0]]))


def test_infeasible_problem_raises_with_status():
    with pytest.raises(SynthesisInfeasible) as err:
        theorem1(np.array([[1.0]]), np.array([[1.0]]), np.array([[1.0]]))
    assert err.value.status.startswith("infeasible")
    x = cp.Variable()
    with pytest.raises(SynthesisInfeasible, match="toy"):
        LMISolver().solve(cp.Problem(cp.Minimize(x), [x >= 1, x <= 0]), "toy")


def test_symmetric_bmat_is_symmetric_by_construction():
    p = cp.Variable((2, 2), symmetric=True)
    q = cp.Variable((2, 3))
    m = symmetric_bmat([[p, q], [None, -np.eye(3)]])
    p.value = np.array([[1.0, 2.0], [2.0, 3.0]])
    q.value = np.arange(6.0).reshape(2, 3)
    np.testing.assert_array_equal(m.value, m.value.T)
    np.testing.assert_array_equal(m.value[2:, :2], q.value.T)
