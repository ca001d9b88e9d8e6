"""The recurrent residual distilled from the dead-reckoning innovation (train.agents.distill)."""

import json

import gymnasium as gym
import numpy as np
import pytest
import yaml

import hv_envs  # noqa: F401
from train.agents.distill import DistillArgs, distill
from train.agents.residual import ResidualAgent, ResidualLaw
from train.agents.sb3 import HYPERPARAMS_DIR, default_env_kwargs
from train.agents.validation import validation_score
from train.leaderboard.registry import ZooAgent

ID = "HypersonicSensorFault-v0"


class _Zero:
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros((np.asarray(obs).shape[0], 4), dtype=np.float32), None


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    table = yaml.safe_load((HYPERPARAMS_DIR / "distill.yml").read_text())
    hp = table[ID]
    hp.update(n_envs=2)
    hp["distill"].update(rollout_steps=120, epochs=2, chunk=50)
    root = tmp_path_factory.mktemp("distill")
    (root / "tiny.yml").write_text(yaml.safe_dump({ID: hp}))
    return distill(DistillArgs(ID, seed=0, iterations=1, out=str(root / "run"), config=str(root / "tiny.yml")))


def test_the_first_validation_row_is_lqr_integral_and_the_best_is_kept(tiny_run):
    rows = (tiny_run / "validation.csv").read_text().splitlines()
    header = rows[0].split(",")
    scores = [float(r.split(",")[header.index("score")]) for r in rows[1:]]
    assert len(scores) == 2  # before any fit, then after the one iteration
    kwargs = default_env_kwargs(ID)
    base = ResidualAgent(_Zero(), ResidualLaw(gym.make(ID, **kwargs)), lambda o: o)
    expected = validation_score(ID, kwargs, lambda obs, starts: base.predict(obs, episode_start=starts)[0])
    assert scores[0] == pytest.approx(expected["score"], rel=1e-6)
    selection = json.loads((tiny_run / "best" / "selection.json").read_text())
    assert selection["score"] == min(scores)
    config = json.loads((tiny_run / "config.json").read_text())
    assert config["args"]["algo"] == "recurrent_ppo" and config["num_timesteps"] == 2 * 120 and config["finished"]
    assert config["residual"] == {"ref_bound": 1.0, "input_bound": 0.2, "innovation_steps": False}  # the file's


def test_the_distilled_agent_flies_through_the_zoo_loader_and_carries_its_lstm_state(tiny_run):
    env = gym.make(ID, **json.loads((tiny_run / "config.json").read_text())["env_kwargs"])
    agent = ZooAgent(tiny_run / "model.zip", env=env)
    obs, _ = env.reset(seed=0)
    start = True
    for _ in range(40):  # a climb: the measured rates move the LSTM
        action, _ = agent.predict(obs, episode_start=np.array([start]))
        assert action.shape == (2,) and np.all(np.abs(action) <= 1.0)
        obs, _, terminated, _, _ = env.step(action)
        start = False
        assert not terminated
    memory = agent._law_agent._memory
    assert memory is not None and np.abs(memory[0]).max() > 0.0
    agent.predict(obs, episode_start=np.array([True]))
    fresh = ZooAgent(tiny_run / "model.zip", env=env)
    fresh.predict(obs, episode_start=np.array([True]))
    np.testing.assert_array_equal(agent._law_agent._memory[0], fresh._law_agent._memory[0])  # a start resets it


def test_distill_refuses_an_actuator_id():
    with pytest.raises(ValueError, match="the sensor-fault ids"):
        distill(DistillArgs("HypersonicActuatorFault-v0"))


def test_inference_error_compares_the_agent_shift_with_the_innovation(tiny_run):
    from train.agents.distill import inference_error

    result = inference_error(tiny_run / "model.zip", ("nominal", "seed000_sensor_gain"), seeds=(0,))
    keys = {f"{n}_{c}" for n in ("innovation", "shift", "error") for c in ("h_ft", "V_ftps")}
    assert set(result) == {"nominal", "seed000_sensor_gain"} and all(set(r) == keys for r in result.values())
    assert all(np.isfinite(v) for r in result.values() for v in r.values())
    # the design fault halves the measured h change: hundreds of ft of innovation, nominal a few
    assert result["seed000_sensor_gain"]["innovation_h_ft"] > 100.0 > 10 * result["nominal"]["innovation_h_ft"]


def test_a_finished_run_is_refused_and_an_interrupted_one_set_aside(tmp_path):
    from train.agents.distill import _set_aside_unfinished

    run = tmp_path / "run"
    (run / "best").mkdir(parents=True)
    (run / "validation.csv").write_text("timesteps,score\n0,1.0\n")
    (run / "config.json").write_text(json.dumps({"finished": False, "stopped_in_iteration": 3}))
    _set_aside_unfinished(run)
    assert sorted(p.name for p in (run / "interrupted").iterdir()) == ["best", "config.json", "validation.csv"]
    assert not (run / "validation.csv").exists()
    (run / "config.json").write_text(json.dumps({"finished": True}))
    with pytest.raises(ValueError, match="holds a finished run"):
        _set_aside_unfinished(run)


def test_the_episode_length_sets_the_training_distribution_and_one_episode_per_rollout():
    from train.agents.distill import _set_episode_length, _settings

    hp = _settings(DistillArgs(ID))
    _set_episode_length(hp, 200.0, 0.05)
    assert hp["env_wrapper"][0]["train.agents.training_env.TrainingDistribution"]["episode_s"] == 200.0
    assert hp["distill"]["rollout_steps"] == 4000
    with pytest.raises(ValueError, match="episode_s=0.01"):
        _set_episode_length(hp, 0.01, 0.05)
