"""The batched task core: N vehicles' episode state as arrays, reset and stepped in compiled code.

:class:`BatchCore` is the only implementation of the task: :class:`~hv_envs.envs.HypersonicEnv`
is its one-row view and :class:`~hv_envs.envs.vector.HypersonicVectorEnv` an autoreset shell
around it. Each row carries its own scenario (fault slots, command, prefilter, disturbance,
length), drawn at reset from the row's own ``numpy.random.Generator``:

1. if an episode sampler is set and no options were given, one 64-bit word, the seed of the
   generator the sampler draws from;
2. two 64-bit words (``bit_generator.random_raw(2)``, in this order): the row's Philox key for
   every fault draw and the seed of the command levels' generator.

A row's trajectory therefore depends only on its own generator and options, never on the
other rows, the batch size or the thread count.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from hv_envs.core.config import OBS_LIMIT, Departure, RewardTerm, TaskConfig
from hv_envs.core.episode import EpisodePlan, EpisodeSampler, check_options, resolve_scenario
from hv_envs.core.faults import N_FLOAT, N_INT, FaultFloat, FaultInt
from hv_envs.core.kernel import (
    CfgFloat,
    CfgInt,
    Prefilter,
    RowFloat,
    RowInt,
    draw_rows,
    observe_rows,
    step_rows,
    step_rows_serial,
)
from hv_envs.faults import Scenario
from hv_envs.models.kernels import get_num_threads, set_num_threads

__all__ = ["BatchCore"]

_REWARD_KEYS = tuple(term.key for term in RewardTerm)
_REASONS = tuple(d.reason for d in Departure)
_REASON_ARRAY = np.asarray(_REASONS, dtype=object)
_PLAN_CACHE_SIZE = 256
_FAULT_INFO_COLUMNS = [FaultFloat.ONSET, FaultFloat.SEVERITY, FaultFloat.VALUE]
# the info keys' columns as plain slices: slicing with IntEnum members costs a microsecond a step
_COMMAND = slice(int(RowFloat.LEVEL_H), int(RowFloat.LEVEL_V) + 1)
_REFERENCE = slice(int(RowFloat.REF_H), int(RowFloat.REF_V) + 1, 2)
_REFERENCE_RATE = slice(int(RowFloat.REF_H_DOT), int(RowFloat.REF_V_DOT) + 1, 2)
_REFERENCE_ACCELERATION = slice(int(RowFloat.REF_ACC_H), int(RowFloat.REF_ACC_V) + 1)
_U_COMMANDED = slice(int(RowFloat.U_CMD0), int(RowFloat.U_CMD1) + 1)
_U_APPLIED = slice(int(RowFloat.U_APP0), int(RowFloat.U_APP1) + 1)
_TIME, _DEPARTURE = int(RowFloat.TIME), int(RowInt.DEPARTURE)


def _config_arrays(config: TaskConfig) -> tuple[np.ndarray, np.ndarray]:
    vehicle, w, layout = config.vehicle, config.reward_weights, config.layout
    from hv_envs.core.config import ACTION_MODES, INTEGRAL_MODES, PLANTS, REWARDS
    from hv_envs.models.integrators import INTEGRATORS

    ci = np.zeros(len(CfgInt), dtype=np.int64)
    ci[CfgInt.N_SUBSTEPS] = config.n_substeps
    ci[CfgInt.I_H], ci[CfgInt.I_V] = vehicle.output_states
    ci[CfgInt.FIRST_MEASURED] = layout.measured_states[0]
    ci[CfgInt.N_MEASURED] = len(layout.measured_states)
    ci[CfgInt.INTEGRAL] = INTEGRAL_MODES.index(config.integral)
    ci[CfgInt.LAST_ACTION] = int(config.include_last_action)
    ci[CfgInt.PLANT] = PLANTS.index(config.plant)
    ci[CfgInt.INTEGRATOR] = INTEGRATORS.index(config.integrator)
    ci[CfgInt.REWARD] = REWARDS.index(config.reward)
    ci[CfgInt.ACTION_MODE] = ACTION_MODES.index(config.action_mode)
    ci[CfgInt.REFERENCE_RATE] = int(config.reference_rate)
    ci[CfgInt.OUTPUT_RATES] = int(config.output_rates)
    ci[CfgInt.REFERENCE_ACCELERATION] = int(config.reference_acceleration)
    cf = np.zeros(len(CfgFloat))
    cf[CfgFloat.CONTROL_DT], cf[CfgFloat.SIM_DT] = config.control_dt, config.sim_dt
    cf[CfgFloat.LEVEL_TOL] = 1e-9 * config.control_dt  # a level starting "at" a step's time counts
    cf[CfgFloat.W_H], cf[CfgFloat.W_V], cf[CfgFloat.W_EFFORT] = w.h, w.V, w.effort
    cf[CfgFloat.W_DEPARTURE] = w.departure_per_step
    cf[CfgFloat.W_DEPARTURE_LUMP], cf[CfgFloat.W_ACTION_RATE] = w.departure, w.action_rate
    cf[CfgFloat.ACTION_STEP] = config.action_rate_per_s * config.control_dt
    cf[CfgFloat.ALPHA_LO : CfgFloat.QBAR_HI + 1] = config.envelope.as_array()
    cf[CfgFloat.OBS_LIMIT] = OBS_LIMIT
    cf[CfgFloat.U_LO0], cf[CfgFloat.U_LO1] = vehicle.input_lower
    cf[CfgFloat.U_HI0], cf[CfgFloat.U_HI1] = vehicle.input_upper
    cf[CfgFloat.HALF0], cf[CfgFloat.HALF1] = config.action_half_range
    scales = vehicle.state_scales
    cf[CfgFloat.SCALE_H], cf[CfgFloat.SCALE_V] = (scales[i] for i in vehicle.output_states)
    return ci, cf


def _kernel_array(values: Any) -> np.ndarray:
    """A writable C-contiguous float64 copy of ``values``, for the compiled kernels.

    numba compiles one machine-code version per combination of array flags (a full compile of
    the step takes one to two minutes on a fresh install), and an unpickled array is always writable: every
    configuration array is a writable copy, so that all envs, pickled or not, share one version.
    """
    return np.array(values, dtype=np.float64, order="C")


class BatchCore:
    """Episode state of ``num_rows`` vehicles and the one implementation of reset, step and info.

    Parameters
    ----------
    config : TaskConfig
        The validated task configuration (shared by every row).
    num_rows : int
        Number of vehicles ``N``.
    parallel : bool
        Use the ``prange`` kernel (batches) or the serial one (a single env).

    Attributes
    ----------
    x : ndarray, shape (N, n)
        True states (physical units).
    measured : ndarray, shape (N, n)
        States as the sensors read them at the last measurement.
    obs : ndarray, shape (N, m), float32
        Observations (a departed row keeps its last finite one).
    reward : ndarray, shape (N,)
    terms : ndarray, shape (N, len(RewardTerm))
    ended : ndarray, shape (N, 2), bool
        (terminated, truncated) of each row's last step.
    ints, floats : ndarray
        Row state with columns :class:`~hv_envs.core.kernel.RowInt` / ``RowFloat``.
    plans : list of EpisodePlan
        Each row's episode (its scenario after overrides).
    started : bool
        Whether a reset has run (before it, the rows hold no episode to step).
    """

    def __init__(self, config: TaskConfig, num_rows: int, parallel: bool) -> None:
        self.config = config
        self.num_rows = n = num_rows
        self._parallel = parallel
        vehicle, trim = config.vehicle, config.trim_point
        self._x_trim = _kernel_array(trim.x)
        self._u_trim = _kernel_array(trim.u)
        self._packed = _kernel_array(vehicle.params.packed)
        self._lin_a = _kernel_array(config.linear_model.A)
        self._lin_b = _kernel_array(config.linear_model.B)
        self._etd = _kernel_array(config.etd)
        self._inv_scales = _kernel_array(1.0 / np.asarray(config.layout.scales))
        self._ci, self._cf = _config_arrays(config)
        self.x = np.tile(self._x_trim, (n, 1))
        self.measured = self.x.copy()
        self.obs = np.zeros((n, config.layout.size), dtype=np.float32)
        self.reward = np.zeros(n)
        self.terms = np.zeros((n, len(RewardTerm)))
        self.ints = np.zeros((n, len(RowInt)), dtype=np.int64)
        self.floats = np.zeros((n, len(RowFloat)))
        self.actions = np.zeros((n, len(vehicle.input_names)))
        self.keys = np.zeros(n, dtype=np.uint64)
        self.live = np.ones(n, dtype=np.bool_)
        self.ended = np.zeros((n, 2), dtype=np.bool_)
        self._fi = np.zeros((n, 0, N_INT), dtype=np.int64)
        self._ff = np.zeros((n, 0, N_FLOAT))
        self._labels = np.full((3, n, 0), "", dtype=object)  # target, channel, kind per slot
        self._sched_t = np.full((n, 1), np.inf)
        self._sched_lv = np.zeros((n, 1, 2))
        self._pf = np.zeros((n, len(Prefilter)))
        self._dist = np.zeros((n, 6))
        self.plans: list[EpisodePlan | None] = [None] * n
        self.started = False
        self._plan_cache: dict[Scenario, EpisodePlan] = {}
        self._base_plan: EpisodePlan | None = None
        self._static_faults: dict[str, np.ndarray] | None = None
        self._no_departures = np.empty(n, dtype=object)
        self._no_departures.flags.writeable = False
        measured = config.layout.measured_states
        self._measured_slice = slice(measured[0], measured[-1] + 1)

    # ------------------------------------------------------------------------- episodes

    def plan(self, scenario: Scenario) -> EpisodePlan:
        """The (cached) plan of a scenario on this configuration."""
        plan = self._plan_cache.get(scenario)
        if plan is None:
            if len(self._plan_cache) >= _PLAN_CACHE_SIZE:
                self._plan_cache.clear()
            plan = self._plan_cache[scenario] = EpisodePlan.build(scenario, self.config)
        return plan

    def resolve(self, base: Scenario, options: dict[str, Any] | None) -> EpisodePlan:
        """The plan of ``base`` with one episode's ``options`` (validated) applied."""
        if not options:
            if self._base_plan is None or self._base_plan.scenario is not base:
                self._base_plan = self.plan(base)  # by identity: hashing a scenario costs microseconds
            return self._base_plan
        check_options(options)
        return self.plan(
            resolve_scenario(
                options.get("scenario", base), options.get("faults"), options.get("command"),
                options.get("disturbance"), options.get("episode_s"),
            )
        )  # fmt: skip

    def _ensure_capacity(self, n_slots: int, n_levels: int) -> None:
        n, f = self.num_rows, self._fi.shape[1]
        if n_slots > f:
            self._fi = np.concatenate([self._fi, np.zeros((n, n_slots - f, N_INT), dtype=np.int64)], axis=1)
            self._ff = np.concatenate([self._ff, np.zeros((n, n_slots - f, N_FLOAT))], axis=1)
            self._labels = np.concatenate([self._labels, np.full((3, n, n_slots - f), "", dtype=object)], axis=2)
        k = self._sched_t.shape[1]
        if n_levels > k:
            self._sched_t = np.concatenate([self._sched_t, np.full((n, n_levels - k), np.inf)], axis=1)
            self._sched_lv = np.concatenate([self._sched_lv, np.zeros((n, n_levels - k, 2))], axis=1)

    def _plans(
        self,
        rngs: Sequence[np.random.Generator],
        base: Scenario,
        options: Sequence[dict[str, Any] | None],
        sampler: EpisodeSampler | None,
    ) -> list[EpisodePlan]:
        """Each row's plan: its options resolved, or the sampler's, drawn from a seed the row's generator gives.

        If any plan fails, the generators the sampler drew from are put back as they were.
        """
        sampled = sampler is not None
        plans = [None if opts is None and sampled else self.resolve(base, opts) for opts in options]
        drawing = [k for k, plan in enumerate(plans) if plan is None]
        if not drawing:
            return plans
        states = [rngs[k].bit_generator.state for k in drawing]
        try:
            for k in drawing:
                plans[k] = self.resolve(base, sampler(np.random.default_rng(int(rngs[k].bit_generator.random_raw()))))
        except BaseException:
            for k, state in zip(drawing, states, strict=True):
                rngs[k].bit_generator.state = state
            raise
        return plans

    def reset_rows(
        self,
        rows: Sequence[int],
        rngs: Sequence[np.random.Generator],
        base: Scenario,
        options: Sequence[dict[str, Any] | None],
        sampler: EpisodeSampler | None = None,
    ) -> None:
        """Start a new episode in each of ``rows``, drawing from its generator (module docstring).

        ``options[k]`` overrides the episode of ``rows[k]`` (``None``: the sampler's draw if a
        sampler is given, else ``base``). Bad options raise ``ValueError`` before anything
        changes, the generators included.
        """
        rows = np.asarray(rows, dtype=np.int64)
        plans = self._plans(rngs, base, options, sampler)  # the only step that may fail: nothing has changed yet
        roots = np.array([rng.bit_generator.random_raw(2) for rng in rngs], dtype=np.uint64).reshape(-1, 2)
        self._ensure_capacity(max(p.faults.n_slots for p in plans), max(len(p.times_s) for p in plans))
        self.keys[rows] = roots[:, 0]
        groups: dict[int, list[int]] = {}
        for k, plan in enumerate(plans):
            groups.setdefault(id(plan), []).append(k)
            self.plans[rows[k]] = plan
        for members in groups.values():  # rows that start the same plan: one assignment each
            plan, g = plans[members[0]], rows[members]
            template, n_levels = plan.faults, len(plan.times_s)
            self._fi[g] = 0
            self._fi[g, : template.n_slots] = template.ints
            self._ff[g, : template.n_slots] = template.floats
            self._labels[:, g] = ""
            self._labels[:, g, : template.n_slots] = template.label_array[:, None, :]
            self._sched_t[g] = np.inf
            self._sched_t[g, :n_levels] = plan.times_s
            if plan.levels is not None:
                self._sched_lv[g, :n_levels] = plan.levels
            else:  # drawn per episode from each row's command seed
                for k, r in zip(members, g, strict=True):
                    self._sched_lv[r, :n_levels] = plan.draw_levels(int(roots[k, 1]))
            self._pf[g] = plan.prefilter
            self._dist[g] = plan.disturbance
            self.ints[g, RowInt.MAX_STEPS] = plan.max_steps
        self.x[rows] = self._x_trim
        self.ints[rows, RowInt.STEPS] = 0
        self.ints[rows, RowInt.DEPARTURE] = 0
        self.floats[rows] = 0.0
        self.floats[rows, RowFloat.U_CMD0 : RowFloat.U_CMD1 + 1] = self._u_trim
        self.floats[rows, RowFloat.U_APP0 : RowFloat.U_APP1 + 1] = self._u_trim
        self.reward[rows] = 0.0
        self.terms[rows] = 0.0
        draw_rows(rows, self._fi, self._ff, self.keys)
        self._static_faults = None
        observe_rows(
            rows, self.x, self.floats, self.measured, self.obs, self._fi, self._ff, self.keys, self._sched_t,
            self._sched_lv, self._pf, self._ci, self._cf, self._x_trim, self._inv_scales,
        )  # fmt: skip
        self.started = True

    # ----------------------------------------------------------------------------- step

    def step(self, threads: int = 1) -> bool:
        """Advance every row with ``live`` set by one control period with ``actions``.

        ``ended`` then holds each stepped row's (terminated, truncated); ``threads`` is the
        parallel kernel's thread count (ignored by the serial one). Returns False, having
        changed nothing, if an action of a row with ``live`` set is not finite (the other rows'
        actions are not read).
        """
        args = (
            self.live, self.actions, self.x, self.ints, self.floats, self.measured, self.obs, self.reward, self.terms,
            self.ended, self._fi, self._ff, self.keys, self._sched_t, self._sched_lv, self._pf, self._dist, self._ci,
            self._cf, self._packed, self._lin_a, self._lin_b, self._etd, self._x_trim, self._u_trim, self._inv_scales,
        )  # fmt: skip
        if not self._parallel:
            return step_rows_serial(*args)
        previous = get_num_threads()
        if previous == threads:
            return step_rows(*args)
        set_num_threads(threads)
        try:
            return step_rows(*args)
        finally:
            set_num_threads(previous)

    # ----------------------------------------------------------------------------- info

    def row_info(self, r: int) -> dict[str, Any]:
        """The single env's ``info`` for row ``r`` (every array fresh: views of one copy)."""
        fl = self.floats[r].copy()
        plan = self.plans[r]
        n_slots = plan.faults.n_slots
        drawn = self._ff[r][:n_slots, _FAULT_INFO_COLUMNS].tolist() if n_slots else ()
        return {
            "time_s": float(fl[_TIME]),
            "state": self.x[r].copy(),
            "measurement": self.measured[r, self._measured_slice].copy(),
            "command": fl[_COMMAND],
            "reference": fl[_REFERENCE],
            "reference_rate": fl[_REFERENCE_RATE],
            "reference_acceleration": fl[_REFERENCE_ACCELERATION],
            "u_commanded": fl[_U_COMMANDED],
            "u_applied": fl[_U_APPLIED],
            "faults": [
                {"target": t, "channel": c, "kind": k, "onset_s": onset, "active": s > 0.0, "severity": s, "value": v}
                for (t, c, k), (onset, s, v) in zip(plan.faults.labels, drawn, strict=True)
            ],
            "reward_terms": dict(zip(_REWARD_KEYS, self.terms[r].tolist(), strict=True)),
            "termination": _REASONS[self.ints[r, RowInt.DEPARTURE]],
        }

    def fault_arrays(self) -> dict[str, np.ndarray]:
        """Ground truth of every row's slots, ``(N, F)`` arrays (padding: ``""``, False, NaN).

        The labels and onsets change only at a reset: they are built once per reset, read-only,
        and replaced (never written) by the next one; so is everything when there are no slots.
        """
        if self._static_faults is None:
            self._static_faults = static = {
                "target": self._labels[0].copy(),
                "channel": self._labels[1].copy(),
                "kind": self._labels[2].copy(),
                "used": self._fi[:, :, FaultInt.TARGET] > 0,
            }
            static["onset_s"] = np.where(static["used"], self._ff[:, :, FaultFloat.ONSET], np.nan)
            if not self._ff.shape[1]:
                static.update(self._fault_states(static["used"]))
            for array in static.values():
                array.flags.writeable = False
        static = self._static_faults
        states = static if not self._ff.shape[1] else self._fault_states(static["used"])
        return {
            "target": static["target"],
            "channel": static["channel"],
            "kind": static["kind"],
            "onset_s": static["onset_s"],
            "active": states["active"],
            "severity": states["severity"],
            "value": states["value"],
        }

    def _fault_states(self, used: np.ndarray) -> dict[str, np.ndarray]:
        sev = np.where(used, self._ff[:, :, FaultFloat.SEVERITY], np.nan)
        value = np.where(used, self._ff[:, :, FaultFloat.VALUE], np.nan)
        return {"active": sev > 0.0, "severity": sev, "value": value}

    def batch_info(self, termination: np.ndarray) -> dict[str, Any]:
        """The single env's ``info`` keys as ``(N, ...)`` arrays (without Gymnasium's masks).

        Every array is fresh (views of one copy of the row state) or read-only (the fault labels
        and onsets), so nothing the core hands out changes under the caller.
        """
        fl = self.floats.copy()  # whole: a copy of a column block is slower
        terms = self.terms.copy()
        return {
            "time_s": fl[:, _TIME],
            "state": self.x.copy(),
            "measurement": self.measured.copy()[:, self._measured_slice],
            "command": fl[:, _COMMAND],
            "reference": fl[:, _REFERENCE],
            "reference_rate": fl[:, _REFERENCE_RATE],
            "reference_acceleration": fl[:, _REFERENCE_ACCELERATION],
            "u_commanded": fl[:, _U_COMMANDED],
            "u_applied": fl[:, _U_APPLIED],
            "faults": self.fault_arrays(),
            "reward_terms": dict(zip(_REWARD_KEYS, terms.T, strict=True)),
            "termination": termination,
        }

    def terminations(self) -> np.ndarray:
        """(N,) read-only object array of ``info["termination"]`` strings (``None`` where no departure)."""
        codes = self.ints[:, _DEPARTURE]
        if not np.count_nonzero(codes):
            return self._no_departures  # most steps: one shared read-only array
        out = np.empty(self.num_rows, dtype=object)  # None-filled
        departed = np.flatnonzero(codes)
        out[departed] = _REASON_ARRAY[codes[departed]]
        out.flags.writeable = False
        return out
