"""Validation of the rigid CRM against models.md §2.4 and of the numerical tools."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hv_envs.models import CRMParams, RigidState, TrimError, crm, linearize, make_vehicle, rk4_step

DEG = np.pi / 180
PUBLISHED_X = np.array([85_000.0, 7702.0808, 1.5153 * DEG, 1.5153 * DEG, 0.0])
PUBLISHED_U = np.array([0.2514, 11.4635 * DEG])


@pytest.fixture(scope="module")
def vehicle():
    return make_vehicle("crm_rigid")


def test_dynamic_pressure_and_forces_at_published_point():
    f = crm.forces(PUBLISHED_X, PUBLISHED_U, CRMParams())
    assert f["q_bar"] == pytest.approx(2000.0, abs=0.05)
    assert f["lift"] == pytest.approx(8754.8, abs=0.1)
    assert f["drag"] == pytest.approx(1560.0, abs=0.1)
    assert f["thrust"] == pytest.approx(1665.1, abs=0.1)
    assert f["moment"] == pytest.approx(9630.5, abs=0.5)


def test_published_point_does_not_trim_rigid_model():
    # models.md §2.4: residuals V_dot = +0.348, alpha_dot = +3.7e-4, q_dot = +0.0193
    xdot = crm.dynamics(PUBLISHED_X, PUBLISHED_U, CRMParams())
    assert xdot[RigidState.V] == pytest.approx(0.348, abs=1e-3)
    assert xdot[RigidState.ALPHA] == pytest.approx(3.7e-4, abs=1e-5)
    assert xdot[RigidState.Q] == pytest.approx(0.0193, abs=1e-4)


def test_rigid_trim_matches_reference(vehicle):
    trim = vehicle.trim()
    assert np.rad2deg(trim.x[RigidState.ALPHA]) == pytest.approx(1.6446, abs=1e-4)
    assert trim.u[0] == pytest.approx(0.2681, abs=1e-4)
    assert np.rad2deg(trim.u[1]) == pytest.approx(12.540, abs=1e-3)
    assert trim.x[RigidState.THETA] == trim.x[RigidState.ALPHA]
    assert np.max(np.abs(vehicle.f(trim.x, trim.u)[1:])) < 1e-10


def test_trim_raises_when_no_equilibrium(vehicle):
    with pytest.raises(TrimError, match="did not converge"):
        vehicle.trim(85_000.0, 500.0)


def test_jacobian_at_published_point_matches_reference():
    a, b = linearize(crm.dynamics, PUBLISHED_X, PUBLISHED_U, CRMParams())
    a_ref = np.array(
        [
            [0, 0, -7702.08, 7702.08, 0],
            [2.4347e-4, -1.3503e-3, 21.184, -32.174, 0],
            [1.7740e-7, -1.0318e-6, -0.069611, 0, 1],
            [0, 0, 0, 0, 1],
            [4.0171e-7, -2.2279e-6, 2.9461, 0, 0],
        ]
    )
    b_ref = np.array([[0, 0], [24.426, -37.216], [-8.3891e-5, -1.1216e-2], [0, 0], [0.12256, -1.4909]])
    np.testing.assert_allclose(a, a_ref, rtol=2e-4, atol=1e-12)
    np.testing.assert_allclose(b, b_ref, rtol=2e-4, atol=1e-12)


def test_eigenvalues_at_rigid_trim(vehicle):
    lm = vehicle.linearize(vehicle.trim())
    eig = np.linalg.eigvals(lm.A)
    real = np.sort(eig[np.abs(eig.imag) < 1e-9].real)
    assert real[-1] == pytest.approx(1.694, abs=1e-3)
    assert real[0] == pytest.approx(-1.764, abs=1e-3)
    phugoid = eig[eig.imag > 1e-6]
    assert len(phugoid) == 1
    assert phugoid[0].imag == pytest.approx(0.0423, abs=1e-4)
    assert phugoid[0].real == pytest.approx(-8.16e-4, abs=1e-5)
    np.testing.assert_array_equal(lm.C, [[1, 0, 0, 0, 0], [0, 1, 0, 0, 0]])


def test_linear_model_predicts_small_nonlinear_perturbation(vehicle):
    trim = vehicle.trim()
    lm = vehicle.linearize(trim)
    dx0 = np.array([10.0, 1.0, 0.01 * DEG, 0.0, 0.0])
    du = np.array([0.002, 0.02 * DEG])
    nonlinear = solve_ivp(lambda t, x: vehicle.f(x, trim.u + du), (0, 1), trim.x + dx0, rtol=1e-11, atol=1e-12)
    linear = solve_ivp(lambda t, d: lm.A @ d + lm.B @ du, (0, 1), dx0, rtol=1e-11, atol=1e-12)
    dev_nl = nonlinear.y[:, -1] - trim.x
    dev_lin = linear.y[:, -1]
    scales = np.array(vehicle.state_scales)
    # The deviation itself is O(1) in scaled units; the linearization error must be far smaller.
    assert np.max(np.abs(dev_nl) / scales) > 0.01
    assert np.max(np.abs(dev_nl - dev_lin) / scales) < 0.02 * np.max(np.abs(dev_nl) / scales)


def test_linearize_exact_on_known_function():
    def f(x, u, p):
        return np.stack((x[..., 0] ** 2 * u[..., 0], np.sin(x[..., 1]) + p * u[..., 0]), axis=-1)

    a, b = linearize(f, np.array([3.0, 0.5]), np.array([2.0]), 4.0)
    np.testing.assert_allclose(a, [[12.0, 0.0], [0.0, np.cos(0.5)]], rtol=1e-8)
    np.testing.assert_allclose(b, [[9.0], [4.0]], rtol=1e-8)


def test_rk4_is_fourth_order():
    def rhs(t, x):
        return np.array([x[1], -x[0]])

    errors = []
    for dt in (0.1, 0.05):
        x = np.array([1.0, 0.0])
        for k in range(round(1.0 / dt)):
            x = rk4_step(rhs, k * dt, x, dt)
        errors.append(abs(x[0] - np.cos(1.0)))
    assert 14 < errors[0] / errors[1] < 18


def test_dynamics_batched_equals_single(vehicle):
    trim = vehicle.trim()
    xs = trim.x + np.array([[0, 0, 0, 0, 0], [100, 5, 0.01, 0.02, 0.001]])
    us = np.array([trim.u, trim.u + 0.01])
    batched = vehicle.f(xs, us)
    for i in range(2):
        np.testing.assert_array_equal(batched[i], vehicle.f(xs[i], us[i]))


def test_params_validate():
    with pytest.raises(ValueError, match="mass"):
        CRMParams(mass=-1.0)


def test_dynamic_pressure_matches_the_kernel_scalar_and_batched():
    from hv_envs.models.atmosphere import dynamic_pressure

    p = CRMParams()
    kernel = crm.forces(PUBLISHED_X, PUBLISHED_U, p)["q_bar"]
    assert dynamic_pressure(float(PUBLISHED_X[0]), float(PUBLISHED_X[1]), p) == pytest.approx(kernel, rel=1e-14)
    hs, vs = np.array([80_000.0, 85_000.0]), np.array([7000.0, 7702.0808])
    np.testing.assert_allclose(
        dynamic_pressure(hs, vs, p), crm.forces(np.column_stack([hs, vs, np.zeros((2, 3))]), PUBLISHED_U, p)["q_bar"]
    )
