"""Every policy the leaderboard knows: built-in baselines, zoo agents, and user policies.

A policy is named by one string:

* a built-in name (``"observer_ftc"``, ``"lqr_integral"``, ...; :data:`BUILTIN`),
* ``"zoo/<dir>"`` for a trained agent in ``train/zoo/<dir>/`` (model.zip + card.json),
* ``"module:callable"`` for a user factory ``callable(env) -> policy with predict``,
* a path ending in ``.zip`` for any stable-baselines3 model (algorithm read from the file);
* a path ending in ``.npz`` for an ARS residual policy of ``python -m train.agents.ars`` (``config.json`` beside it).

Each spec says which env kwargs the policy needs (for instance ``observation="full"``) and
which vehicles it supports, so the suite builds the right env for it, and which information
track it competes in (:data:`TRACKS`), read from what it observes.
"""

from __future__ import annotations

import ast
import hashlib
import importlib
import importlib.util
import inspect
import itertools
import json
import re
import zipfile
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from train import ZOO_DIR

__all__ = [
    "BUILTIN",
    "TRACKS",
    "ZOO_DIR",
    "AgentRun",
    "PolicySpec",
    "ZooAgent",
    "build_policy",
    "check_observation_space",
    "policy_content_hash",
    "policy_spec",
    "read_agent_run",
    "zoo_specs",
]

ROOT = ZOO_DIR.parent.parent

#: Information tracks, by what the policy observes: ``outputs`` = the (faulty) measured h and V
#: only (seed 000's problem); ``full`` = every state through the (faulty) sensors. Each track is
#: ranked on its own: no policy is ranked against one that sees more.
TRACKS = {
    "outputs": "measured h and V only (seed 000's problem)",
    "full": "every state through the sensors (alpha, theta, q and elastic states too)",
}
#: The env's default observation (``HypersonicFaultEnv(observation="outputs")``).
DEFAULT_OBSERVATION = "outputs"


@dataclass(frozen=True)
class PolicySpec:
    """How to build a policy, where it can fly, and which information track it competes in.

    ``track`` is what the policy observes, the env's ``observation`` kwarg it is flown with
    (``"outputs"`` by default); a given ``track`` that contradicts ``env_kwargs`` is a ``ValueError``.
    """

    name: str
    description: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    vehicles: tuple[str, ...] = ("crm_rigid", "crm_flexible")
    kind: str = "classical"
    env_ids: tuple[str, ...] | None = None  # restrict to these ids (zoo agents: their training id)
    track: str | None = None

    def __post_init__(self) -> None:
        observed = self.env_kwargs.get("observation", DEFAULT_OBSERVATION)
        if observed not in TRACKS:
            raise ValueError(f"policy {self.name!r}: observation={observed!r} is not a track; allowed: {list(TRACKS)}")
        if self.track is not None and self.track != observed:
            raise ValueError(
                f"policy {self.name!r}: track={self.track!r} contradicts env_kwargs observation={observed!r}"
            )
        object.__setattr__(self, "track", observed)


def _observer_ftc(env: Any, f_design: tuple[float, float], feedforward: bool, name: str) -> Any:
    from baselines.observer_ftc import ObserverFTCPolicy, design_observer_ftc

    return ObserverFTCPolicy(env, design_observer_ftc(env, f_design=f_design), feedforward=feedforward, name=name)


def _fuzzy(env: Any, case: str, name: str, bounded: bool = False) -> Any:
    from baselines.fuzzy.policy import FuzzyPDCPolicy, cached_design

    return FuzzyPDCPolicy(env, cached_design(env, case, bounded=bounded), name=name)


def _observer_weighted(env: Any) -> Any:
    from baselines.observer_ftc import WEIGHTED_LQR_Q_OUTPUT, ObserverFTCPolicy, design_observer_ftc

    design = design_observer_ftc(env, weighted=True, lqr_q_output=WEIGHTED_LQR_Q_OUTPUT)
    return ObserverFTCPolicy(env, design, name="observer_ftc_weighted")


def _active(env: Any) -> Any:
    from baselines.active import SensorGainEstimatingLQR

    return SensorGainEstimatingLQR(env)


def _robust(env: Any) -> Any:
    from baselines.fuzzy.policy import FuzzyPDCPolicy
    from baselines.robust import robust_design

    return FuzzyPDCPolicy(env, robust_design(env), name="robust_state_feedback")


def _dead_reckoning(env: Any) -> Any:
    from baselines.dead_reckoning import DeadReckoningLQR

    return DeadReckoningLQR(env)


def _lqr(env: Any) -> Any:
    from baselines.lqr import LQRIntegralPolicy

    return LQRIntegralPolicy(env)


_FACTORIES = {
    "observer_ftc": lambda env: _observer_ftc(env, (0.5, 0.5), False, "observer_ftc"),
    "observer_ftc_ff": lambda env: _observer_ftc(env, (0.5, 0.5), True, "observer_ftc_ff"),
    "observer_nominal": lambda env: _observer_ftc(env, (1.0, 1.0), False, "observer_nominal"),
    "lqr_integral": _lqr,
    "fuzzy_reliable_actuator": lambda env: _fuzzy(env, "actuator", "fuzzy_reliable_actuator", bounded=True),
    "fuzzy_nominal": lambda env: _fuzzy(env, "nominal", "fuzzy_nominal", bounded=True),
    "fuzzy_reliable_actuator_paper": lambda env: _fuzzy(env, "actuator", "fuzzy_reliable_actuator_paper"),
    "fuzzy_nominal_paper": lambda env: _fuzzy(env, "nominal", "fuzzy_nominal_paper"),
    "observer_ftc_weighted": _observer_weighted,
    "robust_state_feedback": _robust,
    "active_sensor_gain_lqr": _active,
    "lqr_dead_reckoning": _dead_reckoning,
}

#: The helper each factory above calls and the module that holds the policy's code (for the content hash).
_BUILTIN_CODE = {
    "observer_ftc": (_observer_ftc, "baselines.observer_ftc"),
    "observer_ftc_ff": (_observer_ftc, "baselines.observer_ftc"),
    "observer_nominal": (_observer_ftc, "baselines.observer_ftc"),
    "lqr_integral": (_lqr, "baselines.lqr"),
    "lqr_dead_reckoning": (_dead_reckoning, "baselines.dead_reckoning"),
    "fuzzy_reliable_actuator": (_fuzzy, "baselines.fuzzy.policy"),
    "fuzzy_nominal": (_fuzzy, "baselines.fuzzy.policy"),
}

#: Built-in classical policies.
BUILTIN: dict[str, PolicySpec] = {
    "observer_ftc": PolicySpec(
        "observer_ftc",
        "Seed 000 observer-based FTC designed at F = diag(0.5, 0.5): Theorem 2 infeasible on this vehicle; "
        "fault-aware observer, K = LQR, L from Theorem 1 with block-diagonal P (certified)",
        {"observation": "outputs"},
        ("crm_rigid",),
    ),
    "observer_ftc_ff": PolicySpec(
        "observer_ftc_ff",
        "observer_ftc plus the model-following feedforward Nm delta - Km xm (not in seed 000)",
        {"observation": "outputs"},
        ("crm_rigid",),
    ),
    "observer_nominal": PolicySpec(
        "observer_nominal",
        "The same observer-based design for F = I (fault-free), seed 000's comparison",
        {"observation": "outputs"},
        ("crm_rigid",),
    ),
    "fuzzy_reliable_actuator": PolicySpec(
        "fuzzy_reliable_actuator",
        "Seed 001 T-S fuzzy reliable PDC controller, Theorem 1 (actuator factors in [0.6, 1], rho = 2) with "
        "bounded gains: decay rate 0.1 1/s, 20 Hz sampled-loop region, input ellipsoid (X >= I, u_max twice the "
        "smallest feasible)",
        {"observation": "full"},
        ("crm_rigid", "crm_flexible"),
    ),
    "fuzzy_nominal": PolicySpec(
        "fuzzy_nominal",
        "Seed 001 nominal fuzzy PDC controller (Theorem 1 with F_a = I) with the same bounds as "
        "fuzzy_reliable_actuator, the comparison seed 001 makes",
        {"observation": "full"},
        ("crm_rigid", "crm_flexible"),
    ),
    "fuzzy_reliable_actuator_paper": PolicySpec(
        "fuzzy_reliable_actuator_paper",
        "Seed 001 Theorem 1 exactly as published (actuator factors in [0.6, 1], rho = 2, Omega = 1e-4 I): "
        "unbounded gains that saturate the inputs at 20 Hz",
        {"observation": "full"},
        ("crm_rigid", "crm_flexible"),
    ),
    "fuzzy_nominal_paper": PolicySpec(
        "fuzzy_nominal_paper",
        "Seed 001 nominal fuzzy PDC controller exactly as published (Theorem 1 with F_a = I, unbounded gains)",
        {"observation": "full"},
        ("crm_rigid", "crm_flexible"),
    ),
    "observer_ftc_weighted": PolicySpec(
        "observer_ftc_weighted",
        "Seed 000 observer-based FTC at F = diag(0.5, 0.5), H-infinity certificate with omega weighted by seed "
        "000's amplitudes and the h, V tracking errors as output (eta < 10); Hurwitz only near f = 0.5",
        {"observation": "outputs"},
        ("crm_rigid",),
    ),
    "robust_state_feedback": PolicySpec(
        "robust_state_feedback",
        "Robust state feedback with integral action certified over actuator effectiveness [0.5, 1]^2: decay "
        "0.1 1/s, H-infinity rho = 2, 20 Hz sampled loop and input ellipsoid (full state measured)",
        {"observation": "full"},
        ("crm_rigid", "crm_flexible"),
    ),
    "active_sensor_gain_lqr": PolicySpec(
        "active_sensor_gain_lqr",
        "Active FTC: h and V sensor gains estimated online from kinematic and airspeed redundancies (assumes "
        "healthy alpha, theta, q sensors and actuators), measurements corrected, LQR with integral action",
        {"observation": "full"},
        ("crm_rigid", "crm_flexible"),
    ),
    "lqr_dead_reckoning": PolicySpec(
        "lqr_dead_reckoning",
        "lqr_integral's gains with its integrators on dead-reckoned h and V (kinematic and linear airspeed "
        "redundancies integrated from the episode's start; assumes healthy alpha, theta, q sensors and actuators)",
        {"observation": "full"},
        ("crm_rigid", "crm_flexible"),
    ),
    "lqr_integral": PolicySpec(
        "lqr_integral",
        "LQR with integral action on the fault-free linearization, full state measured",
        {"observation": "full"},
        ("crm_rigid", "crm_flexible"),
    ),
}


def register_builtin(spec: PolicySpec, factory: Any) -> None:
    """Add a built-in policy (used by the fuzzy baseline module)."""
    BUILTIN[spec.name] = spec
    _FACTORIES[spec.name] = factory


def zoo_specs() -> dict[str, PolicySpec]:
    """Specs of the trained agents in :data:`ZOO_DIR` (one per directory with a card.json)."""
    out = {}
    if not ZOO_DIR.is_dir():
        return out
    for card_path in sorted(ZOO_DIR.glob("*/card.json")):
        card = json.loads(card_path.read_text())
        name = f"zoo/{card_path.parent.name}"
        out[name] = PolicySpec(
            name,
            card.get("description", f"{card['algo'].upper()} agent"),
            dict(card.get("env_kwargs", {})),
            (card["vehicle"],),
            kind="rl",
            env_ids=(card["env_id"],),
        )
    return out


def policy_spec(name: str) -> PolicySpec:
    """The spec of a policy name (built-in, zoo, module:callable, .zip or .npz path).

    Raises
    ------
    ValueError
        If the name is none of those, or the path does not exist.
    """
    if name in BUILTIN:
        return BUILTIN[name]
    zoo = zoo_specs()
    if name in zoo:
        return zoo[name]
    if name.endswith(".npz"):
        path = Path(name)
        if not path.is_file() or not path.with_name("config.json").is_file():
            raise ValueError(f"policy {name!r}: no such ARS policy file with a config.json beside it")
        config = json.loads(path.with_name("config.json").read_text())
        import gymnasium as gym

        env_id = config["args"]["env"]
        vehicle = gym.make(env_id).unwrapped.vehicle.name
        from train.agents.ars import OBSERVER_FEATURES, observes_dead_reckoning

        base = (config.get("law") or {}).get("base", "lqr_integral")
        kind = f"linear residual on {base}" if config.get("residual") else "linear policy"
        kind += f" {OBSERVER_FEATURES}" if observes_dead_reckoning(config) else ""
        return PolicySpec(
            name, f"ARS {kind} ({env_id})", dict(config["env_kwargs"]), (vehicle,),
            kind="rl", env_ids=(env_id,),
        )  # fmt: skip
    if name.endswith(".zip"):
        run = read_agent_run(Path(name))
        if run.env_id is None:
            return PolicySpec(name, f"SB3 model {run.model_path.name}", dict(run.env_kwargs), kind="rl")
        import gymnasium as gym

        env = gym.make(run.env_id, **run.env_kwargs)
        if run.residual is None:  # a residual agent observes the env's observation plus its law's integral
            check_observation_space(run, _observation_shape(run.model_path), env)  # fail before any episode flies
        return PolicySpec(
            name,
            f"SB3 model {run.model_path.name} ({run.source}, trained on {run.env_id})",
            dict(run.env_kwargs),
            (env.unwrapped.vehicle.name,),
            kind="rl",
            env_ids=(run.env_id,),
        )
    if ":" in name:
        module, _, attr = name.partition(":")
        try:
            factory = getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError) as err:
            raise ValueError(f"policy {name!r}: cannot import {attr!r} from {module!r} ({err})") from err
        return PolicySpec(
            name,
            getattr(factory, "__doc__", None) or name,
            dict(getattr(factory, "env_kwargs", {})),
            tuple(getattr(factory, "vehicles", ("crm_rigid", "crm_flexible"))),
            kind="user",
        )
    allowed = sorted(BUILTIN) + sorted(zoo)
    raise ValueError(
        f"policy {name!r} is unknown; built-in and zoo policies: {allowed}, or module:callable, or a .zip or .npz path"
    )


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
    residual: dict[str, float] | None = None
    """Bounds of a residual agent's :class:`~train.agents.residual.ResidualLaw` (None: the model acts alone)."""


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


def _read_yaml(path: Path) -> dict[str, Any]:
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


def _observation_shape(path: Path) -> tuple[int, ...] | None:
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
            config = json.loads(config_path.read_text())
            args = config.get("args", {})
            return AgentRun(
                model_path,
                "hv-ftc-bench run",
                args.get("algo"),
                args.get("env"),
                dict(config.get("env_kwargs", {})),
                **_normalization(directories, model_path),
                residual=config.get("residual"),
            )
    params = _rl_zoo_params_dir(model_path)
    if params is not None:
        args = _read_yaml(params / "args.yml") if (params / "args.yml").is_file() else {}
        hyperparams = _read_yaml(params / "config.yml")
        env_kwargs = dict(hyperparams.get("env_kwargs") or {})
        if (params / "env_kwargs.yml").is_file():
            env_kwargs.update(_read_yaml(params / "env_kwargs.yml"))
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
    for observation, last_action, rates in itertools.product(("outputs", "full"), (False, True), (False, True)):
        kwargs = {"observation": observation, "include_last_action": last_action}
        if rates:
            kwargs.update(reference_rate=True, output_rates=True)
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

    Loading a model unpickles objects from its zip (and from ``vecnormalize.pkl``): only load
    models you trust, as for ``stable_baselines3`` itself.

    Parameters
    ----------
    model_path : Path
        ``model.zip`` of a ``python -m train.agents.sb3`` run or a zoo agent, an rl-zoo3 run's model, or any SB3 zip.
    algo : str or None
        ``"ppo"``, ``"sac"`` or ``"td3"``; default: from the run, else from the zip.
    env : gymnasium.Env or None
        If given, the model's observation space is checked against it.
    """

    def __init__(self, model_path: Path, algo: str | None = None, env: Any = None) -> None:
        import stable_baselines3 as sb3

        self.run = read_agent_run(Path(model_path))
        if env is not None and self.run.residual is None:
            check_observation_space(self.run, _observation_shape(self.run.model_path), env)
        algo = (algo or self.run.algo or _algo_from_zip(self.run.model_path)).lower()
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
        self._recurrent = algo == "recurrent_ppo"
        self._lstm_state: Any = None
        self._residual = None
        if self.run.residual is not None:
            if env is None:
                raise ValueError(f"policy {str(model_path)!r} is a residual agent: its base law needs the env")
            from train.agents.residual import ResidualAgent, ResidualLaw

            self._residual = ResidualAgent(self.model, ResidualLaw(env, **self.run.residual), self.normalize)

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        """The run's observation normalization (VecNormalize's, clipped), or the observation as float32."""
        obs = np.asarray(obs, dtype=np.float32)
        if self._mean is None:
            return obs
        return np.clip((obs - self._mean) / self._std, -self._clip, self._clip).astype(np.float32)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        if self._residual is not None:
            return self._residual.predict(observation, episode_start=episode_start, deterministic=deterministic)
        obs = self.normalize(observation)
        if self._recurrent and state is None:  # the evaluator passes no state: keep the LSTM's here
            action, self._lstm_state = self.model.predict(
                obs, state=self._lstm_state, episode_start=episode_start, deterministic=deterministic
            )
            return action, None
        return self.model.predict(obs, state=state, episode_start=episode_start, deterministic=deterministic)


def _algo_from_zip(path: Path) -> str:
    policy_class = json.dumps(_read_zip_data(path).get("policy_class", {}))
    for algo in ("sac", "td3"):
        if f"stable_baselines3.{algo}." in policy_class:
            return algo
    if "ActorCriticPolicy" in policy_class:  # PPO's policies live in stable_baselines3.common
        return "ppo"
    raise ValueError(f"cannot tell the algorithm of {path}; pass it in card.json as 'algo'")


def _project_sources(module_name: str, seen: set[str] | None = None) -> list[Path]:
    """Source files of ``module_name`` and of every project module it imports, transitively (sorted)."""
    seen = set() if seen is None else seen
    if module_name in seen:
        return []
    seen.add(module_name)
    top = module_name.partition(".")[0]
    if not ((ROOT / top / "__init__.py").is_file() or (ROOT / f"{top}.py").is_file()):
        return []  # another distribution (even one installed in a venv under ROOT): finding it imports it
    spec = importlib.util.find_spec(module_name)
    if spec is None or spec.origin is None or not spec.origin.endswith(".py"):
        return []
    path = Path(spec.origin).resolve()
    if ROOT not in path.parents or "hv_envs" in path.relative_to(ROOT).parts:
        return []  # outside the project, or the env (keyed by its configuration and version)
    found = [path]
    for node in ast.walk(ast.parse(path.read_text())):
        names = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] + [f"{node.module}.{alias.name}" for alias in node.names]
        for name in names:
            try:
                found += _project_sources(name, seen)
            except (ImportError, ValueError):  # "pkg.attr" is an attribute, not a module
                continue
    return sorted(set(found))


def _digest(*chunks: bytes) -> str:
    h = hashlib.sha256()
    for chunk in chunks:
        h.update(hashlib.sha256(chunk).digest())
    return h.hexdigest()[:16]


def policy_content_hash(name: str) -> str:
    """What the policy IS, as a short hash: its records go stale exactly when this changes.

    * built-in: the factory's source (with its design parameters) and every project source
      file the policy's modules import (``baselines/...``), the spec's env kwargs;
    * zoo agent, ``.zip`` or ``.npz``: the bytes of the model file, its observation statistics, card
      and config, and for a residual agent the sources of its base law;
    * ``module:callable``: the module's source and the project modules it imports.
    """
    spec = policy_spec(name)
    kwargs = json.dumps(spec.env_kwargs, sort_keys=True).encode()
    if name in _FACTORIES:
        factory = _FACTORIES[name]
        helper, module = _BUILTIN_CODE.get(name, (factory, factory.__module__))
        code = inspect.getsource(factory) + inspect.getsource(helper)
        return _digest(code.encode(), kwargs, *(p.read_bytes() for p in _project_sources(module)))
    if name.startswith("zoo/") or name.endswith((".zip", ".npz")):
        model = _model_file(name)
        extra = [model.with_name(f) for f in ("obs_normalization.json", "card.json", "config.json")]
        # a residual agent flies its base law's code too
        code = _project_sources("train.agents.residual") if _is_residual(model) else []
        return _digest(
            model.read_bytes(), kwargs, *(p.read_bytes() for p in extra if p.is_file()), *(p.read_bytes() for p in code)
        )
    module = name.partition(":")[0]
    return _digest(name.encode(), kwargs, *(p.read_bytes() for p in _project_sources(module)))


def _model_file(name: str) -> Path:
    """The file of a zoo agent (``model.zip``, or ``policy.npz`` for an ARS residual) or of a path policy."""
    if not name.startswith("zoo/"):
        return Path(name)
    directory = ZOO_DIR / name.removeprefix("zoo/")
    return directory / "policy.npz" if (directory / "policy.npz").is_file() else directory / "model.zip"


def _is_residual(model: Path) -> bool:
    config = model.with_name("config.json")
    return model.suffix == ".npz" or (config.is_file() and bool(json.loads(config.read_text()).get("residual")))


def build_policy(name: str, env: Any) -> Any:
    """Build the named policy for ``env`` (designs are computed from the env's own model)."""
    if name in _FACTORIES:
        return _FACTORIES[name](env)
    if name.startswith("zoo/") or name.endswith(".npz"):
        model = _model_file(name)
        if model.suffix == ".npz":
            from train.agents.ars import load_policy

            return load_policy(model, env)
        card = json.loads(model.with_name("card.json").read_text())
        return ZooAgent(model, card["algo"], env)
    if name.endswith(".zip"):
        return ZooAgent(Path(name), env=env)
    policy_spec(name)  # validates
    module, _, attr = name.partition(":")
    return getattr(importlib.import_module(module), attr)(env)
