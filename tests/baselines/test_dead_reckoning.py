"""lqr_dead_reckoning: its integrators settle on the TRUE reference under h, V sensor gains and biases."""

import gymnasium as gym
import numpy as np
import pytest

import hv_envs  # noqa: F401
from baselines.dead_reckoning import AnalyticRedundancy, DeadReckoningLQR
from baselines.lqr import LQRIntegralPolicy
from hv_envs.faults.scenarios import Scenario
from hv_envs.faults.spec import FaultSpec
from hv_envs.metrics import episode_metrics
from train.evaluate import run_episode


def _score(env, policy, seed=0):
    return episode_metrics(run_episode(env, policy, seed)[0])["score"]


@pytest.mark.parametrize(
    ("faults", "ratio"),
    [
        ((FaultSpec("sensor", "h", "gain", magnitude=0.5), FaultSpec("sensor", "V", "gain", magnitude=0.5)), 0.5),
        ((FaultSpec("sensor", "h", "bias", magnitude=250.0, onset_s=20.0),), 0.75),  # measured 0.62
    ],
    ids=["hV_gain", "h_bias"],
)
def test_sensor_faults_on_h_and_V_leave_no_offset(faults, ratio):
    env = gym.make("HypersonicSensorFault-v0", observation="full", scenario=Scenario("t", "t", "design", faults))
    lqr, dead = _score(env, LQRIntegralPolicy(env)), _score(env, DeadReckoningLQR(env))
    assert dead < ratio * lqr


def test_without_faults_it_flies_about_as_lqr_integral():
    env = gym.make("HypersonicSensorFault-v0", observation="full", scenario="nominal")
    assert _score(env, DeadReckoningLQR(env)) < 1.1 * _score(env, LQRIntegralPolicy(env))


def test_the_kinematic_rate_is_the_true_climb_rate_at_trim_and_off_it():
    env = gym.make("HypersonicSensorFault-v0", observation="full", scenario="nominal")
    redundancy = AnalyticRedundancy(env)
    n = len(env.unwrapped.vehicle.state_names)
    np.testing.assert_allclose(redundancy.rates(np.zeros(n), np.zeros(2)), [[0.0, 0.0]], atol=1e-9)
    x = np.zeros(n)
    x[redundancy._theta] = 0.01  # a scaled pitch-up: climbs at V sin(gamma)
    assert redundancy.rates(x, np.zeros(2))[0, 0] > 0
