"""Revalidation: a run moved to the current validation set selects as trained on it; its best flies as scored."""

import csv
import json

import gymnasium as gym
import pytest

import hv_envs
from hv_envs.faults import SCENARIOS
from train.agents import validation
from train.agents.revalidate import on_current_set, revalidate, schedule
from train.agents.sb3 import TrainArgs, train
from train.leaderboard.registry import ZooAgent

ENV = "HypersonicSensorFault-v0"


def _header(path):
    with path.open(newline="") as handle:
        return next(csv.reader(handle))


def test_the_schedule_is_every_validation_interval_and_the_last_checkpoint(tmp_path):
    (tmp_path / "checkpoints").mkdir()
    for steps in (20, 40, 60, 80, 100, 110):
        (tmp_path / "checkpoints" / f"model_{steps}_steps.zip").touch()
    expected = ["model_40_steps.zip", "model_80_steps.zip", "model_110_steps.zip"]
    assert [p.name for p in schedule(tmp_path, 40)] == expected
    with pytest.raises(ValueError, match="eval_freq=0"):
        schedule(tmp_path, 0)
    with pytest.raises(ValueError, match="has no checkpoints"):
        schedule(tmp_path / "empty", 40)


def test_every_validation_set_is_as_long_as_its_ids_design_scenarios():
    """A policy that departs after minutes (seed 000's 500 s design scenario) must be able to lose on validation."""
    for target, names in validation.VALIDATION_SETS.items():
        design = max(SCENARIOS[e.scenario].duration_s for e in hv_envs.ENV_IDS.values() if e.target == target)
        assert max(SCENARIOS[n].duration_s for n in names) >= 0.9 * design, target


@pytest.mark.parametrize("backend", ["torch", "jax"])
def test_a_revalidated_run_selects_on_the_current_set_and_its_best_flies_as_scored(tmp_path, monkeypatch, backend):
    import train.agents.sb3 as sb3_module

    if backend == "jax":
        pytest.importorskip("sbx")
    original = sb3_module.load_hyperparams
    monkeypatch.setattr(
        sb3_module,
        "load_hyperparams",
        lambda args: {**original(args), "learning_starts": 64, "n_envs": 1, "buffer_size": 2000, "batch_size": 32},
    )
    current = validation.VALIDATION_SETS["sensor"]
    monkeypatch.setitem(validation.VALIDATION_SETS, "sensor", current[:2])  # the set the run was trained on
    args = TrainArgs(
        "td3", ENV, 384, 0, out=str(tmp_path / "run"), eval_freq=128, checkpoint_freq=128, progress_bar=False,
        backend=backend, dead_reckoning=True,
    )  # fmt: skip
    run = train(args)
    assert on_current_set(run, ENV)
    trained_on = _header(run / "validation.csv")

    monkeypatch.setitem(validation.VALIDATION_SETS, "sensor", current)
    assert not on_current_set(run, ENV)
    selected = revalidate(run)
    assert _header(run / "validation_previous.csv") == trained_on and (run / "best_previous" / "model.zip").is_file()
    assert {c for c in _header(run / "validation.csv") if c.startswith("score/")} == {f"score/{s}" for s in current}
    with (run / "validation.csv").open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [int(r["timesteps"]) for r in rows] == [128, 256, 384]
    assert selected["score"] == min(float(r["score"]) for r in rows) and selected["rule"] == "lowest validation score"
    assert json.loads((run / "best" / "config.json").read_text())["args"]["out"] == str(run)

    # what ships from best/ (the zoo's loader, through its law) scores what the selection recorded
    env = gym.make(ENV, **json.loads((run / "config.json").read_text())["env_kwargs"])
    agent = ZooAgent(run / "best" / "model.zip", "td3", env=env)
    flown = validation.validation_score(ENV, agent.run.env_kwargs, lambda o, s: agent.predict(o, episode_start=s)[0])
    assert flown["score"] == pytest.approx(selected["score"], rel=1e-6)

    assert revalidate(run) is None  # already on the current set
    monkeypatch.setitem(validation.VALIDATION_SETS, "sensor", current[:3])
    with pytest.raises(ValueError, match="already has validation_previous.csv: it was revalidated once"):
        revalidate(run)


def test_a_directory_without_a_run_config_is_refused(tmp_path):
    with pytest.raises(ValueError, match="has no config.json"):
        revalidate(tmp_path)
