"""Every shipped zoo agent loads, flies its env and carries its card (chosen on validation, several seeds)."""

import json

import numpy as np
import pytest

from tests.train.conftest import AGENT_KWARGS, ENV_ID
from train import ZOO_DIR
from train.eval.runner import Episode, fly, single_env
from train.leaderboard.registry import build_policy

ZOO_AGENTS = sorted(p.name for p in ZOO_DIR.iterdir() if (p / "card.json").is_file())


def test_the_zoo_has_a_pure_rl_and_a_residual_agent_on_every_id():
    import hv_envs

    cards = [json.loads((ZOO_DIR / name / "card.json").read_text()) for name in ZOO_AGENTS]
    assert {c["env_id"] for c in cards if not c.get("residual")} == set(hv_envs.ENV_IDS)
    assert {c["env_id"] for c in cards if c.get("residual")} == set(hv_envs.ENV_IDS)


@pytest.mark.parametrize("name", ZOO_AGENTS)
def test_zoo_agent_reproduces_its_cards_nominal_score_and_has_its_card(name):
    card = json.loads((ZOO_DIR / name / "card.json").read_text())
    kwargs = dict(card["env_kwargs"])
    policy = build_policy(f"zoo/{name}", single_env(card["env_id"], kwargs))
    (record,) = fly(policy, card["env_id"], kwargs, [Episode("nominal", 0)])
    # the flexible vehicle's propagator and the LQR designs go through LAPACK/BLAS, whose last bits
    # differ between CPUs: a card computed on another machine agrees to 7e-5 (measured), not to 1e-6;
    # the cards of the torch agents were flown with torch's actor, the leaderboard flies its numpy
    # twin (train.agents.inference): float32 rounding, fed back through a closed loop, moves a score by 5e-6
    expected = card["summary"]["seeds"][card["summary"]["shipped"]]["nominal"]
    torch_actor = card["algo"] != "ars"
    rel = 1e-3 if "Flexible" in card["env_id"] else (1e-4 if torch_actor else 1e-6)
    assert record["score"] == pytest.approx(expected, rel=rel)
    readme = (ZOO_DIR / name / "README.md").read_text()
    assert "checkpoint rule: each seed: lowest validation score" in readme and "IQM over seeds" in readme
    assert len(card["seeds"]) >= 3 and card["selection"].startswith("each seed: lowest validation score")
    assert (ZOO_DIR / name / "learning_curve.png").stat().st_size > 1000
    assert card["timesteps"] >= 0 and card["wall_time_s"] > 0


def test_zoo_add_takes_an_rl_zoo3_run(rl_zoo_run, tmp_path, monkeypatch):
    import gymnasium as gym

    import train.leaderboard.registry
    import train.leaderboard.zoo
    from train.leaderboard.registry import build_policy, policy_spec

    monkeypatch.setattr(train.leaderboard.zoo, "ZOO_DIR", tmp_path / "zoo")
    monkeypatch.setattr(train.leaderboard.registry, "ZOO_DIR", tmp_path / "zoo")
    target = train.leaderboard.zoo.add(rl_zoo_run[0], "ppo_from_rl_zoo", card=False)
    card = json.loads((target / "card.json").read_text())
    assert (card["algo"], card["env_id"], card["env_kwargs"], card["timesteps"]) == ("ppo", ENV_ID, AGENT_KWARGS, 64)
    stats = json.loads((target / "obs_normalization.json").read_text())
    np.testing.assert_allclose(stats["mean"], rl_zoo_run[1].obs_rms.mean)
    assert (target / "learning_curve.png").stat().st_size > 0
    spec = policy_spec("zoo/ppo_from_rl_zoo")
    assert spec.env_kwargs == AGENT_KWARGS and spec.env_ids == (ENV_ID,)
    agent = build_policy("zoo/ppo_from_rl_zoo", gym.make(ENV_ID, **AGENT_KWARGS))
    assert agent.predict(gym.make(ENV_ID, **AGENT_KWARGS).reset(seed=0)[0])[0].shape == (2,)
    with pytest.raises(ValueError, match="neither a train.agents.sb3 run"):
        train.leaderboard.zoo.add(tmp_path, "nothing", card=False)
