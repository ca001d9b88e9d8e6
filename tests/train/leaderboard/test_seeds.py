"""Cross-seed selection and statistics, and the campaign's job table."""

import json
from pathlib import Path

import numpy as np
import pytest

from train.agents.campaign import JOBS, SEEDS, SHORT
from train.leaderboard.seeds import iqm, iqm_ci, shipped_run


def test_iqm_trims_a_quarter_each_side_and_its_ci_brackets_it():
    assert iqm([1.0, 2.0, 3.0, 100.0, 4.0, 5.0, 6.0, 7.0]) == pytest.approx(np.mean([3.0, 4.0, 5.0, 6.0]))
    assert iqm([1.0, 2.0, 6.0]) == pytest.approx(3.0)  # fewer than 4 values: nothing is trimmed
    lo, hi = iqm_ci([0.1, 0.2, 0.3, 0.4, 0.5])
    assert lo <= iqm([0.1, 0.2, 0.3, 0.4, 0.5]) <= hi and lo < hi
    assert iqm_ci([0.1, 0.2, 0.3]) == iqm_ci([0.1, 0.2, 0.3])  # fixed resampling seed


def test_the_shipped_seed_is_the_lowest_validation_score(tmp_path):
    runs = []
    for seed, score in ((0, 0.3), (1, 0.1), (2, 0.2)):
        run = tmp_path / f"s{seed}"
        (run / "best").mkdir(parents=True)
        (run / "best" / "selection.json").write_text(json.dumps({"score": score, "timesteps": 100}))
        runs.append(run)
    assert shipped_run(runs) == runs[1]
    with pytest.raises(ValueError, match="no best/selection.json"):
        shipped_run([tmp_path / "missing"])


def test_saved_test_records_are_reused_only_for_the_same_selected_policies(tmp_path, monkeypatch):
    import hashlib

    import train.leaderboard.seeds as seeds

    flown = []
    monkeypatch.setattr(seeds, "evaluate_runs", lambda runs, workers: flown.append(1) or {"flight": len(flown)})
    monkeypatch.setattr(seeds, "policy_content_hash", lambda p: hashlib.sha256(Path(p).read_bytes()).hexdigest())
    run = tmp_path / "s0"
    (run / "best").mkdir(parents=True)
    (run / "best" / "policy.npz").write_bytes(b"first")
    saved = tmp_path / "agent_test_records.json"
    assert seeds._saved_or_evaluated([run], saved, 1) == {"flight": 1}
    assert seeds._saved_or_evaluated([run], saved, 1) == {"flight": 1}  # the same policy: reused
    (run / "best" / "policy.npz").write_bytes(b"retrained")
    assert seeds._saved_or_evaluated([run], saved, 1) == {"flight": 2} and len(flown) == 2


def test_campaign_trains_three_seeds_of_each_shipped_recipe_on_every_id():
    names = {j.name for j in JOBS}
    repeated = [j for j in JOBS if [k.name for k in JOBS].count(j.name) > 1]  # listed again to a longer length
    assert [j.name for j in repeated] == ["ablation_v2_sac_torch_rigid_actuator_s0"] * 2
    assert repeated[0].timesteps < repeated[1].timesteps and len(names) == len(JOBS) - 1
    for short in SHORT.values():
        for kind in ("ppo", "ars_residual", "ars_linear"):
            assert {f"{kind}_{short}_s{s}" for s in SEEDS} <= names
        assert {f"sac_{short}_s0", f"td3_{short}_s0"} <= names
        if "sensor" in short:
            assert {f"ars_residual_dr_{short}_s{s}" for s in SEEDS} <= names
            assert {f"recurrent_residual_{short}_s{s}" for s in SEEDS} <= names
            dr = [j for j in JOBS if j.name in {f"ars_linear_dr_{short}_s{s}" for s in SEEDS}]
            assert len(dr) == len(SEEDS) and all("--innovations" in j.extra for j in dr)
    residuals = [
        j for j in JOBS if "residual" in j.name or j.name.startswith(("ars_servo_", "ars_ftc_", "ablation_ars_ftc_"))
    ]
    assert all(j.residual == (j in residuals or (j.algo == "ars" and "--base" not in j.extra)) for j in JOBS)
    for short in SHORT.values():
        servo = [j for j in JOBS if j.name in {f"ars_servo_{'dr_' * ('sensor' in short)}{short}_s{s}" for s in SEEDS}]
        assert len(servo) == len(SEEDS) and all(("--innovations" in j.extra) == ("sensor" in short) for j in servo)
        ftc = [j for j in JOBS if j.name in {f"ars_ftc_{short}_s{s}" for s in SEEDS}]
        assert len(ftc) == len(SEEDS) and all(j.extra[:2] == ("--base", "active_ftc") for j in ftc)
    assert all("--base" in j.extra and "none" in j.extra for j in JOBS if j.name.startswith("ars_linear"))
    residual = {j.name: j.extra for j in JOBS if j.name.startswith("ars_residual_") and "_dr_" not in j.name}
    assert all(
        extra == (("--episode-s", "100") if "rigid_actuator" in name else ()) for name, extra in residual.items()
    )


def _fake_run(tmp_path, seed, score):
    run = tmp_path / f"ppo_s{seed}"
    (run / "best").mkdir(parents=True)
    (run / "best" / "selection.json").write_text(json.dumps({"score": score, "timesteps": 100 * seed}))
    config = {"args": {"env": "HypersonicActuatorFault-v0", "algo": "ppo", "seed": seed},
              "env_kwargs": {"observation": "full"}}  # fmt: skip
    (run / "config.json").write_text(json.dumps(config))
    return run


def _records(scale):
    rows = []
    for scenario, family in (
        ("nominal", "nominal"),
        ("seed001_actuator_gain", "design"),
        ("actuator_gain_easy", "held_out"),
    ):
        for seed in range(3):
            rows.append({"scenario": scenario, "seed": seed, "family": family, "score": scale * (1 + seed),
                         "departed": False})  # fmt: skip
    return rows


def test_report_compares_every_seed_and_their_iqm_with_lqr_integral_and_the_best_classical_on_the_same_jobs(tmp_path):
    from train.leaderboard.seeds import report

    runs = [_fake_run(tmp_path, s, v) for s, v in ((0, 0.5), (1, 0.2), (2, 0.9))]
    records = {str(r): _records(k) for r, k in zip(runs, (1.0, 2.0, 4.0), strict=True)}
    records["lqr_integral"] = _records(1.0)
    records["fuzzy_nominal"] = _records(0.5)  # a better classical policy of the same track, on the same jobs
    records["lqg_servo"] = _records(0.1)  # better still, but in another track (outputs): not the agent's comparison
    out = report(runs, records)
    assert out["shipped"] == str(runs[1]) and out["best_classical"]["name"] == "fuzzy_nominal"
    assert out["ratio_shipped_best"]["nominal"] == pytest.approx(4.0)
    assert out["ratio_iqm_best"]["score"] == pytest.approx(2 * np.mean([1.0, 2.0, 4.0]))
    assert out["ratio_shipped"]["nominal"] == pytest.approx(2.0)
    assert out["iqm"]["design_scenario"] == pytest.approx(np.mean([2.0, 4.0, 8.0]))
    assert out["ratio_iqm"]["score"] == pytest.approx(np.mean([1.0, 2.0, 4.0]))
    assert np.isnan(out["ratio_iqm"]["held_out_covered"])  # actuator_gain_easy scales the whole input: not trained


def test_coverage_is_the_training_faults_own_kind_reference_point_and_sizes(monkeypatch):
    from hv_envs.faults import SCENARIOS, FaultSpec
    from train.leaderboard import seeds

    rigid_actuator, rigid_sensor = "HypersonicActuatorFault-v0", "HypersonicSensorFault-v0"
    assert seeds._covered("seed001_actuator_gain", rigid_actuator)  # the training's own faults
    assert seeds._covered("seed000_sensor_gain", rigid_sensor) and seeds._covered("seed001_sensor_gain", rigid_sensor)
    assert not seeds._covered("nominal", rigid_actuator)  # no fault: nothing to cover
    assert not seeds._covered("seed001_actuator_gain", rigid_sensor)  # another target's training
    # the held-out gain tiers scale the whole input (about zero); training scales its deviation from trim
    assert SCENARIOS["actuator_gain_hard"].faults[0].about == "zero"
    assert not any(seeds._covered(s, rigid_actuator) for s in ("actuator_gain_easy", "midflight_actuator_loss"))
    trim = FaultSpec("actuator", "all", "gain", bounds=(0.7, 0.74))
    assert seeds._within(trim, FaultSpec("actuator", "all", "gain", bounds=(0.6, 1.0)))
    assert not seeds._within(trim, FaultSpec("actuator", "all", "gain", bounds=(0.72, 1.0)))  # sizes outside
    assert not seeds._within(FaultSpec("actuator", "all", "gain", bounds=(0.7, 0.74), onset_s=5.0),
                             FaultSpec("actuator", "all", "gain", bounds=(0.6, 1.0)))  # fmt: skip
    assert not any(seeds._covered(s, e) for s, sc in SCENARIOS.items() if sc.family == "held_out" for e in SHORT)


def test_validation_sets_hold_validation_scenarios_only():
    from hv_envs.faults import SCENARIOS
    from train.agents.validation import VALIDATION_SEEDS, VALIDATION_SETS

    for names in VALIDATION_SETS.values():
        assert names and all(SCENARIOS[n].family == "validation" for n in names)
    assert not set(VALIDATION_SEEDS) & {0, 1, 2}  # the leaderboard's seeds


def test_campaign_runs_get_one_numba_and_one_openmp_thread_unless_the_user_set_them(tmp_path, monkeypatch):
    import subprocess

    from train.agents import campaign

    seen = []
    monkeypatch.setattr(subprocess, "call", lambda cmd, stdout, stderr, env: seen.append(env) or 0)
    monkeypatch.delenv("NUMBA_NUM_THREADS", raising=False)
    monkeypatch.setenv("OMP_NUM_THREADS", "2")
    name, code, _ = campaign._run_one(JOBS[0], tmp_path)
    assert (name, code) == (JOBS[0].name, 0)
    assert seen[0]["NUMBA_NUM_THREADS"] == "1" and seen[0]["OMP_NUM_THREADS"] == "2"


def test_recount_coverage_clears_what_no_training_covers_and_refuses_what_needs_the_records(tmp_path, monkeypatch):
    import shutil

    from train import ZOO_DIR
    from train.leaderboard import seeds

    shutil.copytree(ZOO_DIR / "td3_rigid_actuator", tmp_path / "agent")
    card_path = tmp_path / "agent" / "card.json"
    card = json.loads(card_path.read_text())
    for seed in card["summary"]["seeds"].values():
        seed["held_out_covered"] = 1.0  # as the cards counted the gain tiers before
    card_path.write_text(json.dumps(card))
    spec = seeds.policy_spec("zoo/td3_rigid_actuator")
    monkeypatch.setattr(seeds, "ZOO_DIR", tmp_path)
    monkeypatch.setattr(seeds, "policy_spec", lambda name: spec)
    seeds.recount_coverage("agent")
    recounted = json.loads(card_path.read_text())["summary"]["seeds"].values()
    assert all(np.isnan(s["held_out_covered"]) and s["nominal"] > 0 for s in recounted)
    monkeypatch.setattr(seeds, "_covered", lambda scenario, env_id: scenario == "actuator_gain_easy")
    with pytest.raises(ValueError, match=r"\['actuator_gain_easy'\] are covered; re-ship"):
        seeds.recount_coverage("agent")


def test_a_card_names_the_library_that_trained_its_agent(tmp_path, monkeypatch):
    from train.leaderboard import seeds

    monkeypatch.setattr(seeds, "ZOO_DIR", tmp_path)
    for name, backend in (("by_sbx", "jax"), ("by_sb3", "torch")):
        (tmp_path / name).mkdir()
        (tmp_path / name / "config.json").write_text(json.dumps({"backend": backend}))
    assert "sbx" in seeds._algorithm_source("by_sbx", {"algo": "td3"})
    assert seeds._algorithm_source("by_sb3", {"algo": "sac"}) == "sac (stable-baselines3)"
    assert seeds._algorithm_source("by_sb3", {"algo": "ars"}).startswith("Augmented Random Search")


def test_a_card_states_the_training_episode_length_by_its_trainers_rule(tmp_path, monkeypatch):
    from train.leaderboard import seeds

    monkeypatch.setattr(seeds, "ZOO_DIR", tmp_path)
    wrapper = "train.agents.training_env.TrainingDistribution"
    old_path = "train.training_env.TrainingDistribution"  # how the early runs' configs spell it
    configs = {
        "ars_flexible_default": ("ars", "FlexibleHypersonicActuatorFault-v0", {"args": {"episode_s": None}}),
        "ars_rigid_set": ("ars", "HypersonicActuatorFault-v0", {"args": {"episode_s": 100.0}}),
        "ars_rigid_default": ("ars", "HypersonicActuatorFault-v0", {"args": {}}),  # before the setting existed
        "td3": (
            "td3",
            "HypersonicSensorFault-v0",
            {"hyperparams": {"env_wrapper": [{wrapper: {"target": "sensor", "episode_s": 100.0}}]}},
        ),
        "ppo_default": (
            "ppo",
            "HypersonicSensorFault-v0",
            {"hyperparams": {"env_wrapper": [{old_path: {"target": "sensor"}}]}},
        ),
        "no_wrapper": ("sac", "HypersonicSensorFault-v0", {"hyperparams": {}}),
    }
    for name, (_, _, config) in configs.items():
        (tmp_path / name).mkdir()
        (tmp_path / name / "config.json").write_text(json.dumps(config))
    stated = {n: seeds._training_episodes(n, {"algo": a, "env_id": e}) for n, (a, e, _) in configs.items()}
    assert stated == {
        "ars_flexible_default": "; training episodes of 100 s",
        "ars_rigid_set": "; training episodes of 100 s",
        "ars_rigid_default": "; training episodes of 60 s",
        "td3": "; training episodes of 100 s",
        "ppo_default": "; training episodes of 60 s",
        "no_wrapper": "",
    }
