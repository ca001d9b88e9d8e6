"""The policy protocol shared by classical controllers and RL agents, and env adapters.

Every controller implements stable-baselines3's signature::

    predict(observation, state=None, episode_start=None, deterministic=True) -> (action, state)

so one evaluator runs them all. Classical controllers are batched: they keep their internal state (observer,
reference model, integrators) as arrays with one row per environment, and restart a row where
``episode_start`` is true (every row on the first call).

Two optional extensions, which a policy that does not use them need not implement:

* :class:`DiagnosingPolicy`: after each ``predict`` the evaluator reads ``diagnosis()``, the
  policy's fault estimate per row, and scores it against the env's ground truth (detection
  delay, false alarms, isolation, size: ``train.eval.diagnosis``);
* :class:`PrivilegedPolicy`: before each ``predict`` the evaluator hands the policy the env's
  ground truth of every fault (``observe_faults``). Such a policy is an oracle, a bound for the
  others: it competes in its own track (``privileged``) and is never ranked against them.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = [
    "DIAGNOSIS_KEYS",
    "ActionMapper",
    "ClassicalPolicy",
    "DiagnosingPolicy",
    "ObservationReader",
    "Policy",
    "PrivilegedPolicy",
    "no_diagnosis",
    "rows_matvec",
]

#: The arrays of a diagnosis, each of shape ``(N,)``: ``detected`` (bool), ``target``
#: (``"sensor"``, ``"actuator"`` or ``""``), ``channel`` (``"h"``, ``"delta_e"``, ...),
#: ``kind`` (``"gain"``, ``"stuck"``, ... as in :data:`hv_envs.faults.FAULT_KINDS`) and
#: ``size`` (float: the factor, bias, held value, ... the env reports as the fault's ``value``).
DIAGNOSIS_KEYS = ("detected", "target", "channel", "kind", "size")


def no_diagnosis(n: int) -> dict[str, np.ndarray]:
    """The diagnosis of ``n`` rows that detected nothing (the arrays of :data:`DIAGNOSIS_KEYS`)."""
    return {
        "detected": np.zeros(n, dtype=bool),
        "target": np.full(n, "", dtype=object),
        "channel": np.full(n, "", dtype=object),
        "kind": np.full(n, "", dtype=object),
        "size": np.full(n, np.nan),
    }


@runtime_checkable
class Policy(Protocol):
    """What the evaluator needs: SB3's ``predict``."""

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]: ...


@runtime_checkable
class DiagnosingPolicy(Protocol):
    """A policy that reports its fault estimate: ``diagnosis()`` after each ``predict``, one entry per row."""

    def diagnosis(self) -> dict[str, np.ndarray]:
        """The current estimate of every row: the arrays of :data:`DIAGNOSIS_KEYS`."""
        ...


@runtime_checkable
class PrivilegedPolicy(Protocol):
    """An oracle: before each ``predict`` it is told the TRUE faults of every row (never observable)."""

    privileged: bool

    def observe_faults(self, faults: dict[str, np.ndarray], time_s: np.ndarray) -> None:
        """Take the ground truth of every row before the policy acts.

        ``faults`` is the vector env's ``info["faults"]``: ``(N, F)`` arrays of target, channel,
        kind, onset_s, active, severity and value; ``time_s`` ``(N,)`` the observation's time.
        """
        ...


class ObservationReader:
    """Read physical quantities out of an env's scaled observation, by entry name.

    Parameters
    ----------
    env : gymnasium.Env
        The env (wrapped or not) whose observations will be read.
    """

    def __init__(self, env: Any) -> None:
        base = env.unwrapped
        self.names = tuple(base.observation_names)
        self.scales = base.observation_scales
        self.state_names = base.vehicle.state_names
        self._index = {name: i for i, name in enumerate(self.names)}
        self._columns: dict[tuple[str, ...], tuple[np.ndarray, np.ndarray]] = {}  # per tuple of names

    def has(self, name: str) -> bool:
        """Whether the observation contains entry ``name``."""
        return name in self._index

    def read(self, observation: np.ndarray, names: tuple[str, ...]) -> np.ndarray:
        """Physical values (deviations from trim) of the named entries, shape ``(..., len(names))``."""
        columns = self._columns.get(names)
        if columns is None:
            missing = [n for n in names if n not in self._index]
            if missing:
                raise ValueError(f"observation has no entries {missing}; it has {self.names}")
            idx = np.array([self._index[n] for n in names])
            columns = self._columns[names] = (idx, self.scales[idx])
        idx, scales = columns
        return np.asarray(observation)[..., idx].astype(float) * scales

    def measured(self, observation: np.ndarray, channels: tuple[str, ...]) -> np.ndarray:
        """Measured deviations of the named state channels (``"h"``, ``"V"``, ...)."""
        return self.read(observation, tuple(f"meas_{c}" for c in channels))

    def reference(self, observation: np.ndarray) -> np.ndarray:
        """Reference deviation ``[dh_ref ft, dV_ref ft/s]``."""
        return self.read(observation, ("ref_h", "ref_V"))


class ActionMapper:
    """Physical input deviations ``[dPhi, d delta_e rad]`` to the env's normalized action.

    Uses the env's own scaling, then clips to [-1, 1] exactly as the env does.
    """

    def __init__(self, env: Any) -> None:
        self.half_range = np.asarray(env.unwrapped.action_half_range, dtype=float)

    def __call__(self, du: np.ndarray) -> np.ndarray:
        return np.clip(np.asarray(du) / self.half_range, -1.0, 1.0).astype(np.float32)


def rows_matvec(matrix: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """``rows @ matrix.T`` for a batch of row vectors, each row's result independent of the batch.

    BLAS's matrix product sums a row's products in an order that depends on the batch size, so
    a vehicle's last bits (and through them its trajectory) would depend on which other
    vehicles share its batch; ``einsum`` sums each row alone, provided its operands are
    C-contiguous (its iteration order follows their strides, and ``np.concatenate`` along
    axis 1 of a batch returns a column-major array). ``(m, n), (N, n) -> (N, m)``, or one matrix
    per row: ``(N, m, n), (N, n) -> (N, m)``.
    """
    rows = np.ascontiguousarray(rows)
    if np.ndim(matrix) == 3:
        return np.einsum("nij,nj->ni", np.ascontiguousarray(matrix), rows)
    return np.einsum("ij,nj->ni", np.ascontiguousarray(matrix), rows)


class ClassicalPolicy:
    """Base class for stateful classical controllers with SB3's ``predict``, batched over rows.

    Subclasses implement :meth:`_initial_state` (the internal state of ``n`` fresh episodes: a
    dict of arrays whose first axis is the row) and :meth:`_act` (one control period of every
    row: observations ``(N, m)`` to normalized actions ``(N, n_inputs)``, updating the state
    dict). ``predict`` keeps the state between calls and restarts the rows whose
    ``episode_start`` is true (every row on the first call, or when the batch size changes).
    Row ``i``'s actions depend only on row ``i``'s observations: every product is taken row by
    row (:func:`rows_matvec`), so a vehicle flies the same bits alone or in any batch.
    """

    #: Env kwargs this controller needs (the evaluator applies them), e.g. full observation.
    required_env_kwargs: dict[str, Any] = {}
    name: str = "classical"

    def __init__(self) -> None:
        self._state: dict[str, np.ndarray] | None = None
        self._rows = 0

    def _initial_state(self, n: int) -> dict[str, np.ndarray]:
        raise NotImplementedError

    def _act(self, observation: np.ndarray, state: dict[str, np.ndarray]) -> np.ndarray:
        raise NotImplementedError

    def reset(self) -> None:
        """Forget every row's internal state."""
        self._state, self._rows = None, 0

    @property
    def state(self) -> dict[str, np.ndarray] | None:
        """The internal state of every row (``None`` before the first call): read it, do not write it."""
        return self._state

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation, dtype=float)
        single = obs.ndim == 1
        batch = obs[None] if single else obs
        n = batch.shape[0]
        if self._state is None or self._rows != n:
            self.restart(n)
        elif episode_start is not None:
            self.restart(n, np.flatnonzero(np.atleast_1d(episode_start)))
        out = np.asarray(self._act(batch, self._state), dtype=np.float32)
        return (out[0] if single else out), None

    def restart(self, n: int, rows: np.ndarray | None = None) -> None:
        """Start fresh episodes on ``rows`` (every row if ``None``, or if the batch is not ``n`` rows).

        What ``predict`` does on ``episode_start``; for a caller that steps the policy's rows itself
        (a residual law on it, :class:`train.agents.residual.FTCLaw`).
        """
        if self._state is None or self._rows != n or rows is None:
            self._state, self._rows = self._initial_state(n), n
        elif len(rows):
            fresh = self._initial_state(len(rows))
            for key, value in fresh.items():
                self._state[key][rows] = value
