"""The main job end to end on the smoke suite: resume, re-fly what changed, failures tabled, clean reruns."""

import json
from pathlib import Path

import numpy as np
import pytest

from train.leaderboard import jobs as jobs_module
from train.leaderboard import main as leaderboard

SMOKE = dict(suite_name="smoke", executor="serial", progress=False)


def _kwargs(tmp_path, **kw):
    return {**SMOKE, "out_dir": tmp_path / "out", "markdown": tmp_path / "LEADERBOARD.md",
            "state_dir": tmp_path / "state", **kw}  # fmt: skip


def _counting(monkeypatch):
    flown = []
    original = jobs_module.fly_group

    def counting(group):
        flown.extend(group.jobs)
        return original(group)

    monkeypatch.setattr(leaderboard, "fly_group", counting)
    return flown


def test_an_interrupted_run_resumes_with_what_is_left(tmp_path, monkeypatch):
    kwargs = _kwargs(tmp_path, policies=["lqr_integral", "observer_nominal"])
    partial = leaderboard.run(max_jobs=2, **kwargs)
    assert len(partial.records) == 2 and not (tmp_path / "LEADERBOARD.md").exists() and not partial.outputs
    store = tmp_path / "state" / "episodes.jsonl"
    first_lines = store.read_text().splitlines()
    flown = _counting(monkeypatch)
    result = leaderboard.run(**kwargs)
    assert len(result.records) == 4 and len(flown) == 2 and result.reused == 2  # only what was left flew
    assert store.read_text().splitlines()[:2] == first_lines
    text = (tmp_path / "LEADERBOARD.md").read_text()
    assert "| rank | policy |" in text and "`lqr_integral`" in text
    data = json.loads((tmp_path / "out" / "episodes.json").read_text())
    assert {d["policy"] for d in data} == {"lqr_integral", "observer_nominal"}
    assert list((tmp_path / "out").glob("tracking_*.pdf")) and tmp_path / "LEADERBOARD.md" in result.outputs


def test_a_changed_policy_reflies_alone_and_fresh_reflies_only_the_selection(tmp_path, monkeypatch):
    contents = {"lqr_integral": "v1", "observer_nominal": "v1"}
    monkeypatch.setattr(jobs_module, "_policy_content", lambda name: f"{name}:{contents[name]}")
    kwargs = _kwargs(tmp_path, policies=["lqr_integral", "observer_nominal"])
    leaderboard.run(**kwargs)
    flown = _counting(monkeypatch)
    contents["lqr_integral"] = "v2"
    result = leaderboard.run(**kwargs)
    assert {j.policy for j in flown} == {"lqr_integral"} and len(flown) == 2 and result.reused == 2
    flown.clear()
    leaderboard.run(**{**kwargs, "policies": ["observer_nominal"], "fresh": True})
    assert {j.policy for j in flown} == {"observer_nominal"} and len(flown) == 2
    flown.clear()
    assert leaderboard.run(**kwargs).flown == 0 and not flown  # the store kept lqr_integral's episodes


def test_a_rerun_leaves_every_committed_file_byte_for_byte(tmp_path):
    kwargs = _kwargs(tmp_path, policies=["lqr_integral"])
    first = leaderboard.run(**kwargs)
    committed = {p: p.read_bytes() for p in first.outputs if p.suffix in (".md", ".json", ".csv", ".pdf")}
    assert any(p.suffix == ".pdf" for p in committed)
    again = leaderboard.run(**{**kwargs, "state_dir": tmp_path / "state2"})  # flown again from scratch
    assert again.flown == 2 and all(p.read_bytes() == data for p, data in committed.items())


def nan_at_step_ten(env):
    """A user's policy that emits NaN from step 10 on."""

    class Broken:
        calls = 0

        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            self.calls += 1
            obs = np.asarray(observation)
            return np.full((*obs.shape[:-1], 2), np.nan if self.calls > 10 else 0.0, dtype=np.float32), None

    return Broken()


def test_a_failing_policy_is_tabled_as_failed_and_the_others_still_rank(tmp_path, monkeypatch):
    monkeypatch.setattr(leaderboard, "_check_user_policies", lambda specs, jobs: None)  # fails in flight, not at load
    name = "tests.train.leaderboard.test_main:nan_at_step_ten"
    result = leaderboard.run(**_kwargs(tmp_path, policies=["lqr_integral", name]))
    assert result.failed == 2 and len(result.records) == 4
    text = (tmp_path / "LEADERBOARD.md").read_text()
    assert "## Failed episodes" in text and "ValueError at step 10: non-finite action" in text
    assert "(2 failed)" in text and "`lqr_integral`" in text


def test_a_torn_or_edited_store_line_is_flown_again_and_kept_aside(tmp_path, capsys):
    kwargs = _kwargs(tmp_path, policies=["lqr_integral"], progress=True)
    full = leaderboard.run(**kwargs)
    store = tmp_path / "state" / "episodes.jsonl"
    lines = store.read_text().splitlines()
    edited = json.loads(lines[0]) | {"score": 0.0001}
    store.write_text(json.dumps(edited) + "\n" + lines[1][: len(lines[1]) // 2])  # edited, then torn mid-write
    capsys.readouterr()
    again = leaderboard.run(**kwargs)
    err = capsys.readouterr().err
    assert "episodes.jsonl:1: its checksum does not match" in err and "episodes.jsonl:2: not JSON" in err
    assert again.flown == 2 and [r["score"] for r in again.records] == [r["score"] for r in full.records]
    assert len((tmp_path / "state" / "episodes.rejected.jsonl").read_text().splitlines()) == 2
    assert len(store.read_text().splitlines()) == 2


def test_a_complete_store_that_cannot_be_written_still_builds_the_tables(tmp_path, monkeypatch):
    kwargs = _kwargs(tmp_path, policies=["lqr_integral"])
    leaderboard.run(**kwargs)
    state = tmp_path / "state"
    original_open = Path.open

    def read_only(path, mode="r", *args, **kw):
        if state in Path(path).parents and set(mode) & set("wa+"):
            raise PermissionError(13, "Read-only file system", str(path))
        return original_open(path, mode, *args, **kw)

    monkeypatch.setattr(Path, "open", read_only)
    (tmp_path / "LEADERBOARD.md").unlink()
    result = leaderboard.run(**kwargs)
    assert result.flown == 0 and (tmp_path / "LEADERBOARD.md").is_file()


def test_the_cli_says_bad_names_in_one_line_and_prints_where_it_wrote(tmp_path, monkeypatch, capsys):
    with pytest.raises(SystemExit) as exit_info:
        leaderboard.main(["--suite", "smoke", "--policy", "lqr_integrall", "--state-dir", str(tmp_path)])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and err.count("\n") == 1 and "Did you mean 'lqr_integral'" in err
    monkeypatch.setattr(leaderboard, "ROOT", tmp_path)
    leaderboard.main(["--suite", "smoke", "--policy", "lqr_integral", "--executor", "serial", "--state-dir",
                      str(tmp_path / "state")])  # fmt: skip
    out = capsys.readouterr().out
    assert "2 episodes (2 flown, 0 reused, 0 failed)" in out and f"wrote {tmp_path}" in out
    assert "LEADERBOARD.md" in out


def test_the_cli_refuses_bad_worker_counts_seeds_and_scenarios_and_reports_ctrl_c(monkeypatch, capsys):
    cases = (
        ("--workers", "-3", "workers='-3' is not allowed"),
        ("--seeds", "a-b", "seeds='a-b' is not allowed"),
        ("--scenario", "nope", "scenario='nope' is neither a scenario nor a family"),
    )
    for flag, bad, message in cases:
        with pytest.raises(SystemExit):
            leaderboard.build_parser().parse_args([flag, bad])
        assert message in capsys.readouterr().err
    assert leaderboard.build_parser().parse_args(["--seeds", "0-2,7"]).seeds == (0, 1, 2, 7)

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(leaderboard, "run", interrupted)
    with pytest.raises(SystemExit) as exit_info:
        leaderboard.main(["--suite", "smoke", "--policy", "lqr_integral"])
    assert exit_info.value.code == 130
    assert "every finished episode is in the store; run the same command again" in capsys.readouterr().out
