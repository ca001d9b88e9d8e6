"""The PDC controller (4) as a policy, and a disk cache of the (slow) fuzzy syntheses."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

import hv_envs
from baselines.fuzzy import reliable, takagi_sugeno
from baselines.fuzzy.reliable import INTEGRAL_SCALE_S, FuzzyDesign, bounded_synthesis, synthesize
from baselines.fuzzy.takagi_sugeno import TSModel
from baselines.linear import ReferenceFeedforward, ScaledPlant, conditional_integration, reference_env_kwargs
from baselines.lmi import core as lmi_core
from baselines.lmi.core import SynthesisResult
from baselines.policy import ClassicalPolicy, ObservationReader

__all__ = ["SHIPPED_DIR", "FuzzyPDCPolicy", "cached_design", "design_key", "ship_used", "shipped_name"]

#: Modules whose source decides a fuzzy design: a change to any of them invalidates the cache.
_SYNTHESIS_MODULES = (reliable, takagi_sugeno, lmi_core)


def _cache_dir() -> Path:
    return Path(os.environ.get("HV_FTC_CACHE_DIR", Path.home() / ".cache" / "hv-ftc-bench"))


def design_key(ts: TSModel, case: str, kwargs: dict[str, Any]) -> str:
    """Hex key of a design: package version, synthesis source code, T-S model arrays and arguments.

    The T-S arrays stand for the vehicle parameters, the trim point and the scalings (they are
    computed from them), so any change of the model, of the code that synthesizes, or of an
    argument gives a new key.
    """
    digest = hashlib.sha256()
    digest.update(hv_envs.__version__.encode())
    for module in _SYNTHESIS_MODULES:
        digest.update(Path(module.__file__).read_bytes())
    for array in (ts.A, ts.B, ts.Tx, ts.Tu, ts.x_trim, ts.u_trim):
        # in float32: the last bits of a linearization differ between CPUs (LAPACK, SIMD), the model does not
        digest.update(np.ascontiguousarray(array, dtype=np.float32).tobytes())
    digest.update(json.dumps([ts.vehicle.name, case, sorted(kwargs.items())], default=repr).encode())
    return digest.hexdigest()[:20]


def _save(design: FuzzyDesign, path: Path, key: str) -> None:
    """Write the design as arrays (``.npz``) plus a JSON record with its key; no pickle."""
    r = design.result
    meta = {
        "key": key,
        "case": design.case,
        "bounds": list(design.bounds),
        "method": r.method,
        "certificate": r.certificate,
        "verification": {k: v for k, v in r.verification.items() if np.isscalar(v)},
        "status": r.status,
        "compile_time_s": r.compile_time_s,
        "solve_time_s": r.solve_time_s,
        "citation": r.citation,
        "notes": list(r.notes),
        "gain_names": sorted(r.gains),
    }
    arrays = {f"gain_{k}": np.asarray(v) for k, v in r.gains.items()}
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("wb") as handle:
        np.savez(handle, meta=np.array(json.dumps(meta, default=lambda value: value.item())), **arrays)
    tmp.replace(path)


def _load(ts: TSModel, path: Path) -> FuzzyDesign:
    with np.load(path, allow_pickle=False) as data:
        meta = json.loads(str(data["meta"]))
        gains = {k: np.array(data[f"gain_{k}"]) for k in meta["gain_names"]}
    result = SynthesisResult(
        method=meta["method"],
        gains=gains,
        certificate=meta["certificate"],
        verification=meta["verification"],
        status=meta["status"],
        compile_time_s=meta["compile_time_s"],
        solve_time_s=meta["solve_time_s"],
        scaling={"Tx": ts.Tx, "Tu": ts.Tu},
        citation=meta["citation"],
        notes=tuple(meta["notes"]),
    )
    return FuzzyDesign(ts, gains["K"], result, meta["case"], tuple(meta["bounds"]))


#: Designs shipped with the package (what the leaderboard flies), checked against the code and model on load.
SHIPPED_DIR = Path(__file__).resolve().parent / "designs"


def shipped_name(ts: TSModel, case: str, bounded: bool, linear: bool, kwargs: dict[str, Any]) -> str:
    """The file name of a shipped design: vehicle, case, bounded or paper, one-rule or T-S, other arguments."""
    extra = hashlib.sha256(json.dumps(sorted(kwargs.items()), default=repr).encode()).hexdigest()[:8]
    form = ("bounded" if bounded else "paper") + ("_linear" if linear else "")
    return f"{ts.vehicle.name}_{case}_{form}" + (f"_{extra}" if kwargs else "") + ".npz"


def _shipped(ts: TSModel, name: str, key: str) -> FuzzyDesign | None:
    """The shipped design of that name if it was made by this code on this model, else None (and say why)."""
    path = SHIPPED_DIR / name
    shipped_key = _shipped_key(path)
    if shipped_key is None:
        return None
    if shipped_key == key:
        return _load(ts, path)
    print(f"the shipped fuzzy design {name} was made by other synthesis code or another model (key {shipped_key}, "
          f"now {key}): synthesizing it again (minutes on a laptop)")  # fmt: skip
    return None


def cached_design(env: Any, case: str, bounded: bool = False, linear: bool = False, **kwargs: Any) -> FuzzyDesign:
    """A fuzzy design on the env's model: shipped with the package, cached on disk, or synthesized.

    Parameters
    ----------
    env : gymnasium.Env
    case : {"actuator", "sensor", "nominal"}
    bounded : bool
        :func:`~baselines.fuzzy.reliable.bounded_synthesis` (decay rate, sampled-loop region,
        input bound by its rule) instead of the paper's :func:`~baselines.fuzzy.reliable.synthesize`.
    linear : bool
        Design on the one-rule model :meth:`TSModel.linear` (a linear state feedback) instead
        of the 9-rule T-S model.
    **kwargs
        Passed to the synthesis.

    Keyed by :func:`design_key` (the synthesis code, the model, the arguments). The designs the
    leaderboard needs ship in ``baselines/fuzzy/designs/`` (:func:`ship_used`) and are used when their
    key matches; otherwise the cache ``fuzzy_<key>.npz`` (arrays and a JSON record, loaded without
    pickle) in ``$HV_FTC_CACHE_DIR`` or ``~/.cache/hv-ftc-bench``; otherwise the design is
    synthesized and cached. An unreadable cache file is recomputed and overwritten.
    """
    ts = TSModel.linear(env) if linear else TSModel.from_env(env)
    key = design_key(ts, case, dict(kwargs, bounded=bounded))
    name = shipped_name(ts, case, bounded, linear, kwargs)
    design = _shipped(ts, name, key) or _from_cache(ts, key)
    if design is None:
        design = (bounded_synthesis if bounded else synthesize)(ts, case, **kwargs)
        path = _cache_dir() / f"fuzzy_{key}.npz"
        path.parent.mkdir(parents=True, exist_ok=True)
        _save(design, path, key)
    _USED[name] = (key, design)
    return design


def _from_cache(ts: TSModel, key: str) -> FuzzyDesign | None:
    path = _cache_dir() / f"fuzzy_{key}.npz"
    if path.is_file():
        try:
            return _load(ts, path)
        except (OSError, ValueError, KeyError):
            pass  # a torn or foreign file: recomputed
    return None


#: The designs this process has used, by shipped name (what :func:`ship_used` writes into the package).
_USED: dict[str, tuple[str, FuzzyDesign]] = {}


def ship_used() -> list[Path]:
    """Write every design this process has used into the package (:data:`SHIPPED_DIR`); return the paths."""
    SHIPPED_DIR.mkdir(exist_ok=True)
    paths = []
    for name, (key, design) in sorted(_USED.items()):
        if _shipped_key(SHIPPED_DIR / name) != key:  # an unchanged design keeps its file (a zip's bytes carry a date)
            _save(design, SHIPPED_DIR / name, key)
        paths.append(SHIPPED_DIR / name)
    return paths


def _shipped_key(path: Path) -> str | None:
    if not path.is_file():
        return None
    with np.load(path, allow_pickle=False) as data:
        return json.loads(str(data["meta"])).get("key")


class FuzzyPDCPolicy(ClassicalPolicy):
    """PDC law (4) ``u = sum_i h_i(V, alpha) K_i zeta`` on the measured state, optionally with the servo's feedforward.

    Memberships are computed from the measured (possibly faulty) V and alpha; the integral
    state integrates the measured tracking error (rectangle rule at ``control_dt``) — what a
    real controller can do. Needs ``observation="full"``.

    With ``feedforward`` (an order, 1 or 2) the law becomes two degrees of freedom, as
    :class:`baselines.servo.LQRServoPolicy`: ``u = u* + K_h [z - x*; d]`` with ``x*, u*`` the
    model inversion of the reference on the trim linearization (the rule at trim), and the
    integral under conditional integration. Seed 001's law (4) has no feedforward; the option
    lets its reliable and nominal designs be compared as 2-DOF designs.

    Parameters
    ----------
    env : gymnasium.Env
    design : FuzzyDesign
    name : str
        Leaderboard name.
    feedforward : {None, 1, 2}
        Order of the reference feedforward (``None``: law (4) as published).
    acceleration_lag_s : float, s
        Lag on the reference acceleration (order 2), :class:`baselines.linear.ReferenceFeedforward`.
    """

    required_env_kwargs = {"observation": "full"}

    def __init__(
        self,
        env: Any,
        design: FuzzyDesign,
        name: str = "fuzzy",
        feedforward: int | None = None,
        acceleration_lag_s: float = 0.0,
    ) -> None:
        super().__init__()
        base = env.unwrapped
        if base.observation_mode != "full":
            raise ValueError(f"FuzzyPDCPolicy needs observation='full', got observation={base.observation_mode!r}")
        if feedforward not in (None, 1, 2) or isinstance(feedforward, bool):
            raise ValueError(f"feedforward={feedforward!r} is not allowed; allowed: None, 1 or 2")
        self.name = name
        self.design = design
        self.reader = ObservationReader(env)
        self.states = base.vehicle.state_names
        self.outputs = tuple(self.states[i] for i in base.vehicle.output_states)
        ts = design.ts
        self._tx_inv = 1.0 / np.diag(ts.Tx)
        self._y_inv = self._tx_inv[list(base.vehicle.output_states)] / INTEGRAL_SCALE_S
        self._v_trim, self._alpha_trim = ts.x_trim[1], ts.x_trim[2]
        self._errors = tuple(f"err_{c}" for c in self.outputs)
        self._dt = base.control_dt
        self.feedforward = None
        if feedforward is not None:
            self.required_env_kwargs = {"observation": "full", **reference_env_kwargs(feedforward)}
            self.feedforward = ReferenceFeedforward(env, ScaledPlant.from_env(env), feedforward, acceleration_lag_s)

    def _initial_state(self, n: int) -> dict[str, np.ndarray]:
        p = len(self.outputs)
        return {"integral": np.zeros((n, p)), "acceleration": np.zeros((n, p))}

    def _act(self, observation: np.ndarray, state: dict[str, np.ndarray]) -> np.ndarray:
        dx = self.reader.measured(observation, self.states)
        h = self.design.ts.weights(self._v_trim + dx[:, 1], self._alpha_trim + dx[:, 2])
        k = np.einsum("nr,rij->nij", h, self.design.K)
        z = dx * self._tx_inv
        increment = self._dt * self.reader.read(observation, self._errors) * self._y_inv
        if self.feedforward is None:
            u = np.clip(np.einsum("nij,nj->ni", k, np.concatenate([z, state["integral"]], axis=1)), -1.0, 1.0)
            state["integral"] = state["integral"] + increment
            return u
        derivs, state["acceleration"] = self.feedforward.terms(observation, state["acceleration"])
        x_star, u_star = self.feedforward.evaluate(derivs)
        zeta = np.concatenate([z - x_star, state["integral"]], axis=1)
        command = u_star + np.einsum("nij,nj->ni", k, zeta)
        state["integral"] = conditional_integration(state["integral"], increment, command, k[:, :, z.shape[1] :])
        return np.clip(command, -1.0, 1.0)
