"""Where work units run: serial, local processes and Ray give the same results; Ctrl-C keeps what finished."""

import os
import signal
import subprocess
import sys
import time

import pytest

from train.eval.executors import run_units


def square(x):
    return x * x


def test_serial_and_local_give_the_same_results():
    units = list(range(12))
    serial = dict(run_units(square, units, "serial"))
    local = dict(run_units(square, units, "local", workers=2))
    assert serial == local == {i: i * i for i in units}


def test_ray_matches_serial():
    pytest.importorskip("ray", reason="Ray is an optional extra (pip install 'hv-ftc-bench[ray]'); not installed")
    assert dict(run_units(square, [1, 2, 3], "ray")) == dict(run_units(square, [1, 2, 3], "serial"))


@pytest.mark.parametrize("workers", [0, -3, 1.5, "2", True])
def test_bad_worker_counts_are_refused(workers):
    with pytest.raises(ValueError, match=f"workers={workers!r} is not allowed"):
        run_units(square, [1], workers=workers)


def test_an_unknown_executor_is_refused():
    with pytest.raises(ValueError, match="executor='mpi' is not allowed"):
        run_units(square, [1], "mpi")


_INTERRUPTED_RUN = """
import sys, time
from pathlib import Path
from train.eval.executors import run_units

out = Path(sys.argv[1])


def unit(i):  # runs in the workers (fork): marks when each unit finished
    time.sleep(0.05)
    (out / f"finished_{i}").write_text(repr(time.time()))
    return i


store = (out / "records.txt").open("a")
try:
    for _, i in run_units(unit, list(range(400)), "local", workers=2):
        store.write(f"{i}\\n")
        store.flush()
except KeyboardInterrupt:
    sys.exit(130)
sys.exit(0)
"""


def test_ctrl_c_stops_the_local_executor_at_once_and_keeps_every_finished_unit(tmp_path):
    script = tmp_path / "run.py"
    script.write_text(_INTERRUPTED_RUN)
    store = tmp_path / "records.txt"
    env = {**os.environ, "PYTHONPATH": os.getcwd()}
    proc = subprocess.Popen([sys.executable, str(script), str(tmp_path)], env=env, start_new_session=True)
    deadline = time.monotonic() + 120
    while not (store.is_file() and len(store.read_text().splitlines()) >= 6):
        assert proc.poll() is None and time.monotonic() < deadline, "the run ended before it was interrupted"
        time.sleep(0.02)
    sent, sent_wall = time.monotonic(), time.time()
    os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the parent and its workers
    assert proc.wait(timeout=30) == 130
    stopped_s = time.monotonic() - sent
    recorded = [int(line) for line in store.read_text().splitlines()]
    finished_at = {int(p.name.removeprefix("finished_")): float(p.read_text()) for p in tmp_path.glob("finished_*")}
    before_ctrl_c = {i for i, when in finished_at.items() if when < sent_wall}
    assert stopped_s < 2.0, f"stopped {stopped_s:.2f} s after SIGINT"
    assert before_ctrl_c <= set(recorded), f"finished but not recorded: {sorted(before_ctrl_c - set(recorded))}"
    assert set(recorded) <= set(finished_at) and len(recorded) == len(set(recorded))  # each once, none invented
    assert len(set(recorded) - before_ctrl_c) <= 2  # no unit started after Ctrl-C: at most one per worker
    assert len(recorded) < 400
