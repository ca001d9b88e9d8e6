"""Loading trained agents: what a run directory says about its model, and the model behind SB3's ``predict``.

A model is read with its run's env kwargs and observation normalization, from a
``python -m train.agents.sb3`` run or a zoo agent (``config.json``, ``obs_normalization.json`` or
``vecnormalize.pkl``), or from an rl-zoo3 run (``<env_id>/config.yml``, ``args.yml``,
``env_kwargs.yml``, ``vecnormalize.pkl``). Loading a model unpickles objects from its zip (and
from ``vecnormalize.pkl``), which can run code: only load models you trust, as for
``stable_baselines3`` itself.
"""

from __future__ import annotations

import itertools
import json
import re
import zipfile
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["AgentRun", "ZooAgent", "check_observation_space", "observation_shape", "read_agent_run", "read_yaml"]


@dataclass(frozen=True)
class AgentRun:
    """What a training run says about one of its models: algorithm, env and observation normalization.

    Read by :func:`read_agent_run` from the model's directory: a ``python -m train.agents.sb3`` run or
    a zoo agent (``config.json``, ``obs_normalization.json`` or ``vecnormalize.pkl``), or an
    rl-zoo3 run (``<env_id>/config.yml``, ``args.yml``, ``env_kwargs.yml``, ``vecnormalize.pkl``).
    """

    model_path: Path
    source: str
    """``"hv-ftc-bench run"``, ``"rl-zoo3 run"`` or ``"bare model"`` (nothing found beside it)."""
    algo: str | None = None
    env_id: str | None = None
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    obs_mean: np.ndarray | None = None
    """Observation normalization (``VecNormalize``): mean, variance, epsilon and clip; None if not normalized."""
    obs_var: np.ndarray | None = None
    epsilon: float = 1e-8
    clip_obs: float = 10.0
    law: dict[str, Any] | None = None
    """What the model acts through (:func:`train.agents.residual.make_law`'s description: a residual's base
    law and bounds, or the observer of a policy observing the dead reckoning); None: the model acts alone."""


@cache
def _rl_zoo_loader() -> type:
    """A ``yaml.SafeLoader`` that also reads rl-zoo3's ``OrderedDict`` dumps (``config.yml``, ``args.yml``) as dicts.

    Every other Python tag stays refused, as in ``yaml.safe_load``.
    """
    import yaml

    class RlZooLoader(yaml.SafeLoader):
        pass

    def ordered_dict(loader: yaml.SafeLoader, node: yaml.Node) -> dict[str, Any]:
        (pairs,) = loader.construct_sequence(node, deep=True)
        return {key: value for key, value in pairs}

    RlZooLoader.add_constructor("tag:yaml.org,2002:python/object/apply:collections.OrderedDict", ordered_dict)
    return RlZooLoader


def read_yaml(path: Path) -> dict[str, Any]:
    """An rl-zoo3 yml file as a dict (``{}`` if empty); a ValueError naming the file if it is not readable."""
    import yaml

    try:
        return yaml.load(path.read_text(), Loader=_rl_zoo_loader()) or {}  # noqa: S506  (a SafeLoader subclass)
    except yaml.YAMLError as err:
        raise ValueError(f"{path}: not a readable rl-zoo3 yml file ({err})") from None


def _read_zip_data(path: Path) -> dict[str, Any]:
    """The JSON ``data`` entry of an SB3 zip; a ValueError naming the file if it is not one."""
    try:
        with zipfile.ZipFile(path) as archive:
            return json.loads(archive.read("data").decode())
    except (zipfile.BadZipFile, KeyError, UnicodeDecodeError, json.JSONDecodeError, OSError) as err:
        raise ValueError(
            f"policy {str(path)!r} is not a stable-baselines3 model zip (an archive with a JSON 'data' entry): "
            f"{type(err).__name__}: {err}"
        ) from None


def observation_shape(path: Path) -> tuple[int, ...] | None:
    """The model's observation shape as SB3 writes it into ``data`` (None if it cannot be read without unpickling)."""
    space = _read_zip_data(path).get("observation_space", {})
    shape = space.get("_shape") if isinstance(space, dict) else None
    return tuple(shape) if shape is not None else None


def _normalization_from_vecnormalize(path: Path) -> dict[str, Any]:
    import pickle

    try:
        with path.open("rb") as handle:
            vec_normalize = pickle.load(handle)  # noqa: S301  (as trusted as the model zip itself; see the README)
    except Exception as err:  # noqa: BLE001  (a broken pickle raises anything)
        raise ValueError(f"{path}: cannot read the VecNormalize statistics ({type(err).__name__}: {err})") from None
    if not getattr(vec_normalize, "norm_obs", True):
        return {}
    rms = vec_normalize.obs_rms
    return {
        "obs_mean": np.asarray(rms.mean),
        "obs_var": np.asarray(rms.var),
        "epsilon": float(vec_normalize.epsilon),
        "clip_obs": float(vec_normalize.clip_obs),
    }


def _normalization(directories: list[Path], model_path: Path) -> dict[str, Any]:
    """A checkpoint's own statistics first, then JSON statistics (no unpickling), then ``vecnormalize.pkl``.

    SB3's ``CheckpointCallback`` names a checkpoint ``<prefix>_<N>_steps.zip`` and its statistics
    ``<prefix>_vecnormalize_<N>_steps.pkl`` (``model_`` in our runs, ``rl_model_`` in rl-zoo3's).
    """
    checkpoint = re.fullmatch(r"(.+)_(\d+)_steps", model_path.stem)
    candidates = []
    if checkpoint is not None:
        candidates.append(model_path.with_name(f"{checkpoint[1]}_vecnormalize_{checkpoint[2]}_steps.pkl"))
    candidates += [d / name for d in directories for name in ("obs_normalization.json", "vecnormalize.pkl")]
    for path in candidates:
        if path.suffix == ".json" and path.is_file():
            data = json.loads(path.read_text())
            return {
                "obs_mean": np.asarray(data["mean"]),
                "obs_var": np.asarray(data["var"]),
                "epsilon": float(data["epsilon"]),
                "clip_obs": float(data["clip_obs"]),
            }
        if path.is_file():
            return _normalization_from_vecnormalize(path)
    return {}


def _rl_zoo_params_dir(model_path: Path) -> Path | None:
    """rl-zoo3 saves ``<run>/<env_id>.zip`` (and best_model.zip, checkpoints) beside ``<run>/<env_id>/args.yml``."""
    for directory in (model_path.parent, model_path.parent.parent):
        subdirs = [d for d in sorted(directory.iterdir()) if d.is_dir() and (d / "config.yml").is_file()]
        if subdirs:
            return subdirs[0]
    return None


def read_agent_run(model_path: Path) -> AgentRun:
    """Read what the run directory of ``model_path`` says about the model (see :class:`AgentRun`).

    Raises
    ------
    ValueError
        If the file does not exist or is not an SB3 model zip, naming the file.
    """
    model_path = Path(model_path)
    if not model_path.is_file():
        raise ValueError(f"policy {str(model_path)!r}: no such SB3 model file")
    _read_zip_data(model_path)
    directories = [model_path.parent, model_path.parent.parent]  # the run, or the run of a checkpoint
    for directory in directories:
        config_path = directory / "config.json"
        if config_path.is_file():
            from train.agents.residual import law_description

            config = json.loads(config_path.read_text())
            args = config.get("args", {})
            law = config.get("law") or law_description(config.get("residual"), False)  # older runs: no "law"
            return AgentRun(
                model_path,
                "hv-ftc-bench run",
                args.get("algo"),
                args.get("env"),
                dict(config.get("env_kwargs", {})),
                **_normalization(directories, model_path),
                law=law,
            )
    params = _rl_zoo_params_dir(model_path)
    if params is not None:
        args = read_yaml(params / "args.yml") if (params / "args.yml").is_file() else {}
        hyperparams = read_yaml(params / "config.yml")
        env_kwargs = dict(hyperparams.get("env_kwargs") or {})
        if (params / "env_kwargs.yml").is_file():
            env_kwargs.update(read_yaml(params / "env_kwargs.yml"))
        env_kwargs.update(args.get("env_kwargs") or {})
        normalization = _normalization([params], model_path) if hyperparams.get("normalize") else {}
        return AgentRun(
            model_path, "rl-zoo3 run", args.get("algo"), args.get("env", params.name), env_kwargs, **normalization
        )
    return AgentRun(model_path, "bare model", **_normalization([model_path.parent], model_path))


def _env_kwargs_giving(shape: tuple[int, ...], env: Any) -> list[dict[str, Any]]:
    """The observation kwargs under which ``env``'s id observes ``shape`` (to say what a model needs)."""
    import gymnasium as gym

    found = []
    options = itertools.product(("outputs", "full"), (False, True), (False, True), (False, True))
    for observation, last_action, rates, acceleration in options:
        kwargs = {"observation": observation, "include_last_action": last_action}
        if rates:
            kwargs.update(reference_rate=True, output_rates=True)
        if acceleration:
            kwargs.update(reference_acceleration=True)
        if gym.make(env.spec.id, **kwargs).observation_space.shape == shape:
            found.append(kwargs)
    return found


def check_observation_space(run: AgentRun, model_shape: tuple[int, ...] | None, env: Any) -> None:
    """Fail early when the model cannot read ``env``'s observations.

    Raises
    ------
    ValueError
        If the shapes differ, saying which env kwargs the model needs.
    """
    env_shape = env.observation_space.shape
    if model_shape is None or tuple(model_shape) == tuple(env_shape):
        return
    needs = run.env_kwargs or (_env_kwargs_giving(tuple(model_shape), env) if env.spec is not None else [])
    raise ValueError(
        f"policy {str(run.model_path)!r} ({run.source}) observes shape {tuple(model_shape)} but the env "
        f"{getattr(env.spec, 'id', env)} gives {tuple(env_shape)}; the model needs env kwargs {needs or 'unknown'}"
        + ("" if run.env_kwargs else " (none were found beside the model: pass them with the env)")
    )


class ZooAgent:
    """An SB3 model with its run's observation normalization, behind the shared ``predict``.

    The actions come from the model's actor rebuilt in numpy where its layers allow
    (:func:`train.agents.inference.numpy_actor`: every row computed alone, so a vehicle's
    episode does not depend on the batch it flies in), else from SB3's own ``predict``. Loading a
    model unpickles objects from its zip (and from ``vecnormalize.pkl``): only load models you
    trust, as for ``stable_baselines3`` itself.

    Parameters
    ----------
    model_path : Path
        ``model.zip`` of a ``python -m train.agents.sb3`` run or a zoo agent, an rl-zoo3 run's model, or any SB3 zip.
    algo : str or None
        ``"ppo"``, ``"sac"``, ``"td3"``, ``"recurrent_ppo"`` or ``"crossq"`` (an SB3 SAC zip of its
        actor); default: from the run, else from the zip.
    env : gymnasium.Env or None
        If given, the model's observation space is checked against it.
    """

    def __init__(self, model_path: Path, algo: str | None = None, env: Any = None) -> None:
        import stable_baselines3 as sb3

        self.run = read_agent_run(Path(model_path))
        if env is not None and self.run.law is None:
            check_observation_space(self.run, observation_shape(self.run.model_path), env)
        algo = (algo or self.run.algo or _algo_from_zip(self.run.model_path)).lower()
        if algo == "crossq":  # sbx's CrossQ ships as the SB3 SAC zip of its actor (train.agents.sbx_export)
            algo = _algo_from_zip(self.run.model_path)
        classes = {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}
        if algo == "recurrent_ppo":
            from sb3_contrib import RecurrentPPO

            classes[algo] = RecurrentPPO
        if algo not in classes:
            raise ValueError(f"policy {str(model_path)!r}: algo={algo!r} is not allowed; allowed: {sorted(classes)}")
        try:
            self.model = classes[algo].load(str(self.run.model_path), device="cpu")
        except Exception as err:  # noqa: BLE001  (a damaged zip raises anything from zipfile, pickle or torch)
            raise ValueError(f"policy {str(model_path)!r}: cannot load the {algo.upper()} model ({err!r})") from None
        self.name = self.run.model_path.parent.name
        self._mean = self.run.obs_mean
        if self._mean is not None:
            self._std = np.sqrt(self.run.obs_var + self.run.epsilon)
            self._clip = self.run.clip_obs
        from train.agents.inference import numpy_actor

        self.actor = numpy_actor(self.model) or self.model
        self._recurrent = algo == "recurrent_ppo"
        self._lstm_state: Any = None
        self._law_agent = None
        if self.run.law is not None:
            if env is None:
                raise ValueError(
                    f"policy {str(model_path)!r} acts through a law ({self.run.law}): the law needs the env"
                )
            from train.agents.residual import ResidualAgent, make_law

            self._law_agent = ResidualAgent(self.actor, make_law(env, self.run.law), self.normalize)

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        """The run's observation normalization (VecNormalize's, clipped), or the observation as float32."""
        obs = np.asarray(obs, dtype=np.float32)
        if self._mean is None:
            return obs
        return np.clip((obs - self._mean) / self._std, -self._clip, self._clip).astype(np.float32)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        if self._law_agent is not None:
            return self._law_agent.predict(observation, episode_start=episode_start, deterministic=deterministic)
        obs = self.normalize(observation)
        if self._recurrent and state is None:  # the evaluator passes no state: keep the LSTM's here
            if episode_start is not None and np.all(episode_start):
                self._lstm_state = None  # every row starts (a new batch, perhaps of another size)
            action, self._lstm_state = self.actor.predict(
                obs, state=self._lstm_state, episode_start=episode_start, deterministic=deterministic
            )
            return action, None
        return self.actor.predict(obs, state=state, episode_start=episode_start, deterministic=deterministic)


def _algo_from_zip(path: Path) -> str:
    policy_class = json.dumps(_read_zip_data(path).get("policy_class", {}))
    for algo in ("sac", "td3"):
        if f"stable_baselines3.{algo}." in policy_class:
            return algo
    if "ActorCriticPolicy" in policy_class:  # PPO's policies live in stable_baselines3.common
        return "ppo"
    raise ValueError(f"cannot tell the algorithm of {path}; pass it in card.json as 'algo'")
