"""Residual agent on lqr_integral, validation-set checkpoint selection, RecurrentPPO."""

import json

import gymnasium as gym
import numpy as np
import pytest

import hv_envs  # noqa: F401
from baselines.lqr import LQRIntegralPolicy
from train.agents.residual import ResidualAgent, ResidualLaw
from train.agents.sb3 import HYPERPARAMS_DIR, TrainArgs, default_env_kwargs, train
from train.agents.validation import VALIDATION_SETS, validation_score
from train.leaderboard.registry import ZooAgent

ID = "HypersonicActuatorFault-v0"
KWARGS = default_env_kwargs(ID)  # what the training runs observe (train/hyperparams/env_kwargs.yml)


class _Zero:
    """A model whose every action is zero (what a zeroed last layer gives deterministically)."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros((np.asarray(obs).shape[0], 4), dtype=np.float32), None


def test_a_zero_residual_is_exactly_lqr_integral():
    env = gym.make(ID, **KWARGS)
    lqr, agent = LQRIntegralPolicy(env), ResidualAgent(_Zero(), ResidualLaw(env), lambda o: o)
    obs, _ = env.reset(seed=0)
    start = True
    for _ in range(300):
        a_lqr, _ = lqr.predict(obs, episode_start=np.array([start]))
        a_res, _ = agent.predict(obs, episode_start=np.array([start]))
        np.testing.assert_allclose(a_res, a_lqr, atol=1e-6)
        start = False
        obs, _, terminated, truncated, _ = env.step(a_lqr)
        assert not (terminated or truncated)


def _settled_h_error_ft(env, law) -> float:
    """The measured h error, ft, after 200 s of a constant 0.1 shift of the law's integrator input."""
    law.reset(1)
    obs, _ = env.reset(seed=0)
    for _ in range(int(200 / env.unwrapped.control_dt)):
        obs, _, terminated, _, _ = env.step(law.act(obs[None], np.array([[0.1, 0.0, 0.0, 0.0]]))[0])
        assert not terminated
    return float(obs[env.unwrapped.observation_names.index("err_h")] * 1000.0)


def test_the_residual_moves_the_point_the_loop_settles_at():
    # a constant shift of the integrator's input: the measured h error settles at ref_bound * a_ref
    env = gym.make(ID, scenario="nominal", **KWARGS)
    law = ResidualLaw(env, ref_bound=1.0, input_bound=0.0)
    assert _settled_h_error_ft(env, law) == pytest.approx(100.0, abs=5.0)


def test_bad_residual_bounds_raise():
    env = gym.make(ID, **KWARGS)
    with pytest.raises(ValueError, match="ref_bound must be a finite number >= 0"):
        ResidualLaw(env, ref_bound=-1.0)
    with pytest.raises(ValueError, match="action_mode='absolute'"):
        ResidualLaw(gym.make(ID, action_mode="incremental", observation="full"))


def test_validation_score_of_lqr_integral_is_finite_and_covers_the_set():
    env = gym.make(ID, **KWARGS)
    agent = ResidualAgent(_Zero(), ResidualLaw(env), lambda o: o)
    result = validation_score(ID, KWARGS, lambda obs, starts: agent.predict(obs, episode_start=starts)[0], (1000,))
    assert set(result) == {"score", "departures", *(f"score/{s}" for s in VALIDATION_SETS["actuator"])}
    assert 0.0 < result["score"] < 1.0 and result["departures"] == 0.0


def _tiny(monkeypatch, **extra):
    import train.agents.sb3 as sb3_module

    original = sb3_module.load_hyperparams

    def tiny(args):
        hp = original(args)
        hp.update({"n_steps": 64, "batch_size": 64, "n_epochs": 1, "n_envs": 2, **extra})
        return hp

    monkeypatch.setattr(sb3_module, "load_hyperparams", tiny)


def test_residual_training_starts_at_the_base_law_and_keeps_the_best_on_validation(tmp_path, monkeypatch):
    _tiny(monkeypatch)
    args = TrainArgs(
        algo="ppo", env=ID, timesteps=256, out=str(tmp_path / "run"), eval_freq=128, checkpoint_freq=128,
        progress_bar=False, residual=True,
    )  # fmt: skip
    out = train(args)
    rows = (out / "validation.csv").read_text().splitlines()
    assert rows[0].startswith("timesteps,") and len(rows) >= 3
    selection = json.loads((out / "best" / "selection.json").read_text())
    scores = [float(r.split(",")[rows[0].split(",").index("score")]) for r in rows[1:]]
    assert selection["score"] == min(scores) and selection["rule"] == "lowest validation score"
    # before any update the zero last layer makes the agent lqr_integral: the first row is its score
    env = gym.make(ID, **KWARGS)
    base = ResidualAgent(_Zero(), ResidualLaw(env), lambda o: o)
    expected = validation_score(ID, KWARGS, lambda obs, starts: base.predict(obs, episode_start=starts)[0])
    assert scores[0] == pytest.approx(expected["score"], rel=1e-6)
    agent = ZooAgent(out / "best" / "model.zip", env=env)
    obs, _ = env.reset(seed=0)
    action, _ = agent.predict(obs, episode_start=np.array([True]))
    assert action.shape == (2,) and np.all(np.abs(action) <= 1.0)


def test_recurrent_ppo_trains_and_flies_through_the_zoo_loader(tmp_path, monkeypatch):
    _tiny(monkeypatch, policy="MlpLstmPolicy")
    args = TrainArgs(
        algo="recurrent_ppo", env=ID, timesteps=128, out=str(tmp_path / "lstm"), eval_freq=0, checkpoint_freq=128,
        progress_bar=False, config=str(HYPERPARAMS_DIR / "ppo.yml"),
    )  # fmt: skip
    out = train(args)
    env = gym.make(ID, **json.loads((out / "config.json").read_text())["env_kwargs"])
    agent = ZooAgent(out / "model.zip", env=env)
    obs, _ = env.reset(seed=0)
    first, _ = agent.predict(obs, episode_start=np.array([True]))
    second, _ = agent.predict(obs, episode_start=np.array([False]))
    again, _ = agent.predict(obs, episode_start=np.array([True]))
    # what the model gives with its state carried by hand: the loader must carry it the same way
    model, norm = agent.model, agent.normalize(obs)
    expected_first, state = model.predict(norm, state=None, episode_start=np.array([True]), deterministic=True)
    expected_second, _ = model.predict(norm, state=state, episode_start=np.array([False]), deterministic=True)
    np.testing.assert_allclose(first, expected_first, atol=2e-6)  # the loader's numpy actor: float32 rounding
    np.testing.assert_allclose(second, expected_second, atol=2e-6)
    assert not np.array_equal(second, first)  # the carried state changes the action: the test can tell
    np.testing.assert_array_equal(again, first)  # and a start resets it


def test_the_innovation_is_the_gain_offset_of_the_altitude_and_a_zero_residual_is_lqr_dead_reckoning():
    from baselines.dead_reckoning import DeadReckoningLQR

    env_id = "HypersonicSensorFault-v0"
    env, twin = gym.make(env_id, **KWARGS), gym.make(env_id, **KWARGS)  # default: h, V gains 0.5
    law = ResidualLaw(env, innovations=True, dead_reckoning=True)
    law.reset(1)
    base, trim = DeadReckoningLQR(twin), env.unwrapped.trim_point.x
    obs, _ = env.reset(seed=0)
    twin_obs, _ = twin.reset(seed=0)
    for step in range(1200):
        innovation = law.observe(obs[None])[0, -2:]
        action = law.act(obs[None], np.zeros((1, 4)))[0]
        np.testing.assert_array_equal(action, base.predict(twin_obs, episode_start=np.array([step == 0]))[0])
        obs, _, terminated, _, info = env.step(action)
        twin_obs, *_ = twin.step(action)
        assert not terminated
    true_dh = (info["state"][0] - trim[0]) / 1000.0
    assert abs(true_dh) > 0.1 and innovation[0] == pytest.approx(-0.5 * true_dh, rel=0.05)  # (f - 1) dh
    assert law.n_obs == len(env.unwrapped.observation_names) + 4


def test_a_direct_law_with_innovations_observes_what_lqr_dead_reckoning_integrates_and_passes_the_action():
    from baselines.dead_reckoning import DeadReckoningLQR
    from train.agents.residual import DirectLaw

    env_id = "HypersonicSensorFault-v0"
    env = gym.make(env_id, **KWARGS)  # default: h, V gains 0.5
    law, plain = DirectLaw(env, innovations=True), DirectLaw(env)
    law.reset(1)
    pilot = DeadReckoningLQR(gym.make(env_id, **KWARGS))
    obs, _ = env.reset(seed=0)
    n = len(env.unwrapped.observation_names)
    for step in range(600):
        seen = law.observe(obs[None])[0]
        np.testing.assert_array_equal(seen[:n], obs)
        np.testing.assert_allclose(seen[n : n + 2] * 10.0, pilot.state["integral"][0] if step else 0.0, atol=1e-6)
        action = pilot.predict(obs, episode_start=np.array([step == 0]))[0]
        np.testing.assert_array_equal(law.act(obs[None], action[None])[0], plain.act(obs[None], action[None])[0])
        obs, _, terminated, _, _ = env.step(action)
        assert not terminated
    assert np.abs(seen[n : n + 4]).max() > 0.01 and law.n_obs == n + 4 and plain.n_obs == n


def test_the_innovation_steps_sum_to_the_innovation_and_leave_the_action_alone():
    env_id = "HypersonicSensorFault-v0"
    env = gym.make(env_id, **KWARGS)  # default: h, V gains 0.5
    law, plain = ResidualLaw(env, innovations=True, innovation_steps=True), ResidualLaw(env)
    law.reset(1)
    plain.reset(1)
    obs, _ = env.reset(seed=0)
    total = np.zeros(2)
    residual = np.array([[0.1, -0.1, 0.05, 0.0]])
    for _ in range(400):
        seen = law.observe(obs[None])[0]
        total += law.dt * seen[-4:-2]
        np.testing.assert_allclose(total, seen[-2:], atol=1e-9)  # the steps' sum is the innovation
        action = law.act(obs[None], residual)[0]
        np.testing.assert_array_equal(action, plain.act(obs[None], residual)[0])
        obs, _, terminated, _, _ = env.step(action)
        assert not terminated
    assert np.abs(total).max() > 0.01 and law.n_obs == len(env.unwrapped.observation_names) + 6


def test_a_validation_log_refuses_rows_of_other_columns(tmp_path):
    from train.agents.validation import append_row

    append_row(tmp_path / "v.csv", {"timesteps": 0, "score": 1.0})
    append_row(tmp_path / "v.csv", {"timesteps": 1, "score": 0.5})
    with pytest.raises(ValueError, match="start a new run directory"):
        append_row(tmp_path / "v.csv", {"timesteps": 2, "score/new": 0.1, "score": 0.4})
    assert len((tmp_path / "v.csv").read_text().splitlines()) == 3


@pytest.mark.parametrize("base", ["lqr_servo", "dead_reckoning_servo"])
def test_a_zero_residual_on_a_servo_law_flies_the_servo(base):
    from baselines.linear import reference_env_kwargs
    from train.agents.residual import ServoLaw
    from train.eval.runner import Episode, fly, single_env
    from train.leaderboard.registry import build_policy

    env_id, kwargs = "HypersonicSensorFault-v0", {**KWARGS, **reference_env_kwargs(2), "episode_s": 30.0}
    env = single_env(env_id, kwargs)
    law = ServoLaw(env, base)
    episodes = [Episode("seed000_sensor_gain_calm", 0), Episode("sensor_bias_h_medium", 1)]
    agent = fly(ResidualAgent(_Zero(), law, lambda o: o), env_id, kwargs, episodes)
    servo = fly(build_policy(base, env), env_id, kwargs, episodes)
    for a, s in zip(agent, servo, strict=True):
        assert a["score"] == pytest.approx(s["score"], rel=1e-9) and a["steps"] == s["steps"] == 600
    with pytest.raises(ValueError, match="base='lqr_integral' is not allowed"):
        ServoLaw(env, "lqr_integral")


def test_a_zero_residual_on_the_ftc_law_flies_active_ftc_and_the_residual_enters_its_loop():
    from baselines.linear import reference_env_kwargs
    from train.agents.residual import FTCLaw
    from train.eval.runner import Episode, fly, single_env
    from train.leaderboard.registry import build_policy

    for env_id, scenario in (("HypersonicActuatorFault-v0", "seed001_actuator_gain"),
                             ("HypersonicSensorFault-v0", "seed000_sensor_gain_calm")):  # fmt: skip
        kwargs = {**KWARGS, **reference_env_kwargs(2), "episode_s": 30.0}
        env = single_env(env_id, kwargs)
        episodes = [Episode("nominal", 0), Episode(scenario, 1)]
        agent = fly(ResidualAgent(_Zero(), FTCLaw(env), lambda o: o), env_id, kwargs, episodes)
        ftc = fly(build_policy("active_ftc", env), env_id, kwargs, episodes)
        for a, f in zip(agent, ftc, strict=True):
            assert a["score"] == f["score"] and a["steps"] == f["steps"] == 600
    law = FTCLaw(env, ref_bound=0.5, input_bound=0.2)
    obs, _ = env.reset(seed=0)
    law.reset(1)
    assert law.observe(obs[None]).shape == (1, law.n_obs)
    base = FTCLaw(env)
    base.reset(1)
    pushed = law.act(obs[None], np.array([[0.0, 0.0, 1.0, 0.0]]))
    held = base.act(obs[None], np.zeros((1, 4)))
    np.testing.assert_allclose(pushed - held, [[0.2, 0.0]], atol=1e-6)  # the input residual reaches the command
    with pytest.raises(ValueError, match="input_bound must be a finite number >= 0"):
        FTCLaw(env, input_bound=-1.0)


def test_the_ftc_law_shift_moves_the_point_the_ftc_settles_at():
    from baselines.linear import reference_env_kwargs
    from train.agents.residual import FTCLaw

    env = gym.make(ID, scenario="nominal", **{**KWARGS, **reference_env_kwargs(2)})
    law = FTCLaw(env, ref_bound=1.0, input_bound=0.0)
    assert _settled_h_error_ft(env, law) == pytest.approx(100.0, abs=5.0)
