"""Every policy the leaderboard knows: built-in baselines, zoo agents, and user policies.

A policy is named by one string:

* a built-in name (``"observer_ftc"``, ``"lqr_integral"``, ...; :data:`BUILTIN`),
* ``"zoo/<dir>"`` for a trained agent in ``train/zoo/<dir>/`` (model.zip + card.json),
* ``"module:callable"`` for a user factory ``callable(env) -> policy with predict``,
* a path ending in ``.zip`` for any stable-baselines3 model (algorithm read from the file).

Each spec says which env kwargs the policy needs (for instance ``observation="full"``) and
which vehicles it supports, so the suite builds the right env for it.
"""

from __future__ import annotations

import importlib
import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["BUILTIN", "ZOO_DIR", "PolicySpec", "ZooAgent", "build_policy", "policy_spec", "zoo_specs"]

ZOO_DIR = Path(__file__).resolve().parent / "zoo"


@dataclass(frozen=True)
class PolicySpec:
    """How to build a policy and where it can fly."""

    name: str
    description: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    vehicles: tuple[str, ...] = ("crm_rigid", "crm_flexible")
    kind: str = "classical"
    env_ids: tuple[str, ...] | None = None  # restrict to these ids (zoo agents: their training id)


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
    """The spec of a policy name (built-in, zoo, module:callable or .zip path).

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
    if name.endswith(".zip"):
        path = Path(name)
        if not path.is_file():
            raise ValueError(f"policy {name!r}: no such SB3 model file")
        card_path = path.with_name("card.json")
        card = json.loads(card_path.read_text()) if card_path.is_file() else {}
        return PolicySpec(name, f"SB3 model {path.name}", dict(card.get("env_kwargs", {})), kind="rl")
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
    raise ValueError(f"policy {name!r} is unknown; built-in and zoo policies: {allowed}, or module:callable, or a .zip")


class ZooAgent:
    """An SB3 model with its saved observation normalization, behind the shared ``predict``."""

    def __init__(self, model_path: Path, algo: str | None = None) -> None:
        import stable_baselines3 as sb3

        algo = algo or _algo_from_zip(model_path)
        cls = {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[algo.lower()]
        self.model = cls.load(str(model_path), device="cpu")
        self.name = model_path.parent.name
        stats = model_path.with_name("obs_normalization.json")
        if stats.is_file():
            data = json.loads(stats.read_text())
            self._mean = np.asarray(data["mean"])
            self._std = np.sqrt(np.asarray(data["var"]) + data["epsilon"])
            self._clip = data["clip_obs"]
        else:
            self._mean = None

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(observation, dtype=np.float32)
        if self._mean is not None:
            obs = np.clip((obs - self._mean) / self._std, -self._clip, self._clip).astype(np.float32)
        return self.model.predict(obs, state=state, episode_start=episode_start, deterministic=deterministic)


def _algo_from_zip(path: Path) -> str:
    with zipfile.ZipFile(path) as archive:
        data = json.loads(archive.read("data").decode())
    policy_class = json.dumps(data.get("policy_class", {}))
    for algo in ("sac", "td3"):
        if f"stable_baselines3.{algo}." in policy_class:
            return algo
    if "ActorCriticPolicy" in policy_class:  # PPO's policies live in stable_baselines3.common
        return "ppo"
    raise ValueError(f"cannot tell the algorithm of {path}; pass it in card.json as 'algo'")


def build_policy(name: str, env: Any) -> Any:
    """Build the named policy for ``env`` (designs are computed from the env's own model)."""
    if name in _FACTORIES:
        return _FACTORIES[name](env)
    if name.startswith("zoo/"):
        directory = ZOO_DIR / name.removeprefix("zoo/")
        card = json.loads((directory / "card.json").read_text())
        return ZooAgent(directory / "model.zip", card["algo"])
    if name.endswith(".zip"):
        return ZooAgent(Path(name))
    policy_spec(name)  # validates
    module, _, attr = name.partition(":")
    return getattr(importlib.import_module(module), attr)(env)
