"""The flexible CRM: calibration acceptance test, eigenvalues, rigid limit, integrator accuracy."""

import numpy as np
import pytest

from hv_envs.models import crm, crm_flexible, linearize, make_vehicle, rk4_step
from hv_envs.models.crm_flexible import PUBLISHED_TRIM, FlexibleCalibration, FlexibleCRMParams

DEG = np.pi / 180


@pytest.fixture(scope="module", params=["crm_flexible", "crm_flexible_3mode"])
def vehicle(request):
    return make_vehicle(request.param)


def published_state(p):
    """Published trim with eta at its static value N_i / omega_i^2."""
    x = crm_flexible.state_vector(
        PUBLISHED_TRIM["h"], PUBLISHED_TRIM["V"], PUBLISHED_TRIM["alpha"], np.zeros(p.n_modes)
    )
    u = np.array([PUBLISHED_TRIM["Phi"], PUBLISHED_TRIM["delta_e"]])
    x[5::2] = crm_flexible.generalized_forces(x, u, p) / p.array("omega") ** 2
    return x, u


def test_acceptance_xdot_vanishes_at_published_trim(vehicle):
    p = vehicle.params
    x, u = published_state(p)
    xdot = vehicle.f(x, u)
    # relative 1e-8: each derivative against its state's typical size per second
    scale = np.array([x[1], vehicle.params.rigid.g, 1.0, 1.0, 1.0] + [1.0, 1.0] * p.n_modes)
    assert np.max(np.abs(xdot) / scale) < 1e-8
    np.testing.assert_allclose(
        x[5::2],
        FlexibleCalibration().static_eta if p.n_modes == 2 else FlexibleCalibration.three_modes().static_eta,
        rtol=1e-12,
    )


def test_trim_solver_recovers_the_published_point(vehicle):
    t = vehicle.trim()
    assert np.rad2deg(t.x[2]) == pytest.approx(1.5153, abs=1e-6)
    assert t.u[0] == pytest.approx(0.2514, abs=1e-8)
    assert np.rad2deg(t.u[1]) == pytest.approx(11.4635, abs=1e-6)
    assert t.residual < 1e-9


def test_required_increments_match_the_reference_note():
    req = crm_flexible.required_increments()
    assert req["normal"] == pytest.approx(853.4, abs=0.1)
    assert req["axial"] == pytest.approx(-104.5, abs=0.1)
    assert req["pitch"] == pytest.approx(-9630.5, abs=0.1)


def test_eigenvalues_elastic_pair_and_short_period(vehicle):
    lm = vehicle.linearize(vehicle.trim())
    eig = np.linalg.eigvals(lm.A)
    omega1 = vehicle.params.omega[0]
    elastic = eig[eig.imag > 5.0]
    first = elastic[np.argmin(np.abs(elastic))]
    assert abs(abs(first) - omega1) / omega1 < 0.15
    rigid = make_vehicle("crm_rigid")
    rigid_eig = np.linalg.eigvals(rigid.linearize(rigid.trim()).A)
    unstable = np.max(eig.real[np.abs(eig.imag) < 1e-9])
    unstable_rigid = np.max(rigid_eig.real[np.abs(rigid_eig.imag) < 1e-9])
    assert unstable / unstable_rigid - 1 == pytest.approx(-0.03, abs=1e-6)  # the calibration target
    assert np.sum(eig.real > 1e-6) == 1  # still exactly one unstable pole


def test_zero_coupling_follows_the_rigid_model_exactly():
    p = make_vehicle("crm_flexible").params.without_coupling()
    rigid = crm.CRMParams()
    rng = np.random.default_rng(0)
    t_r = crm.trim(PUBLISHED_TRIM["h"], PUBLISHED_TRIM["V"], rigid)
    x_r = t_r.x.copy()
    x_f = np.concatenate((x_r, [0.3, -1.0, 0.1, 2.0]))  # modes excited, but uncoupled
    for _ in range(200):
        u = t_r.u + np.array([0.01, 0.2 * DEG]) * rng.standard_normal(2)
        x_r = rk4_step(lambda t, x: crm.dynamics(x, u, rigid), 0.0, x_r, 0.005)
        x_f = rk4_step(lambda t, x: crm_flexible.dynamics(x, u, p), 0.0, x_f, 0.005)
        np.testing.assert_array_equal(x_f[:5], x_r)


def test_integrators_against_solve_ivp(vehicle):
    """10 s of closed-loop flight with a varying input; error < 1e-6 of each state's size.

    ETDRK4 at one step per control period (the env's default for elastic modes) is at least as
    accurate as RK4 at the 10 or 20 sub-steps it replaces; RK4 at that one step is not.
    """
    from hv_envs.models.flexible_report import integration_error

    rk4 = integration_error(vehicle.name, "rk4")
    etd = integration_error(vehicle.name, "etdrk4")
    assert rk4 < 1e-6 and etd <= rk4
    assert integration_error(vehicle.name, "rk4", n_substeps=2) > 100 * etd


def test_calibration_is_reproducible_and_validates():
    assert crm_flexible.calibrate() == crm_flexible.calibrate()
    with pytest.raises(ValueError, match="static_eta"):
        crm_flexible.calibrate(FlexibleCalibration(static_eta=(0.2,)))
    with pytest.raises(ValueError, match="modes"):
        FlexibleCRMParams(omega=(21.0,), zeta=(0.02,))


def test_q_bar_flag_scales_generalized_forces():
    p = make_vehicle("crm_flexible").params
    from dataclasses import replace

    scaled = replace(p, n_scales_with_q_bar=True)
    x, u = published_state(p)
    # at the reference dynamic pressure the flag changes nothing ...
    np.testing.assert_allclose(crm_flexible.dynamics(x, u, scaled), crm_flexible.dynamics(x, u, p), atol=1e-9)
    # ... and above it the generalized forces grow with q_bar
    x_low = x.copy()
    x_low[0] -= 2000.0
    d_scaled = crm_flexible.dynamics(x_low, u, scaled)[6]
    d_plain = crm_flexible.dynamics(x_low, u, p)[6]
    assert d_scaled > d_plain


def test_batched_equals_single(vehicle):
    t = vehicle.trim()
    xs = np.stack([t.x, t.x + 0.01])
    us = np.stack([t.u, t.u + 0.001])
    out = vehicle.f(xs, us)
    for i in range(2):
        np.testing.assert_array_equal(out[i], vehicle.f(xs[i], us[i]))


def test_flexible_jacobian_rigid_block_close_to_rigid_model():
    flex = make_vehicle("crm_flexible")
    a_flex, _ = linearize(flex.dynamics, flex.trim().x, flex.trim().u, flex.params)
    rigid = make_vehicle("crm_rigid")
    a_rigid = rigid.linearize(rigid.trim()).A
    # same order of magnitude in every rigid entry that is not structurally zero
    mask = np.abs(a_rigid) > 1e-9
    ratio = a_flex[:5, :5][mask] / a_rigid[mask]
    assert np.all((ratio > 0.8) & (ratio < 1.25))


def test_committed_tables_are_current():
    from pathlib import Path

    from hv_envs.models.flexible_report import report

    committed = Path(__file__).resolve().parents[2] / "docs" / "flexible_model_tables.md"
    assert committed.read_text() == report()
