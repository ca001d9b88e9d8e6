"""Every shipped zoo agent loads, flies its env and carries its card."""

import json

import pytest

from train.evaluate import Job, evaluate
from train.policies import ZOO_DIR

ZOO_AGENTS = sorted(p.name for p in ZOO_DIR.iterdir() if (p / "model.zip").is_file())


def test_the_zoo_has_ppo_and_sac_on_every_id():
    import hv_envs

    cards = [json.loads((ZOO_DIR / name / "card.json").read_text()) for name in ZOO_AGENTS]
    for algo in ("ppo", "sac"):
        assert {c["env_id"] for c in cards if c["algo"] == algo} == set(hv_envs.ENV_IDS), algo


@pytest.mark.parametrize("name", ZOO_AGENTS)
def test_zoo_agent_flies_the_nominal_scenario_and_has_its_card(name):
    card = json.loads((ZOO_DIR / name / "card.json").read_text())
    (record,) = evaluate(
        [Job(f"zoo/{name}", card["env_id"], "nominal", 0, dict(card["env_kwargs"]))], executor="serial"
    )
    assert not record["departed"], record["termination"]
    readme = (ZOO_DIR / name / "README.md").read_text()
    assert "Nominal scenario, 10 seeds: departures 0/10" in readme
    assert (ZOO_DIR / name / "learning_curve.png").stat().st_size > 1000
    assert card["timesteps"] > 0 and card["wall_time_s"] > 0
