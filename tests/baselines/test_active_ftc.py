"""The active FTC: dead-reckoned h and V only where a sensor gain or bias explains them, the actuator FTC otherwise."""

import numpy as np
import pytest

import hv_envs  # noqa: F401
from baselines.active_actuator import ActuatorFTC
from baselines.active_ftc import EXPLAINED_RMS, MIN_FIT_SAMPLES, ActiveFTC, explained
from baselines.servo import DeadReckoningServoPolicy
from tests.utils import ELEVATOR_FAILURES, fly_validation

THRESHOLD = 0.02


def _sums(innovation, change):
    return np.array([len(innovation), innovation.sum(), (innovation**2).sum(), (change * innovation).sum(),
                     (change**2).sum()])  # fmt: skip


def test_a_gain_and_a_bias_are_explained_and_sized():
    change = np.linspace(0.0, 1.0, 200)
    ok, gain, size = explained(_sums(-0.5 * change, change), THRESHOLD)
    assert ok and gain and size == pytest.approx(0.5)
    ok, gain, size = explained(_sums(np.full(200, 0.3), change), THRESHOLD)
    assert ok and not gain and size == pytest.approx(0.3)


def test_what_a_sensor_gain_or_bias_does_not_do_is_not_explained():
    t = np.linspace(0.0, 1.0, 200)
    drifting_alpha = 0.5 * t**2  # the climb a drifting alpha reads as, while the loop holds the true altitude
    change = np.full(200, 1.0) - drifting_alpha
    assert not explained(_sums(drifting_alpha, change), THRESHOLD)[0]
    noise = 5 * EXPLAINED_RMS * THRESHOLD * np.random.default_rng(0).standard_normal(200)
    assert not explained(_sums(noise, t), THRESHOLD)[0]
    few = MIN_FIT_SAMPLES - 1
    assert not explained(_sums(np.full(few, 0.3), t[:few]), THRESHOLD)[0]


def test_without_a_fault_it_flies_the_actuator_ftc_bit_for_bit_and_detects_nothing():
    env_id = "HypersonicSensorFault-v0"
    ftc = fly_validation(ActiveFTC, env_id, "validation_nominal")
    actuator = fly_validation(ActuatorFTC, env_id, "validation_nominal")
    assert [r["score"] for r in ftc] == [r["score"] for r in actuator]
    assert not any(r["diag_detected"] or r["diag_false_alarm"] for r in ftc)


def test_it_flies_the_true_reference_under_h_and_v_gains_and_sizes_them():
    env_id = "HypersonicSensorFault-v0"
    ftc = fly_validation(ActiveFTC, env_id, "validation_sensor_gain")
    actuator = fly_validation(ActuatorFTC, env_id, "validation_sensor_gain")
    for mine, other in zip(ftc, actuator, strict=True):
        assert not mine["departed"] and mine["score"] < 0.3 * other["score"]
        assert mine["diag_channel"] in ("h", "V") and mine["diag_kind"] == "gain"
        assert 0.42 - 0.05 <= mine["diag_size"] <= 0.58 + 0.05  # the drawn gains' band


def test_a_drifting_alpha_is_not_read_as_a_climb():
    env_id = "FlexibleHypersonicSensorFault-v0"
    ftc = fly_validation(ActiveFTC, env_id, "validation_sensor_drift_alpha")
    reckoning = fly_validation(DeadReckoningServoPolicy, env_id, "validation_sensor_drift_alpha")
    assert not any(r["departed"] for r in ftc)
    assert np.mean([r["score"] for r in ftc]) < 0.5 * np.mean([r["score"] for r in reckoning])


@pytest.mark.parametrize("scenario", ["validation_sensor_gain_all", "validation_sensor_noise_V"])
def test_sensor_faults_the_correction_is_not_for_fly_at_least_as_the_actuator_ftc(scenario):
    env_id = "HypersonicSensorFault-v0"
    ftc = fly_validation(ActiveFTC, env_id, scenario)
    actuator = fly_validation(ActuatorFTC, env_id, scenario)
    assert not any(r["departed"] for r in ftc)
    assert np.mean([r["score"] for r in ftc]) <= 1.05 * np.mean([r["score"] for r in actuator])


@pytest.mark.parametrize("scenario", ELEVATOR_FAILURES[:2])
def test_it_detects_isolates_and_flies_elevator_failures(scenario):
    for r in fly_validation(ActiveFTC, "FlexibleHypersonicActuatorFault-v0", scenario):
        assert not r["departed"] and r["diag_detected"] and r["diag_channel"] == "delta_e"


def test_an_episode_scores_the_same_bits_alone_or_in_a_batch():
    env_id, scenario = "HypersonicSensorFault-v0", "validation_sensor_gain_all"
    batch = fly_validation(ActiveFTC, env_id, scenario, seeds=(1000, 1001, 1002))
    alone = fly_validation(ActiveFTC, env_id, scenario, seeds=(1001,))
    assert batch[1]["score"] == alone[0]["score"] and batch[1]["diag_delay_s"] == alone[0]["diag_delay_s"]
