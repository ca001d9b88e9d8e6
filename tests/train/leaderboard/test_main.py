"""Suites, information tracks, content-keyed records and the summary statistics of the leaderboard."""

import shutil

import numpy as np
import pytest

from hv_envs.faults import SCENARIOS
from train.eval import runner as evaluate
from train.eval.runner import Job
from train.leaderboard import main as leaderboard
from train.leaderboard.registry import BUILTIN, TRACKS, PolicySpec, policy_content_hash, policy_spec, zoo_specs


def test_every_policy_is_in_exactly_one_track_read_from_what_it_observes():
    for name in list(BUILTIN) + list(zoo_specs()):
        spec = policy_spec(name)
        assert spec.track in TRACKS
        assert spec.track == spec.env_kwargs.get("observation", "outputs")
    assert {n for n in BUILTIN if BUILTIN[n].track == "outputs"} == {
        "observer_ftc",
        "observer_ftc_ff",
        "observer_ftc_weighted",
        "observer_nominal",
    }
    with pytest.raises(ValueError, match="contradicts"):
        PolicySpec("x", "x", {"observation": "full"}, track="outputs")
    with pytest.raises(ValueError, match="not a track"):
        PolicySpec("x", "x", {"observation": "camera"})


def test_deterministic_scenarios_fly_once_and_tracks_skip_what_they_cannot_see():
    suite = leaderboard.SUITES["default"]
    jobs = leaderboard.build_jobs(suite, ["lqr_integral", "observer_nominal"])
    seeds = {}
    for j in jobs:
        if j.env_id.startswith("Hypersonic"):  # the rigid vehicle
            seeds.setdefault((j.policy, j.scenario), []).append(j.seed)
    assert seeds[("lqr_integral", "nominal")] == [0] and seeds[("lqr_integral", "seed000_sensor_gain")] == [0]
    assert seeds[("lqr_integral", "seed001_sensor_gain")] == [0, 1, 2]
    assert seeds[("lqr_integral", "sensor_noise_alpha_q_medium")] == [0, 1, 2]
    assert ("observer_nominal", "sensor_noise_alpha_q_medium") not in seeds  # alpha, q unobserved
    assert ("observer_nominal", "actuator_stuck_elevator") in seeds
    assert all(SCENARIOS[s].random == (len(v) == 3) for (_, s), v in seeds.items())


def test_default_suite_has_no_validation_scenario_and_full_suite_every_held_out_one():
    held_out = {n for n, s in SCENARIOS.items() if s.family == "held_out"}
    for suite in leaderboard.SUITES.values():
        for scenarios in suite.scenarios.values():
            assert all(SCENARIOS[s].family != "validation" for s in scenarios)
    assert held_out <= set(leaderboard.SUITES["full"].scenarios["crm_rigid"])


def _record(scenario, score, seed=0, departed=False, recovery=float("nan")):
    return {
        "vehicle": "crm_rigid",
        "policy": "p",
        "scenario": scenario,
        "family": SCENARIOS[scenario].family,
        "seed": seed,
        "score": score,
        "departed": departed,
        "effort": 0.0,
        "saturation_fraction": 0.0,
        "recovery_time_s": recovery,
    }


def test_summary_weighs_scenarios_equally_and_holds_deterministic_ones_fixed():
    records = [
        _record("nominal", 0.1),
        _record("sensor_bias_h_medium", 0.2, 0, recovery=12.0),
        _record("sensor_bias_h_medium", 0.4, 1),
        _record("sensor_bias_h_medium", 0.6, 2, recovery=8.0),
    ]
    s = leaderboard.summarize(records)[("crm_rigid", "p")]
    assert s["episodes"] == 4
    assert s["score"] == pytest.approx((0.1 + 0.4) / 2)
    assert (0.1 + 0.2) / 2 <= s["ci"][0] < s["score"] < s["ci"][1] <= (0.1 + 0.6) / 2
    assert s["degradation"] == pytest.approx(4.0)
    assert s["recovery_s"] == pytest.approx(10.0) and s["recovered"] == pytest.approx(2 / 3)
    only_deterministic = leaderboard.summarize([_record("nominal", 0.1)])[("crm_rigid", "p")]
    assert only_deterministic["ci"] == pytest.approx((0.1, 0.1))


def test_job_key_is_the_policys_content_not_its_name(monkeypatch):
    contents = {"a": "same", "b": "same", "c": "other"}
    monkeypatch.setattr(evaluate, "_policy_content", lambda name: contents[name])
    key = {p: Job(p, "HypersonicSensorFault-v0", "nominal", 0).key for p in contents}
    assert key["a"] == key["b"] != key["c"]
    assert Job("a", "HypersonicSensorFault-v0", "nominal", 1).key != key["a"]
    assert Job("a", "HypersonicSensorFault-v0", "nominal", 0, {"episode_s": 5.0}).key != key["a"]
    identity = Job("a", "HypersonicSensorFault-v0", "nominal", 0).identity
    assert identity["scenario"] == SCENARIOS["nominal"].to_dict() and "package_version" in identity


def test_content_hash_follows_the_weights_file(tmp_path):
    source = next(
        s for s in sorted(zoo_specs()) if (leaderboard.ROOT / "train" / "zoo" / s[4:] / "model.zip").is_file()
    )
    directory = leaderboard.ROOT / "train" / "zoo" / source.removeprefix("zoo/")
    model = tmp_path / "agent" / "model.zip"
    model.parent.mkdir()
    shutil.copy(directory / "model.zip", model)
    before = policy_content_hash(str(model))
    assert before == policy_content_hash(str(model))
    with model.open("ab") as handle:
        handle.write(b"\0")
    assert policy_content_hash(str(model)) != before
    assert policy_content_hash("lqr_integral") != policy_content_hash("fuzzy_nominal")


def test_rerun_after_a_policy_change_reflies_that_policy_only(tmp_path, monkeypatch, capsys):
    contents = {"lqr_integral": "v1", "fuzzy_nominal": "v1"}
    monkeypatch.setattr(evaluate, "_policy_content", lambda name: f"{name}:{contents[name]}")
    monkeypatch.setattr(leaderboard, "ROOT", tmp_path)
    kwargs = dict(suite_name="smoke", executor="serial", progress=True, state_dir=tmp_path / "state")
    first = leaderboard.run(policies=["lqr_integral", "fuzzy_nominal"], **kwargs)
    assert len(first) == 4
    flown = []
    original = leaderboard.evaluate

    def counting(jobs, **kw):
        jobs = list(jobs)
        flown.extend(jobs)
        return original(jobs, **kw)

    monkeypatch.setattr(leaderboard, "evaluate", counting)
    contents["lqr_integral"] = "v2"
    capsys.readouterr()
    second = leaderboard.run(policies=["lqr_integral", "fuzzy_nominal"], **kwargs)
    assert {j.policy for j in flown} == {"lqr_integral"} and len(flown) == 2
    assert "2 of 4 episodes reused" in capsys.readouterr().out
    assert {r["suite_version"] for r in second} == {leaderboard.SUITE_VERSION}
    # a subset of the policies never writes the committed LEADERBOARD.md
    assert not (tmp_path / "LEADERBOARD_smoke.md").exists()
    partial = list((tmp_path / "results").glob("leaderboard_smoke/partial/*/LEADERBOARD.md"))
    assert len(partial) == 1 and "`lqr_integral`" in partial[0].read_text()
    text = partial[0].read_text()
    assert "Track `full`" in text and "1 (deterministic)" in text
    assert np.isfinite([r["score"] for r in second]).all()


def test_summary_does_not_depend_on_the_order_records_were_stored():
    from train.leaderboard.main import summarize

    rng = np.random.default_rng(0)
    records = [
        {"vehicle": "crm_rigid", "policy": "p", "scenario": sc, "seed": seed, "score": float(rng.random()),
         "family": SCENARIOS[sc].family, "departed": False, "recovery_time_s": float("nan"), "effort": 0.0,
         "saturation_fraction": 0.0}
        for sc in ("nominal", "sensor_bias_h_medium", "actuator_gain_easy") for seed in range(3)
    ]  # fmt: skip
    shuffled = [records[i] for i in rng.permutation(len(records))]
    assert repr(summarize(records)) == repr(summarize(shuffled))  # repr: NaN fields compare equal
