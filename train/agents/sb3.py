"""Train a stable-baselines3 agent on a hv_envs id.

    python -m train.agents.sb3 --algo {ppo,sac,td3,crossq,recurrent_ppo} --env <id> [--timesteps N] [--seed S]
                        [--backend {torch,jax}] [--residual | --dead-reckoning]
                        [--env-kwargs '{"observation": "full"}']
                        [--config FILE] [--out DIR] [--resume]

Hyper-parameters come from ``train/hyperparams/<algo>.yml`` (``residual_<algo>.yml`` with
``--residual``; rl-zoo format, keyed by env id) unless ``--config`` names another file. Training
envs are the batched vector env (``n_envs`` vehicles, vehicle ``i`` seeded ``seed + i``) drawing
the :class:`~train.agents.training_env.TrainingDistribution` per vehicle (faults over the design bounds,
randomized commands); observations (and, for PPO, rewards) are normalized by ``VecNormalize``,
whose statistics are saved with the model. ``--residual`` puts the agent on top of
``lqr_integral`` (:mod:`train.agents.residual`); ``--dead-reckoning`` adds an observer's outputs to
the agent's observation, no control law (:class:`~train.agents.residual.DirectLaw`: the
dead-reckoned error integral and the h, V innovations, which make a sensor gain observable to a
memoryless policy; the ``config.json`` key ``law`` says so). The run directory holds TensorBoard and CSV logs,
periodic checkpoints, ``validation.csv`` and ``best/`` (the lowest validation score,
:mod:`train.agents.validation`), the final ``model.zip``, ``obs_normalization.json``,
``vecnormalize.pkl`` and ``config.json`` (the resolved arguments, hyper-parameters, package
version, git revision, wall time and env-steps/s). Ctrl-C, or SIGTERM at the next env step, saves the model and a
checkpoint; ``--resume`` continues from the latest checkpoint with the step count preserved (an
off-policy run with its replay buffer: the latest checkpoint's is kept beside it).

``--backend jax`` trains SAC, TD3 or CrossQ with sbx, SB3's JAX edition (the optional extra
``hv-ftc-bench[sbx]``; same API, faster gradient updates). Its checkpoints are sbx zips; the
models in ``best/`` and the run directory are SB3 (torch) zips holding the trained actor
(:mod:`train.agents.sbx_export`), so the shipped agent flies without JAX, and validation flies that
converted actor. sbx explores with a plain Gaussian (no gSDE): a recipe with ``use_sde`` is refused.
CrossQ trains with the jax backend only.
"""

from __future__ import annotations

import argparse
import ast
import functools
import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

import hv_envs
from train import HYPERPARAMS_DIR
from train.agents.stopping import StopRequest, stop_callback
from train.eval.provenance import git_revision

__all__ = ["TrainArgs", "main", "make_vec_env", "parse_hyperparameter", "train", "write_obs_normalization"]

ALGOS = ("ppo", "sac", "td3", "crossq", "recurrent_ppo")
VEC_ENVS = ("batched", "dummy")
BACKENDS = ("torch", "jax")
#: Algorithms sbx trains (``backend="jax"``).
JAX_ALGOS = ("sac", "td3", "crossq")
OFF_POLICY = ("sac", "td3", "crossq")


@dataclass
class TrainArgs:
    """Arguments of one training run."""

    algo: str = "ppo"
    """Algorithm: ppo, sac, td3, crossq (backend jax) or recurrent_ppo."""
    env: str = "HypersonicSensorFault-v0"
    """Registered hv_envs id."""
    timesteps: int | None = None
    """Total environment steps (default: n_timesteps of the hyper-parameter file)."""
    seed: int = 0
    """Seed of the agent, of torch/numpy and (plus the rank) of every training env."""
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    """Extra gym.make kwargs (merged over the hyper-parameter file's env_kwargs)."""
    config: str | None = None
    """Hyper-parameter file (rl-zoo format); default train/hyperparams/<algo>.yml (residual: residual_<algo>.yml)."""
    out: str | None = None
    """Run directory; default runs/sb3/<algo>_<env>_s<seed>."""
    resume: bool = False
    """Continue from the latest checkpoint in the run directory."""
    eval_freq: int = 50_000
    """Score on the validation set (train.agents.validation) every this many steps and keep the best (0: never)."""
    checkpoint_freq: int = 20_000
    """Checkpoint every this many steps."""
    progress_bar: bool = True
    """Show a progress bar."""
    vec_env: str = "batched"
    """Training envs: "batched" (the vector env) or "dummy" (a DummyVecEnv of single envs)."""
    residual: bool = False
    """Train a residual agent on top of lqr_integral (train.agents.residual; bounds: the file's ``residual`` key)."""
    dead_reckoning: bool = False
    """Observe the dead reckoning's integral and innovations (train.agents.residual.DirectLaw); not with residual."""
    backend: str = "torch"
    """"torch" (stable-baselines3) or "jax" (sbx: sac, td3, crossq; the actor ships as an SB3 zip)."""
    hyperparams: dict[str, Any] = field(default_factory=dict)
    """Hyper-parameters replacing the file's (values as rl-zoo writes them; a recipe variant of the ablation)."""


def load_hyperparams(args: TrainArgs) -> dict[str, Any]:
    """The hyper-parameters of ``args.env`` from the rl-zoo file (a copy, keys as in rl-zoo)."""
    default = f"residual_{args.algo}.yml" if args.residual else f"{args.algo}.yml"
    path = Path(args.config) if args.config else HYPERPARAMS_DIR / default
    table = yaml.safe_load(path.read_text())
    if args.env not in table:
        raise ValueError(f"{path} has no entry for env {args.env!r}; it has {sorted(table)}")
    return {**table[args.env], **args.hyperparams}


def default_env_kwargs(env_id: str) -> dict[str, Any]:
    """The zoo agents' gym.make kwargs from ``train/hyperparams/env_kwargs.yml``."""
    table = yaml.safe_load((HYPERPARAMS_DIR / "env_kwargs.yml").read_text())
    return dict(table.get(env_id, {}))


#: Names a hyper-parameter string may use (rl-zoo writes ``"dict(activation_fn=nn.ReLU, net_arch=[64])"``):
#: ``dict`` and the activation modules of ``torch.nn`` (as ``nn.X`` or ``th.nn.X``), nothing else.
TORCH_ACTIVATIONS = ("ReLU", "Tanh", "ELU", "LeakyReLU", "SiLU", "GELU", "Sigmoid", "Softplus", "Identity")


def _parse_node(node: ast.AST, text: str) -> Any:
    """Evaluate one node of the whitelisted grammar: literals, ``dict(k=v, ...)`` and ``nn.<activation>``."""
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict":
        if node.args or any(k.arg is None for k in node.keywords):
            raise ValueError(f"hyper-parameter {text!r}: dict(...) takes keyword arguments only")
        return {k.arg: _parse_node(k.value, text) for k in node.keywords}
    if isinstance(node, ast.List):
        return [_parse_node(e, text) for e in node.elts]
    if isinstance(node, ast.Tuple):
        return tuple(_parse_node(e, text) for e in node.elts)
    if isinstance(node, ast.Dict) and None not in node.keys:
        return {_parse_node(k, text): _parse_node(v, text) for k, v in zip(node.keys, node.values, strict=True)}
    if isinstance(node, ast.Attribute):
        dotted = ast.unparse(node)
        module, _, name = dotted.rpartition(".")
        if module in ("nn", "th.nn", "torch.nn") and name in TORCH_ACTIVATIONS:
            import torch.nn

            return getattr(torch.nn, name)
        raise ValueError(
            f"hyper-parameter {text!r}: {dotted!r} is not allowed; "
            f"allowed names: dict, nn.<{'|'.join(TORCH_ACTIVATIONS)}>"
        )
    try:  # numbers, strings, booleans, None, signed numbers
        return ast.literal_eval(node)
    except ValueError:
        raise ValueError(
            f"hyper-parameter {text!r}: {ast.unparse(node)!r} is not allowed; allowed: Python literals, "
            f"dict(key=value, ...) and nn.<{'|'.join(TORCH_ACTIVATIONS)}>"
        ) from None


def parse_hyperparameter(value: Any) -> Any:
    """A hyper-parameter value as rl-zoo writes it, parsed without ``eval``.

    rl-zoo writes some values as Python expressions in strings (``"dict(net_arch=[64])"``,
    ``"{'norm_obs': True}"``, ``"lin_3e-4"``). Strings that open with ``dict(``, ``[``, ``{`` or
    ``(`` are parsed by a whitelisted grammar: Python literals, ``dict(key=value, ...)`` and
    ``nn.<activation>`` (:data:`TORCH_ACTIVATIONS`); ``"lin_<x>"`` is a linear schedule from x to
    0. Other values pass unchanged.

    Raises
    ------
    ValueError
        If the string uses anything else (a call, a name, an import, an operator).

    Examples
    --------
    >>> parse_hyperparameter("dict(log_std_init=-2.0, net_arch=dict(pi=[64, 64], vf=[64]))")
    {'log_std_init': -2.0, 'net_arch': {'pi': [64, 64], 'vf': [64]}}
    >>> parse_hyperparameter("[__import__('os').getpid()]")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: hyper-parameter "[__import__('os').getpid()]": "__import__('os').getpid()" is not allowed; ...
    """
    if isinstance(value, str) and value.startswith("lin_"):
        start = float(value.removeprefix("lin_"))
        return lambda progress: progress * start
    if isinstance(value, str) and value.startswith(("dict(", "[", "{", "(")):
        try:
            tree = ast.parse(value, mode="eval")
        except SyntaxError as err:
            raise ValueError(f"hyper-parameter {value!r} is not a Python expression ({err.msg})") from None
        return _parse_node(tree.body, value)
    return value


def _wrappers(spec: list[dict[str, dict[str, Any]]] | None) -> list[tuple[type, dict[str, Any]]]:
    """rl-zoo's ``env_wrapper`` list: ``[{"module.Class": {kwargs}}, ...]``."""
    import importlib

    out = []
    for item in spec or []:
        ((path, kwargs),) = item.items()
        module, _, name = path.rpartition(".")
        out.append((getattr(importlib.import_module(module), name), dict(kwargs or {})))
    return out


def make_vec_env(
    env_id: str, n_envs: int, seed: int, env_kwargs: dict[str, Any], wrappers: list, batched: bool = True
) -> Any:
    """``n_envs`` training envs, env ``i`` seeded ``seed + i``.

    Batched (default): the vector env through the SB3 adapter
    (:func:`train.agents.vec_env.make_sb3_vec_env`), with rl-zoo's
    :class:`~train.agents.training_env.TrainingDistribution` wrapper turned into the vector env's
    ``episode_sampler`` (the same rule, drawn per vehicle). Any other wrapper, or
    ``batched=False``: a ``DummyVecEnv`` of ``gym.make(env_id, **env_kwargs)``, then
    ``Monitor``, then the wrappers (as rl-zoo orders them).
    """
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    from train.agents.training_env import TrainingDistribution, TrainingSampler

    others = [(cls, kwargs) for cls, kwargs in wrappers if cls is not TrainingDistribution]
    if batched and not others:
        from train.agents.vec_env import make_sb3_vec_env

        samplers = [TrainingSampler(**kwargs) for cls, kwargs in wrappers if cls is TrainingDistribution]
        kwargs = {**env_kwargs, "episode_sampler": samplers[-1]} if samplers else env_kwargs
        vec = make_sb3_vec_env(env_id, n_envs, **kwargs)
        vec.seed(seed)
        return vec

    def factory(rank: int):
        def make() -> gym.Env:
            env = Monitor(gym.make(env_id, **env_kwargs))
            for cls, kwargs in wrappers:
                env = cls(env, **kwargs)
            env.reset(seed=seed + rank)
            return env

        return make

    vec = DummyVecEnv([factory(i) for i in range(n_envs)])
    vec.seed(seed)
    return vec


def write_obs_normalization(vec_normalize: Any, path: Path) -> None:
    """Save a ``VecNormalize``'s observation statistics as JSON (what the zoo's agent loader reads)."""
    rms = vec_normalize.obs_rms
    data = {"mean": rms.mean.tolist(), "var": rms.var.tolist(), "epsilon": vec_normalize.epsilon}
    path.write_text(json.dumps({**data, "clip_obs": vec_normalize.clip_obs}))


def _algorithm(name: str, backend: str = "torch") -> type:
    import stable_baselines3 as sb3

    if backend == "jax":
        try:
            import sbx
        except ImportError as err:  # pragma: no cover - sbx is the optional extra
            raise ValueError("backend='jax' needs sbx: pip install 'hv-ftc-bench[sbx]'") from err
        return {"sac": sbx.SAC, "td3": sbx.TD3, "crossq": sbx.CrossQ}[name]
    if name == "recurrent_ppo":
        try:
            from sb3_contrib import RecurrentPPO
        except ImportError as err:  # pragma: no cover - sb3-contrib is in the train extra
            raise ValueError("algo='recurrent_ppo' needs sb3-contrib: pip install 'hv-ftc-bench[train]'") from err
        return RecurrentPPO
    return {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[name]


def _save_run(model: Any, directory: Path) -> None:
    """The model and its observation normalization (``vecnormalize.pkl`` and JSON) into ``directory``.

    An sbx model is written as the SB3 zip of its actor (``model.zip``, what flies) and as
    itself (``sbx_model.zip``).
    """
    from stable_baselines3.common.vec_env import VecNormalize

    from train.agents.sbx_export import is_sbx, save_as_sb3

    directory.mkdir(parents=True, exist_ok=True)
    if is_sbx(model):
        save_as_sb3(model, directory / "model.zip")
        model.save(directory / "sbx_model.zip")
    else:
        model.save(directory / "model.zip")
    if isinstance(model.get_env(), VecNormalize):
        vn = model.get_env()
        vn.save(str(directory / "vecnormalize.pkl"))
        write_obs_normalization(vn, directory / "obs_normalization.json")


def make_batched_act(
    model: Any,
    env_id: str,
    env_kwargs: dict[str, Any],
    law: dict[str, Any] | None,
    normalize: Callable[[np.ndarray], np.ndarray] | None = None,
) -> Any:
    """The trained policy as a batched ``act(obs, starts)`` on the env's observation (train.agents.validation).

    ``law``: :func:`train.agents.residual.law_description`'s, or None. ``normalize``: the observation
    normalization; None takes the model's env's (a ``VecNormalize``, else none).
    """
    from stable_baselines3.common.vec_env import VecNormalize

    from train.agents.sbx_export import is_sbx

    if normalize is None:
        venv = model.get_env()
        normalize = venv.normalize_obs if isinstance(venv, VecNormalize) else (lambda o: o)
    if is_sbx(model):  # fly what ships: the actor converted to SB3, in numpy (train.agents.inference)
        from train.agents.inference import numpy_actor
        from train.agents.sbx_export import to_sb3

        actor = numpy_actor(to_sb3(model))
        if law is None:
            return lambda obs, starts: actor.predict(normalize(obs), deterministic=True)[0]
    else:
        actor = model
    if law is not None:
        from train.agents.residual import ResidualAgent, make_law

        agent = ResidualAgent(actor, make_law(gym.make(env_id, **env_kwargs), law), normalize)
        return lambda obs, starts: agent.predict(obs, episode_start=starts)[0]
    recurrent = {"state": None}

    def act(obs: np.ndarray, starts: np.ndarray) -> np.ndarray:
        action, recurrent["state"] = model.predict(
            normalize(obs), state=recurrent["state"], episode_start=starts, deterministic=True
        )
        return action

    return act


@functools.cache
def _checkpoint_class() -> type:
    """The checkpoint callback's class, built on first use (SB3 imports torch; importing this module does not)."""
    from stable_baselines3.common.callbacks import CheckpointCallback

    class LatestReplayBufferCheckpoint(CheckpointCallback):
        """SB3's ``CheckpointCallback`` that keeps only the latest checkpoint's replay buffer.

        A resumed off-policy run needs its buffer (else it restarts from an empty one), and one
        buffer of 300 k transitions takes a hundred MB or so: one per checkpoint would fill the
        disk. :meth:`save_now` checkpoints off the schedule (what an interrupted run resumes from).
        """

        def _on_step(self) -> bool:
            if self.n_calls % self.save_freq == 0:
                self.save_now()
            return True

        def save_now(self) -> None:
            """Save the normalization, (off-policy) the replay buffer and the model now; then drop older buffers.

            The model zip comes last: a resume takes the latest zip, so a kill while saving leaves
            the previous checkpoint, complete, as the latest.
            """
            self.num_timesteps = self.model.num_timesteps  # an interrupt can come between a step and its callback
            if self.save_vecnormalize and self.model.get_vec_normalize_env() is not None:
                self.model.get_vec_normalize_env().save(self._checkpoint_path("vecnormalize_", extension="pkl"))
            buffer = None
            if self.save_replay_buffer and getattr(self.model, "replay_buffer", None) is not None:
                buffer = Path(self._checkpoint_path("replay_buffer_", extension="pkl"))
                self.model.save_replay_buffer(buffer)
            self.model.save(self._checkpoint_path(extension="zip"))
            if buffer is not None:
                for old in buffer.parent.glob(f"{self.name_prefix}_replay_buffer_*_steps.pkl"):
                    if old != buffer:
                        old.unlink()

    return LatestReplayBufferCheckpoint


def LatestReplayBufferCheckpoint(*args: Any, **kwargs: Any) -> Any:  # named as the class it builds
    """SB3's ``CheckpointCallback`` keeping only the latest replay buffer, with ``save_now()``."""
    return _checkpoint_class()(*args, **kwargs)


def train(args: TrainArgs) -> Path:
    """Run one training; return the run directory."""
    import torch
    from stable_baselines3.common.callbacks import CallbackList
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.utils import set_random_seed
    from stable_baselines3.common.vec_env import VecNormalize

    from train.agents.validation import ValidationCallback

    if args.algo not in ALGOS:
        raise ValueError(f"algo={args.algo!r} is not allowed; allowed: {ALGOS}")
    if args.backend not in BACKENDS:
        raise ValueError(f"backend={args.backend!r} is not allowed; allowed: {BACKENDS}")
    if args.backend == "jax" and (args.algo not in JAX_ALGOS or args.residual):
        raise ValueError(f"backend='jax' trains algo in {JAX_ALGOS} without --residual; got algo={args.algo!r}")
    if args.algo == "crossq" and args.backend != "jax":
        raise ValueError("algo='crossq' trains with backend='jax' (sbx): its actor converts to an SB3 SAC zip")
    if args.env not in hv_envs.ENV_IDS:
        raise ValueError(f"env={args.env!r} is not a hv_envs id; allowed: {sorted(hv_envs.ENV_IDS)}")
    hp = load_hyperparams(args)
    raw_hp = dict(hp)
    n_timesteps = int(args.timesteps or hp.pop("n_timesteps", 100_000))
    hp.pop("n_timesteps", None)
    n_envs = int(hp.pop("n_envs", 1))
    normalize = parse_hyperparameter(hp.pop("normalize", False))
    wrappers = _wrappers(hp.pop("env_wrapper", None))
    noise_type, noise_std = hp.pop("noise_type", None), float(hp.pop("noise_std", 0.1))
    residual_hp = hp.pop("residual", None)
    residual = {"ref_bound": 1.0, "input_bound": 0.2, **(residual_hp or {})} if args.residual else None
    warmup = int(residual.pop("critic_warmup_steps", 0)) if residual is not None else 0
    from train.agents.residual import law_description

    law = law_description(residual, args.dead_reckoning)
    env_kwargs = {**default_env_kwargs(args.env), **hp.pop("env_kwargs", {}), **args.env_kwargs}
    policy = hp.pop("policy", "MlpPolicy")
    algo_kwargs = {k: parse_hyperparameter(v) for k, v in hp.items()}
    if args.backend == "jax" and algo_kwargs.get("use_sde"):
        # sbx accepts use_sde and explores with a plain Gaussian all the same: say so instead
        raise ValueError("use_sde: sbx (backend='jax') has no state-dependent exploration; set use_sde: false")
    if noise_type == "normal":
        from stable_baselines3.common.noise import NormalActionNoise

        n_act = 4 if residual is not None else 2
        algo_kwargs["action_noise"] = NormalActionNoise(np.zeros(n_act), noise_std * np.ones(n_act))
    kind = args.algo + ("_residual" if residual is not None else "_dr" if args.dead_reckoning else "")
    out = Path(args.out or Path("runs") / "sb3" / f"{kind}_{args.env}_s{args.seed}")
    out.mkdir(parents=True, exist_ok=True)

    set_random_seed(args.seed)
    torch.set_num_threads(1)
    if args.vec_env not in VEC_ENVS:
        raise ValueError(f"vec_env={args.vec_env!r} is not allowed; allowed: {VEC_ENVS}")
    venv = make_vec_env(args.env, n_envs, args.seed, env_kwargs, wrappers, batched=args.vec_env == "batched")
    if law is not None:
        from train.agents.residual import ResidualVecEnv, make_law

        venv = ResidualVecEnv(venv, make_law(gym.make(args.env, **env_kwargs), law))
    normalize_kwargs = normalize if isinstance(normalize, dict) else ({} if normalize else None)
    checkpoints = sorted(out.glob("checkpoints/model_*_steps.zip"), key=lambda p: int(p.stem.split("_")[-2]))
    cls = _algorithm(args.algo, args.backend)
    if args.resume and checkpoints:
        latest = checkpoints[-1]
        steps = latest.stem.split("_")[-2]
        vecnormalize = out / "checkpoints" / f"model_vecnormalize_{steps}_steps.pkl"
        if vecnormalize.is_file():
            venv = VecNormalize.load(str(vecnormalize), venv)
        model = cls.load(str(latest), env=venv, device="cpu")
        buffer = out / "checkpoints" / f"model_replay_buffer_{steps}_steps.pkl"
        if hasattr(model, "replay_buffer"):
            if buffer.is_file():
                model.load_replay_buffer(str(buffer))
            else:
                print(f"warning: {buffer} is missing: the resumed run starts with an empty replay buffer", flush=True)
    else:
        if normalize_kwargs is not None:
            venv = VecNormalize(venv, gamma=algo_kwargs.get("gamma", 0.99), **normalize_kwargs)
        model = cls(policy, venv, seed=args.seed, device="cpu", verbose=0, **algo_kwargs)
        if residual is not None:
            from train.agents.residual import zero_last_layer

            zero_last_layer(model)  # the agent starts as exactly lqr_integral
    formats = ["csv"]
    try:
        import tensorboard  # noqa: F401

        formats.append("tensorboard")
    except ImportError:
        pass
    progress = out / "logs" / "progress.csv"
    if args.resume and progress.is_file():  # SB3's CSV logger truncates: keep the earlier segment's log
        progress.rename(progress.with_name(f"progress_until_{model.num_timesteps}.csv"))
    model.set_logger(configure(str(out / "logs"), formats))
    if "tensorboard" in formats:
        print(f"TensorBoard log directory: {out / 'logs'}  (tensorboard --logdir {out / 'logs'})", flush=True)
    else:
        print(f"CSV log directory: {out / 'logs'} (tensorboard is not installed)", flush=True)

    checkpoint = LatestReplayBufferCheckpoint(
        max(args.checkpoint_freq // n_envs, 1),
        str(out / "checkpoints"),
        name_prefix="model",
        save_vecnormalize=True,
        save_replay_buffer=args.algo in OFF_POLICY,
    )
    callbacks = [checkpoint]
    if warmup:
        from train.agents.residual import CriticWarmup

        callbacks.append(CriticWarmup(warmup))
    if args.eval_freq:
        validation = ValidationCallback(
            args.env,
            env_kwargs,
            lambda m: make_batched_act(m, args.env, env_kwargs, law),
            out,
            args.eval_freq,
            lambda directory: _save_run(model, directory),
        )
        callbacks.append(validation)
    config = {
        "args": asdict(args),
        "hyperparams": raw_hp,
        "n_timesteps": n_timesteps,
        "env_kwargs": env_kwargs,
        "residual": residual,
        "law": law,
        "critic_warmup_steps": warmup,
        "backend": args.backend,
        "package_version": hv_envs.__version__,
        "git_revision": git_revision(),
    }
    previous = out / "config.json"
    earlier_wall = 0.0
    if args.resume and previous.is_file():
        earlier_wall = float(json.loads(previous.read_text()).get("wall_time_s") or 0.0)
    config["wall_time_s"] = earlier_wall  # carried over even if this segment dies before its end
    (out / "config.json").write_text(json.dumps(config, indent=2, sort_keys=True, default=str))
    started = time.perf_counter()

    with StopRequest() as stop:  # also over the final saves: a SIGTERM there waits for them
        try:
            try:
                remaining = max(n_timesteps - model.num_timesteps, 0)
                model.learn(
                    remaining,
                    callback=CallbackList([*callbacks, stop_callback(stop)]),
                    reset_num_timesteps=not args.resume,
                    progress_bar=args.progress_bar,
                )
            except KeyboardInterrupt:
                stop.requested = True
            if stop.requested:
                print(f"interrupted at {model.num_timesteps} steps; saving a checkpoint to resume from")
            elif args.eval_freq:
                validation.validate()  # the final policy is a candidate too
            checkpoint.save_now()  # a longer run of the same directory resumes from the end, replay buffer and all
        finally:
            wall = earlier_wall + time.perf_counter() - started
            config["wall_time_s"] = wall
            config["env_steps_per_s"] = int(model.num_timesteps) / wall if wall > 0 else None
            (out / "config.json").write_text(json.dumps(config, indent=2, sort_keys=True, default=str))
            _save_run(model, out)
            config["num_timesteps"] = int(model.num_timesteps)  # only once the model is saved: the run counts as done
            (out / "config.json").write_text(json.dumps(config, indent=2, sort_keys=True, default=str))
            if (out / "best").is_dir():
                (out / "best" / "config.json").write_text(json.dumps(config, indent=2, sort_keys=True, default=str))
    return out


def _json_object(text: str) -> dict[str, Any]:
    """``--env-kwargs``, ``--hyperparams``: a JSON object."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as err:
        raise argparse.ArgumentTypeError(f"{text!r} is not JSON ({err.msg})") from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(f'{text!r} must be a JSON object, like \'{{"observation": "full"}}\'')
    return value


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``python -m train.agents.sb3`` (every flag documented)."""
    defaults = TrainArgs()
    parser = argparse.ArgumentParser(
        prog="python -m train.agents.sb3",
        description=__doc__.splitlines()[0],
    )
    parser.add_argument("--algo", default=defaults.algo, choices=ALGOS, help="algorithm (default: %(default)s)")
    parser.add_argument(
        "--env",
        default=defaults.env,
        choices=sorted(hv_envs.ENV_IDS),
        metavar="ID",
        help="env id to train on: %(choices)s (default: %(default)s)",
    )
    parser.add_argument(
        "--timesteps", type=int, default=None, help="total env steps (default: n_timesteps of the hyper-parameter file)"
    )
    parser.add_argument(
        "--seed",
        type=int,
        default=defaults.seed,
        help="seed of the agent and (plus rank) of each env (default: %(default)s)",
    )
    parser.add_argument(
        "--env-kwargs",
        type=_json_object,
        default={},
        help="extra gym.make kwargs as a JSON object, merged over train/hyperparams/env_kwargs.yml (default: none)",
    )
    parser.add_argument(
        "--hyperparams",
        type=_json_object,
        default={},
        help="hyper-parameters replacing the file's, as a JSON object, like '{\"use_sde\": false}' (default: none)",
    )
    parser.add_argument(
        "--config", default=None, help="hyper-parameter file in rl-zoo format (default: train/hyperparams/<algo>.yml)"
    )
    parser.add_argument("--out", default=None, help="run directory (default: runs/sb3/<algo>_<env>_s<seed>)")
    parser.add_argument("--resume", action="store_true", help="continue from the run directory's latest checkpoint")
    parser.add_argument(
        "--eval-freq",
        type=int,
        default=defaults.eval_freq,
        help="score on the validation set every N steps and keep the best in <out>/best, 0: never "
        "(default: %(default)s)",
    )
    parser.add_argument(
        "--checkpoint-freq",
        type=int,
        default=defaults.checkpoint_freq,
        help="save a checkpoint every N steps (default: %(default)s)",
    )
    parser.add_argument(
        "--progress-bar",
        action=argparse.BooleanOptionalAction,
        default=defaults.progress_bar,
        help="show a progress bar, needs tqdm and rich (default: on)",
    )
    parser.add_argument(
        "--vec-env",
        default=defaults.vec_env,
        choices=VEC_ENVS,
        help="training envs: the batched vector env or a DummyVecEnv of single envs (default: %(default)s)",
    )
    parser.add_argument(
        "--backend",
        default=defaults.backend,
        choices=BACKENDS,
        help="torch: stable-baselines3; jax: sbx for sac, td3, crossq (optional extra hv-ftc-bench[sbx]; the "
        "actor ships as an SB3 zip) (default: %(default)s)",
    )
    parser.add_argument(
        "--residual",
        action="store_true",
        help="train a residual agent on top of lqr_integral (train.agents.residual; needs observation='full')",
    )
    parser.add_argument(
        "--dead-reckoning",
        action="store_true",
        help="observe the dead reckoning's error integral and h, V innovations, no base law "
        "(train.agents.residual.DirectLaw; needs observation='full'; not with --residual)",
    )
    return parser


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    a = build_parser().parse_args(argv)
    out = train(
        TrainArgs(
            a.algo,
            a.env,
            a.timesteps,
            a.seed,
            a.env_kwargs,
            a.config,
            a.out,
            a.resume,
            a.eval_freq,
            a.checkpoint_freq,
            a.progress_bar,
            a.vec_env,
            a.residual,
            a.dead_reckoning,
            a.backend,
            a.hyperparams,
        )
    )
    print(f"saved to {out}")


if __name__ == "__main__":
    main()
