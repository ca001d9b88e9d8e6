"""The reward choices, the rate blocks of the observation and incremental actions (TaskConfig options)."""

import gymnasium as gym
import numpy as np
import pytest

import hv_envs  # noqa: F401
from hv_envs.core import RewardWeights
from tests.utils import TrueStateLQR

ID = "HypersonicSensorFault-v0"


def _fly(env, n=200, seed=0, scale=0.05):
    """Rows of (reward, info, obs) under a true-state LQR with small random actions."""
    lqr, rng = TrueStateLQR(env), np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)
    out = []
    for _ in range(n):
        a = (scale * rng.standard_normal(2)).astype(np.float32)
        obs, reward, terminated, truncated, info = env.step(lqr(info, a))
        out.append((reward, info, obs))
        if terminated or truncated:
            break
    return out


def _true_errors(env, info):
    base = env.unwrapped
    trim, outputs = base.trim_point.x, list(base.vehicle.output_states)
    return info["state"][outputs] - trim[outputs] - info["reference"]


def test_tracking_reward_is_one_minus_clipped_linear_errors_and_action_rate():
    env = gym.make(ID)
    previous = np.zeros(2)
    lqr, rng = TrueStateLQR(env), np.random.default_rng(1)
    _, info = env.reset(seed=1)
    for _ in range(150):
        a = np.clip(lqr(info, (0.1 * rng.standard_normal(2)).astype(np.float32)), -1, 1)
        _, reward, terminated, _, info = env.step(a)
        e_h, e_v = _true_errors(env, info)
        expected = (
            1.0
            - 0.45 * min(abs(e_h) / 1000.0, 1.0)
            - 0.45 * min(abs(e_v) / 100.0, 1.0)
            - 0.1 * np.mean(np.abs(a - previous)) / 2.0
        )
        assert reward == pytest.approx(expected, abs=1e-7)  # the test recomputes in another order
        assert 0.0 <= reward <= 1.0 and not terminated
        previous = a


def test_quadratic_reward_is_v0s():
    env = gym.make(ID, reward="quadratic")
    assert env.unwrapped.task.reward_weights == RewardWeights.for_reward("quadratic")
    for reward, info, _ in _fly(env, 100):
        e_h, e_v = _true_errors(env, info)
        terms = info["reward_terms"]
        assert terms["tracking_h"] == pytest.approx(-((e_h / 1000.0) ** 2), rel=1e-9, abs=1e-15)
        assert terms["tracking_V"] == pytest.approx(-((e_v / 100.0) ** 2), rel=1e-9, abs=1e-15)
        assert terms["survival"] == 0.0 and terms["action_rate"] == 0.0
        assert reward == pytest.approx(sum(terms.values()), abs=1e-12)


@pytest.mark.parametrize(
    ("reward", "expected"), [("tracking", lambda left: -5.0), ("quadratic", lambda left: -4.0 * left)]
)
def test_departure_penalty_of_each_reward(reward, expected):
    env = gym.make(ID, scenario="nominal", reward=reward)
    env.reset(seed=0)
    for _ in range(2000):
        _, reward_value, terminated, _, info = env.step(np.array([0.0, 1.0], dtype=np.float32))
        if terminated:
            break
    assert terminated
    left = env.unwrapped.core.ints[0, 1] - env.unwrapped.core.ints[0, 0]
    assert info["reward_terms"]["departure"] == pytest.approx(expected(left))
    assert info["reward_terms"]["survival"] == 0.0


def test_reward_weights_dict_overrides_the_rewards_defaults():
    task = gym.make(ID, reward="quadratic", reward_weights={"h": 2.0}).unwrapped.task
    assert task.reward_weights.h == 2.0 and task.reward_weights.departure_per_step == 4.0
    assert gym.make(ID, reward_weights={"V": 0.2}).unwrapped.task.reward_weights.departure == 5.0


def test_rate_blocks_read_the_prefilter_and_the_measured_outputs():
    env = gym.make(ID, reference_rate=True, output_rates=True)
    names = env.unwrapped.observation_names
    assert names[-4:] == ("ref_rate_h", "ref_rate_V", "meas_rate_h", "meas_rate_V")
    scales = env.unwrapped.observation_scales[-4:]
    np.testing.assert_allclose(scales, [100.0, 10.0, 100.0, 10.0])
    obs, info = env.reset(seed=0)
    np.testing.assert_array_equal(obs[-4:], 0.0)
    previous = info["measurement"].copy()
    for _, info, obs in _fly(env, 60):
        np.testing.assert_allclose(obs[-4:-2], (info["reference_rate"] / scales[:2]).astype(np.float32), rtol=1e-6)
        rate = (info["measurement"] - previous) / env.unwrapped.control_dt
        np.testing.assert_allclose(obs[-2:], (rate / scales[2:]).astype(np.float32), rtol=1e-5, atol=1e-6)
        previous = info["measurement"].copy()


def test_incremental_actions_move_the_input_at_the_rate_and_are_observed():
    env = gym.make(ID, scenario="nominal", action_mode="incremental", action_rate_per_s=2.0)
    base = env.unwrapped
    assert base.observation_names[-2:] == ("last_action_Phi", "last_action_delta_e")
    env.reset(seed=0)
    level = np.zeros(2)
    for a in ([1.0, -0.5], [1.0, 0.0], [-0.25, 0.5], [3.0, 0.0]):
        obs, _, _, _, info = env.step(np.array(a, dtype=np.float32))
        level = np.clip(level + 0.1 * np.clip(a, -1, 1), -1, 1)
        np.testing.assert_allclose(obs[-2:], level, atol=1e-7)
        np.testing.assert_allclose(info["u_commanded"], base.trim_point.u + level * base.action_half_range, atol=1e-12)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"reference_rate": True, "output_rates": True},
        {"reference_rate": True, "reference_acceleration": True, "output_rates": True},
        {"action_mode": "incremental", "reward": "quadratic"},
    ],
)
def test_vector_env_equals_single_envs_with_the_options(kwargs):
    from tests.hv_envs.test_vector import assert_vector_equals_singles

    assert_vector_equals_singles(ID, "seed000_sensor_gain", 3, **kwargs)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"reward": "sparse"}, "reward='sparse' is not allowed"),
        ({"action_mode": "delta"}, "action_mode='delta' is not allowed"),
        ({"action_rate_per_s": 0.0}, "action_rate_per_s must be a finite number > 0"),
        ({"reference_rate": 1}, "reference_rate must be True or False"),
        ({"output_rates": "yes"}, "output_rates must be True or False"),
        ({"reference_acceleration": None}, "reference_acceleration must be True or False, got None"),
        ({"reward_weights": {"action_rate": -1.0}}, "reward_weights.action_rate"),
    ],
)
def test_bad_option_values_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(ID, **kwargs)


def test_reference_acceleration_block_follows_the_rates_and_is_scaled():
    base = gym.make(ID, reference_rate=True, reference_acceleration=True, output_rates=True).unwrapped
    names = ("ref_rate_h", "ref_rate_V", "ref_acc_h", "ref_acc_V", "meas_rate_h", "meas_rate_V")
    assert base.observation_names[-6:] == names
    np.testing.assert_allclose(base.observation_scales[-4:-2], [10.0, 1.0])  # 1000 ft / (10 s)^2, 100 ft/s / (10 s)^2
    assert base.config()["reference_acceleration"] is True
    alone = gym.make(ID, reference_acceleration=True).unwrapped
    assert alone.observation_names[-4:] == ("int_err_h", "int_err_V", "ref_acc_h", "ref_acc_V")
    assert "ref_acc_h" not in gym.make(ID).unwrapped.observation_names


@pytest.mark.parametrize(("times_s", "first_step"), [((0.0,), 0), ((2.0,), 40)])
def test_reference_acceleration_jumps_to_wn2_times_the_level_when_the_level_starts(times_s, first_step):
    # the prefilter is at rest until the first level starts: there y_ddot = wn^2 level exactly
    command = {"times_s": times_s, "h_ft": (500.0,), "V_ftps": (-50.0,), "zeta": 0.8, "omega_n": 0.2}
    env = gym.make(ID, scenario="nominal", command=command, reference_acceleration=True)
    lqr = TrueStateLQR(env)
    obs, info = env.reset(seed=0)
    for _ in range(first_step):
        np.testing.assert_array_equal(info["reference_acceleration"], 0.0)
        obs, *_, info = env.step(lqr(info))
    expected = 0.2**2 * np.array([500.0, -50.0])
    np.testing.assert_array_equal(info["reference_acceleration"], expected)
    np.testing.assert_array_equal(obs[-2:], (expected / [10.0, 1.0]).astype(np.float32))


SWITCH_S = 250.0  # seed000_sensor_gain_calm's command switches its levels here


def _prefilter_parameters():
    from hv_envs.faults import get_scenario

    command = get_scenario("seed000_sensor_gain_calm").command
    return command.omega_n**2, 2.0 * command.zeta * command.omega_n


@pytest.fixture(scope="module")
def switch_flights():
    """Infos of a single env and of a 2-row vector env (row 0 seeded alike) flown 10 s past the switch."""
    kwargs = {"scenario": "seed000_sensor_gain_calm", "reference_acceleration": True}
    env = gym.make(ID, **kwargs)
    venv = gym.make_vec(ID, num_envs=2, vectorization_mode="vector_entry_point", **kwargs)
    lqr = TrueStateLQR(env)
    obs, info = env.reset(seed=0)
    vobs, vinfo = venv.reset(seed=0)
    singles, vectors = [(obs, info)], [(vobs, vinfo)]
    for _ in range(round((SWITCH_S + 10.0) / env.unwrapped.control_dt)):
        action = lqr(info)
        obs, _, terminated, _, info = env.step(action)
        vobs, *_, vinfo = venv.step(np.stack([action, action]))
        assert not terminated
        singles.append((obs, info))
        vectors.append((vobs, vinfo))
    return env.unwrapped.control_dt, singles, vectors


def test_reference_acceleration_is_the_closed_form_with_the_level_of_the_next_step(switch_flights):
    _, singles, _ = switch_flights
    wn2, two_zeta_wn = _prefilter_parameters()
    for (_, info), (_, following) in zip(singles, singles[1:], strict=False):
        level = following["command"]  # the level the next step holds, the one in force from this step's end on
        expected = wn2 * (level - info["reference"]) - two_zeta_wn * info["reference_rate"]
        np.testing.assert_allclose(info["reference_acceleration"], expected, rtol=1e-12, atol=1e-15)


def _trapezoid_error_bound(dt, acc, rate, wn2, two_zeta_wn):
    """dt^2 / 12 max|y''''|: the trapezoid rule's error on the mean of y'' over a step (a safety factor 2)."""
    jerk = -wn2 * rate - two_zeta_wn * acc
    snap = -wn2 * acc - two_zeta_wn * jerk
    return 2.0 * dt**2 / 12.0 * np.abs(snap)


def test_reference_acceleration_integrates_to_the_rate_over_each_step_and_jumps_at_the_switch(switch_flights):
    dt, singles, _ = switch_flights
    wn2, two_zeta_wn = _prefilter_parameters()
    switch = round(SWITCH_S / dt)
    jumps = 0
    for k, ((_, now), (_, after)) in enumerate(zip(singles, singles[1:], strict=False)):
        mean = (after["reference_rate"] - now["reference_rate"]) / dt  # the exact mean of y'' over the step
        trapezoid = (now["reference_acceleration"] + after["reference_acceleration"]) / 2.0
        bound = np.maximum(
            _trapezoid_error_bound(dt, now["reference_acceleration"], now["reference_rate"], wn2, two_zeta_wn),
            _trapezoid_error_bound(dt, after["reference_acceleration"], after["reference_rate"], wn2, two_zeta_wn),
        )
        if k + 1 == switch:  # the value at 250 s already holds the new level: the left limit is not it
            assert np.all(np.abs(mean - trapezoid) > 1e3 * (bound + 1e-12))
            jumps += 1
        else:
            np.testing.assert_array_less(np.abs(mean - trapezoid), bound + 1e-12)
    jump = singles[switch][1]["reference_acceleration"] - singles[switch - 1][1]["reference_acceleration"]
    np.testing.assert_allclose(jump, wn2 * np.array([-2000.0, -200.0]), rtol=1e-3)  # levels +-1000 ft, +-100 ft/s
    assert jumps == 1


def test_vector_reference_acceleration_equals_the_single_envs_bit_for_bit(switch_flights):
    _, singles, vectors = switch_flights
    for (obs, info), (vobs, vinfo) in zip(singles, vectors, strict=True):
        assert vinfo["reference_acceleration"].shape == (2, 2) and vinfo["_reference_acceleration"].all()
        np.testing.assert_array_equal(vinfo["reference_acceleration"][0], info["reference_acceleration"])
        np.testing.assert_array_equal(vobs[0], obs)
