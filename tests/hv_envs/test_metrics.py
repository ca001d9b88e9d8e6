"""Metrics on hand-computable logs."""

import numpy as np
import pytest

from hv_envs.metrics import (
    DEPARTURE_SCORE,
    EpisodeLog,
    bootstrap_ci,
    cvar,
    episode_metrics,
    iae,
    nmae,
    recovery_time,
    rmse,
    step_response,
)


def make_log(y, ref, cmd, action=None, dt=1.0, **kw):
    n = len(y)
    return EpisodeLog(
        t=dt * np.arange(1, n + 1),
        y=np.asarray(y, float),
        y_ref=np.asarray(ref, float),
        command=np.asarray(cmd, float),
        action=np.zeros((n, 2)) if action is None else np.asarray(action, float),
        alpha_dev=np.zeros(n),
        q_bar=np.full(n, 2000.0),
        dt=dt,
        **kw,
    )


def test_basic_error_metrics():
    e = np.array([[1.0, -2.0], [-1.0, 2.0], [3.0, 0.0], [-3.0, 0.0]])
    np.testing.assert_allclose(nmae(e, np.array([10.0, 4.0])), [0.2, 0.25])
    np.testing.assert_allclose(rmse(e), [np.sqrt(5.0), np.sqrt(2.0)])
    np.testing.assert_allclose(iae(e, 0.5), [4.0, 2.0])


def test_step_response_settling_and_overshoot():
    t = np.arange(1, 11, dtype=float)
    y = np.array([0.0, 5.0, 9.0, 12.0, 10.4, 10.2, 10.1, 10.0, 10.0, 10.0])
    cmd = np.full(10, 10.0)
    (step,) = step_response(t, y, cmd, dt=1.0)
    assert step["size"] == 10.0 and step["start_s"] == 0.0
    assert step["overshoot"] == pytest.approx(0.2)
    # last sample outside the 5 % band (|y - 10| > 0.5) is t = 4 (y = 12): settled from t = 5
    assert step["settling_s"] == 5.0


def test_step_response_never_settles_and_two_steps():
    t = np.arange(1, 7, dtype=float)
    y = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    steps = step_response(t, y, np.array([5.0, 5.0, 5.0, -5.0, -5.0, -5.0]), dt=1.0)
    assert [s["size"] for s in steps] == [5.0, -10.0]
    assert all(np.isnan(s["settling_s"]) for s in steps)


def test_recovery_time():
    t = np.arange(1, 11, dtype=float)
    err = np.zeros((10, 2))
    err[4:7, 0] = 0.2  # t = 5, 6, 7 outside
    assert recovery_time(t, err, onset=4.0) == pytest.approx(4.0)  # back inside from t = 8
    err[-1, 1] = 0.5
    assert np.isnan(recovery_time(t, err, onset=4.0))
    assert recovery_time(t, np.zeros((10, 2)), onset=2.0) == 0.0


def test_episode_metrics_on_perfect_tracking_and_departure():
    cmd = np.tile([100.0, 10.0], (5, 1))
    ref = np.tile([50.0, 5.0], (5, 1))
    m = episode_metrics(make_log(ref, ref, cmd))
    assert m["nmae_h"] == 0.0 and m["nmae_V"] == 0.0 and m["score"] == 0.0
    assert not m["departed"] and np.isnan(m["departure_time_s"])
    action = np.array([[1.0, 0.0], [0.5, 0.0], [0.0, 0.0], [0.0, -1.0], [0.0, 0.0]])
    m = episode_metrics(make_log(ref + [10.0, 0.0], ref, cmd, action=action, terminated=True, termination="x"))
    assert m["nmae_h"] == pytest.approx(0.1) and m["score"] == DEPARTURE_SCORE
    assert m["departed"] and m["departure_time_s"] == 5.0
    assert m["saturation_fraction"] == pytest.approx(0.4)
    assert m["effort"] == pytest.approx((1 + 0.25 + 1) / 10)


def test_envelope_violation_fraction():
    log = make_log(np.zeros((4, 2)), np.zeros((4, 2)), np.ones((4, 2)))
    log.alpha_dev = np.radians([0.0, 3.0, 0.0, 0.0])
    log.q_bar = np.array([2000.0, 2000.0, 1000.0, 2000.0])
    assert episode_metrics(log)["envelope_violation_fraction"] == 0.5


def test_aggregates():
    values = np.array([1.0, 2.0, 3.0, 4.0, 10.0])
    lo, hi = bootstrap_ci(values)
    assert lo < values.mean() < hi
    assert bootstrap_ci(values) == bootstrap_ci(values)  # seeded
    assert cvar(values, 0.2) == 10.0 and cvar(values, 0.4) == 7.0
