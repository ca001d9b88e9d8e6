"""Hardening: safe config parsing, CLIs, agent loading, the JSONL store, interruption, packaging."""

import json

import pytest
import yaml

import hv_envs  # noqa: F401
from train.sb3 import HYPERPARAMS_DIR, build_parser, parse_hyperparameter

# ------------------------------------------------------------------ config strings (train.sb3)


def test_every_shipped_hyperparameter_string_parses():
    for path in HYPERPARAMS_DIR.glob("*.yml"):
        for entry in (yaml.safe_load(path.read_text()) or {}).values():
            for value in entry.values():
                parse_hyperparameter(value)  # raises on anything outside the grammar


def test_the_grammar_covers_rl_zoo_forms():
    import torch.nn

    assert parse_hyperparameter("dict(activation_fn=nn.ReLU, net_arch=[64, 64])") == {
        "activation_fn": torch.nn.ReLU,
        "net_arch": [64, 64],
    }
    assert parse_hyperparameter("dict(activation_fn=th.nn.Tanh, ortho_init=False)")["activation_fn"] is torch.nn.Tanh
    assert parse_hyperparameter("{'norm_obs': True, 'norm_reward': False}") == {"norm_obs": True, "norm_reward": False}
    assert parse_hyperparameter("dict(log_std_init=-2.0)") == {"log_std_init": -2.0}
    assert parse_hyperparameter("lin_3e-4")(0.5) == pytest.approx(1.5e-4)
    assert parse_hyperparameter(0.99) == 0.99 and parse_hyperparameter("MlpPolicy") == "MlpPolicy"


@pytest.mark.parametrize(
    "text",
    [
        "[__import__('os').getpid()]",
        "dict(x=open('/etc/passwd').read())",
        "[().__class__.__bases__[0].__subclasses__()]",
        "dict(activation_fn=nn.Module)",
        "dict(activation_fn=os.system)",
        "[1 + 2]",
        "dict(**{'a': 1})",
        "dict([('a', 1)])",
        "[lambda: 0]",
        "[x for x in range(3)]",
        "dict(net_arch=[64,",
    ],
)
def test_code_in_a_config_string_is_refused(text):
    with pytest.raises(ValueError, match="hyper-parameter"):
        parse_hyperparameter(text)


def test_sb3_cli_help_prog_and_progress_bar_pair(capsys):
    parser = build_parser()
    assert parser.prog == "python -m train.sb3"
    for action in parser._actions:
        assert action.help, f"{action.option_strings} has no help"
    assert parser.parse_args(["--no-progress-bar"]).progress_bar is False
    assert parser.parse_args(["--progress-bar"]).progress_bar is True
    assert parser.parse_args([]).progress_bar is True
    with pytest.raises(SystemExit):
        parser.parse_args(["--env-kwargs", "[1]"])
    assert "must be a JSON object" in capsys.readouterr().err


# ------------------------------------------------------------------ the executor (train.evaluate)

_INTERRUPTED_RUN = """
import json, sys
from pathlib import Path
import train.evaluate as ev

out = Path(sys.argv[1])
fly = ev.run_job


def marked(job, trace_every=0):  # runs in the workers (fork): marks each episode that finished
    record = fly(job, trace_every)
    (out / f"finished_{job['seed']}").touch()
    return record


ev.run_job = marked
jobs = [ev.Job("lqr_integral", "HypersonicSensorFault-v0", "nominal", s, {"observation": "full", "episode_s": 4.0})
        for s in range(400)]
store = (out / "records.jsonl").open("a")
try:
    ev.evaluate(jobs, workers=2, on_record=lambda r: (store.write(json.dumps(r["seed"]) + "\\n"), store.flush()))
except KeyboardInterrupt:
    sys.exit(130)
sys.exit(0)
"""


def test_ctrl_c_stops_the_local_executor_at_once_and_keeps_every_finished_episode(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    script = tmp_path / "run.py"
    script.write_text(_INTERRUPTED_RUN)
    store = tmp_path / "records.jsonl"
    env = {**os.environ, "PYTHONPATH": os.getcwd()}
    proc = subprocess.Popen([sys.executable, str(script), str(tmp_path)], env=env, start_new_session=True)
    deadline = time.monotonic() + 120
    while not (store.is_file() and len(store.read_text().splitlines()) >= 6):
        assert proc.poll() is None and time.monotonic() < deadline, "the run ended before it was interrupted"
        time.sleep(0.05)
    sent = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the parent and its workers
    assert proc.wait(timeout=30) == 130
    stopped_s = time.monotonic() - sent
    recorded = {int(line) for line in store.read_text().splitlines()}
    finished = {int(p.name.removeprefix("finished_")) for p in tmp_path.glob("finished_*")}
    assert stopped_s < 2.0, f"stopped {stopped_s:.2f} s after SIGINT"
    assert recorded == finished, f"finished but not recorded: {sorted(finished - recorded)}"
    assert len(recorded) < 400


@pytest.mark.parametrize("workers", [0, -3, 1.5, "2", True])
def test_bad_worker_counts_are_refused(workers):
    from train.evaluate import evaluate

    with pytest.raises(ValueError, match=f"workers={workers!r} is not allowed"):
        evaluate([], workers=workers)
