"""The record store: nothing unsealed is used, nothing is lost, one run holds it at a time."""

import json
import os
import subprocess
import sys
import time

import pytest

from train.eval.store import RecordStore, seal

FIELDS = ("policy", "score")


def _records(n):
    return [{"key": f"k{i}", "policy": "p", "score": 0.1 * i} for i in range(n)]


def _store(tmp_path, n=3):
    store = RecordStore(tmp_path / "episodes.jsonl", FIELDS)
    for r in _records(n):
        store.append(r)
    store.close()
    return store


def test_appended_records_load_back_sealed(tmp_path):
    store = _store(tmp_path)
    done, problems = store.load()
    assert not problems and sorted(done) == ["k0", "k1", "k2"]
    assert done["k1"] == seal(_records(3)[1]) and done["k1"]["checksum"]


@pytest.mark.parametrize(
    ("line", "reason"),
    [
        (b"123", "not a record (a JSON int)"),
        (b"[1, 2]", "not a record (a JSON list)"),
        (b'{"foo": 1}', "without the fields ['key', 'policy', 'score', 'checksum']"),
        (b'{"key": "k9", "score": 0.5}', "without the fields ['policy', 'checksum']"),
        (b'{"key": "k9", "sc', "not JSON"),
        (b'{"key": "\xff\xfe"}', "not UTF-8"),
    ],
)
def test_a_line_that_is_not_a_sealed_record_is_reported_and_set_aside(tmp_path, line, reason):
    store = _store(tmp_path)
    with store.path.open("ab") as handle:
        handle.write(line + b"\n")
    done, problems = store.load()
    assert sorted(done) == ["k0", "k1", "k2"]
    assert len(problems) == 1 and problems[0].line == 4 and reason in problems[0].reason
    assert str(problems[0]).startswith(f"{store.path}:4: ")
    store.set_aside(problems, done)
    assert store.load() == (done, []) and store.rejected_path.read_bytes() == line + b"\n"  # nothing is lost


def test_a_hand_edited_score_fails_its_checksum(tmp_path):
    store = _store(tmp_path)
    lines = store.path.read_text().splitlines()
    edited = json.loads(lines[1]) | {"score": 0.0001}
    store.path.write_text("\n".join([lines[0], json.dumps(edited), lines[2]]) + "\n")
    done, problems = store.load()
    assert "k1" not in done and "checksum does not match" in problems[0].reason and problems[0].line == 2


def test_a_key_repeated_with_other_content_is_used_nowhere(tmp_path):
    store = _store(tmp_path)
    store.append({"key": "k1", "policy": "p", "score": 0.7})  # sealed, but the key's content differs
    store.append({"key": "k2", "policy": "p", "score": 0.2})  # the same content again: harmless
    done, problems = store.load()
    assert sorted(done) == ["k0", "k2"] and {p.line for p in problems} == {2, 4}


def test_a_store_deleted_mid_run_is_recreated_with_every_record_of_the_run(tmp_path, capsys):
    store = RecordStore(tmp_path / "state" / "episodes.jsonl", FIELDS)
    first, second, third = _records(3)
    store.append(first)
    (tmp_path / "state" / "episodes.jsonl").unlink()
    (tmp_path / "state").rmdir()
    store.append(second)
    store.append(third)
    store.close()
    assert sorted(store.load()[0]) == ["k0", "k1", "k2"]
    assert "vanished during the run; re-created with the 1 records" in capsys.readouterr().out


def test_a_torn_last_line_is_repaired_before_the_next_append(tmp_path):
    store = _store(tmp_path)
    whole = store.path.read_bytes()
    store.path.write_bytes(whole[:-9])  # a crash mid-write of the last record
    done, problems = store.load()
    assert sorted(done) == ["k0", "k1"] and "not JSON" in problems[0].reason
    store.append({"key": "k3", "policy": "p", "score": 0.3})
    store.close()
    done, problems = store.load()
    assert sorted(done) == ["k0", "k1", "k3"] and not problems


def test_a_read_only_store_still_loads(tmp_path):
    store = _store(tmp_path)
    os.chmod(store.path, 0o444)
    os.chmod(tmp_path, 0o555)
    try:
        with store.locked():
            assert sorted(store.load()[0]) == ["k0", "k1", "k2"]
    finally:
        os.chmod(tmp_path, 0o755)


_HOLDER = """
import sys, time
from pathlib import Path
from train.eval.store import RecordStore
store = RecordStore(Path(sys.argv[1]), ("policy", "score"))
with store.locked():
    Path(sys.argv[2]).write_text("holding")
    time.sleep(1.5)
    store.append({"key": "from_the_first_run", "policy": "p", "score": 0.5})
"""


@pytest.mark.skipif(sys.platform == "win32", reason="flock is POSIX")
def test_a_second_run_waits_for_the_first_and_then_sees_its_records(tmp_path):
    path, flag = tmp_path / "episodes.jsonl", tmp_path / "holding"
    holder = subprocess.Popen([sys.executable, "-c", _HOLDER, str(path), str(flag)], cwd=os.getcwd())
    deadline = time.monotonic() + 60
    while not flag.exists():
        assert time.monotonic() < deadline and holder.poll() is None
        time.sleep(0.02)
    store = RecordStore(path, FIELDS)
    started = time.monotonic()
    with store.locked():
        waited = time.monotonic() - started
        assert "from_the_first_run" in store.load()[0]
    assert holder.wait(timeout=30) == 0 and waited > 0.5
