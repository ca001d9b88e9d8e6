"""The batched vector env against the single env; Gymnasium and SB3 checks."""

import gymnasium as gym
import numpy as np
import pytest

import hv_envs  # noqa: F401
from tests.utils import ALL_ENV_IDS, TrueStateLQR

CASES = [
    ("HypersonicSensorFault-v0", "seed000_sensor_gain"),
    ("HypersonicSensorFault-v0", "sensor_frozen_h"),
    ("HypersonicActuatorFault-v0", "seed001_actuator_gain"),
    ("HypersonicActuatorFault-v0", "actuator_gain_hard"),
    ("FlexibleHypersonicSensorFault-v0", "seed001_sensor_gain"),
    ("FlexibleHypersonicActuatorFault-v0", "actuator_limit_Phi_medium"),
]


def assert_vector_equals_singles(env_id, scenario, seed, n=3, **kwargs):
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", scenario=scenario, **kwargs)
    singles = [gym.make(env_id, scenario=scenario, **kwargs) for _ in range(n)]
    lqr = TrueStateLQR(singles[0])
    obs, _ = venv.reset(seed=seed)
    results = [env.reset(seed=seed + i) for i, env in enumerate(singles)]
    np.testing.assert_allclose(obs, np.array([r[0] for r in results]), rtol=0, atol=1e-12)
    infos = [r[1] for r in results]
    for _ in range(200):
        actions = np.array([lqr(info) for info in infos])
        obs, reward, terminated, truncated, vinfo = venv.step(actions)
        steps = [env.step(a) for env, a in zip(singles, actions, strict=True)]
        infos = [s[4] for s in steps]
        np.testing.assert_allclose(obs, np.array([s[0] for s in steps]), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(reward, np.array([s[1] for s in steps]), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(vinfo["state"], np.array([i["state"] for i in infos]), rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(terminated, [s[2] for s in steps])
        if terminated.any():
            assert list(vinfo["termination"]) == [i["termination"] for i in infos]
            break


@pytest.mark.parametrize(("env_id", "scenario"), CASES)
@pytest.mark.parametrize("seed", [0, 5])
def test_vector_env_equals_single_envs_over_200_steps(env_id, scenario, seed):
    assert_vector_equals_singles(env_id, scenario, seed)


@pytest.mark.parametrize(
    "kwargs",
    [{"observation": "full", "include_last_action": True}, {"integral": "true_sensed"}, {"integral": "none"}],
)
def test_vector_env_equals_single_envs_for_every_observation_layout(kwargs):
    assert_vector_equals_singles("HypersonicSensorFault-v0", "seed000_sensor_gain", 2, **kwargs)


def test_vector_env_reports_departures_like_the_single_env():
    # full down elevator departs within seconds: reason, penalty and kept observation must match
    venv = gym.make_vec("HypersonicActuatorFault-v0", num_envs=2, vectorization_mode="vector_entry_point")
    singles = [gym.make("HypersonicActuatorFault-v0") for _ in range(2)]
    venv.reset(seed=1)
    for i, env in enumerate(singles):
        env.reset(seed=1 + i)
    actions = np.array([[0.0, 1.0], [0.0, -1.0]], dtype=np.float32)
    for _ in range(400):
        obs, reward, terminated, _, vinfo = venv.step(actions)
        steps = [env.step(a) for env, a in zip(singles, actions, strict=True)]
        np.testing.assert_allclose(reward, [s[1] for s in steps], rtol=1e-12)
        np.testing.assert_allclose(obs, [s[0] for s in steps], rtol=1e-12, atol=1e-12)
        if terminated.all():
            break
    assert terminated.all()
    assert list(vinfo["termination"]) == [s[4]["termination"] for s in steps]
    assert all(s[4]["termination"] == "alpha_out_of_envelope" for s in steps)


def test_vector_env_threads_give_the_same_trajectories():
    import numba

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("one CPU: nothing to compare")
    runs = []
    for threads in (1, 2):
        venv = gym.make_vec(
            "FlexibleHypersonicSensorFault-v0", num_envs=8, vectorization_mode="vector_entry_point", num_threads=threads
        )
        venv.reset(seed=4)
        for _ in range(50):
            obs, *_, info = venv.step(np.full((8, 2), 0.1, dtype=np.float32))
        runs.append((obs, info["state"]))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])


def test_vector_env_autoresets_on_the_next_step():
    venv = gym.make_vec(
        "HypersonicSensorFault-v0",
        num_envs=2,
        vectorization_mode="vector_entry_point",
        scenario="nominal",
        episode_s=0.1,
    )
    venv.reset(seed=0)
    zeros = np.zeros((2, 2), dtype=np.float32)
    venv.step(zeros)
    _, _, _, truncated, _ = venv.step(zeros)
    assert truncated.all()
    obs, reward, terminated, truncated, info = venv.step(zeros)
    assert not truncated.any() and np.all(reward == 0.0) and np.all(info["time_s"] == 0.0)


@pytest.mark.parametrize("env_id", ALL_ENV_IDS)
def test_gymnasium_vector_checks(env_id):
    from gymnasium.utils.env_checker import check_env

    venv = gym.make_vec(env_id, num_envs=4, vectorization_mode="vector_entry_point")
    obs, _ = venv.reset(seed=0)
    assert venv.observation_space.contains(obs)
    actions = venv.action_space.sample()
    obs, reward, terminated, truncated, _ = venv.step(actions)
    assert venv.observation_space.contains(obs) and reward.shape == (4,) and terminated.dtype == bool
    check_env(gym.make(env_id).unwrapped, skip_render_check=True)  # the sub-env itself


def test_sb3_vec_env_adapter_checks():
    from stable_baselines3.common.vec_env import VecEnv
    from stable_baselines3.common.vec_env.base_vec_env import VecEnvWrapper  # noqa: F401

    from train.vec_env import make_sb3_vec_env

    venv = make_sb3_vec_env("HypersonicSensorFault-v0", 4, scenario="nominal", episode_s=0.2)
    assert isinstance(venv, VecEnv)
    venv.seed(3)
    obs = venv.reset()
    assert obs.shape == (4, *venv.observation_space.shape)
    for _ in range(5):
        venv.step_async(np.zeros((4, 2), dtype=np.float32))
        obs, rewards, dones, infos = venv.step_wait()
        if dones.any():
            assert all("terminal_observation" in infos[i] for i in np.flatnonzero(dones))
            assert infos[int(np.flatnonzero(dones)[0])]["TimeLimit.truncated"]
            break
    assert dones.all()
    assert venv.get_attr("control_dt") == [0.05] * 4
    from stable_baselines3 import PPO

    PPO("MlpPolicy", venv, n_steps=16, batch_size=32, n_epochs=1, device="cpu").learn(64)


def test_bad_vector_arguments():
    with pytest.raises(ValueError, match="num_envs"):
        gym.make_vec("HypersonicSensorFault-v0", num_envs=0, vectorization_mode="vector_entry_point")
    with pytest.raises(ValueError, match="num_threads must be an integer in"):
        gym.make_vec("HypersonicSensorFault-v0", num_envs=2, vectorization_mode="vector_entry_point", num_threads=0)
    venv = gym.make_vec("HypersonicSensorFault-v0", num_envs=2, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="finite array"):
        venv.step(np.full((2, 2), np.nan, dtype=np.float32))
