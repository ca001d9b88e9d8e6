"""SB3 training: smoke runs, save/load/predict, determinism, interrupt and resume."""

import json

import gymnasium as gym
import numpy as np
import pytest
import yaml

import hv_envs  # noqa: F401
from train.agents.sb3 import HYPERPARAMS_DIR, TrainArgs, build_parser, load_hyperparams, parse_hyperparameter, train
from train.leaderboard.registry import ZooAgent


def small(tmp_path, algo, **kw):
    return TrainArgs(
        algo=algo,
        env="HypersonicSensorFault-v0",
        timesteps=kw.pop("timesteps", 256),
        seed=kw.pop("seed", 0),
        out=str(tmp_path / algo),
        eval_freq=128,
        checkpoint_freq=128,
        progress_bar=False,
        **kw,
    )


@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
def test_smoke_training_save_load_predict(tmp_path, algo, monkeypatch):
    import train.agents.sb3 as sb3_module

    original = sb3_module.load_hyperparams

    def tiny(args):
        hp = original(args)
        hp.update({"n_steps": 64, "batch_size": 64, "n_epochs": 1} if algo == "ppo" else {"learning_starts": 64})
        hp["n_envs"] = 2 if algo == "ppo" else 1
        return hp

    monkeypatch.setattr(sb3_module, "load_hyperparams", tiny)
    out = train(small(tmp_path, algo))
    config = json.loads((out / "config.json").read_text())
    assert config["num_timesteps"] >= 256 and config["env_kwargs"]["observation"] == "full"
    assert (out / "logs" / "progress.csv").is_file() and list((out / "checkpoints").glob("*.zip"))
    agent = ZooAgent(out / "model.zip", algo)
    env = gym.make("HypersonicSensorFault-v0", **config["env_kwargs"])
    obs, _ = env.reset(seed=0)
    a1, _ = agent.predict(obs)
    a2, _ = agent.predict(obs)
    assert a1.shape == (2,) and np.array_equal(a1, a2)


def test_same_seed_same_actions(tmp_path, monkeypatch):
    import train.agents.sb3 as sb3_module

    original = sb3_module.load_hyperparams

    def tiny(args):
        return {**original(args), "n_steps": 64, "batch_size": 64, "n_epochs": 1, "n_envs": 2}

    monkeypatch.setattr(sb3_module, "load_hyperparams", tiny)
    first = train(
        TrainArgs("ppo", "HypersonicSensorFault-v0", 256, 3, out=str(tmp_path / "a"), eval_freq=0, progress_bar=False)
    )
    second = train(
        TrainArgs("ppo", "HypersonicSensorFault-v0", 256, 3, out=str(tmp_path / "b"), eval_freq=0, progress_bar=False)
    )
    env = gym.make("HypersonicSensorFault-v0", **json.loads((first / "config.json").read_text())["env_kwargs"])
    obs, _ = env.reset(seed=1)
    batch = np.stack([obs, obs * 0.5])
    a = ZooAgent(first / "model.zip", "ppo").predict(batch)[0]
    b = ZooAgent(second / "model.zip", "ppo").predict(batch)[0]
    np.testing.assert_array_equal(a, b)


def test_interrupt_then_resume_continues_the_step_count(tmp_path, monkeypatch, tiny_ppo):
    from stable_baselines3 import PPO

    calls = {"n": 0}
    learn = PPO.learn

    def interrupted(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 1:
            learn(self, 256, **{k: v for k, v in kwargs.items() if k != "total_timesteps"})
            raise KeyboardInterrupt
        return learn(self, *args, **kwargs)

    monkeypatch.setattr(PPO, "learn", interrupted)
    args = TrainArgs(
        "ppo",
        "HypersonicSensorFault-v0",
        512,
        0,
        out=str(tmp_path / "run"),
        eval_freq=0,
        checkpoint_freq=128,
        progress_bar=False,
    )
    out = train(args)
    saved = json.loads((out / "config.json").read_text())["num_timesteps"]
    assert 256 <= saved < 512  # saved on interrupt
    args.resume = True
    train(args)
    resumed = json.loads((out / "config.json").read_text())["num_timesteps"]
    assert resumed >= 512
    from train.leaderboard.zoo import _progress_rows

    (earlier,) = (out / "logs").glob("progress_until_*.csv")  # the first segment's log is kept
    steps = [float(r["time/total_timesteps"]) for r in _progress_rows(out)]
    assert steps == sorted(steps) and steps[0] <= 256 and steps[-1] >= 512


@pytest.mark.parametrize("algo", ["sac", "td3", "crossq"])
def test_jax_backend_ships_the_actor_as_an_sb3_zip(tmp_path, algo, tiny_off_policy):
    pytest.importorskip("sbx")
    out = train(small(tmp_path, algo, backend="jax"))
    config = json.loads((out / "config.json").read_text())
    assert config["backend"] == "jax" and config["args"]["algo"] == algo and config["num_timesteps"] >= 256
    assert (out / "sbx_model.zip").is_file() and (out / "best" / "sbx_model.zip").is_file()
    # what ships is an SB3 zip: it loads without sbx and acts as the sbx model it came from
    from sbx import SAC, TD3, CrossQ

    sbx_model = {"sac": SAC, "td3": TD3, "crossq": CrossQ}[algo].load(out / "best" / "sbx_model.zip")
    agent = ZooAgent(out / "best" / "model.zip", "td3" if algo == "td3" else "sac")
    assert type(agent.model).__module__.startswith("stable_baselines3")
    env = gym.make("HypersonicSensorFault-v0", **config["env_kwargs"])
    obs = np.stack([env.reset(seed=s)[0] for s in range(4)])
    np.testing.assert_allclose(
        agent.predict(obs)[0], sbx_model.predict(agent.normalize(obs), deterministic=True)[0], atol=1e-5
    )


def test_an_interrupted_off_policy_run_resumes_with_its_replay_buffer(tmp_path, monkeypatch, tiny_off_policy):
    from stable_baselines3 import SAC
    from stable_baselines3.common.save_util import load_from_pkl

    learn = SAC.learn
    calls = {"n": 0}

    def interrupted(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 1:
            learn(self, 200, **{k: v for k, v in kwargs.items() if k != "total_timesteps"})
            raise KeyboardInterrupt
        return learn(self, *args, **kwargs)

    monkeypatch.setattr(SAC, "learn", interrupted)
    args = small(tmp_path, "sac", timesteps=400)
    out = train(args)
    (buffer,) = (out / "checkpoints").glob("model_replay_buffer_*_steps.pkl")  # only the latest is kept
    assert buffer.name == "model_replay_buffer_200_steps.pkl"  # the interrupt checkpointed off the schedule
    assert (out / "checkpoints" / "model_200_steps.zip").is_file()
    args.resume = True
    train(args)
    (buffer,) = (out / "checkpoints").glob("model_replay_buffer_*_steps.pkl")
    assert load_from_pkl(buffer).size() == 400  # both segments' transitions: the buffer was restored


def test_a_jax_run_resumes_and_still_ships_its_actor(tmp_path, tiny_off_policy):
    pytest.importorskip("sbx")
    args = small(tmp_path, "sac", backend="jax")
    out = train(args)
    args.resume, args.timesteps = True, 512  # longer: resumes from the end (the model comes back from its zip)
    train(args)
    config = json.loads((out / "config.json").read_text())
    assert config["num_timesteps"] >= 512
    rows = (out / "validation.csv").read_text().splitlines()
    assert int(rows[-1].split(",")[0]) >= 512  # validated after the resume: the loaded actor converts
    (buffer,) = (out / "checkpoints").glob("model_replay_buffer_*_steps.pkl")
    assert buffer.name == f"model_replay_buffer_{config['num_timesteps']}_steps.pkl"


def test_a_segment_that_crashes_keeps_the_earlier_wall_time(tmp_path, monkeypatch, tiny_off_policy):
    from stable_baselines3 import SAC

    args = small(tmp_path, "sac")
    out = train(args)
    wall = json.loads((out / "config.json").read_text())["wall_time_s"]

    import train.agents.sb3 as sb3_module

    def crash(*a, **kw):
        raise RuntimeError("a crash mid-run")

    monkeypatch.setattr(SAC, "learn", crash)
    monkeypatch.setattr(sb3_module, "_save_run", crash)  # even saving fails
    args.resume, args.timesteps = True, 512
    with pytest.raises(RuntimeError, match="mid-run"):
        train(args)
    config = json.loads((out / "config.json").read_text())
    assert config["wall_time_s"] >= wall and config["args"]["timesteps"] == 512


def test_backend_and_algo_are_checked():
    with pytest.raises(ValueError, match="backend='gpu'"):
        train(TrainArgs(algo="sac", backend="gpu"))
    with pytest.raises(ValueError, match="algo='crossq' trains with backend='jax'"):
        train(TrainArgs(algo="crossq"))
    with pytest.raises(ValueError, match="backend='jax' trains algo in"):
        train(TrainArgs(algo="ppo", backend="jax"))
    pytest.importorskip("sbx")
    with pytest.raises(ValueError, match="use_sde"):
        train(TrainArgs(algo="sac", backend="jax", hyperparams={"use_sde": True}))


def test_hyperparams_replace_the_file_values():
    hp = load_hyperparams(TrainArgs(algo="sac", env="HypersonicActuatorFault-v0", hyperparams={"gradient_steps": 1}))
    assert hp["gradient_steps"] == 1 and hp["gamma"] == 0.995
    assert build_parser().parse_args(["--hyperparams", '{"use_sde": true}']).hyperparams == {"use_sde": True}


def test_hyperparams_cover_every_id():
    for algo in ("ppo", "sac", "td3", "crossq", "recurrent_ppo"):
        for env_id in hv_envs.ENV_IDS:
            hp = load_hyperparams(TrainArgs(algo=algo, env=env_id))
            assert hp["n_timesteps"] > 0 and "env_wrapper" in hp and hp["gamma"] == 0.995
    for env_id in hv_envs.ENV_IDS:
        hp = load_hyperparams(TrainArgs(algo="ppo", env=env_id, residual=True))
        assert hp["residual"]["critic_warmup_steps"] > 0
    with pytest.raises(ValueError, match="algo='a2c'"):
        train(TrainArgs(algo="a2c"))


def test_training_on_the_default_distribution_uses_the_batched_env(tmp_path, monkeypatch):
    import train.agents.sb3 as sb3_module
    from train.agents.vec_env import HypersonicSB3VecEnv

    original = sb3_module.load_hyperparams
    monkeypatch.setattr(
        sb3_module,
        "load_hyperparams",
        lambda args: {
            **original(args),  # with ppo.yml's TrainingDistribution: the batched env's episode sampler
            "n_steps": 32,
            "batch_size": 32,
            "n_epochs": 1,
            "n_envs": 4,
        },
    )
    seen = []
    make = sb3_module.make_vec_env
    monkeypatch.setattr(sb3_module, "make_vec_env", lambda *a, **kw: seen.append(make(*a, **kw)) or seen[-1])
    args = TrainArgs(
        "ppo", "HypersonicSensorFault-v0", 256, 0, out=str(tmp_path / "run"), eval_freq=0, progress_bar=False
    )
    train(args)
    assert isinstance(seen[0], HypersonicSB3VecEnv)
    assert json.loads((tmp_path / "run" / "config.json").read_text())["num_timesteps"] >= 256


def test_training_distribution_runs_batched_with_the_same_sampler():
    from train.agents.sb3 import make_vec_env
    from train.agents.training_env import TrainingDistribution, TrainingSampler
    from train.agents.vec_env import HypersonicSB3VecEnv

    wrappers = [(TrainingDistribution, {"target": "actuator", "episode_s": 1.0})]
    batched = make_vec_env("HypersonicActuatorFault-v0", 4, 0, {}, wrappers)
    assert isinstance(batched, HypersonicSB3VecEnv)
    sampler = batched.venv.episode_sampler
    assert isinstance(sampler, TrainingSampler) and (sampler.target, sampler.episode_s) == ("actuator", 1.0)
    batched.reset()
    kinds = {tuple(row) for row in batched.venv.core.fault_arrays()["kind"]}
    dummy = make_vec_env("HypersonicActuatorFault-v0", 4, 0, {}, wrappers, batched=False)
    assert type(dummy).__name__ == "DummyVecEnv"
    assert all(env.unwrapped.episode_sampler.target == "actuator" for env in dummy.envs)
    assert kinds <= {("", ""), ("gain", "gain")}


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


def test_training_prints_the_tensorboard_directory(our_run):
    assert f"TensorBoard log directory: {our_run / 'logs'}" in (our_run.parent / "stdout.txt").read_text()
    assert list((our_run / "logs").glob("events.out.tfevents.*"))


@pytest.mark.parametrize("backend", ["torch", "jax"])
def test_a_dead_reckoning_agent_observes_the_observer_and_ships_it(tmp_path, backend, tiny_off_policy):
    from train.agents.residual import DirectLaw

    if backend == "jax":
        pytest.importorskip("sbx")
    out = train(small(tmp_path, "td3", backend=backend, dead_reckoning=True))
    config = json.loads((out / "config.json").read_text())
    assert config["law"] == {"base": "none", "innovations": True} and config["residual"] is None
    env = gym.make("HypersonicSensorFault-v0", **config["env_kwargs"])
    agent = ZooAgent(out / "best" / "model.zip", "td3", env=env)
    law = DirectLaw(env, innovations=True)
    assert agent.model.observation_space.shape == (law.n_obs,) == (env.observation_space.shape[0] + 4,)
    obs = np.stack([env.reset(seed=s)[0] for s in range(3)])
    law.reset(3)
    seen = agent.normalize(law.observe(obs))
    expected = np.clip(agent.model.predict(seen, deterministic=True)[0], -1.0, 1.0)
    np.testing.assert_allclose(agent.predict(obs, episode_start=np.ones(3, bool))[0], expected, atol=1e-5)


def test_a_residual_cannot_also_observe_the_dead_reckoning():
    with pytest.raises(ValueError, match="residual and dead_reckoning are not allowed together"):
        train(TrainArgs(algo="ppo", residual=True, dead_reckoning=True))
