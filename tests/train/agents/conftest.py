"""Fixtures shared by the training tests: the recipes cut to runs of a few hundred steps."""

import pytest


def _cut_recipe(monkeypatch, **overrides):
    import train.agents.sb3 as sb3_module

    original = sb3_module.load_hyperparams
    monkeypatch.setattr(sb3_module, "load_hyperparams", lambda args: {**original(args), **overrides})


@pytest.fixture
def tiny_ppo(monkeypatch):
    """PPO with 64-step rollouts of 2 envs and one epoch."""
    _cut_recipe(monkeypatch, n_steps=64, batch_size=64, n_epochs=1, n_envs=2)


@pytest.fixture
def tiny_off_policy(monkeypatch):
    """SAC, TD3 or CrossQ learning from step 64, one env, a 2000-transition buffer, batches of 32."""
    _cut_recipe(monkeypatch, learning_starts=64, n_envs=1, buffer_size=2000, batch_size=32)
