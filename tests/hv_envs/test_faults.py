"""Fault specs (validation, JSON round trip) and exact fault semantics inside the env."""

import json

import gymnasium as gym
import numpy as np
import pytest

import hv_envs  # noqa: F401
from hv_envs.envs import HypersonicEnv
from hv_envs.faults import SCENARIOS, FaultSpec, Scenario, get_scenario
from tests.utils import TrueStateLQR

ZERO = np.zeros(2, dtype=np.float32)


def make(faults, **kw):
    kw.setdefault("observation", "full")
    return HypersonicEnv(scenario="nominal", faults=faults, **kw)


def excite(k):
    """A small deterministic action sequence that moves every state."""
    return np.array([0.05 * np.sin(0.1 * k), 0.02 * np.sin(0.3 * k)], dtype=np.float32)


def run(env, n, seed=0):
    """Step ``env`` n times under a true-state LQR plus excitation; yield each info."""
    lqr = TrueStateLQR(env)
    _, info = env.reset(seed=seed)
    for k in range(n):
        _, _, terminated, _, info = env.step(lqr(info, excite(k)))
        assert not terminated, info["termination"]
        yield info


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_scenarios_round_trip_through_json(name):
    scenario = SCENARIOS[name]
    assert Scenario.from_json(scenario.to_json()) == scenario
    assert Scenario.from_dict(json.loads(json.dumps(scenario.to_dict()))) == scenario


def test_fault_spec_round_trip():
    spec = FaultSpec("sensor", "V", "gain", bounds=(0.4, 1.0), variation="random_walk", walk_std=0.1, onset_s=3.0)
    assert FaultSpec.from_dict(json.loads(json.dumps(spec.to_dict()))) == spec


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"target": "sensor", "channel": "h", "kind": "melt", "magnitude": 1.0}, "kind='melt'"),
        ({"target": "sensor", "channel": "altitude", "kind": "gain", "magnitude": 0.5}, "channel='altitude'"),
        ({"target": "wing", "channel": "h", "kind": "gain", "magnitude": 0.5}, "target='wing'"),
        ({"target": "sensor", "channel": "h", "kind": "gain", "magnitude": 2.5}, r"magnitude=2.5 .*\[0.0, 2.0\]"),
        ({"target": "actuator", "channel": "Phi", "kind": "gain", "magnitude": 1.2}, r"\[0.0, 1.0\]"),
        ({"target": "actuator", "channel": "Phi", "kind": "gain", "bounds": (0.7, 0.6)}, "low <= high"),
        ({"target": "sensor", "channel": "h", "kind": "gain"}, "exactly one of magnitude and bounds"),
        ({"target": "sensor", "channel": "h", "kind": "frozen", "magnitude": 1.0}, "takes no magnitude"),
        ({"target": "sensor", "channel": "h", "kind": "gain", "magnitude": 0.5, "onset_s": -1}, "onset_s"),
        ({"target": "sensor", "channel": "h", "kind": "gain", "magnitude": 0.5, "about": "mean"}, "about='mean'"),
        ({"target": "actuator", "channel": "delta_e", "kind": "noise", "magnitude": 0.1}, "kind='noise'"),
    ],
)
def test_bad_fault_specs_raise_value_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        FaultSpec(**kwargs)


def test_unknown_scenario_and_fault_keys_raise():
    with pytest.raises(ValueError, match="scenario='nope'"):
        get_scenario("nope")
    with pytest.raises(ValueError, match="unknown keys"):
        FaultSpec.from_dict({"target": "sensor", "channel": "h", "kind": "bias", "magnitude": 1, "size": 2})


def test_fault_channel_missing_on_vehicle_raises():
    with pytest.raises(ValueError, match="channel='eta1' is not a sensor channel of vehicle 'crm_rigid'"):
        make([FaultSpec("sensor", "eta1", "gain", magnitude=0.5)])


def test_gain_half_on_h_halves_the_measured_deviation_every_step():
    env = make([FaultSpec("sensor", "h", "gain", magnitude=0.5)])
    trim_h = env.trim_point.x[0]
    for info in run(env, 500):
        true_dev = info["state"][0] - trim_h
        measured_dev = info["measurement"][0] - trim_h
        assert measured_dev == pytest.approx(0.5 * true_dev, rel=1e-12, abs=1e-9)
        # other channels are untouched
        np.testing.assert_array_equal(info["measurement"][1:], info["state"][1:])


def test_gain_about_zero_scales_the_total_signal():
    env = make([FaultSpec("sensor", "V", "gain", magnitude=0.9, about="zero")])
    env.reset(seed=0)
    _, _, _, _, info = env.step(excite(1))
    assert info["measurement"][1] == pytest.approx(0.9 * info["state"][1], rel=1e-14)


def test_nothing_changes_before_onset_and_bias_after():
    onset = 2.0
    faulty = make([FaultSpec("sensor", "h", "bias", magnitude=100.0, onset_s=onset)])
    healthy = make([])
    faulty.reset(seed=1)
    healthy.reset(seed=1)
    for k in range(80):
        of, _, _, _, inf_f = faulty.step(excite(k))
        oh, _, _, _, inf_h = healthy.step(excite(k))
        if inf_f["time_s"] < onset:
            np.testing.assert_array_equal(of, oh)
            assert not inf_f["faults"][0]["active"]
        else:
            assert inf_f["measurement"][0] - inf_f["state"][0] == pytest.approx(100.0)
            assert inf_f["faults"][0]["active"]


def test_frozen_sensor_holds_its_onset_value():
    env = make([FaultSpec("sensor", "V", "frozen", onset_s=1.0)])
    held = None
    for info in run(env, 100):
        if info["time_s"] >= 1.0:
            if held is None:
                held = info["measurement"][1]
                assert held == info["state"][1]
            assert info["measurement"][1] == held
    assert info["state"][1] != held


def test_stuck_actuator_holds_its_position():
    env = make([FaultSpec("actuator", "delta_e", "stuck", onset_s=0.5)])
    env.reset(seed=0)
    held = None
    for k in range(40):
        _, _, terminated, _, info = env.step(excite(k))
        if info["time_s"] - env.control_dt >= 0.5:
            held = info["u_applied"][1] if held is None else held
            assert info["u_applied"][1] == held
        else:
            assert info["u_applied"][1] == info["u_commanded"][1]
        if terminated:
            break
    assert held is not None


def test_actuator_gain_and_limit():
    env = make(
        [FaultSpec("actuator", "Phi", "gain", magnitude=0.6), FaultSpec("actuator", "delta_e", "limit", magnitude=0.2)]
    )
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0.5, 1.0], dtype=np.float32))
    u_trim = env.trim_point.u
    assert info["u_applied"][0] - u_trim[0] == pytest.approx(0.6 * (info["u_commanded"][0] - u_trim[0]))
    assert info["u_applied"][1] - u_trim[1] == pytest.approx(0.2 * env.action_half_range[1])


def test_ramp_and_duration_profile():
    env = make([FaultSpec("sensor", "h", "bias", magnitude=10.0, onset_s=1.0, ramp_s=1.0, duration_s=3.0)])
    seen = {}
    for info in run(env, 100):
        seen[round(info["time_s"], 2)] = info["measurement"][0] - info["state"][0]
    assert seen[0.5] == 0.0
    assert seen[1.5] == pytest.approx(5.0)
    assert seen[2.5] == pytest.approx(10.0)
    assert seen[4.5] == 0.0


def test_bounds_draws_stay_inside_and_come_from_the_env_generator():
    env = make([FaultSpec("sensor", "all", "gain", bounds=(0.4, 1.0))])
    draws = []
    for seed in range(20):
        _, info = env.reset(seed=seed)
        values = [f["value"] for f in info["faults"]]
        assert len(values) == env.vehicle.n_states
        assert all(0.4 <= v <= 1.0 for v in values)
        draws.append(values)
        _, info_again = env.reset(seed=seed)
        assert [f["value"] for f in info_again["faults"]] == values
    assert len({tuple(d) for d in draws}) == 20
    np.random.seed(0)
    _, info = env.reset(seed=3)
    a = [f["value"] for f in info["faults"]]
    np.random.seed(1)  # the global generator must play no part
    _, info = env.reset(seed=3)
    assert [f["value"] for f in info["faults"]] == a


def test_adding_a_fault_changes_no_other_draw():
    first = FaultSpec("actuator", "Phi", "gain", bounds=(0.6, 1.0))
    one = make([first])
    two = make([first, FaultSpec("actuator", "delta_e", "gain", bounds=(0.6, 1.0))])
    _, i1 = one.reset(seed=5)
    _, i2 = two.reset(seed=5)
    assert i1["faults"][0]["value"] == i2["faults"][0]["value"]


def test_random_walk_stays_in_bounds_and_moves():
    env = make([FaultSpec("sensor", "h", "gain", bounds=(0.5, 0.6), variation="random_walk", walk_std=2.0)])
    values = []
    for info in run(env, 200):
        values.append(info["faults"][0]["value"])
    assert min(values) >= 0.5 and max(values) <= 0.6
    assert np.std(values) > 0.005


def test_noise_is_reproducible_and_zero_mean():
    env = make([FaultSpec("sensor", "V", "noise", magnitude=2.0)])
    noise = []
    for info in run(env, 400):
        noise.append(info["measurement"][1] - info["state"][1])
    assert abs(np.mean(noise)) < 0.3 and 1.7 < np.std(noise) < 2.3
    again = [
        i["measurement"][1] - i["state"][1] for i in run(make([FaultSpec("sensor", "V", "noise", magnitude=2.0)]), 400)
    ]
    assert again == noise


def test_actuator_faults_change_the_trajectory_sensor_faults_do_not():
    sensor = make([FaultSpec("sensor", "all", "gain", magnitude=0.5)])
    actuator = make([FaultSpec("actuator", "all", "gain", magnitude=0.5)])
    healthy = make([])
    for env in (sensor, actuator, healthy):
        env.reset(seed=0)
    for k in range(20):
        _, _, _, _, i_s = sensor.step(excite(k))
        _, _, _, _, i_a = actuator.step(excite(k))
        _, _, _, _, i_h = healthy.step(excite(k))
    np.testing.assert_array_equal(i_s["state"], i_h["state"])
    assert not np.array_equal(i_a["state"], i_h["state"])


def test_gym_make_scenario_override():
    env = gym.make("HypersonicSensorFault-v0", scenario="sensor_bias_h_hard")
    _, info = env.reset(seed=0)
    assert info["faults"][0]["kind"] == "bias" and info["faults"][0]["value"] == 500.0


def test_rate_limit_and_stuck_offset_follow_their_formulas():
    rate = 0.04  # rad/s
    env = make(
        [
            FaultSpec("actuator", "delta_e", "rate_limit", magnitude=rate),
            FaultSpec("actuator", "Phi", "stuck_offset", magnitude=0.05, onset_s=0.2),
        ]
    )
    env.reset(seed=0)
    dt = env.unwrapped.control_dt
    u_trim = env.unwrapped.trim_point.u
    previous = u_trim[1]
    held = None
    for k in range(10):
        _, _, _, _, info = env.step(np.array([0.3, 1.0], dtype=np.float32))
        applied = info["u_applied"]
        # the elevator leaves trim (its first applied value) at the limited rate towards full up
        np.testing.assert_allclose(applied[1] - previous, rate * dt if k else 0.0, rtol=1e-12)
        previous = applied[1]
        if k * dt >= 0.2 - 1e-12:  # Phi jams at the value entering the fault, moved by the offset
            held = info["u_commanded"][0] + 0.05 if held is None else held
            assert applied[0] == held and info["faults"][1]["value"] == held
        else:
            assert applied[0] == info["u_commanded"][0] and np.isnan(info["faults"][1]["value"])


def test_onset_windows_draw_per_seed_and_report_the_drawn_onset():
    env = make([FaultSpec("sensor", "h", "bias", magnitude=100.0, onset_range_s=(1.0, 3.0))])
    onsets = {env.reset(seed=s)[1]["faults"][0]["onset_s"] for s in range(10)}
    assert len(onsets) == 10 and all(1.0 <= t <= 3.0 for t in onsets)
    _, info = env.reset(seed=4)
    onset = info["faults"][0]["onset_s"]
    for _ in range(80):
        _, _, _, _, info = env.step(np.zeros(2, dtype=np.float32))
        assert info["faults"][0]["active"] == (info["time_s"] >= onset)
