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
        # bad input that used to slip through or fail without naming the field (issue 16)
        ({"target": "sensor", "channel": "h", "kind": "bias", "magnitude": "abc"}, "FaultSpec.magnitude"),
        ({"target": "sensor", "channel": "h", "kind": "bias", "magnitude": True}, "FaultSpec.magnitude"),
        ({"target": "sensor", "channel": "h", "kind": "bias", "magnitude": float("nan")}, "FaultSpec.magnitude"),
        ({"target": "sensor", "channel": "h", "kind": "bias", "bounds": "ab"}, "FaultSpec.bounds"),
        ({"target": "sensor", "channel": "h", "kind": "bias", "bounds": (0.0, "x")}, r"FaultSpec.bounds\[1\]"),
        ({"target": "sensor", "channel": "h", "kind": "bias", "magnitude": 1, "onset_s": "5"}, "FaultSpec.onset_s"),
        ({"target": "sensor", "channel": "h", "kind": "bias", "magnitude": 1, "walk_std": None}, "walk_std"),
        ({"target": "sensor", "channel": "h", "kind": "bias", "magnitude": 1, "duration_s": "1"}, "duration_s"),
        ({"target": "sensor", "channel": ["h"], "kind": "bias", "magnitude": 1}, "FaultSpec.channel"),
        ({"target": "sensor", "channel": "h", "kind": ["bias"], "magnitude": 1}, "FaultSpec.kind"),
        ({"target": None, "channel": "h", "kind": "bias", "magnitude": 1}, "FaultSpec.target"),
        ({"target": "sensor", "channel": "h", "kind": "bias", "magnitude": 1, "variation": 3}, "variation"),
        ({"target": "actuator", "channel": "delta_e", "kind": "rate_limit", "magnitude": -0.1}, "rate_limit"),
        ({"target": "actuator", "channel": "delta_e", "kind": "stuck_offset"}, "exactly one of"),
        (
            {"target": "actuator", "channel": "delta_e", "kind": "stuck_offset", "magnitude": 0.01, "ramp_s": 1},
            "ramp_s",
        ),
        ({"target": "actuator", "channel": "Phi", "kind": "rate_limit", "magnitude": 0.1, "ramp_s": 2}, "ramp_s"),
        ({"target": "sensor", "channel": "h", "kind": "frozen", "onset_range_s": (5.0, 1.0)}, "low <= high"),
        ({"target": "sensor", "channel": "h", "kind": "frozen", "onset_range_s": (-1.0, 1.0)}, ">= 0"),
        ({"target": "sensor", "channel": "h", "kind": "frozen", "onset_range_s": 3.0}, "onset_range_s"),
        (
            {"target": "sensor", "channel": "h", "kind": "frozen", "onset_s": 2.0, "onset_range_s": (1.0, 3.0)},
            "exclusive",
        ),
    ],
)
def test_bad_fault_specs_raise_value_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        FaultSpec(**kwargs)


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ({"target": "sensor"}, r"missing the required keys \['channel', 'kind'\]"),
        ({}, "missing the required keys"),
        ("sensor", "must be a FaultSpec or a dict"),
        (None, "must be a FaultSpec or a dict"),
    ],
)
def test_fault_dicts_missing_fields_raise_value_error_naming_them(data, match):
    with pytest.raises(ValueError, match=match):
        FaultSpec.coerce(data)
    with pytest.raises(ValueError, match=match):
        make([data])


def _scenario(**changes):
    return {**SCENARIOS["nominal"].to_dict(), **changes}


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"command": "abc"}, "Command must be a Command or a dict"),
        ({"command": {"bogus": 1}}, r"Command got unknown keys \['bogus'\]"),
        ({"command": {"h_ft": "abc"}}, "Command.h_ft must be a list"),
        ({"command": {"h_ft": ["x"]}}, r"Command.h_ft\[0\]"),
        ({"command": {"h_range_ft": [1.0]}}, "Command.h_range_ft must be"),
        ({"command": {"random_sign": "yes"}}, "Command.random_sign"),
        ({"command": {"zeta": "0.9"}}, "Command.zeta"),
        ({"disturbance": "storm"}, "Scenario.disturbance='storm' is not a preset"),
        ({"disturbance": 3}, "Disturbance must be a Disturbance or a dict"),
        ({"disturbance": {"kind": "gust", "power": 2}}, r"unknown keys \['power'\]"),
        ({"disturbance": {"kind": ["gust"]}}, "Disturbance.kind"),
        ({"disturbance": {"angles_in_deg": "no"}}, "Disturbance.angles_in_deg"),
        ({"severity": "extreme"}, "Scenario.severity='extreme'"),
        ({"name": 5}, "Scenario.name must be a string"),
        ({"description": None}, "Scenario.description must be a string"),
        ({"family": "test"}, "Scenario.family='test'"),
        ({"duration_s": "100"}, "Scenario.duration_s must be a finite number"),
        ({"duration_s": -1.0}, "Scenario.duration_s"),
        ({"duration_s": True}, "Scenario.duration_s"),
        ({"faults": {"target": "sensor"}}, "Scenario.faults must be a list"),
        ({"faults": [{"target": "sensor"}]}, "missing the required keys"),
        ({"color": "red"}, r"Scenario got unknown keys \['color'\]"),
    ],
)
def test_bad_scenarios_raise_value_error_naming_the_field(changes, match):
    with pytest.raises(ValueError, match=match):
        Scenario.from_json(json.dumps(_scenario(**changes)))


def test_scenario_accepts_a_disturbance_preset_by_name_and_rejects_bad_json():
    assert Scenario.from_dict(_scenario(disturbance="gust")).disturbance == SCENARIOS["combined_easy"].disturbance
    with pytest.raises(ValueError, match="missing the required keys"):
        Scenario.from_dict({"name": "x"})
    with pytest.raises(ValueError, match="needs JSON text"):
        Scenario.from_json("{not json")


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
    assert info["faults"][0]["kind"] == "bias" and 1300.0 <= info["faults"][0]["value"] <= 1600.0


def test_rate_limit_follows_its_formula_from_trim():
    rate = 0.02  # rad/s on the elevator
    env = make([FaultSpec("actuator", "delta_e", "rate_limit", magnitude=rate)])
    env.reset(seed=0)
    trim, dt = env.trim_point.u[1], env.control_dt
    previous = trim
    for k in range(6):
        _, _, _, _, info = env.step(np.array([0.0, 1.0], dtype=np.float32))
        # u_k = u_{k-1} + clip(c_k - u_{k-1}, +/- r (t_k - t_{k-1})); t_0 = 0 and u_{-1} = trim
        assert info["u_applied"][1] == pytest.approx(trim + rate * dt * k)
        assert info["u_applied"][1] - previous <= rate * dt + 1e-12
        previous = info["u_applied"][1]
    # a commanded step below the rate passes unchanged
    env = make([FaultSpec("actuator", "delta_e", "rate_limit", magnitude=10.0)])
    env.reset(seed=0)
    env.step(ZERO)
    _, _, _, _, info = env.step(np.array([0.0, 0.01], dtype=np.float32))
    assert info["u_applied"][1] == pytest.approx(info["u_commanded"][1])


def test_stuck_offset_holds_onset_position_plus_offset():
    offset = np.radians(0.3)
    env = make([FaultSpec("actuator", "delta_e", "stuck_offset", magnitude=offset, onset_s=0.5)])
    env.reset(seed=0)
    commanded = {}
    for k in range(20):
        _, _, _, _, info = env.step(excite(k))
        start = round(info["time_s"] - env.control_dt, 6)
        commanded[start] = info["u_commanded"][1]
        if start >= 0.5:
            assert info["u_applied"][1] == pytest.approx(commanded[0.5] + offset)
            assert info["faults"][0]["value"] == pytest.approx(commanded[0.5] + offset)
        else:
            assert info["u_applied"][1] == info["u_commanded"][1]


def test_onset_window_and_magnitude_are_drawn_per_seed():
    spec = FaultSpec("sensor", "h", "bias", bounds=(10.0, 20.0), onset_range_s=(1.0, 2.0))
    assert spec.draws == ("magnitude", "onset")
    # seeded, inside the window and the band, different per seed, and acting from the drawn onset
    env = make([spec])
    seen = set()
    for seed in (0, 1, 2):
        _, info = env.reset(seed=seed)
        fault = info["faults"][0]
        assert 10.0 <= fault["value"] <= 20.0 and 1.0 <= fault["onset_s"] <= 2.0
        assert env.reset(seed=seed)[1]["faults"][0] == fault
        seen.add((fault["value"], fault["onset_s"]))
        for info in run(env, 50, seed=seed):
            offset = info["measurement"][0] - info["state"][0]
            assert offset == (pytest.approx(fault["value"]) if info["time_s"] >= fault["onset_s"] else 0.0)
    assert len(seen) == 3


def test_command_draws_size_then_sign():
    from hv_envs.tasks import Command

    command = Command(h_range_ft=(800.0, 1200.0), V_range_ftps=(80.0, 120.0), random_sign=True)
    levels = command.levels(np.random.default_rng(7))
    rng = np.random.default_rng(7)
    h, v = rng.uniform(800.0, 1200.0, size=1), rng.uniform(80.0, 120.0, size=1)
    signs = 1 - 2 * rng.integers(0, 2, size=2)
    assert levels.tolist() == [[h[0] * signs[0], v[0] * signs[1]]]
    assert command.random and not Command().random
    drawn = {tuple(np.sign(command.levels(np.random.default_rng(s))[0])) for s in range(20)}
    assert len(drawn) == 4  # climbs and descents, speed-ups and slow-downs


def test_design_scenarios_keep_the_papers_values():
    seed000 = SCENARIOS["seed000_sensor_gain"]
    assert [(f.channel, f.kind, f.magnitude) for f in seed000.faults] == [("h", "gain", 0.5), ("V", "gain", 0.5)]
    assert not seed000.random and not SCENARIOS["nominal"].random
    assert SCENARIOS["seed001_actuator_gain"].faults[0].bounds == (0.6, 1.0)
    assert SCENARIOS["seed001_sensor_gain"].faults[0].bounds == (0.4, 1.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"command": {"bogus": 1}}, r"Command got unknown keys \['bogus'\]"),
        ({"command": {"V_ftps": [1.0, 2.0]}}, "equal length"),
        ({"faults": [{"target": "sensor"}]}, "missing the required keys"),
        ({"faults": [{"target": "sensor", "channel": "h", "kind": "bias", "magnitude": "abc"}]}, "FaultSpec.magnitude"),
        ({"disturbance": {"kind": "gust", "scale": "big"}}, "Disturbance.scale"),
    ],
)
def test_env_kwargs_with_bad_task_pieces_raise_value_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("HypersonicSensorFault-v0", **kwargs)
    env = gym.make("HypersonicSensorFault-v0")
    with pytest.raises(ValueError, match=match):
        env.reset(seed=0, options=kwargs)


def test_actuator_fault_activity_is_reported_as_applied_during_the_step():
    # a 1 s stuck elevator from t = 0.5 s acts on the steps that START in [0.5, 1.5); info says so
    env = make([FaultSpec("actuator", "delta_e", "stuck", onset_s=0.5, duration_s=1.0)])
    _, info = env.reset(seed=0)
    assert info["faults"][0]["active"] is False
    dt = env.unwrapped.control_dt
    for k in range(40):
        _, _, _, _, info = env.step(np.array([0.0, 0.3 * np.sin(k)], dtype=np.float32))
        started = k * dt
        acting = 0.5 - 1e-9 <= started < 1.5 - 1e-9
        assert info["faults"][0]["active"] == acting
        held = info["u_applied"][1] != info["u_commanded"][1]
        assert held == (acting and k * dt > 0.5 + 1e-9)  # the first active step holds its own command
