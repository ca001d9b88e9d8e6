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
from baselines.lmi import core as lmi_core
from baselines.lmi.core import SynthesisResult
from baselines.policy import ClassicalPolicy, ObservationReader

__all__ = ["FuzzyPDCPolicy", "cached_design", "design_key"]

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
        digest.update(np.ascontiguousarray(array, dtype=float).tobytes())
    digest.update(json.dumps([ts.vehicle.name, case, sorted(kwargs.items())], default=repr).encode())
    return digest.hexdigest()[:20]


def _save(design: FuzzyDesign, path: Path) -> None:
    """Write the design as arrays (``.npz``) plus a JSON record; no pickle."""
    r = design.result
    meta = {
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


def cached_design(env: Any, case: str, bounded: bool = False, linear: bool = False, **kwargs: Any) -> FuzzyDesign:
    """A fuzzy design on the env's model, cached on disk.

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

    Keyed by :func:`design_key`; stored as ``fuzzy_<key>.npz`` (arrays and a JSON record,
    loaded without pickle) in ``$HV_FTC_CACHE_DIR`` or ``~/.cache/hv-ftc-bench``. An unreadable
    cache file is recomputed and overwritten.
    """
    ts = TSModel.linear(env) if linear else TSModel.from_env(env)
    path = _cache_dir() / f"fuzzy_{design_key(ts, case, dict(kwargs, bounded=bounded))}.npz"
    if path.is_file():
        try:
            return _load(ts, path)
        except (OSError, ValueError, KeyError):
            pass  # a torn or foreign file: fall through and recompute
    design = (bounded_synthesis if bounded else synthesize)(ts, case, **kwargs)
    path.parent.mkdir(parents=True, exist_ok=True)
    _save(design, path)
    return design


class FuzzyPDCPolicy(ClassicalPolicy):
    """PDC law (4) ``u = sum_i h_i(V, alpha) K_i zeta`` on the measured state.

    Memberships are computed from the measured (possibly faulty) V and alpha; the integral
    state integrates the measured tracking error (rectangle rule at ``control_dt``) — what a
    real controller can do. Needs ``observation="full"``.
    """

    required_env_kwargs = {"observation": "full"}

    def __init__(self, env: Any, design: FuzzyDesign, name: str = "fuzzy") -> None:
        super().__init__()
        base = env.unwrapped
        if base.observation_mode != "full":
            raise ValueError(f"FuzzyPDCPolicy needs observation='full', got observation={base.observation_mode!r}")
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

    def _initial_state(self, n: int) -> dict[str, np.ndarray]:
        return {"integral": np.zeros((n, len(self.outputs)))}

    def _act(self, observation: np.ndarray, state: dict[str, np.ndarray]) -> np.ndarray:
        dx = self.reader.measured(observation, self.states)
        h = self.design.ts.weights(self._v_trim + dx[:, 1], self._alpha_trim + dx[:, 2])
        k = np.einsum("nr,rij->nij", h, self.design.K)
        zeta = np.concatenate([dx * self._tx_inv, state["integral"]], axis=1)
        u = np.clip(np.einsum("nij,nj->ni", k, zeta), -1.0, 1.0)
        error = self.reader.read(observation, self._errors)
        state["integral"] = state["integral"] + self._dt * error * self._y_inv
        return u
