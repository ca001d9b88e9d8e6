"""The PDC controller (4) as a policy, and a disk cache of the (slow) fuzzy syntheses."""

from __future__ import annotations

import hashlib
import os
import pickle
from pathlib import Path
from typing import Any

import numpy as np

from baselines.fuzzy.reliable import INTEGRAL_SCALE_S, FuzzyDesign, synthesize
from baselines.fuzzy.takagi_sugeno import TSModel
from baselines.policy import ClassicalPolicy, ObservationReader

__all__ = ["FuzzyPDCPolicy", "cached_design"]


def _cache_dir() -> Path:
    return Path(os.environ.get("HV_FTC_CACHE_DIR", Path.home() / ".cache" / "hv-ftc-bench"))


def cached_design(env: Any, case: str, **kwargs: Any) -> FuzzyDesign:
    """:func:`~baselines.fuzzy.reliable.synthesize` on the env's T-S model, cached on disk.

    The key hashes the vehicle parameters, the trim point, the action scaling, the case and
    the synthesis arguments, so any change of the model recomputes. The directory is
    ``$HV_FTC_CACHE_DIR`` or ``~/.cache/hv-ftc-bench``.
    """
    base = env.unwrapped
    key = repr(
        (
            base.vehicle.name,
            base.vehicle.params,
            base.trim_point.x.tolist(),
            base.trim_point.u.tolist(),
            base.action_half_range.tolist(),
            case,
            sorted(kwargs.items()),
        )
    )
    path = _cache_dir() / f"fuzzy_{hashlib.sha256(key.encode()).hexdigest()[:16]}.pkl"
    if path.is_file():
        with path.open("rb") as handle:
            return pickle.load(handle)
    design = synthesize(TSModel.from_env(env), case, **kwargs)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    with tmp.open("wb") as handle:
        pickle.dump(design, handle)
    tmp.replace(path)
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
        self._dt = base.control_dt

    def _initial_state(self) -> np.ndarray:
        return np.zeros(len(self.outputs))

    def _act(self, observation: np.ndarray, integral: np.ndarray):
        dx = self.reader.measured(observation, self.states)
        h = self.design.ts.weights(self._v_trim + dx[1], self._alpha_trim + dx[2])
        k = np.tensordot(h, self.design.K, axes=1)
        u = np.clip(k @ np.concatenate([dx * self._tx_inv, integral]), -1.0, 1.0)
        error = self.reader.read(observation, tuple(f"err_{c}" for c in self.outputs))
        return u, integral + self._dt * error * self._y_inv
