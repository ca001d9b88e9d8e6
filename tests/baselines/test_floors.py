"""H-infinity floors and the DGKF central controller (Riccati, no LMI)."""

import gymnasium as gym
import numpy as np
import pytest
from scipy.linalg import solve_continuous_are

import hv_envs  # noqa: F401
from baselines.linear import ScaledPlant
from baselines.lmi import hinf_norm
from baselines.lmi.floors import (
    hinf_central_controller,
    hinf_filter_floor,
    hinf_output_feedback_floor,
    stabilizing_riccati,
)
from baselines.observer_ftc import closed_loop, design_observer_ftc


@pytest.fixture(scope="module")
def env():
    return gym.make("HypersonicSensorFault-v0")


@pytest.fixture(scope="module")
def plant(env):
    return ScaledPlant.from_env(env)


def test_stabilizing_riccati_is_the_lqr_riccati(plant):
    q, r = np.eye(5), np.eye(2)
    x = stabilizing_riccati(plant.A, -plant.B @ plant.B.T, q)
    np.testing.assert_allclose(x, solve_continuous_are(plant.A, plant.B, q, r), rtol=1e-8, atol=1e-10)


def test_floors_decrease_with_eps_and_bound_a_real_design(env, plant):
    f = np.diag([0.5, 0.5])
    floors = [hinf_output_feedback_floor(plant.A, np.eye(5), plant.B, np.eye(5), f @ plant.C, e) for e in (1e-2, 1e-3)]
    assert floors[0] >= floors[1] > 100
    # the certified observer design is a controller on F [h, V]: its omega -> x norm is above the floor
    design = design_observer_ftc(env)
    g = design.result.gains
    at, bt = closed_loop(plant, g["Am"], g["Bm"], f, g["K"], g["L"], f_design=g["F_obs"])
    c_x = np.hstack([np.eye(5), np.eye(5), np.zeros((5, 5))])  # x = e_p + x_m; omega does not reach x_m
    assert hinf_norm(at, bt[:, :5], c_x)[0] >= floors[1]
    filters = [hinf_filter_floor(plant.A, np.eye(5), np.eye(5), f @ plant.C, e) for e in (1e-2, 1e-3)]
    assert filters[0] >= filters[1] > 100


def test_central_controller_achieves_its_gamma(plant):
    eps, gamma = 0.1, 60.0
    b1 = eps * np.eye(5)
    c1 = 0.75 * plant.C
    controller = hinf_central_controller(plant.A, b1, plant.B, c1, c1, gamma, eps)
    assert controller is not None
    ak, bk, ck = controller
    a_cl = np.block([[plant.A, plant.B @ ck], [bk @ c1, ak]])
    b_cl = np.block([[b1, np.zeros((5, 2))], [np.zeros((5, 5)), bk]])
    c_cl = np.block([[c1, np.zeros((2, 5))], [np.zeros((2, 5)), eps * ck]])
    assert hinf_norm(a_cl, b_cl, c_cl)[0] < gamma
    assert hinf_central_controller(plant.A, b1, plant.B, c1, c1, 1.0, eps) is None
