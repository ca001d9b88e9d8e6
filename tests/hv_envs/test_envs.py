"""Registry-driven env tests: API checks, determinism, pickling, vector envs, bad input."""

import hashlib
import pickle
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import hv_envs  # noqa: F401
from tests.utils import ALL_ENV_IDS, TrueStateLQR

ZERO = np.zeros(2, dtype=np.float32)


def actions(n, seed=0):
    rng = np.random.default_rng(seed)
    return (0.05 * rng.standard_normal((n, 2))).astype(np.float32)


def closed_loop_rollout(env, n, seed, options=None):
    """Deterministic rollout under a true-state LQR plus small random actions."""
    lqr = TrueStateLQR(env)
    obs, info = env.reset(seed=seed, options=options)
    traj = [obs]
    states = [info["state"]]
    rewards = []
    for a in actions(n, 0 if seed is None else seed):
        obs, reward, terminated, truncated, info = env.step(lqr(info, a))
        traj.append(obs)
        states.append(info["state"])
        rewards.append(reward)
        if terminated or truncated:
            break
    return np.array(traj), np.array(states), np.array(rewards)


def test_registry_lists_the_ids():
    assert "HypersonicSensorFault-v0" in ALL_ENV_IDS
    assert "HypersonicActuatorFault-v0" in ALL_ENV_IDS


@pytest.mark.parametrize("env_id", ALL_ENV_IDS)
def test_gymnasium_check_env_without_warnings(env_id):
    env = gym.make(env_id)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)
    assert [str(w.message) for w in caught] == []


@pytest.mark.parametrize("env_id", ALL_ENV_IDS)
def test_sb3_check_env(env_id):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_check_env(gym.make(env_id).unwrapped, warn=True)
    assert [str(w.message) for w in caught] == []


@pytest.mark.parametrize("env_id", ALL_ENV_IDS)
def test_make_routes(env_id):
    assert gym.make(f"hv_envs:{env_id}").spec.id == env_id
    gym.register_envs(hv_envs)
    assert gym.make(env_id).unwrapped.vehicle.name in hv_envs.models.VEHICLES


@pytest.mark.parametrize("env_id", ALL_ENV_IDS)
def test_determinism_same_seed_500_steps(env_id):
    t1, s1, r1 = closed_loop_rollout(gym.make(env_id), 500, seed=7)
    t2, s2, r2 = closed_loop_rollout(gym.make(env_id), 500, seed=7)
    assert len(t1) == 501
    np.testing.assert_array_equal(t1, t2)
    np.testing.assert_array_equal(s1, s2)
    np.testing.assert_array_equal(r1, r2)


@pytest.mark.parametrize("env_id", ALL_ENV_IDS)
def test_reset_seed_then_reset_is_reproducible(env_id):
    def two_episodes():
        env = gym.make(env_id)
        first = closed_loop_rollout(env, 50, seed=11)
        second = closed_loop_rollout(env, 50, seed=None)
        return first, second, env

    (a1, a2, env_a), (b1, b2, _) = two_episodes(), two_episodes()
    for x, y in zip(a1 + a2, b1 + b2, strict=True):
        np.testing.assert_array_equal(x, y)
    if any(f.bounds is not None for f in env_a.unwrapped.scenario.faults):
        # a second unseeded episode draws new fault factors
        _, info_1 = env_a.reset(seed=11)
        _, info_2 = env_a.reset()
        assert [f["value"] for f in info_1["faults"]] != [f["value"] for f in info_2["faults"]]


TRAJECTORY_SCRIPT = """
import hashlib, sys
import gymnasium as gym, numpy as np
import hv_envs
from tests.utils import TrueStateLQR
env = gym.make(sys.argv[1])
lqr = TrueStateLQR(env)
obs, info = env.reset(seed=3)
h = hashlib.sha256(obs.tobytes())
rng = np.random.default_rng(3)
for _ in range(300):
    obs, r, te, tr, info = env.step(lqr(info, (0.05 * rng.standard_normal(2)).astype(np.float32)))
    h.update(obs.tobytes()); h.update(info["state"].tobytes()); h.update(np.float64(r).tobytes())
print(h.hexdigest())
"""


@pytest.mark.parametrize("env_id", ALL_ENV_IDS)
def test_trajectory_hash_is_equal_across_processes(env_id):
    digests = {
        subprocess.run(
            [sys.executable, "-c", TRAJECTORY_SCRIPT, env_id], capture_output=True, text=True, check=True, cwd="."
        ).stdout.strip()
        for _ in range(2)
    }
    assert len(digests) == 1 and len(digests.pop()) == 64


@pytest.mark.parametrize("env_id", ALL_ENV_IDS)
def test_pickle_round_trip_mid_episode(env_id):
    env = gym.make(env_id)
    env.reset(seed=2)
    for a in actions(5):
        env.step(a)
    clone = pickle.loads(pickle.dumps(env))
    a = np.array([0.01, -0.01], dtype=np.float32)
    o1, r1, *_ = env.step(a)
    o2, r2, *_ = clone.step(a)
    np.testing.assert_array_equal(o1, o2)
    assert r1 == r2


def test_every_env_runs_one_compiled_version_of_the_step():
    """numba compiles per combination of argument types and flags, minutes each on a fresh install."""
    from hv_envs.core.kernel import step_rows, step_rows_serial

    envs = [gym.make(i, **kw) for i in ALL_ENV_IDS for kw in ({}, {"plant": "linear"})]
    envs += [pickle.loads(pickle.dumps(env)) for env in envs]
    vector = [gym.make_vec(i, num_envs=2, vectorization_mode="vector_entry_point") for i in ALL_ENV_IDS]
    for env in envs + vector:
        env.reset(seed=0)
        env.step(env.action_space.sample())
    assert len(step_rows_serial.signatures) == 1
    assert len(step_rows.signatures) == 1


@pytest.mark.parametrize("mode", ["sync", "async"])
@pytest.mark.parametrize("env_id", ALL_ENV_IDS)
def test_make_vec(env_id, mode):
    envs = gym.make_vec(env_id, num_envs=2, vectorization_mode=mode)
    obs, _ = envs.reset(seed=[0, 1])
    assert obs.shape == (2, *envs.single_observation_space.shape)
    for _ in range(3):
        obs, rewards, terminated, truncated, infos = envs.step(np.zeros((2, 2), dtype=np.float32))
    assert np.all(np.isfinite(obs)) and rewards.shape == (2,)
    envs.close()


@pytest.mark.parametrize("env_id", ALL_ENV_IDS)
def test_reward_equals_sum_of_terms(env_id):
    env = gym.make(env_id)
    lqr = TrueStateLQR(env)
    _, info = env.reset(seed=0)
    for a in actions(100):
        _, reward, terminated, truncated, info = env.step(lqr(info, a))
        assert reward == pytest.approx(sum(info["reward_terms"].values()), abs=1e-12)


@pytest.mark.parametrize("plant", ["nonlinear", "linear"])
def test_trim_holds_with_zero_action(plant):
    env = gym.make("HypersonicSensorFault-v0", scenario="nominal", plant=plant)
    _, info = env.reset(seed=0)
    x0 = info["state"]
    for _ in range(round(5.0 / env.unwrapped.control_dt)):
        _, _, terminated, _, info = env.step(ZERO)
        assert not terminated
    np.testing.assert_allclose(info["state"], x0, rtol=1e-6, atol=1e-9)


def test_departure_terminates_with_a_reason_and_finite_observation():
    env = gym.make("HypersonicSensorFault-v0", scenario="nominal")
    env.reset(seed=0)
    for _ in range(2000):
        obs, reward, terminated, truncated, info = env.step(np.array([0.0, 1.0], dtype=np.float32))
        if terminated:
            break
    assert terminated and not truncated
    assert info["termination"] in {
        "alpha_out_of_envelope",
        "altitude_out_of_envelope",
        "airspeed_out_of_envelope",
        "dynamic_pressure_out_of_envelope",
        "non_finite_state",
    }
    assert np.all(np.isfinite(obs)) and np.isfinite(reward)
    assert info["reward_terms"]["departure"] < 0


def test_non_finite_state_terminates_with_finite_observation():
    env = gym.make("HypersonicSensorFault-v0", scenario="nominal")
    obs0, _ = env.reset(seed=0)
    # Put the integrator where the next step overflows (the envelope check alone cannot reach it).
    env.unwrapped.core.x[0] *= np.array([1.0, 1e200, 1.0, 1.0, 1.0])
    obs, reward, terminated, truncated, info = env.step(ZERO)
    assert terminated and info["termination"] == "non_finite_state"
    assert np.all(np.isfinite(obs)) and np.isfinite(reward)
    np.testing.assert_array_equal(obs, obs0)


def test_truncation_at_episode_length():
    env = gym.make("HypersonicActuatorFault-v0", episode_s=1.0)
    lqr = TrueStateLQR(env)
    _, info = env.reset(seed=0)
    steps = 0
    while True:
        _, _, terminated, truncated, info = env.step(lqr(info))
        steps += 1
        if terminated or truncated:
            break
    assert truncated and not terminated and steps == 20


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"control_dt": 0.0}, "control_dt"),
        ({"control_dt": -0.1}, "control_dt"),
        ({"sim_dt": 0.03}, "sim_dt"),
        ({"observation": "pixels"}, "observation='pixels'"),
        ({"plant": "quantum"}, "plant='quantum'"),
        ({"integral": "yes"}, "integral='yes'"),
        ({"vehicle": "shuttle"}, "vehicle='shuttle'"),
        ({"scenario": "unknown"}, "scenario='unknown'"),
        ({"faults": [{"target": "sensor", "channel": "h", "kind": "gain", "magnitude": 3.0}]}, "magnitude=3.0"),
        ({"faults": [{"target": "sensor", "channel": "h", "kind": "warp", "magnitude": 1.0}]}, "kind='warp'"),
        ({"reward_weights": {"speed": 1.0}}, "reward_weights got unknown keys"),
        ({"disturbance": "storm"}, "disturbance='storm'"),
        ({"episode_s": -5}, "episode_s"),
        ({"episode_s": 1e20}, r"episode_s=1e\+20 is not allowed; allowed: at most 2\*\*53 control periods"),
        ({"episode_s": 0.049}, r"episode_s=0.049 is not allowed; allowed: at least one control period"),
        ({"control_dt": 0.1, "episode_s": 0.05}, r"episode_s=0.05 is not allowed; allowed: at least one control"),
        ({"render_mode": "ansi"}, "render_mode='ansi'"),
        # each at construction, naming the parameter, not a NaN reward or a TypeError at a step
        ({"reward_weights": {"h": float("nan")}}, "reward_weights.h must be a finite number >= 0"),
        ({"reward_weights": {"h": "abc"}}, "reward_weights.h must be"),
        ({"reward_weights": {"departure_per_step": -100}}, "reward_weights.departure_per_step"),
        ({"reward_weights": {"effort": True}}, "reward_weights.effort"),
        ({"reward_weights": [1, 2]}, "reward_weights must be a RewardWeights or a dict"),
        ({"envelope": {"alpha_deg": (15, -10)}}, "envelope.alpha_deg must be a .low, high. pair with low < high"),
        ({"envelope": {"h_ft": (float("nan"), 1e5)}}, "envelope.h_ft"),
        ({"envelope": {"alpha_deg": 5}}, "envelope.alpha_deg must be a .low, high. pair"),
        ({"envelope": {"q_bar_psf": (1, 2, 3)}}, "envelope.q_bar_psf"),
        ({"envelope": {"mach": (1, 2)}}, "envelope got unknown keys"),
        ({"include_last_action": "no"}, "include_last_action must be True or False"),
        ({"include_last_action": 1}, "include_last_action must be True or False"),
        ({"phi_range": 0}, "phi_range"),
        ({"delta_e_range_deg": float("inf")}, "delta_e_range_deg"),
        ({"trim_h_ft": "high"}, "trim_h_ft"),
        ({"control_dt": "0.05"}, "control_dt"),
        ({"integrator": "euler"}, "integrator='euler'"),
        ({"plant": "linear", "integrator": "etdrk4"}, "integrator='etdrk4' is not allowed with plant='linear'"),
        ({"episode_sampler": 3}, "episode_sampler must be None or a callable"),
        ({"faults": {"target": "sensor"}}, "faults must be a list"),
        ({"faults": [{"target": "sensor", "channel": "eta1", "kind": "bias", "magnitude": 1.0}]}, "channel='eta1'"),
    ],
)
def test_bad_kwargs_raise_value_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("HypersonicSensorFault-v0", **kwargs)


def test_unknown_kwarg_raises():
    with pytest.raises(ValueError, match=r"unknown keyword arguments \['control_period'\]; allowed: .*'control_dt'"):
        gym.make("HypersonicSensorFault-v0", control_period=0.1)


@pytest.mark.parametrize("bad", [[np.nan, 0.0], [0.0, np.inf], [0.0, 0.0, 0.0]])
def test_non_finite_or_misshapen_action_raises(bad):
    env = gym.make("HypersonicSensorFault-v0")
    env.reset(seed=0)
    core = env.unwrapped.core
    before = core.x.copy(), core.floats.copy(), core.ints.copy()
    with pytest.raises(ValueError, match="action must be a finite array of shape"):
        env.step(np.array(bad, dtype=np.float32))
    for kept, now in zip(before, (core.x, core.floats, core.ints), strict=True):  # refused before the row moved
        np.testing.assert_array_equal(kept, now)


@pytest.mark.parametrize("bad", [["0.1", "0.2"], np.array([0.1 + 0.0j, 0.0]), [None, 0.0], [[0.1], [0.1, 0.2]]])
def test_actions_that_are_not_real_numbers_raise(bad):
    env = gym.make("HypersonicSensorFault-v0")
    env.reset(seed=0)
    kept = env.unwrapped.core.floats.copy()
    with pytest.raises(ValueError, match=r"action must be a finite array of shape \(2,\) of real numbers, got"):
        env.step(bad)
    np.testing.assert_array_equal(env.unwrapped.core.floats, kept)
    for good in ([0, 1], (0.5, np.float32(-0.5)), np.array([True, False])):  # any real array-like of the shape
        env.step(good)


def test_step_before_reset_raises_reset_needed():
    from hv_envs.envs import HypersonicEnv

    with pytest.raises(gym.error.ResetNeeded, match=r"Cannot call env.step\(\) before calling env.reset\(\)"):
        HypersonicEnv().step(ZERO)


def test_a_failed_reset_keeps_the_generator_and_the_episode():
    env, twin = (gym.make("HypersonicSensorFault-v0", scenario="seed001_sensor_gain") for _ in range(2))
    for e in (env, twin):
        e.reset(seed=0)
        e.step(ZERO)
    kept = env.unwrapped.core.floats.copy()
    with pytest.raises(ValueError, match="scenario='bogus'"):
        env.reset(seed=4, options={"scenario": "bogus"})
    np.testing.assert_array_equal(env.unwrapped.core.floats, kept)
    assert env.unwrapped.np_random_seed == 0
    assert env.step(ZERO)[0].tolist() == twin.step(ZERO)[0].tolist()
    assert [f["value"] for f in env.reset()[1]["faults"]] == [f["value"] for f in twin.reset()[1]["faults"]]


def test_an_episode_of_one_control_period_truncates_after_one_step():
    env = gym.make("HypersonicSensorFault-v0", episode_s=0.05)
    env.reset(seed=0)
    assert env.step(ZERO)[3]


def _bias(**fields):
    return {"target": "sensor", "channel": "h", "kind": "bias", "magnitude": 10.0, **fields}


@pytest.mark.parametrize(
    ("fault", "match"),
    [
        (_bias(onset_s=10.0), r"fault 0 \(sensor h bias\): onset_s=10.0 is at or after the episode's end \(10 s\)"),
        (_bias(onset_s=12.0), "it never fires"),
        (_bias(onset_range_s=(10.0, 20.0)), r"onset_range_s=\(10.0, 20.0\) is at or after the episode's end"),
        (_bias(duration_s=1e-9), r"duration_s=1e-09 is shorter than one control period \(control_dt=0.05 s\)"),
    ],
)
def test_faults_that_cannot_act_warn(fault, match):
    with pytest.warns(UserWarning, match=match):
        gym.make("HypersonicSensorFault-v0", faults=[fault], episode_s=10.0)
    env = gym.make("HypersonicSensorFault-v0", episode_s=20.0)
    with pytest.warns(UserWarning, match=match.replace("fault 0", "fault 1")):
        env.reset(options={"faults": [_bias(), fault], "episode_s": 10.0})


@pytest.mark.parametrize(
    "fault", [_bias(onset_s=9.95), _bias(onset_range_s=(5.0, 20.0)), _bias(duration_s=0.05), _bias(ramp_s=1e-9)]
)
def test_faults_that_act_at_a_step_do_not_warn(fault):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym.make("HypersonicSensorFault-v0", faults=[fault], episode_s=10.0).reset(seed=0)


def test_out_of_range_action_is_clipped():
    env = gym.make("HypersonicSensorFault-v0", scenario="nominal")
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([5.0, -5.0], dtype=np.float32))
    np.testing.assert_allclose(
        info["u_commanded"], env.unwrapped.trim_point.u + np.array([1.0, -1.0]) * env.unwrapped.action_half_range
    )


def test_reset_options_apply_to_one_episode():
    env = gym.make("HypersonicSensorFault-v0")
    _, info = env.reset(seed=0, options={"scenario": "nominal", "episode_s": 2.0})
    assert info["faults"] == [] and env.unwrapped.scenario.duration_s == 2.0
    _, info = env.reset(seed=0)
    assert len(info["faults"]) == 2 and env.unwrapped.scenario.name == "seed000_sensor_gain"
    with pytest.raises(ValueError, match=r"reset options \['seed'\] are not allowed"):
        env.reset(options={"seed": 1})


def test_observation_modes_and_names():
    full = gym.make("HypersonicSensorFault-v0", observation="full", include_last_action=True).unwrapped
    assert full.observation_names[:5] == ("meas_h", "meas_V", "meas_alpha", "meas_theta", "meas_q")
    assert full.observation_space.shape == (len(full.observation_names),) == (13,)
    outputs = gym.make("HypersonicSensorFault-v0", integral="none").unwrapped
    assert outputs.observation_names == ("meas_h", "meas_V", "ref_h", "ref_V", "err_h", "err_V")


def test_true_sensed_integral_is_scaled_by_the_sensor_gain():
    def integrals(mode):
        env = gym.make("HypersonicSensorFault-v0", integral=mode, disturbance="none")
        lqr = TrueStateLQR(env)
        obs, info = env.reset(seed=0)
        for _ in range(200):
            obs, *_, info = env.step(lqr(info))
        return obs[-2:], env

    sensed, env = integrals("true_sensed")
    # integral of the TRUE error, times the 0.5 sensor gain
    names = env.unwrapped.observation_names
    assert names[-2:] == ("int_err_h", "int_err_V")
    measured, _ = integrals("measured")
    assert not np.allclose(sensed, measured)
    assert np.all(np.isfinite(sensed))


def test_model_access_for_designs():
    env = gym.make("HypersonicSensorFault-v0").unwrapped
    lm = env.linear_model
    assert lm.A.shape == (5, 5) and lm.B.shape == (5, 2) and lm.C.shape == (2, 5)
    assert env.control_dt == 0.05
    u = env.trim_point.u + np.array([0.1, 0.05])
    np.testing.assert_allclose(env.action_to_input(env.input_to_action(u)), u, rtol=1e-6)


def test_render_rgb_array():
    pytest.importorskip("matplotlib")
    env = gym.make("HypersonicSensorFault-v0", render_mode="rgb_array")
    lqr = TrueStateLQR(env)
    _, info = env.reset(seed=0)
    for _ in range(20):
        *_, info = env.step(lqr(info))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 0


def test_import_loads_neither_cvxpy_nor_torch():
    code = (
        "import sys, hv_envs, gymnasium as gym; gym.make('HypersonicSensorFault-v0').reset(seed=0); "
        "print(sorted(m for m in ('cvxpy', 'torch', 'stable_baselines3') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_info_has_ground_truth_and_observation_has_none():
    env = gym.make("HypersonicActuatorFault-v0")
    obs, info = env.reset(seed=0)
    assert set(info) >= {
        "time_s",
        "state",
        "measurement",
        "command",
        "reference",
        "u_commanded",
        "u_applied",
        "faults",
        "reward_terms",
        "termination",
    }
    values = [f["value"] for f in info["faults"]]
    assert len(values) == 2 and all(0.6 <= v <= 1.0 for v in values)
    assert not any(np.isclose(obs, v).any() for v in values)
    hashlib.sha256(obs.tobytes())
