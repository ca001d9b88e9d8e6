"""The evaluation runner and the leaderboard on tiny suites."""

import json

import gymnasium as gym
import numpy as np
import pytest

import hv_envs  # noqa: F401
from train.eval.runner import Job, evaluate, run_job
from train.leaderboard import main as leaderboard
from train.leaderboard.registry import build_policy, policy_spec

STABLE_KEYS = ("wall_s", "git_revision")


def strip(records):
    """Records without run-dependent fields, as JSON text (so that NaN compares equal to NaN)."""
    return json.dumps([{k: v for k, v in r.items() if k not in STABLE_KEYS} for r in records], sort_keys=True)


def test_runner_with_a_classical_policy_is_reproducible():
    jobs = [Job("lqr_integral", "HypersonicSensorFault-v0", "nominal", s, {"observation": "full"}) for s in (0, 1)]
    first = evaluate(jobs, executor="serial")
    second = evaluate(jobs, executor="local", workers=2)
    assert strip(first) == strip(second)
    r = next(r for r in first if r["seed"] == 0)
    assert r["policy"] == "lqr_integral" and r["scenario"] == "nominal" and r["family"] == "nominal"
    assert not r["departed"] and 0 < r["nmae_h"] < 1 and r["package_version"] == hv_envs.__version__
    assert r["steps"] == 2000


@pytest.fixture(scope="module")
def tiny_sb3_zip(tmp_path_factory):
    from stable_baselines3 import PPO

    env = gym.make("HypersonicSensorFault-v0", scenario="nominal", episode_s=2.0)
    model = PPO("MlpPolicy", env, n_steps=32, batch_size=32, n_epochs=1, seed=0, device="cpu")
    model.learn(64)
    path = tmp_path_factory.mktemp("agent") / "model.zip"
    model.save(path)
    return path


def test_runner_with_a_tiny_sb3_model(tiny_sb3_zip):
    assert policy_spec(str(tiny_sb3_zip)).kind == "rl"
    record = run_job(Job(str(tiny_sb3_zip), "HypersonicSensorFault-v0", "nominal", 0, {"episode_s": 5.0}))
    assert record["steps"] >= 1 and "score" in record
    again = run_job(Job(str(tiny_sb3_zip), "HypersonicSensorFault-v0", "nominal", 0, {"episode_s": 5.0}))
    assert strip([record]) == strip([again])


def test_ray_executor_matches_local():
    pytest.importorskip("ray", reason="Ray is an optional extra (pip install 'hv-ftc-bench[ray]'); not installed")
    jobs = [Job("lqr_integral", "HypersonicSensorFault-v0", "nominal", 0, {"observation": "full", "episode_s": 5.0})]
    assert strip(evaluate(jobs, executor="ray")) == strip(evaluate(jobs, executor="serial"))


def test_bad_policy_and_scenario_names():
    with pytest.raises(ValueError, match="no such SB3 model file"):
        policy_spec("/nonexistent/agent.zip")
    with pytest.raises(ValueError, match="is unknown"):
        policy_spec("not_a_policy")
    with pytest.raises(ValueError, match="cannot import"):
        policy_spec("no_such_module:factory")
    with pytest.raises(ValueError, match="scenario='no_such_scenario'"):
        run_job(Job("lqr_integral", "HypersonicSensorFault-v0", "no_such_scenario", 0, {"observation": "full"}))
    with pytest.raises(ValueError, match="executor='mpi'"):
        evaluate([], executor="mpi")


def user_factory(env):
    """A user's policy: hold trim."""

    class Hold:
        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            return np.zeros(2, dtype=np.float32), None

    return Hold()


def test_user_policy_by_module_path():
    name = "tests.train.eval.test_runner:user_factory"
    assert build_policy(name, gym.make("HypersonicSensorFault-v0")).predict(None)[0].shape == (2,)
    record = run_job(Job(name, "HypersonicSensorFault-v0", "nominal", 0, {"episode_s": 5.0}))
    assert record["policy"] == name


def test_leaderboard_interrupt_and_resume(tmp_path, monkeypatch):
    kwargs = dict(
        suite_name="smoke",
        policies=["lqr_integral", "observer_nominal"],
        executor="serial",
        out_dir=tmp_path / "out",
        markdown=tmp_path / "LEADERBOARD.md",
        progress=False,
        state_dir=tmp_path / "state",
    )
    partial = leaderboard.run(max_jobs=2, **kwargs)
    assert len(partial) == 2 and not (tmp_path / "LEADERBOARD.md").exists()
    store = tmp_path / "state" / "episodes.jsonl"
    first_lines = store.read_text().splitlines()
    ran = []
    original = leaderboard.evaluate

    def counting(jobs, **kw):
        jobs = list(jobs)
        ran.extend(jobs)
        return original(jobs, **kw)

    monkeypatch.setattr(leaderboard, "evaluate", counting)
    records = leaderboard.run(**kwargs)
    assert len(records) == 4 and len(ran) == 2  # only the remaining episodes ran
    assert store.read_text().splitlines()[:2] == first_lines
    text = (tmp_path / "LEADERBOARD.md").read_text()
    assert "| rank | policy |" in text and "`lqr_integral`" in text
    assert (tmp_path / "out" / "episodes.csv").is_file()
    data = json.loads((tmp_path / "out" / "episodes.json").read_text())
    assert {d["policy"] for d in data} == {"lqr_integral", "observer_nominal"}
    assert list((tmp_path / "out").glob("tracking_*.png"))
    # a second full run changes no metric
    again = leaderboard.run(**{**kwargs, "state_dir": tmp_path / "state2"})
    assert strip(again) == strip(records)
