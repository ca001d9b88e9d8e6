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
    "kwargs", [{"reference_rate": True, "output_rates": True}, {"action_mode": "incremental", "reward": "quadratic"}]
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
        ({"reward_weights": {"action_rate": -1.0}}, "reward_weights.action_rate"),
    ],
)
def test_bad_option_values_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(ID, **kwargs)
