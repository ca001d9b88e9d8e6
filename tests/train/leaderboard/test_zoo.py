"""Every shipped zoo agent loads, flies its env and carries its card (chosen on validation, several seeds)."""

import json

import pytest

from train.eval.runner import Job, evaluate
from train.leaderboard.registry import ZOO_DIR

ZOO_AGENTS = sorted(p.name for p in ZOO_DIR.iterdir() if (p / "card.json").is_file())


def test_the_zoo_has_a_pure_rl_and_a_residual_agent_on_every_id():
    import hv_envs

    cards = [json.loads((ZOO_DIR / name / "card.json").read_text()) for name in ZOO_AGENTS]
    assert {c["env_id"] for c in cards if not c.get("residual")} == set(hv_envs.ENV_IDS)
    assert {c["env_id"] for c in cards if c.get("residual")} == set(hv_envs.ENV_IDS)


@pytest.mark.parametrize("name", ZOO_AGENTS)
def test_zoo_agent_reproduces_its_cards_nominal_score_and_has_its_card(name):
    card = json.loads((ZOO_DIR / name / "card.json").read_text())
    (record,) = evaluate(
        [Job(f"zoo/{name}", card["env_id"], "nominal", 0, dict(card["env_kwargs"]))], executor="serial"
    )
    # the flexible vehicle's propagator and the LQR designs go through LAPACK/BLAS, whose last bits
    # differ between CPUs: a card computed on another machine agrees to 7e-5 (measured), not to 1e-6
    expected = card["summary"]["seeds"][card["summary"]["shipped"]]["nominal"]
    assert record["score"] == pytest.approx(expected, rel=1e-6 if "Flexible" not in card["env_id"] else 1e-3)
    readme = (ZOO_DIR / name / "README.md").read_text()
    assert "checkpoint rule: each seed: lowest validation score" in readme and "IQM over seeds" in readme
    assert len(card["seeds"]) >= 3 and card["selection"].startswith("each seed: lowest validation score")
    assert (ZOO_DIR / name / "learning_curve.png").stat().st_size > 1000
    assert card["timesteps"] >= 0 and card["wall_time_s"] > 0
