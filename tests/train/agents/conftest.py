"""Fixtures shared by the training tests."""

import pytest


@pytest.fixture
def tiny_ppo(monkeypatch):
    """PPO's recipe cut to 64-step rollouts of 2 envs, one epoch: a run of a few hundred steps trains."""
    import train.agents.sb3 as sb3_module

    original = sb3_module.load_hyperparams
    monkeypatch.setattr(
        sb3_module,
        "load_hyperparams",
        lambda args: {**original(args), "n_steps": 64, "batch_size": 64, "n_epochs": 1, "n_envs": 2},
    )
