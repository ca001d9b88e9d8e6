"""The LQG servo on h and V: its filter, its sampled loop's sensor-gain band, flights, and the multiple-model bank."""

import gymnasium as gym
import numpy as np
import pytest

import hv_envs  # noqa: F401
from baselines.linear import spectral_radius
from baselines.lqg import LQGServoPolicy, MultipleModelLQGPolicy, design_lqg_servo, sampled_lqg_loop
from hv_envs.metrics import episode_metrics
from train.eval.runner import run_episode

OUTPUTS_SERVO = {"observation": "outputs", "reference_rate": True}


@pytest.fixture(scope="module", params=["HypersonicSensorFault-v0", "FlexibleHypersonicSensorFault-v0"])
def env(request):
    return gym.make(request.param, **OUTPUTS_SERVO)


def test_the_filter_is_stable_and_detects_every_state(env):
    d = design_lqg_servo(env)
    ne = d.phi.shape[0]
    assert spectral_radius(d.phi @ (np.eye(ne) - d.gain @ d.h)) < 1.0  # measured 0.95 (rigid)


@pytest.mark.parametrize("f_design", [(1.0, 1.0), (0.5, 0.5)])
def test_the_sampled_loop_is_stable_only_in_a_band_of_relative_sensor_gain(env, f_design):
    """Measured band of f_h / F_d (the V gain does not matter: the filter hardly weighs V): [0.86, 1.54] rigid,
    [0.85, 1.57] flexible. Narrower than the factor 2 between F = 0.5 I and I: no member flies both."""
    d = design_lqg_servo(env, f_design=f_design)
    fd = f_design[0]

    def radius(ratio_h, ratio_v=1.0):
        return spectral_radius(sampled_lqg_loop(d, np.array([ratio_h * fd, ratio_v * fd])))

    assert max(radius(r) for r in (0.9, 1.0, 1.2, 1.5)) < 1.0
    assert radius(1.0, 0.5) < 1.0 and radius(1.0, 2.0) < 1.0
    assert radius(0.8) > 1.0 and radius(1.6) > 1.0
    assert radius(0.5) > 1.0 and radius(2.0) > 1.0


def test_each_design_flies_its_own_case_with_seed_000s_disturbance(env):
    nominal = gym.make(env.spec.id, scenario="nominal", **OUTPUTS_SERVO)
    score = episode_metrics(run_episode(nominal, LQGServoPolicy(nominal, design_lqg_servo(nominal)), 0)[0])
    assert score["score"] < 0.01 and not score["departed"]  # measured 0.0077 (validation_nominal)
    faulty = gym.make(env.spec.id, scenario="validation_sensor_gain", **OUTPUTS_SERVO)
    design = design_lqg_servo(faulty, f_design=(0.5, 0.5))
    metrics = episode_metrics(run_episode(faulty, LQGServoPolicy(faulty, design), 1000)[0])
    assert metrics["score"] < 0.03 and not metrics["departed"]  # omega(t) on, h and V gains drawn in [0.42, 0.58]


def test_bad_designs_and_envs_are_refused_naming_them(env):
    with pytest.raises(ValueError, match="f_design"):
        design_lqg_servo(env, f_design=(0.0, 1.0))
    with pytest.raises(ValueError, match="correlation_time_s"):
        design_lqg_servo(env, correlation_time_s=0.0)
    with pytest.raises(ValueError, match="state_noise"):
        design_lqg_servo(env, state_noise=(1.0, -1.0, 1.0))
    with pytest.raises(ValueError, match="observation='outputs'"):
        LQGServoPolicy(gym.make(env.spec.id, observation="full", reference_rate=True), design_lqg_servo(env))


def test_the_bank_identifies_the_healthy_sensors_and_keeps_every_member_alive():
    env = gym.make("HypersonicSensorFault-v0", scenario="nominal", **OUTPUTS_SERVO)
    grid = (0.5, 0.7, 1.0)
    bank = MultipleModelLQGPolicy(env, [design_lqg_servo(env, f_design=(f, f)) for f in grid], initial=1)
    obs, _ = env.reset(seed=0)
    for step in range(1200):
        action, _ = bank.predict(obs, episode_start=np.array([step == 0]))
        obs, _, terminated, _, _ = env.step(action)
        assert not terminated
    posterior = np.exp(bank.state["log_posterior"][0])
    assert bank.state["flown"][0] == 2 and posterior.argmax() == 2
    assert posterior.sum() == pytest.approx(1.0) and posterior.min() >= 0.9e-3
    with pytest.raises(ValueError, match="hysteresis"):
        MultipleModelLQGPolicy(env, bank.designs, initial=1, hysteresis=0.5)
    with pytest.raises(ValueError, match="initial"):
        MultipleModelLQGPolicy(env, bank.designs, initial=3)
