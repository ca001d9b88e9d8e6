"""Every policy the leaderboard knows: built-in baselines, zoo agents, and user policies, in one table.

A policy is named by one string:

* a built-in name (``"lqr_integral"``, ``"observer_ftc"``, ...; :data:`BUILTIN`),
* ``"zoo/<dir>"`` for a trained agent in ``train/zoo/<dir>/`` (model.zip or policy.npz, card.json),
* ``"module:callable"`` for a user factory ``callable(env) -> policy with predict`` on ``sys.path``,
  or ``"path/to/file.py:callable"`` for one in a file anywhere (no ``PYTHONPATH`` needed),
* a path ending in ``.zip`` for any stable-baselines3 model (algorithm read from the run or the zip),
* a path ending in ``.npz`` for an ARS policy of ``python -m train.agents.ars`` (``config.json`` beside it).

Each spec says which env kwargs the policy needs (for instance ``observation="full"``), which
vehicles it supports, and which information track it competes in (:data:`TRACKS`, read from
what it observes). :func:`policy_content_hash` says what the policy IS (its records go stale
exactly when it changes); :func:`check_policy` tries a user's policy on the env's first
observation before anything flies.
"""

from __future__ import annotations

import difflib
import hashlib
import importlib
import importlib.util
import inspect
import json
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from baselines.linear import reference_env_kwargs
from train import ZOO_DIR
from train.agents.loading import ZooAgent, check_observation_space, observation_shape, read_agent_run
from train.eval.provenance import digest, library_versions, module_sources

__all__ = [
    "BUILTIN",
    "RANKED_TRACKS",
    "TRACKS",
    "PolicySpec",
    "build_policy",
    "check_policy",
    "policy_content_hash",
    "policy_spec",
    "zoo_specs",
]

#: The project's packages: a policy's imports from them are part of its content.
PROJECT_ROOTS = (Path(__file__).resolve().parents[2],)

#: Information tracks, by what the policy observes: ``outputs`` = the (faulty) measured h and V
#: only (seed 000's problem); ``full`` = every state through the (faulty) sensors. Each track is
#: ranked on its own: no policy is ranked against one that sees more.
TRACKS = {
    "outputs": "measured h and V only (seed 000's problem)",
    "full": "every state through the sensors (alpha, theta, q and elastic states too)",
    "privileged": "every state, and the TRUE faults from their TRUE onset: oracles, the bound of the other tracks, "
    "never ranked against them",
}
#: Tracks that compete (the privileged one bounds them).
RANKED_TRACKS = ("outputs", "full")
#: The env's default observation (``HypersonicEnv(observation="outputs")``).
DEFAULT_OBSERVATION = "outputs"
BOTH_VEHICLES = ("crm_rigid", "crm_flexible")
#: Distributions whose versions change what an RL agent does.
RL_LIBRARIES = ("torch", "stable-baselines3", "sb3-contrib")


@dataclass(frozen=True)
class PolicySpec:
    """How to build a policy, where it can fly, and which information track it competes in.

    ``track`` is what the policy observes, the env's ``observation`` kwarg it is flown with
    (``"outputs"`` by default), or ``"privileged"`` for an oracle told the true faults
    (:class:`baselines.policy.PrivilegedPolicy`); a given ``track`` that contradicts ``env_kwargs``
    is a ``ValueError``.
    ``factory(env)`` builds a built-in; ``code`` names the modules that hold its code (their
    sources, with the factory's own, are its content).
    """

    name: str
    description: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    vehicles: tuple[str, ...] = BOTH_VEHICLES
    kind: str = "classical"
    env_ids: tuple[str, ...] | None = None  # restrict to these ids (zoo agents: their training id)
    track: str | None = None
    factory: Callable[[Any], Any] | None = field(default=None, compare=False, repr=False)
    code: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        observed = self.env_kwargs.get("observation", DEFAULT_OBSERVATION)
        if observed not in RANKED_TRACKS:
            raise ValueError(
                f"policy {self.name!r}: observation={observed!r} is not a track; allowed: {list(RANKED_TRACKS)}"
            )
        if self.track == "privileged":
            return
        if self.track is not None and self.track != observed:
            raise ValueError(
                f"policy {self.name!r}: track={self.track!r} contradicts env_kwargs observation={observed!r}"
            )
        object.__setattr__(self, "track", observed)


# ------------------------------------------------------------------------------ built-ins

FULL = {"observation": "full"}
OUTPUTS = {"observation": "outputs"}
#: The 2-DOF servos read the reference, its rate and its acceleration.
FULL_SERVO = {"observation": "full", **reference_env_kwargs(2)}
#: The LQG servos feed the reference and its rate forward.
OUTPUTS_SERVO = {"observation": "outputs", "reference_rate": True}


def _observer_ftc(env: Any, f_design: tuple[float, float] = (0.5, 0.5), feedforward: bool = False) -> Any:
    from baselines.observer_ftc import ObserverFTCPolicy, design_observer_ftc

    return ObserverFTCPolicy(env, design_observer_ftc(env, f_design=f_design), feedforward=feedforward)


def _observer_weighted(env: Any) -> Any:
    from baselines.observer_ftc import WEIGHTED_LQR_Q_OUTPUT, ObserverFTCPolicy, design_observer_ftc

    return ObserverFTCPolicy(env, design_observer_ftc(env, weighted=True, lqr_q_output=WEIGHTED_LQR_Q_OUTPUT))


def _fuzzy(env: Any, case: str, bounded: bool) -> Any:
    from baselines.fuzzy.policy import FuzzyPDCPolicy, cached_design

    return FuzzyPDCPolicy(env, cached_design(env, case, bounded=bounded))


def _robust(env: Any) -> Any:
    from baselines.fuzzy.policy import FuzzyPDCPolicy
    from baselines.robust import robust_design

    return FuzzyPDCPolicy(env, robust_design(env))


def _active(env: Any) -> Any:
    from baselines.active import SensorGainEstimatingLQR

    return SensorGainEstimatingLQR(env)


def _dead_reckoning(env: Any) -> Any:
    from baselines.dead_reckoning import DeadReckoningLQR

    return DeadReckoningLQR(env)


def _lqr(env: Any) -> Any:
    from baselines.lqr import LQRIntegralPolicy

    return LQRIntegralPolicy(env)


def _servo(env: Any, robust: bool) -> Any:
    from baselines.servo import LQRServoPolicy, cached_robust_servo_gains

    return LQRServoPolicy(env, gains=cached_robust_servo_gains(env) if robust else None)


def _dead_reckoning_servo(env: Any) -> Any:
    from baselines.servo import DeadReckoningServoPolicy

    return DeadReckoningServoPolicy(env)


def _fuzzy_servo(env: Any, case: str) -> Any:
    from baselines.fuzzy.policy import FuzzyPDCPolicy, cached_design
    from baselines.servo import ACCELERATION_LAG_S

    design = cached_design(env, case, bounded=True)
    return FuzzyPDCPolicy(env, design, feedforward=2, acceleration_lag_s=ACCELERATION_LAG_S)


def _robust_servo_feedback(env: Any) -> Any:
    from baselines.fuzzy.policy import FuzzyPDCPolicy
    from baselines.robust import robust_design
    from baselines.servo import ACCELERATION_LAG_S

    return FuzzyPDCPolicy(env, robust_design(env), feedforward=2, acceleration_lag_s=ACCELERATION_LAG_S)


def _active_actuator(env: Any) -> Any:
    from baselines.active_actuator import ActuatorFTC

    return ActuatorFTC(env)


def _active_ftc(env: Any) -> Any:
    from baselines.active_ftc import ActiveFTC

    return ActiveFTC(env)


def _oracle(env: Any) -> Any:
    from baselines.oracle import FaultOracle

    return FaultOracle(env)


def _lqg(env: Any, f_design: tuple[float, float]) -> Any:
    from baselines.lqg import LQGServoPolicy, design_lqg_servo

    return LQGServoPolicy(env, design_lqg_servo(env, f_design=f_design))


def _lqg_bank(env: Any) -> Any:
    from baselines.lqg import MMAE_GRID, MMAE_INITIAL, MultipleModelLQGPolicy, design_lqg_servo

    return MultipleModelLQGPolicy(env, [design_lqg_servo(env, f_design=(f, f)) for f in MMAE_GRID], MMAE_INITIAL)


def _lqg_ftc(env: Any) -> Any:
    from baselines.lqg_ftc import build_lqg_ftc

    return build_lqg_ftc(env)


def _builtin(name: str, description: str, env_kwargs: dict[str, Any], factory: Callable, code: str | tuple[str, ...],
             vehicles: tuple[str, ...] = BOTH_VEHICLES, track: str | None = None) -> PolicySpec:  # fmt: skip
    modules = (code,) if isinstance(code, str) else code
    return PolicySpec(name, description, dict(env_kwargs), vehicles, track=track, factory=factory, code=modules)


#: Built-in classical policies: one row each (spec, factory, the module holding its code).
BUILTIN: dict[str, PolicySpec] = {
    spec.name: spec
    for spec in (
        _builtin(
            "observer_ftc",
            "Seed 000 observer-based FTC designed at F = diag(0.5, 0.5): Theorem 2 infeasible on this vehicle; "
            "fault-aware observer, K = LQR, L from Theorem 1 with block-diagonal P (certified)",
            OUTPUTS, _observer_ftc, "baselines.observer_ftc", ("crm_rigid",),
        ),
        _builtin(
            "observer_ftc_ff",
            "observer_ftc plus the model-following feedforward Nm delta - Km xm (not in seed 000)",
            OUTPUTS, lambda env: _observer_ftc(env, feedforward=True), "baselines.observer_ftc", ("crm_rigid",),
        ),
        _builtin(
            "observer_nominal",
            "The same observer-based design for F = I (fault-free), seed 000's comparison",
            OUTPUTS, lambda env: _observer_ftc(env, (1.0, 1.0)), "baselines.observer_ftc", ("crm_rigid",),
        ),
        _builtin(
            "observer_ftc_weighted",
            "Seed 000 observer-based FTC at F = diag(0.5, 0.5), H-infinity certificate with omega weighted by "
            "seed 000's amplitudes and the h, V tracking errors as output (eta < 10); Hurwitz only near f = 0.5",
            OUTPUTS, _observer_weighted, "baselines.observer_ftc", ("crm_rigid",),
        ),
        _builtin(
            "fuzzy_reliable_actuator",
            "Seed 001 T-S fuzzy reliable PDC controller, Theorem 1 (actuator factors in [0.6, 1], rho = 2) with "
            "bounded gains: decay rate 0.1 1/s, 20 Hz sampled-loop region, input ellipsoid (X >= I, u_max twice "
            "the smallest feasible)",
            FULL, lambda env: _fuzzy(env, "actuator", bounded=True), "baselines.fuzzy.policy",
        ),
        _builtin(
            "fuzzy_nominal",
            "Seed 001 nominal fuzzy PDC controller (Theorem 1 with F_a = I) with the same bounds as "
            "fuzzy_reliable_actuator, the comparison seed 001 makes",
            FULL, lambda env: _fuzzy(env, "nominal", bounded=True), "baselines.fuzzy.policy",
        ),
        _builtin(
            "fuzzy_reliable_actuator_paper",
            "Seed 001 Theorem 1 exactly as published (actuator factors in [0.6, 1], rho = 2, Omega = 1e-4 I): "
            "unbounded gains that saturate the inputs at 20 Hz",
            FULL, lambda env: _fuzzy(env, "actuator", bounded=False), "baselines.fuzzy.policy",
        ),
        _builtin(
            "fuzzy_nominal_paper",
            "Seed 001 nominal fuzzy PDC controller exactly as published (Theorem 1 with F_a = I, unbounded gains)",
            FULL, lambda env: _fuzzy(env, "nominal", bounded=False), "baselines.fuzzy.policy",
        ),
        _builtin(
            "robust_state_feedback",
            "Robust state feedback with integral action certified over actuator effectiveness [0.5, 1]^2: decay "
            "0.1 1/s, H-infinity rho = 2, 20 Hz sampled loop and input ellipsoid (full state measured)",
            FULL, _robust, "baselines.robust",
        ),
        _builtin(
            "active_sensor_gain_lqr",
            "Active FTC: h and V sensor gains estimated online from kinematic and airspeed redundancies (assumes "
            "healthy alpha, theta, q sensors and actuators), measurements corrected, LQR with integral action",
            FULL, _active, "baselines.active",
        ),
        _builtin(
            "lqr_dead_reckoning",
            "lqr_integral's gains with its integrators on dead-reckoned h and V (kinematic and linear airspeed "
            "redundancies integrated from the episode's start; assumes healthy alpha, theta, q sensors and "
            "actuators)",
            FULL, _dead_reckoning, "baselines.dead_reckoning",
        ),
        _builtin(
            "lqr_integral",
            "LQR with integral action on the fault-free linearization, full state measured (one degree of "
            "freedom: nothing of the reference fed forward); the reference the fault suite is calibrated on",
            FULL, _lqr, "baselines.lqr",
        ),
        _builtin(
            "lqr_servo",
            "Two-degree-of-freedom servo: lqr_integral's gains, the model-inversion feedforward of the reference, its "
            "rate and its acceleration (lagged 1 s), conditional-integration anti-windup",
            FULL_SERVO, lambda env: _servo(env, robust=False), "baselines.servo",
        ),
        _builtin(
            "robust_servo",
            "lqr_servo's feedforward and anti-windup on a multi-model LQR (lqr_integral's weights) whose 20 Hz loop "
            "stays stable for every sensor gain in seed 001's [0.4, 1] on the five rigid channels",
            FULL_SERVO, lambda env: _servo(env, robust=True), "baselines.servo",
        ),
        _builtin(
            "dead_reckoning_servo",
            "robust_servo with its integrators on dead-reckoned h and V (lqr_dead_reckoning's correction): the "
            "loop settles on the TRUE reference under an h, V sensor gain or bias; assumes healthy alpha, theta, q "
            "sensors",
            FULL_SERVO, _dead_reckoning_servo, "baselines.servo",
        ),
        _builtin(
            "active_actuator_ftc",
            "Active FTC for actuator faults: applied inputs estimated from the measured state, CUSUM detection, "
            "a bank of fault models (stuck, jammed, rate, range, gain, bias) isolating input, kind and size, and "
            "lqr_servo re-designed for the identified fault (Phi flies a stuck elevator); reports its diagnosis",
            FULL_SERVO, _active_actuator, ("baselines.active_actuator", "baselines.reconfiguration"),
        ),
        _builtin(
            "active_ftc",
            "Active FTC for sensor and actuator faults: active_actuator_ftc, with its integrators on dead-reckoned h "
            "and V on a channel whose innovation a sensor gain or bias explains, and robust_servo's gains once the "
            "kinematics flag the sensors; reports its diagnosis",
            FULL_SERVO, _active_ftc, "baselines.active_ftc",
        ),
        _builtin(
            "oracle_servo",
            "Oracle (privileged: told the true faults from their true onsets): lqr_servo re-designed for the true "
            "actuator fault (effectiveness, offset, stuck input trimmed out by the other, range and rate limits), "
            "bumpless switch; sensor faults removed from the measurements (a frozen channel predicted by the model)",
            FULL_SERVO, _oracle, ("baselines.oracle", "baselines.reconfiguration"), track="privileged",
        ),
        _builtin(
            "fuzzy_reliable_actuator_servo",
            "fuzzy_reliable_actuator's gains (seed 001 Theorem 1, bounded) with lqr_servo's feedforward and "
            "anti-windup (not in seed 001)",
            FULL_SERVO, lambda env: _fuzzy_servo(env, "actuator"), ("baselines.fuzzy.policy", "baselines.servo"),
        ),
        _builtin(
            "fuzzy_nominal_servo",
            "fuzzy_nominal's gains with lqr_servo's feedforward and anti-windup: seed 001's reliable-vs-nominal "
            "comparison between 2-DOF designs",
            FULL_SERVO, lambda env: _fuzzy_servo(env, "nominal"), ("baselines.fuzzy.policy", "baselines.servo"),
        ),
        _builtin(
            "robust_state_feedback_servo",
            "robust_state_feedback's gains (certified over actuator effectiveness [0.5, 1]^2) with lqr_servo's "
            "feedforward and anti-windup",
            FULL_SERVO, _robust_servo_feedback, ("baselines.robust", "baselines.servo"),
        ),
        _builtin(
            "lqg_servo",
            "LQG servo on the measured h and V: steady-state Kalman filter with Gauss-Markov disturbance states on "
            "h_dot and V_dot (seed 000's omega amplitudes), lqr_integral's gains, the first-order feedforward; "
            "fault-unaware (F_d = I)",
            OUTPUTS_SERVO, lambda env: _lqg(env, (1.0, 1.0)), "baselines.lqg",
        ),
        _builtin(
            "lqg_servo_seed000",
            "lqg_servo with the filter built for seed 000's sensor fault F_d = 0.5 I (the knowledge observer_ftc is "
            "given)",
            OUTPUTS_SERVO, lambda env: _lqg(env, (0.5, 0.5)), "baselines.lqg",
        ),
        _builtin(
            "lqg_mmae",
            "Fault-tolerant attempt, not told the fault: a bank of lqg_servo filters at F = 0.5, 0.7, 1 (each "
            "stable for f/F in [0.86, 1.54]); the member flown is picked by innovation likelihood with hysteresis",
            OUTPUTS_SERVO, _lqg_bank, "baselines.lqg",
        ),
        _builtin(
            "lqg_ftc",
            "Fault-tolerant, not told the fault: a robust LQG servo (stable on a dense grid of h, V sensor gains "
            "over [0.4, 1.05]^2) flies until a least-squares fit of the airspeed sensor's gain to the model's "
            "input-output relation holds, then the LQG servo of the bank (F = 0.45 ... 1) nearest that gain, latched",
            OUTPUTS_SERVO, _lqg_ftc, "baselines.lqg_ftc",
        ),
    )
}  # fmt: skip


# ------------------------------------------------------------------------------ zoo and user policies


def zoo_specs() -> dict[str, PolicySpec]:
    """Specs of the trained agents in :data:`train.ZOO_DIR` (one per directory with a card.json)."""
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


def _env_vehicle(env_id: str) -> str:
    import hv_envs

    return hv_envs.ENV_IDS[env_id].vehicle


def _ars_spec(name: str) -> PolicySpec:
    path = Path(name)
    if not path.is_file() or not path.with_name("config.json").is_file():
        raise ValueError(f"policy {name!r}: no such ARS policy file with a config.json beside it")
    config = json.loads(path.with_name("config.json").read_text())
    from train.agents.residual import OBSERVER_FEATURES, observes_dead_reckoning

    env_id = config["args"]["env"]
    base = (config.get("law") or {}).get("base", "lqr_integral")
    kind = f"linear residual on {base}" if config.get("residual") else "linear policy"
    kind += f" {OBSERVER_FEATURES}" if observes_dead_reckoning(config) else ""
    return PolicySpec(
        name, f"ARS {kind} ({env_id})", dict(config["env_kwargs"]), (_env_vehicle(env_id),), kind="rl",
        env_ids=(env_id,),
    )  # fmt: skip


def _sb3_spec(name: str) -> PolicySpec:
    run = read_agent_run(Path(name))
    if run.env_id is None:
        return PolicySpec(name, f"SB3 model {run.model_path.name}", dict(run.env_kwargs), kind="rl")
    import gymnasium as gym

    env = gym.make(run.env_id, **run.env_kwargs)
    if run.law is None:  # an agent acting through a law observes the env's observation plus the law's features
        check_observation_space(run, observation_shape(run.model_path), env)  # fail before any episode flies
    return PolicySpec(
        name,
        f"SB3 model {run.model_path.name} ({run.source}, trained on {run.env_id})",
        dict(run.env_kwargs),
        (env.unwrapped.vehicle.name,),
        kind="rl",
        env_ids=(run.env_id,),
    )


def _user_module(name: str) -> Any:
    """The module of ``module:callable`` or ``path/to/file.py:callable`` (a file is imported by its path)."""
    module, _, _ = name.rpartition(":")
    if module.endswith(".py"):
        path = Path(module).resolve()
        if not path.is_file():
            raise ValueError(f"policy {name!r}: no such file {str(path)!r}")
        unique = "hv_user_policy_" + hashlib.sha256(str(path).encode()).hexdigest()[:12]
        if unique not in sys.modules:
            spec = importlib.util.spec_from_file_location(unique, path)
            loaded = importlib.util.module_from_spec(spec)
            sys.modules[unique] = loaded
            try:
                spec.loader.exec_module(loaded)
            except Exception as err:
                del sys.modules[unique]
                why = f"{type(err).__name__}: {err}"
                raise ValueError(f"policy {name!r}: importing {str(path)!r} failed ({why})") from None
        return sys.modules[unique]
    try:
        return importlib.import_module(module)
    except ImportError as err:
        raise ValueError(
            f"policy {name!r}: cannot import {module!r} ({err}); a module must be on sys.path (PYTHONPATH), or "
            f"name its file: path/to/{module.replace('.', '/')}.py:{name.rpartition(':')[2]}"
        ) from None


def _user_factory(name: str) -> Callable[[Any], Any]:
    attr = name.rpartition(":")[2]
    factory = getattr(_user_module(name), attr, None)
    if factory is None:
        raise ValueError(f"policy {name!r}: the module has no attribute {attr!r}")
    if not callable(factory):
        raise ValueError(f"policy {name!r}: {attr!r} is a {type(factory).__name__}, not a callable factory(env)")
    return factory


def _user_spec(name: str) -> PolicySpec:
    factory = _user_factory(name)
    return PolicySpec(
        name,
        (getattr(factory, "__doc__", None) or name).strip().splitlines()[0],
        dict(getattr(factory, "env_kwargs", {})),
        tuple(getattr(factory, "vehicles", BOTH_VEHICLES)),
        kind="user",
    )


def policy_spec(name: str) -> PolicySpec:
    """The spec of a policy name (built-in, zoo, module:callable, file.py:callable, .zip or .npz path).

    Raises
    ------
    ValueError
        If the name is none of those, or names a path or an attribute that does not exist: one
        line, with the closest built-in or zoo name.
    """
    if name in BUILTIN:
        return BUILTIN[name]
    zoo = zoo_specs()
    if name in zoo:
        return zoo[name]
    if name.endswith(".npz"):
        return _ars_spec(name)
    if name.endswith(".zip"):
        return _sb3_spec(name)
    if ":" in name:
        return _user_spec(name)
    known = [*BUILTIN, *zoo]
    close = difflib.get_close_matches(name, known, n=1)
    hint = f" Did you mean {close[0]!r}?" if close else ""
    raise ValueError(
        f"policy {name!r} is unknown.{hint} Built-in and zoo policies: {', '.join(known)}; or module:callable, "
        "path/to/file.py:callable, a .zip (SB3) or .npz (ARS) path"
    )


# ------------------------------------------------------------------------------ content and building


def _model_file(name: str) -> Path:
    """The file of a zoo agent (``model.zip``, or ``policy.npz`` for an ARS policy) or of a path policy."""
    if not name.startswith("zoo/"):
        return Path(name)
    directory = ZOO_DIR / name.removeprefix("zoo/")
    return directory / "policy.npz" if (directory / "policy.npz").is_file() else directory / "model.zip"


def _acts_through_law(model: Path) -> bool:
    """Whether the model acts through a law of :mod:`train.agents.residual` (a residual's, or an observer's)."""
    return model.suffix == ".npz" or read_agent_run(model).law is not None


def _sources(module: str, roots: tuple[Path, ...] = PROJECT_ROOTS) -> list[bytes]:
    return [p.read_bytes() for p in module_sources(module, roots)]


def _shipped_designs() -> list[bytes]:
    """The designs the package ships (fuzzy, robust servo, robust LQG): the built-ins fly them as read."""
    import baselines

    return [p.read_bytes() for p in sorted(Path(baselines.__file__).resolve().parent.rglob("*.npz"))]


def policy_content_hash(name: str) -> str:
    """What the policy IS, as a short hash: its records go stale exactly when this changes.

    * built-in: the factory's source (with its design parameters), every project source file its
      code module imports (``baselines/...``), the designs the package ships (a design file edited
      by hand keeps its key inside, so its bytes count here), the spec's env kwargs and the
      numeric libraries' versions;
    * zoo agent, ``.zip`` or ``.npz``: the bytes of the model file, its observation statistics,
      card and config, for a residual agent the sources of its base law, and the RL libraries'
      versions;
    * ``module:callable`` or ``file.py:callable``: the module's own source wherever it lives, the
      sources it imports from the project or from its own directory, and the libraries' versions.
    """
    spec = policy_spec(name)
    kwargs = json.dumps(spec.env_kwargs, sort_keys=True).encode()
    versions = json.dumps(library_versions(RL_LIBRARIES), sort_keys=True).encode()
    if spec.factory is not None:
        code = inspect.getsource(spec.factory).encode()
        sources = [chunk for module in spec.code for chunk in _sources(module)]
        return digest(code, kwargs, versions, *sources, *_shipped_designs())
    if name.startswith("zoo/") or name.endswith((".zip", ".npz")):
        model = _model_file(name)
        extra = [model.with_name(f) for f in ("obs_normalization.json", "card.json", "config.json")]
        code = [*_sources("train.agents.residual"), *_shipped_designs()] if _acts_through_law(model) else []
        return digest(model.read_bytes(), kwargs, versions, *(p.read_bytes() for p in extra if p.is_file()), *code)
    module = _user_module(name)
    own_dir = Path(module.__file__).resolve().parent
    return digest(name.encode(), kwargs, versions, *_sources(module.__name__, (*PROJECT_ROOTS, own_dir)))


def build_policy(name: str, env: Any) -> Any:
    """Build the named policy for ``env`` (designs are computed from the env's own model)."""
    spec = policy_spec(name)
    if spec.factory is not None:
        policy = spec.factory(env)
        policy.name = name  # one design class serves several built-ins (observer_ftc, observer_nominal, ...)
        return policy
    if name.startswith("zoo/") or name.endswith(".npz"):
        model = _model_file(name)
        if model.suffix == ".npz":
            from train.agents.ars import load_policy

            return load_policy(model, env)
        card = json.loads(model.with_name("card.json").read_text())
        return ZooAgent(model, card["algo"], env)
    if name.endswith(".zip"):
        return ZooAgent(Path(name), env=env)
    return _user_factory(name)(env)


def check_policy(name: str, env: Any) -> None:
    """Build the policy and try it on ``env``'s first observation: fail here, with its name, not mid-suite.

    Raises
    ------
    ValueError
        If the factory fails, the object has no callable ``predict``, or ``predict`` does not
        return a finite action of the env's action shape (batched and single).
    """
    try:
        policy = build_policy(name, env)
    except ValueError:
        raise
    except Exception as err:  # noqa: BLE001  (a user's factory raises anything)
        raise ValueError(f"policy {name!r}: building it failed ({type(err).__name__}: {err})") from None
    if not callable(getattr(policy, "predict", None)):
        raise ValueError(f"policy {name!r}: the factory returned a {type(policy).__name__} without a predict method")
    obs, _ = env.reset(seed=0)
    shape = env.action_space.shape
    for observation, expected in ((obs[None], (1, *shape)), (obs, shape)):
        try:
            out = policy.predict(observation, episode_start=np.ones(1, dtype=bool), deterministic=True)
        except Exception as err:  # noqa: BLE001
            raise ValueError(
                f"policy {name!r}: predict failed on an observation of shape {observation.shape} "
                f"({type(err).__name__}: {err})"
            ) from None
        if not (isinstance(out, tuple) and len(out) == 2):
            raise ValueError(f"policy {name!r}: predict must return (action, state), got {out!r:.80}")
        try:
            action = np.asarray(out[0], dtype=float)
        except (TypeError, ValueError):
            action = np.full(0, np.nan)
        if action.size != int(np.prod(expected)) or not np.isfinite(action).all():
            raise ValueError(
                f"policy {name!r}: predict returned {action.tolist()!r:.80} for an observation of shape "
                f"{observation.shape}; expected a finite action of shape {expected}"
            )
