"""Hardening: safe config parsing, CLIs, agent loading, the JSONL store, interruption, packaging."""

import contextlib
import io
import json
import pickle
from pathlib import Path

import numpy as np
import pytest
import yaml

import hv_envs  # noqa: F401
from train.agents.sb3 import HYPERPARAMS_DIR, build_parser, parse_hyperparameter

# ------------------------------------------------------------------ config strings (train.agents.sb3)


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
    assert parser.prog == "python -m train.agents.sb3"
    for action in parser._actions:
        assert action.help, f"{action.option_strings} has no help"
    assert parser.parse_args(["--no-progress-bar"]).progress_bar is False
    assert parser.parse_args(["--progress-bar"]).progress_bar is True
    assert parser.parse_args([]).progress_bar is True
    with pytest.raises(SystemExit):
        parser.parse_args(["--env-kwargs", "[1]"])
    assert "must be a JSON object" in capsys.readouterr().err


# ------------------------------------------------------------------ the executor (train.eval.runner)

_INTERRUPTED_RUN = """
import json, sys, time
from pathlib import Path
import train.eval.runner as ev

out = Path(sys.argv[1])
fly = ev.run_job


def marked(job, trace_every=0):  # runs in the workers (fork): marks when each episode finished
    record = fly(job, trace_every)
    (out / f"finished_{job['seed']}").write_text(repr(time.time()))
    return record


ev.run_job = marked
jobs = [ev.Job("tests.train.eval.test_runner:user_factory", "HypersonicSensorFault-v0", "nominal", s,
               {"episode_s": 4.0}) for s in range(400)]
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
    sent, sent_wall = time.monotonic(), time.time()
    os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the parent and its workers
    assert proc.wait(timeout=30) == 130
    stopped_s = time.monotonic() - sent
    recorded = [int(line) for line in store.read_text().splitlines()]
    finished_at = {int(p.name.removeprefix("finished_")): float(p.read_text()) for p in tmp_path.glob("finished_*")}
    before_ctrl_c = {seed for seed, when in finished_at.items() if when < sent_wall}
    assert stopped_s < 2.0, f"stopped {stopped_s:.2f} s after SIGINT"
    assert before_ctrl_c <= set(recorded), f"finished but not recorded: {sorted(before_ctrl_c - set(recorded))}"
    assert set(recorded) <= set(finished_at) and len(recorded) == len(set(recorded))  # each once, none invented
    assert len(set(recorded) - before_ctrl_c) <= 2  # no episode started after Ctrl-C: at most one per worker
    assert len(recorded) < 400


@pytest.mark.parametrize("workers", [0, -3, 1.5, "2", True])
def test_bad_worker_counts_are_refused(workers):
    from train.eval.runner import evaluate

    with pytest.raises(ValueError, match=f"workers={workers!r} is not allowed"):
        evaluate([], workers=workers)


# ------------------------------------------------------------------ loading agents (train.leaderboard.registry)

ENV_ID = "HypersonicSensorFault-v0"
AGENT_KWARGS = {"observation": "full", "include_last_action": True, "reference_rate": True, "output_rates": True}


@pytest.fixture(scope="module")
def our_run(tmp_path_factory):
    """A tiny ``python -m train.agents.sb3`` run (PPO, full observation and last action, VecNormalize)."""
    import train.agents.sb3 as sb3_module
    from train.agents.sb3 import TrainArgs, train

    original = sb3_module.load_hyperparams
    sb3_module.load_hyperparams = lambda args: {
        **original(args),
        "n_steps": 64,
        "batch_size": 64,
        "n_epochs": 1,
        "n_envs": 2,
    }
    try:
        out = tmp_path_factory.mktemp("runs") / "ppo_run"
        printed = io.StringIO()
        with contextlib.redirect_stdout(printed):
            train(TrainArgs("ppo", ENV_ID, 128, 0, out=str(out), eval_freq=0, checkpoint_freq=128, progress_bar=False))
    finally:
        sb3_module.load_hyperparams = original
    (out.parent / "stdout.txt").write_text(printed.getvalue())
    return out


@pytest.fixture(scope="module")
def rl_zoo_run(tmp_path_factory):
    """A run directory laid out as rl-zoo3 2.9 writes it (exp_manager.save_trained_model / _save_config)."""
    from collections import OrderedDict

    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    run = tmp_path_factory.mktemp("logs") / "ppo" / f"{ENV_ID}_1"
    params = run / ENV_ID
    params.mkdir(parents=True)
    from stable_baselines3.common.monitor import Monitor

    venv = VecNormalize(
        DummyVecEnv([lambda: Monitor(gym.make(ENV_ID, episode_s=2.0, **AGENT_KWARGS), filename=str(run / "0"))])
    )
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=32, n_epochs=1, seed=0, device="cpu")
    model.learn(64)
    model.save(run / ENV_ID)
    venv.save(str(params / "vecnormalize.pkl"))
    (params / "config.yml").write_text(yaml.dump(OrderedDict([("normalize", True), ("policy", "MlpPolicy")])))
    args = OrderedDict([("algo", "ppo"), ("env", ENV_ID), ("env_kwargs", dict(AGENT_KWARGS)), ("seed", 0)])
    (params / "args.yml").write_text(yaml.dump(args))
    return run, venv


def test_our_own_run_flies_with_its_env_kwargs_and_normalization(our_run, capsys):
    from train.eval.runner import Job, run_job
    from train.leaderboard.registry import policy_spec, read_agent_run

    run = read_agent_run(our_run / "model.zip")
    assert run.source == "hv-ftc-bench run" and run.env_kwargs == AGENT_KWARGS and run.obs_mean.shape == (17,)
    spec = policy_spec(str(our_run / "model.zip"))
    assert spec.env_kwargs == AGENT_KWARGS and spec.env_ids == (ENV_ID,)
    record = run_job(Job(spec.name, ENV_ID, "nominal", 0, {**spec.env_kwargs, "episode_s": 2.0}))
    assert record["steps"] >= 1
    checkpoint = read_agent_run(our_run / "checkpoints" / "model_128_steps.zip")  # a checkpoint: its own statistics
    with (our_run / "checkpoints" / "model_vecnormalize_128_steps.pkl").open("rb") as handle:
        own = pickle.load(handle).obs_rms.mean
    assert checkpoint.env_kwargs == AGENT_KWARGS
    np.testing.assert_array_equal(checkpoint.obs_mean, own)


def test_training_prints_the_tensorboard_directory(our_run):
    assert f"TensorBoard log directory: {our_run / 'logs'}" in (our_run.parent / "stdout.txt").read_text()
    assert list((our_run / "logs").glob("events.out.tfevents.*"))


def test_rl_zoo3_run_reads_args_yml_and_vecnormalize(rl_zoo_run):
    import gymnasium as gym

    from train.leaderboard.registry import ZooAgent, policy_spec, read_agent_run

    run_dir, venv = rl_zoo_run
    model_path = run_dir / f"{ENV_ID}.zip"
    run = read_agent_run(model_path)
    assert (run.source, run.algo, run.env_id, run.env_kwargs) == ("rl-zoo3 run", "ppo", ENV_ID, AGENT_KWARGS)
    np.testing.assert_array_equal(run.obs_mean, venv.obs_rms.mean)
    assert policy_spec(str(model_path)).env_kwargs == AGENT_KWARGS
    env = gym.make(ENV_ID, **AGENT_KWARGS)
    obs, _ = env.reset(seed=0)
    agent = ZooAgent(model_path, env=env)
    expected, _ = agent.model.predict(venv.normalize_obs(obs), deterministic=True)
    np.testing.assert_array_equal(agent.predict(obs)[0], expected)  # normalized as rl-zoo3's enjoy does


def test_an_unsafe_yml_tag_in_an_rl_zoo_run_is_refused(rl_zoo_run, tmp_path):
    import shutil

    from train.leaderboard.registry import read_agent_run

    run_dir = tmp_path / "run"
    shutil.copytree(rl_zoo_run[0], run_dir)
    (run_dir / ENV_ID / "args.yml").write_text("!!python/object/apply:os.system ['touch pwned']\n")
    with pytest.raises(ValueError, match="args.yml: not a readable rl-zoo3 yml"):
        read_agent_run(run_dir / f"{ENV_ID}.zip")
    assert not (tmp_path / "pwned").exists()


def test_an_observation_mismatch_fails_early_naming_the_env_kwargs(our_run, tiny_bare_zip):
    import gymnasium as gym

    from train.leaderboard.registry import build_policy

    with pytest.raises(ValueError, match=r"observes shape \(17,\) but the env .* gives \(8,\).*include_last_action"):
        build_policy(str(our_run / "model.zip"), gym.make(ENV_ID))
    with pytest.raises(ValueError, match=r"needs env kwargs \[\{'observation': 'full'"):
        build_policy(str(tiny_bare_zip), gym.make(ENV_ID))  # no run beside it: the kwargs that fit are named


@pytest.fixture(scope="module")
def tiny_bare_zip(tmp_path_factory):
    import gymnasium as gym
    from stable_baselines3 import PPO

    model = PPO("MlpPolicy", gym.make(ENV_ID, observation="full", episode_s=2.0), n_steps=32, batch_size=32, seed=0)
    path = tmp_path_factory.mktemp("bare") / "agent.zip"
    model.save(path)
    return path


def test_a_corrupted_zip_is_a_value_error_naming_the_file(tmp_path, tiny_bare_zip):
    import zipfile

    from train.leaderboard.registry import ZooAgent, policy_spec

    garbage = tmp_path / "garbage.zip"
    garbage.write_bytes(b"not a zip at all")
    truncated = tmp_path / "truncated.zip"
    truncated.write_bytes(tiny_bare_zip.read_bytes()[:2000])
    no_data = tmp_path / "no_data.zip"
    with zipfile.ZipFile(no_data, "w") as archive:
        archive.writestr("policy.pth", b"")
    bad_json = tmp_path / "bad_json.zip"
    with zipfile.ZipFile(bad_json, "w") as archive:
        archive.writestr("data", b"{not json")
    for path in (garbage, truncated, no_data, bad_json):
        with pytest.raises(ValueError, match=f"{path.name}' is not a stable-baselines3 model zip"):
            policy_spec(str(path))
        with pytest.raises(ValueError, match=path.name):
            ZooAgent(path)
    broken_weights = tmp_path / "broken_weights.zip"  # valid data, damaged policy weights
    with zipfile.ZipFile(tiny_bare_zip) as src, zipfile.ZipFile(broken_weights, "w") as dst:
        for item in src.namelist():
            dst.writestr(item, b"garbage" if item == "policy.pth" else src.read(item))
    with pytest.raises(ValueError, match="broken_weights.zip'.*cannot load the PPO model"):
        ZooAgent(broken_weights)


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


@pytest.mark.parametrize(
    ("module", "command"),
    [("train.agents.sb3", "train.agents.sb3"), ("train.leaderboard.zoo", "train.leaderboard.zoo"),
     ("train.leaderboard.main", "train.leaderboard")],
)  # fmt: skip
def test_every_cli_flag_has_help_and_the_prog_is_python_m(module, command):
    import argparse
    import importlib

    parser = importlib.import_module(module).build_parser()
    assert parser.prog == f"python -m {command}"
    parsers = [parser] + [
        sub
        for action in parser._actions
        if isinstance(action, argparse._SubParsersAction)
        for sub in action.choices.values()
    ]
    for p in parsers:
        for action in p._actions:
            assert action.help, f"{module}: {action.option_strings or action.dest} has no help"


# ------------------------------------------------------------------ the JSONL store (train.leaderboard)


def test_a_torn_last_line_is_repaired_and_the_next_record_starts_a_fresh_line(tmp_path):
    from train.leaderboard.main import _append_record, _load_done, repair_store

    store = tmp_path / "episodes.jsonl"
    first, second, third = ({"key": k, "score": i} for i, k in enumerate("abc"))
    with store.open("a") as handle:
        _append_record(handle, first)
        _append_record(handle, second)
    whole = store.read_bytes()
    store.write_bytes(whole[:-7])  # a crash mid-write of the second record
    assert set(_load_done(store)) == {"a"}  # the torn line is skipped
    assert repair_store(store) == len(whole) - 7 - len(json.dumps(first, sort_keys=True)) - 1
    assert store.read_bytes().endswith(b"\n") and repair_store(store) == 0
    with store.open("a") as handle:
        _append_record(handle, third)
    assert set(_load_done(store)) == {"a", "c"}  # before: "c" was written onto the torn line and lost
    assert all(json.loads(line) for line in store.read_text().splitlines())
    one_torn_line = tmp_path / "torn.jsonl"
    one_torn_line.write_text('{"key": "a", "sc')
    assert repair_store(one_torn_line) == 16 and one_torn_line.read_text() == ""


def test_a_resumed_leaderboard_refies_only_the_torn_episode(tmp_path):
    from train.leaderboard import main as leaderboard

    kwargs = dict(
        suite_name="smoke",
        policies=["lqr_integral"],
        executor="serial",
        out_dir=tmp_path / "out",
        markdown=tmp_path / "LEADERBOARD.md",
        progress=False,
        state_dir=tmp_path / "state",
    )
    full = leaderboard.run(**kwargs)
    store = tmp_path / "state" / "episodes.jsonl"
    lines = store.read_bytes().splitlines(keepends=True)
    store.write_bytes(lines[0] + lines[1][: len(lines[1]) // 2])  # killed while writing the second record
    again = leaderboard.run(**kwargs)
    assert [r["key"] for r in again] == [r["key"] for r in full]
    stored = store.read_text().splitlines()
    assert len(stored) == 2 and all(json.loads(line) for line in stored)


# ------------------------------------------------------------------ plots (train.leaderboard.write_plots)


def _fake_record(policy, scenario, departed, bias):
    t = np.arange(0.0, 30.0, 0.5)
    ref = np.stack([np.minimum(t, 20.0) * 10, np.minimum(t, 20.0)], axis=1)
    y = ref * 0.9
    measured = y + np.where(t[:, None] >= 10.0, bias, 0.0)
    trace = {"t": t.tolist(), "y": y.tolist(), "y_ref": ref.tolist(), "y_measured": measured.tolist()}
    return {
        "policy": policy,
        "vehicle": "crm_rigid",
        "scenario": scenario,
        "seed": 0,
        "departed": departed,
        "score": 10.0 if departed else 0.2,
        "trace": {**trace, "fault_onsets": [10.0]},
    }


def test_plots_show_measured_beside_true_fault_onset_departures_and_label_every_axis(tmp_path, monkeypatch):
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from hv_envs.rendering import FAULT_ONSET_COLOR
    from train.leaderboard.main import Suite, write_plots

    saved = {}
    original = Figure.savefig
    monkeypatch.setattr(
        Figure, "savefig", lambda fig, path, **kw: (saved.update({Path(path).name: fig}), original(fig, path, **kw))
    )
    tiers = ("sensor_bias_h_easy", "sensor_bias_h_medium", "sensor_bias_h_hard")
    records = [_fake_record("steady", s, False, 50.0) for s in tiers] + [
        _fake_record("crasher", s, True, 50.0) for s in tiers
    ]
    suite = Suite("test", (0,), {"crm_rigid": tiers})
    written = write_plots(records, suite, tmp_path)
    assert {p.name for p in written} == {f"tracking_crm_rigid_{s}.png" for s in tiers} | {"severity_crm_rigid.png"}
    tracking = saved["tracking_crm_rigid_sensor_bias_h_medium.png"]
    (legend,) = tracking.legends
    texts = [t.get_text() for t in legend.get_texts()]
    assert "measured by the sensors (dotted)" in texts and "fault onset (t = 10 s)" in texts
    assert "departure (end of flight)" in texts and "crasher (departed)" in texts
    onset_colors = {line.get_color() for ax in tracking.axes for line in ax.get_lines() if line.get_linestyle() == ":"}
    assert FAULT_ONSET_COLOR in onset_colors
    policy_colors = {line.get_color() for ax in tracking.axes for line in ax.get_lines() if line.get_linestyle() == "-"}
    assert FAULT_ONSET_COLOR not in policy_colors
    severity = saved["severity_crm_rigid.png"]
    for fig in (tracking, severity):
        for ax in fig.axes:
            assert ax.get_ylabel(), "every axis has a y label"
        assert not any(ax.get_legend() for ax in fig.axes)  # the legend is the figure's, beside the axes
    assert all(ax.get_xlabel() == "fault severity tier" for ax in severity.axes)
    assert "10 = departure" in severity.axes[0].get_ylabel()
    assert tracking.axes[-1].get_xlabel() == "time (s)"


def test_leaderboard_cli_refuses_bad_worker_counts_and_reports_ctrl_c(monkeypatch, capsys):
    from train.leaderboard import main as leaderboard

    for bad in ("-3", "0", "two"):
        with pytest.raises(SystemExit):
            leaderboard.build_parser().parse_args(["--workers", bad])
        assert f"workers='{bad}' is not allowed" in capsys.readouterr().err

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(leaderboard, "run", interrupted)
    with pytest.raises(SystemExit) as exit_info:
        leaderboard.main(["--suite", "smoke", "--policy", "lqr_integral"])
    assert exit_info.value.code == 130
    assert "every finished episode is in the store; run the same command again" in capsys.readouterr().out
