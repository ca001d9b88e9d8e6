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
    ("HypersonicSensorFault-v0", "sensor_noise_h_medium"),
    ("FlexibleHypersonicSensorFault-v0", "combined_medium"),
    ("FlexibleHypersonicActuatorFault-v0", "actuator_limit_Phi_medium"),
    ("FlexibleHypersonicActuatorFault-v0", "actuator_rate_elevator"),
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
    [
        {"observation": "full", "include_last_action": True},
        {"integral": "true_sensed"},
        {"integral": "none"},
        {"reference_acceleration": True},
        {"observation": "full", "reference_rate": True, "reference_acceleration": True, "output_rates": True},
    ],
)
def test_vector_env_equals_single_envs_for_every_observation_layout(kwargs):
    assert_vector_equals_singles("HypersonicSensorFault-v0", "seed000_sensor_gain", 2, **kwargs)


def test_vector_env_reports_departures_like_the_single_env():
    # full up / down elevator departs within seconds: reason, penalty and kept observation must match
    venv = gym.make_vec("HypersonicActuatorFault-v0", num_envs=2, vectorization_mode="vector_entry_point")
    singles = [gym.make("HypersonicActuatorFault-v0") for _ in range(2)]
    venv.reset(seed=1)
    for i, env in enumerate(singles):
        env.reset(seed=1 + i)
    actions = np.array([[0.0, 1.0], [0.0, -1.0]], dtype=np.float32)
    ended = [None, None]
    for _ in range(400):
        obs, reward, terminated, _, vinfo = venv.step(actions)
        for i, env in enumerate(singles):
            if ended[i] is not None:
                continue
            s_obs, s_reward, s_term, _, s_info = env.step(actions[i])
            assert reward[i] == s_reward
            np.testing.assert_array_equal(obs[i], s_obs)
            assert terminated[i] == s_term and vinfo["termination"][i] == s_info["termination"]
            if s_term:
                ended[i] = s_info["termination"]
        if all(e is not None for e in ended):
            break
    assert ended == ["alpha_out_of_envelope", "alpha_out_of_envelope"]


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

    from train.agents.vec_env import make_sb3_vec_env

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
    core = venv.unwrapped.core
    before = core.x.copy(), core.floats.copy(), core.ints.copy()
    with pytest.raises(ValueError, match="finite array"):
        venv.step(np.array([[0.1, 0.1], [0.1, np.inf]], dtype=np.float32))
    for kept, now in zip(before, (core.x, core.floats, core.ints), strict=True):  # checked before any row moved
        np.testing.assert_array_equal(kept, now)


def test_vector_step_leaves_numbas_thread_count_as_it_was():
    import numba

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("one CPU: one thread count")
    venv = gym.make_vec("HypersonicSensorFault-v0", num_envs=4, vectorization_mode="vector_entry_point", num_threads=1)
    venv.reset(seed=0)
    previous = numba.get_num_threads()
    numba.set_num_threads(2)
    try:
        venv.step(np.zeros((4, 2), dtype=np.float32))  # runs on 1 thread, then restores the caller's count
        assert numba.get_num_threads() == 2
    finally:
        numba.set_num_threads(previous)


#: One of every fault kind (sensor and actuator), with onsets, ramps, clearing, noise and a random walk.
EVERY_KIND = [
    {"target": "sensor", "channel": "h", "kind": "gain", "bounds": [0.5, 0.9], "variation": "random_walk",
     "walk_std": 0.3},
    {"target": "sensor", "channel": "V", "kind": "bias", "magnitude": 5.0, "onset_s": 0.5, "ramp_s": 0.5},
    {"target": "sensor", "channel": "alpha", "kind": "drift", "magnitude": 1e-3, "onset_s": 0.3},
    {"target": "sensor", "channel": "q", "kind": "frozen", "onset_s": 0.4, "duration_s": 0.5},
    {"target": "sensor", "channel": "all", "kind": "noise", "magnitude": 1e-4},
    {"target": "actuator", "channel": "Phi", "kind": "gain", "bounds": [0.6, 1.0]},
    {"target": "actuator", "channel": "delta_e", "kind": "bias", "magnitude": 0.002, "onset_s": 0.2},
    {"target": "actuator", "channel": "delta_e", "kind": "limit", "magnitude": 0.3, "onset_s": 0.6},
    {"target": "actuator", "channel": "Phi", "kind": "stuck", "onset_s": 1.0, "duration_s": 0.3},
    {"target": "actuator", "channel": "delta_e", "kind": "stuck_offset", "bounds": [-0.01, 0.01],
     "onset_range_s": [0.8, 1.2]},
    {"target": "actuator", "channel": "Phi", "kind": "rate_limit", "magnitude": 0.05, "onset_range_s": [0.1, 0.4]},
]  # fmt: skip


def _fly_side_by_side(env_id, n, seed, steps, row_options, **kwargs):
    """Step a vector env and n single envs (seeded seed + i) through autoresets; assert equality."""
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    singles = [gym.make(env_id, **kwargs) for _ in range(n)]
    lqr = TrueStateLQR(singles[0])
    obs, vinfo = venv.reset(seed=seed, options={"rows": row_options})
    infos = []
    for i, env in enumerate(singles):
        s_obs, s_info = env.reset(seed=seed + i, options=row_options[i])
        np.testing.assert_array_equal(obs[i], s_obs)
        infos.append(s_info)
    done = [False] * n
    resets = 0
    for _ in range(steps):
        actions = np.array([lqr(info, 0.02) for info in infos])
        obs, reward, terminated, truncated, vinfo = venv.step(actions)
        for i, env in enumerate(singles):
            if done[i]:  # next-step autoreset: the vector row resets now, without a seed
                s_obs, s_info = env.reset()
                s_reward, s_term, s_trunc = 0.0, False, False
                resets += 1
            else:
                s_obs, s_reward, s_term, s_trunc, s_info = env.step(actions[i])
            np.testing.assert_array_equal(obs[i], s_obs)
            assert reward[i] == s_reward and terminated[i] == s_term and truncated[i] == s_trunc
            np.testing.assert_array_equal(vinfo["state"][i], s_info["state"])
            np.testing.assert_array_equal(vinfo["measurement"][i], s_info["measurement"])
            np.testing.assert_array_equal(vinfo["u_applied"][i], s_info["u_applied"])
            np.testing.assert_array_equal(vinfo["reference_acceleration"][i], s_info["reference_acceleration"])
            assert vinfo["termination"][i] == s_info["termination"]
            for j, fault in enumerate(s_info["faults"]):
                assert vinfo["faults"]["kind"][i, j] == fault["kind"]
                assert vinfo["faults"]["active"][i, j] == fault["active"]
                np.testing.assert_array_equal(vinfo["faults"]["value"][i, j], fault["value"])
            for key, value in s_info["reward_terms"].items():
                assert vinfo["reward_terms"][key][i] == value
            infos[i] = s_info
            done[i] = s_term or s_trunc
    return resets


@pytest.mark.filterwarnings("ignore:.*it never fires:UserWarning")  # the short rows end before the late onsets
@pytest.mark.parametrize("env_id", ["HypersonicSensorFault-v0", "FlexibleHypersonicActuatorFault-v0"])
def test_every_fault_kind_equals_single_envs_through_autoresets_of_other_rows(env_id):
    # rows of different lengths reset at different steps; noise and random walks must not shift
    rows = [
        {"faults": EVERY_KIND, "episode_s": 1.5},
        {"faults": EVERY_KIND, "episode_s": 0.45},
        {"faults": EVERY_KIND[:4], "episode_s": 0.8},
        None,
    ]
    kwargs = {"scenario": "sensor_frozen_h", "episode_s": 0.7, "observation": "full", "include_last_action": True}
    resets = _fly_side_by_side(env_id, 4, 11, 60, rows, **kwargs)
    assert resets >= 6


def test_sensor_noise_stream_is_independent_of_other_rows_resets():
    noise = [{"target": "sensor", "channel": "h", "kind": "noise", "magnitude": 30.0}]
    rows = [{"faults": noise, "episode_s": 2.0}, {"faults": noise, "episode_s": 0.1}, None]
    resets = _fly_side_by_side("HypersonicSensorFault-v0", 3, 0, 50, rows, scenario="nominal", episode_s=0.15)
    assert resets >= 10


@pytest.mark.parametrize("kwargs", [{"integral": "true_sensed"}, {"plant": "linear"}, {"integral": "none"}])
def test_vector_env_equals_single_envs_for_the_other_modes(kwargs):
    rows = [None, {"scenario": "seed001_sensor_gain", "episode_s": 0.5}, {"faults": EVERY_KIND[:2]}]
    _fly_side_by_side("HypersonicSensorFault-v0", 3, 5, 40, rows, **kwargs)


def test_episode_sampler_runs_the_training_distribution_batched():
    from train.agents.training_env import TrainingSampler

    sampler = TrainingSampler("sensor", episode_s=0.4)
    rows = [None] * 3
    resets = _fly_side_by_side("HypersonicSensorFault-v0", 3, 2, 40, rows, episode_sampler=sampler)
    assert resets >= 6


def test_per_row_reset_options_and_their_errors():
    venv = gym.make_vec("HypersonicSensorFault-v0", num_envs=2, vectorization_mode="vector_entry_point")
    _, info = venv.reset(seed=0, options={"rows": [{"scenario": "nominal"}, None]})
    assert list(info["faults"]["kind"][0]) == ["", ""] and list(info["faults"]["kind"][1]) == ["gain", "gain"]
    assert info["_faults"].all() and info["_state"].all()
    with pytest.raises(ValueError, match="list of 2"):
        venv.reset(options={"rows": [None]})
    with pytest.raises(ValueError, match=r"options\['rows'\]\[1\]"):
        venv.reset(options={"rows": [None, {"bogus": 1}]})
    with pytest.raises(ValueError, match="not allowed"):
        venv.reset(options={"scenario": "nominal", "bogus": 1})
    with pytest.raises(ValueError, match="seed must be"):
        venv.reset(seed=[1, 2, 3])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"reward_weights": {"h": float("nan")}}, "reward_weights.h"),
        ({"envelope": {"alpha_deg": (15, -10)}}, "envelope.alpha_deg"),
        ({"include_last_action": "no"}, "include_last_action"),
        ({"integrator": "euler"}, "integrator='euler'"),
        ({"control_period": 0.1}, "unknown keyword arguments"),
    ],
)
def test_vector_env_validates_like_the_single_env(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make_vec("HypersonicSensorFault-v0", num_envs=2, vectorization_mode="vector_entry_point", **kwargs)


def test_vector_infos_never_change_under_the_caller():
    # arrays are fresh copies, or read-only ones that a reset replaces rather than rewrites
    venv = gym.make_vec("HypersonicSensorFault-v0", num_envs=2, vectorization_mode="vector_entry_point")
    _, first = venv.reset(seed=0)
    kept = {key: first[key].copy() for key in ("state", "reference")}
    onsets, mask = first["faults"]["onset_s"], first["_state"]
    kept_onsets = onsets.copy()
    for _ in range(3):
        venv.step(np.full((2, 2), 0.3, dtype=np.float32))
    venv.reset(seed=7)
    for key, value in kept.items():
        np.testing.assert_array_equal(first[key], value)
    np.testing.assert_array_equal(onsets, kept_onsets)
    for shared in (onsets, mask, first["faults"]["kind"], first["termination"]):
        with pytest.raises(ValueError, match="read-only"):
            shared[0] = shared[1]


def test_termination_strings_are_read_only_and_name_each_departure():
    venv = gym.make_vec("HypersonicSensorFault-v0", num_envs=3, vectorization_mode="vector_entry_point",
                        scenario="nominal")  # fmt: skip
    _, info = venv.reset(seed=0)
    quiet = info["termination"]
    actions = np.zeros((3, 2), dtype=np.float32)
    actions[1] = (1.0, -1.0)  # full throttle, elevator hard over: vehicle 1 departs
    for _ in range(400):
        _, _, terminated, _, info = venv.step(actions)
        if terminated.any():
            break
    assert terminated.tolist() == [False, True, False]
    assert info["termination"][0] is None and isinstance(info["termination"][1], str)
    assert all(t is None for t in quiet)  # the shared all-None array was never written
    with pytest.raises(ValueError, match="read-only"):
        info["termination"][0] = "x"


def _vector(n=4, **kwargs):
    return gym.make_vec("HypersonicSensorFault-v0", num_envs=n, vectorization_mode="vector_entry_point", **kwargs)


def _row_state(venv):
    core = venv.unwrapped.core
    return core.x.copy(), core.floats.copy(), core.ints.copy(), core.obs.copy()


def _assert_unchanged(kept, venv):
    for before, now in zip(kept, _row_state(venv), strict=True):
        np.testing.assert_array_equal(before, now)


def test_reset_rows_takes_a_boolean_mask_or_distinct_integer_indices():
    from hv_envs.core.kernel import RowInt

    venv = _vector(scenario="nominal")
    venv.reset(seed=0)
    for _ in range(3):
        venv.step(np.zeros((4, 2), dtype=np.float32))
    steps = venv.unwrapped.core.ints[:, RowInt.STEPS]
    obs = venv.unwrapped.reset_rows(np.array([False, False, False, True]))  # the mask's rows, not rows 0 and 1
    assert steps.tolist() == [3, 3, 3, 0]
    np.testing.assert_array_equal(obs, venv.unwrapped.core.obs)
    venv.unwrapped.reset_rows(np.array([2, 0], dtype=np.uint8))
    assert steps.tolist() == [0, 3, 0, 0]


@pytest.mark.parametrize("rows", [[], np.zeros(0, dtype=np.int64), ()])
def test_reset_rows_without_rows_resets_nothing(rows):
    venv = _vector()
    venv.reset(seed=0)
    venv.step(np.zeros((4, 2), dtype=np.float32))
    kept = _row_state(venv)
    np.testing.assert_array_equal(venv.unwrapped.reset_rows(rows), kept[3])
    _assert_unchanged(kept, venv)


@pytest.mark.parametrize("rows", [[5], [-1], [0.5], [1.0], [1, 1], [True, False], [[0]], ["0"], 2, None])
def test_reset_rows_refuses_anything_else(rows):
    venv = _vector()
    venv.reset(seed=0)
    kept = _row_state(venv)
    with pytest.raises(ValueError, match=r"rows must be distinct integer indices in \[0, 3\] or a boolean mask of"):
        venv.unwrapped.reset_rows(rows)
    _assert_unchanged(kept, venv)


def test_step_and_reset_rows_before_reset_raise_reset_needed():
    venv = _vector()
    with pytest.raises(gym.error.ResetNeeded, match="before calling reset"):
        venv.step(np.zeros((4, 2), dtype=np.float32))
    with pytest.raises(gym.error.ResetNeeded, match="before calling reset"):
        venv.unwrapped.reset_rows([0])


def test_a_closed_vector_env_refuses_to_step_or_reset():
    venv = _vector()
    venv.reset(seed=0)
    venv.close()
    assert venv.unwrapped.closed
    calls = (lambda: venv.step(np.zeros((4, 2))), lambda: venv.reset(seed=0), lambda: venv.unwrapped.reset_rows([0]))
    for call in calls:
        with pytest.raises(gym.error.ClosedEnvironmentError, match="after a call to `close\\(\\)`"):
            call()
    venv.close()  # closing twice is allowed (Gymnasium's VectorEnv.close)


def test_the_actions_of_resetting_rows_are_not_checked_and_the_message_names_the_first_bad_live_row():
    venv = _vector(2, scenario="nominal")
    venv.reset(seed=0, options={"rows": [{"episode_s": 0.1}, None]})
    zeros = np.zeros((2, 2), dtype=np.float32)
    venv.step(zeros)
    *_, truncated, _ = venv.step(zeros)
    assert truncated.tolist() == [True, False]
    _, reward, _, _, info = venv.step(np.array([[np.nan, np.inf], [0.0, 0.0]]))  # row 0 resets: its action is unused
    assert info["time_s"][0] == 0.0 and info["time_s"][1] > 0.1 and reward[0] == 0.0
    kept = _row_state(venv)
    with pytest.raises(ValueError, match=r"finite array of shape \(2, 2\) of real numbers, got .*nan.* in row 1"):
        venv.step(np.array([[0.0, 0.0], [0.0, np.nan]]))
    _assert_unchanged(kept, venv)


@pytest.mark.parametrize(
    "actions", [np.full((2, 2), "0.1"), np.full((2, 2), 0.1 + 0.0j), [[0.1, None], [0.0, 0.0]], [[0.1], [0.0, 0.0]]]
)
def test_vector_actions_must_be_real_numbers(actions):
    venv = _vector(2)
    venv.reset(seed=0)
    kept = _row_state(venv)
    with pytest.raises(ValueError, match=r"actions must be a finite array of shape \(2, 2\) of real numbers"):
        venv.step(actions)
    _assert_unchanged(kept, venv)
    venv.step([[0, 1], [0.5, np.float32(-0.5)]])  # any real array-like of the shape


def test_thread_and_env_counts_may_be_numpy_integers_not_bools():
    venv = _vector(np.int64(3), num_threads=np.int64(1))
    assert venv.unwrapped.num_envs == 3 and type(venv.unwrapped.num_threads) is int
    with pytest.raises(ValueError, match="num_threads must be an integer in .*, got True"):
        _vector(3, num_threads=True)
    with pytest.raises(ValueError, match="num_envs must be a positive integer, got "):
        _vector(np.True_)


class _FailingSampler:
    """Draws valid options until its ``fail_at``-th call, which returns an unknown scenario."""

    def __init__(self):
        self.calls, self.fail_at = 0, None

    def __call__(self, rng):
        self.calls += 1
        return {"scenario": "bogus" if self.calls == self.fail_at else "seed001_sensor_gain", "episode_s": 1.0}


@pytest.mark.parametrize("failure", ["options", "sampler"])
def test_a_failed_reset_changes_nothing_generators_included(failure):
    # the twin does not try the failed reset: both must then fly the same unseeded episodes
    samplers = [_FailingSampler(), _FailingSampler()] if failure == "sampler" else [None, None]
    venv, twin = (_vector(3, scenario="seed001_sensor_gain", episode_sampler=s) for s in samplers)
    for env in (venv, twin):
        env.reset(seed=0)
        env.step(np.zeros((3, 2), dtype=np.float32))
    kept = _row_state(venv)
    if failure == "sampler":
        samplers[0].fail_at = samplers[0].calls + 3  # rows 0 and 1 draw their options, row 2's fail
        with pytest.raises(ValueError, match="scenario='bogus'"):
            venv.reset()
        samplers[0].calls, samplers[0].fail_at = samplers[0].calls - 3, None
    else:
        with pytest.raises(ValueError, match="scenario='bogus'"):
            venv.reset(seed=5, options={"rows": [None, None, {"scenario": "bogus"}]})
    _assert_unchanged(kept, venv)
    for env in (venv, twin):
        env.step(np.zeros((3, 2), dtype=np.float32))
    obs, info = venv.reset()
    twin_obs, twin_info = twin.reset()
    np.testing.assert_array_equal(obs, twin_obs)
    np.testing.assert_array_equal(info["faults"]["value"], twin_info["faults"]["value"])
