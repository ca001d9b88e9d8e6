"""Metrics on hand-computable logs."""

import numpy as np
import pytest

from hv_envs.metrics import (
    DEPARTURE_SCORE,
    EpisodeLog,
    bootstrap_ci,
    cvar,
    degradation_ratio,
    departure_rate,
    episode_metrics,
    iae,
    nmae,
    recovery_time,
    rmse,
    step_response,
    stratified_bootstrap_ci,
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


def test_degradation_ratio_and_departure_rate():
    assert degradation_ratio([0.2, 0.4], [0.1, 0.1]) == pytest.approx(3.0)
    assert degradation_ratio([DEPARTURE_SCORE], [0.5]) == pytest.approx(20.0)
    assert np.isnan(degradation_ratio([0.2], [0.0])) and np.isnan(degradation_ratio([], [0.1]))
    assert departure_rate([True, False, False, True]) == 0.5 and np.isnan(departure_rate([]))


def test_worst_case_is_the_single_worst_at_zero_fraction():
    assert cvar(np.array([0.1, 0.7, 0.3]), 0.0) == 0.7


def test_recovery_time_after_a_midflight_onset_on_a_hand_computed_log():
    # commanded change 100 ft (h) and 10 ft/s (V); band 5 % = 5 ft / 0.5 ft/s. Onset at t = 3 s;
    # the h error is 20 ft at t = 4, 5 (outside), 4 ft at t = 6 (inside) and 0 after: recovered at
    # t = 6, 3 s after the onset. Before the onset an excursion (t = 1) does not count.
    cmd = np.tile([100.0, 10.0], (10, 1))
    ref = np.zeros((10, 2))
    y = np.zeros((10, 2))
    y[0, 0] = 50.0
    y[3:5, 0] = 20.0
    y[5, 0] = 4.0
    log = make_log(y, ref, cmd, fault_onsets=[3.0, 0.0])
    assert episode_metrics(log)["recovery_time_s"] == pytest.approx(3.0)
    y[-1, 1] = 1.0  # V out of its band at the end: never recovers
    assert np.isnan(episode_metrics(make_log(y, ref, cmd, fault_onsets=[3.0]))["recovery_time_s"])
    no_midflight_onset = make_log(y, ref, cmd, fault_onsets=[0.0])
    assert np.isnan(episode_metrics(no_midflight_onset)["recovery_time_s"])


def test_stratified_bootstrap_holds_single_episode_groups_fixed():
    # two deterministic scenarios (one episode each): no spread at all, the CI is the point
    assert stratified_bootstrap_ci([np.array([0.2]), np.array([0.4])]) == pytest.approx((0.3, 0.3))
    lo, hi = stratified_bootstrap_ci([np.array([0.2]), np.array([1.0, 2.0, 3.0])])
    assert (0.2 + 1.0) / 2 <= lo < (0.2 + 2.0) / 2 < hi <= (0.2 + 3.0) / 2
    assert np.isnan(stratified_bootstrap_ci([])[0])
