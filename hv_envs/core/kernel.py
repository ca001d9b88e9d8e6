"""The task's compiled step, written once for every row of a batch (a single env is one row).

Per row and control period: clip the action, map it to the commanded input, apply the actuator
faults (at the start of the step), clip to the physical limits, integrate (RK4 sub-steps of the
nonlinear model or of the trim linearization), advance the random walks, hold the command level
in force at the start of the step, advance the prefilter and take its acceleration at the step's
end (with the level in force from then on), check the envelope, score the TRUE tracking errors,
and — unless the vehicle departed — measure through the sensor faults, update the error integral
and write the observation. A departed row keeps its last observation.

Row state lives in two arrays with named columns: :class:`RowInt` and :class:`RowFloat`.
Configuration is in :class:`CfgInt` / :class:`CfgFloat` arrays built once per env; each row's
prefilter in a :class:`Prefilter` row (every row carries its own scenario's command).
"""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np

from hv_envs.core.config import Departure, RewardTerm
from hv_envs.core.faults import Target, advance_row, apply_row, draw_row, sensed_gain
from hv_envs.models.kernels import (
    _disturbance_row,
    _integrate_etd_row,
    _integrate_row,
    dynamic_pressure_row,
    njit,
    prange,
)

__all__ = [
    "CfgFloat",
    "CfgInt",
    "Prefilter",
    "RowFloat",
    "RowInt",
    "draw_rows",
    "observe_rows",
    "step_rows",
    "step_rows_serial",
]


class RowInt(IntEnum):
    """Integer columns of a row."""

    STEPS = 0  # control steps taken this episode
    MAX_STEPS = 1  # episode length in steps (truncation)
    DEPARTURE = 2  # a Departure code of the last step


class RowFloat(IntEnum):
    """Float columns of a row (physical units; the prefilter in ft and ft/s)."""

    INT_H = 0  # integral of the tracking error (ft s, ft)
    INT_V = 1
    LAST_A0 = 2  # the action just applied (clipped, normalized)
    LAST_A1 = 3
    REF_H = 4  # prefilter output and rate, per channel
    REF_H_DOT = 5
    REF_V = 6
    REF_V_DOT = 7
    LEVEL_H = 8  # command level in force over the last step
    LEVEL_V = 9
    U_CMD0 = 10  # commanded input (Phi, delta_e rad)
    U_CMD1 = 11
    U_APP0 = 12  # applied input after faults and limits
    U_APP1 = 13
    PREV_Y_H = 14  # measured outputs at the previous measurement (for their rates)
    PREV_Y_V = 15
    RATE_Y_H = 16  # measured outputs' change over the last control period / control_dt
    RATE_Y_V = 17
    TIME = 18  # STEPS * control_dt (s), kept here so that the info's copy of this block carries it
    REF_ACC_H = 19  # prefilter acceleration at TIME, with the command level in force from TIME on
    REF_ACC_V = 20


class CfgInt(IntEnum):
    """Integer configuration."""

    N_SUBSTEPS = 0
    I_H = 1
    I_V = 2
    FIRST_MEASURED = 3
    N_MEASURED = 4
    INTEGRAL = 5  # index into config.INTEGRAL_MODES
    LAST_ACTION = 6
    PLANT = 7  # index into config.PLANTS
    INTEGRATOR = 8  # index into hv_envs.models.integrators.INTEGRATORS
    REWARD = 9  # index into config.REWARDS
    ACTION_MODE = 10  # index into config.ACTION_MODES
    REFERENCE_RATE = 11  # observe the prefilter's rates
    OUTPUT_RATES = 12  # observe the measured outputs' rates
    REFERENCE_ACCELERATION = 13  # observe the prefilter's accelerations


class CfgFloat(IntEnum):
    """Float configuration."""

    CONTROL_DT = 0
    SIM_DT = 1
    LEVEL_TOL = 2
    W_H = 3
    W_V = 4
    W_EFFORT = 5
    W_DEPARTURE = 6
    ALPHA_LO = 7
    ALPHA_HI = 8
    H_LO = 9
    H_HI = 10
    V_LO = 11
    V_HI = 12
    QBAR_LO = 13
    QBAR_HI = 14
    OBS_LIMIT = 15
    U_LO0 = 16
    U_LO1 = 17
    U_HI0 = 18
    U_HI1 = 19
    HALF0 = 20
    HALF1 = 21
    SCALE_H = 22
    SCALE_V = 23
    W_ACTION_RATE = 24
    W_DEPARTURE_LUMP = 25
    ACTION_STEP = 26  # largest change of the normalized input per control period (incremental actions)


class Prefilter(IntEnum):
    """Columns of a row's prefilter ``wn^2 / (s^2 + 2 zeta wn s + wn^2)`` per channel, ``z = [y, y_dot]``."""

    AD00 = 0  # z[k+1] = Ad z[k] + Bd level (exact zero-order hold over a control period)
    AD01 = 1
    AD10 = 2
    AD11 = 3
    BD0 = 4
    BD1 = 5
    WN2 = 6  # wn^2 (rad/s)^2: y_ddot = WN2 (level - y) - TWO_ZETA_WN y_dot
    TWO_ZETA_WN = 7  # 2 zeta wn, rad/s


# plain ints: numba types a function that returns IntEnum members of different values poorly
_D_NONE, _D_NON_FINITE_STATE, _D_ALPHA_OUT_OF_ENVELOPE, _D_ALTITUDE_OUT_OF_ENVELOPE, _D_AIRSPEED_OUT_OF_ENVELOPE = (
    int(d) for d in tuple(Departure)[:5]
)
_D_DYNAMIC_PRESSURE_OUT_OF_ENVELOPE = int(Departure.DYNAMIC_PRESSURE_OUT_OF_ENVELOPE)


@njit(cache=True, inline="always")
def _clip(value, limit):
    return min(max(value, -limit), limit)


@njit(cache=True, inline="always")
def _linear_rhs(x, u, a, b, x_trim, u_trim, t, dist, out):
    """``xdot = A (x - x*) + B (u - u*) + d(t)`` (seed 000's linearized setting)."""
    n = x.shape[0]
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += a[i, j] * (x[j] - x_trim[j])
        for j in range(u.shape[0]):
            acc += b[i, j] * (u[j] - u_trim[j])
        out[i] = acc
    code = int(dist[0])
    if code:
        _disturbance_row(code, dist[1], dist[2] > 0.5, dist[3], dist[4], t, dist[5], out)


@njit(cache=True, inline="always")
def _integrate_linear_row(xr, ur, a, b, x_trim, u_trim, t0, dt, n_sub, dist, k1, k2, k3, k4, tmp):
    """RK4 sub-steps of the linearization, in place on ``xr`` (stages in one loop, as in ``_integrate_row``)."""
    n = xr.shape[0]
    half = 0.5 * dt
    for s in range(n_sub):
        t = t0 + s * dt
        for stage in range(4):
            src = xr if stage == 0 else tmp
            k = k1 if stage == 0 else (k2 if stage == 1 else (k3 if stage == 2 else k4))
            ts = t if stage == 0 else (t + dt if stage == 3 else t + half)
            _linear_rhs(src, ur, a, b, x_trim, u_trim, ts, dist, k)
            if stage < 3:
                c = dt if stage == 2 else half
                for i in range(n):
                    tmp[i] = xr[i] + c * k[i]
        for i in range(n):
            xr[i] += dt / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])


@njit(cache=True, inline="always")
def _departure(xr, cf, packed):
    """The :class:`Departure` code of state ``xr`` (checks in the enum's order)."""
    total = 0.0
    for i in range(xr.shape[0]):
        total += xr[i]
    if not math.isfinite(total):
        return _D_NON_FINITE_STATE
    h, v, alpha_deg = xr[0], xr[1], math.degrees(xr[2])
    if not cf[CfgFloat.ALPHA_LO] <= alpha_deg <= cf[CfgFloat.ALPHA_HI]:
        return _D_ALPHA_OUT_OF_ENVELOPE
    if not cf[CfgFloat.H_LO] <= h <= cf[CfgFloat.H_HI]:
        return _D_ALTITUDE_OUT_OF_ENVELOPE
    if not cf[CfgFloat.V_LO] <= v <= cf[CfgFloat.V_HI]:
        return _D_AIRSPEED_OUT_OF_ENVELOPE
    if not cf[CfgFloat.QBAR_LO] <= dynamic_pressure_row(h, v, packed) <= cf[CfgFloat.QBAR_HI]:
        return _D_DYNAMIC_PRESSURE_OUT_OF_ENVELOPE
    return _D_NONE


@njit(cache=True, inline="always")
def _measure_row(xr, mr, fi, ff, key, step, t):
    """Measure the state ``xr`` into ``mr`` through the sensor faults at time ``t``."""
    for i in range(xr.shape[0]):
        mr[i] = xr[i]
    apply_row(Target.SENSOR, t, mr, fi, ff, key, step)


@njit(cache=True, inline="always")
def _observe_row(mr, rf, fi, ff, x_trim, ci, cf, inv_scales, obs):
    """Write the observation ``obs`` of a row from its measurement ``mr`` and row state ``rf``."""
    limit = cf[CfgFloat.OBS_LIMIT]
    ih, iv, first, n_meas = ci[CfgInt.I_H], ci[CfgInt.I_V], ci[CfgInt.FIRST_MEASURED], ci[CfgInt.N_MEASURED]
    for i in range(n_meas):
        obs[i] = _clip((mr[first + i] - x_trim[first + i]) * inv_scales[i], limit)
    ref_h, ref_v = rf[RowFloat.REF_H], rf[RowFloat.REF_V]
    c = n_meas
    obs[c] = _clip(ref_h * inv_scales[c], limit)
    obs[c + 1] = _clip(ref_v * inv_scales[c + 1], limit)
    obs[c + 2] = _clip((mr[ih] - x_trim[ih] - ref_h) * inv_scales[c + 2], limit)
    obs[c + 3] = _clip((mr[iv] - x_trim[iv] - ref_v) * inv_scales[c + 3], limit)
    c += 4
    integral = ci[CfgInt.INTEGRAL]
    if integral:
        g_h = sensed_gain(fi, ff, ih) if integral == 2 else 1.0
        g_v = sensed_gain(fi, ff, iv) if integral == 2 else 1.0
        obs[c] = _clip(rf[RowFloat.INT_H] * g_h * inv_scales[c], limit)
        obs[c + 1] = _clip(rf[RowFloat.INT_V] * g_v * inv_scales[c + 1], limit)
        c += 2
    if ci[CfgInt.LAST_ACTION]:
        obs[c] = _clip(rf[RowFloat.LAST_A0] * inv_scales[c], limit)
        obs[c + 1] = _clip(rf[RowFloat.LAST_A1] * inv_scales[c + 1], limit)
        c += 2
    if ci[CfgInt.REFERENCE_RATE]:
        obs[c] = _clip(rf[RowFloat.REF_H_DOT] * inv_scales[c], limit)
        obs[c + 1] = _clip(rf[RowFloat.REF_V_DOT] * inv_scales[c + 1], limit)
        c += 2
    if ci[CfgInt.REFERENCE_ACCELERATION]:
        obs[c] = _clip(rf[RowFloat.REF_ACC_H] * inv_scales[c], limit)
        obs[c + 1] = _clip(rf[RowFloat.REF_ACC_V] * inv_scales[c + 1], limit)
        c += 2
    if ci[CfgInt.OUTPUT_RATES]:
        obs[c] = _clip(rf[RowFloat.RATE_Y_H] * inv_scales[c], limit)
        obs[c + 1] = _clip(rf[RowFloat.RATE_Y_V] * inv_scales[c + 1], limit)


# Row r of the schedule is indexed in place, not sliced: a slice is an array view, reference counted
# (atomically inside the parallel loop), and these run for every row at every step.
@njit(cache=True, inline="always")
def _level_index(sched_t, r, t, tol):
    """Index of row ``r``'s command level in force from time ``t`` on (-1 before the first one starts)."""
    k = -1
    for j in range(sched_t.shape[1]):
        if t + tol >= sched_t[r, j]:
            k = j
    return k


@njit(cache=True, inline="always")
def _reference_acceleration(rfr, pc, sched_lv, r, k):
    """Write the prefilter's acceleration at its current state, row ``r``'s level ``k`` from now on."""
    for c in range(2):
        level = sched_lv[r, k, c] if k >= 0 else 0.0
        y, d = rfr[RowFloat.REF_H + 2 * c], rfr[RowFloat.REF_H_DOT + 2 * c]
        rfr[RowFloat.REF_ACC_H + c] = pc[Prefilter.WN2] * (level - y) - pc[Prefilter.TWO_ZETA_WN] * d


@njit(cache=True, inline="always")
def _normalized_input(actions, r, i, rfr, ci, cf):
    """The normalized input of channel ``i``: the clipped action, or the last one moved by it (incremental)."""
    a = min(max(actions[r, i], -1.0), 1.0)
    if ci[CfgInt.ACTION_MODE] == 1:
        return min(max(rfr[RowFloat.LAST_A0 + i] + cf[CfgFloat.ACTION_STEP] * a, -1.0), 1.0)
    return a


@njit(cache=True, inline="always")
def _score(tr, e_h, e_v, a0, a1, da0, da1, code, steps_left, ci, cf):
    """Write the reward terms of a step into ``tr`` (see ``RewardWeights``) and return their sum."""
    limit = cf[CfgFloat.OBS_LIMIT]
    if ci[CfgInt.REWARD] == 0:  # "tracking": clipped linear errors, survival
        tr[RewardTerm.TRACKING_H] = -cf[CfgFloat.W_H] * min(abs(e_h), 1.0)
        tr[RewardTerm.TRACKING_V] = -cf[CfgFloat.W_V] * min(abs(e_v), 1.0)
        tr[RewardTerm.EFFORT] = -cf[CfgFloat.W_EFFORT] * 0.5 * (a0 * a0 + a1 * a1)
        tr[RewardTerm.SURVIVAL] = 0.0 if code else 1.0
    else:  # "quadratic" (v0)
        tr[RewardTerm.TRACKING_H] = -cf[CfgFloat.W_H] * min(e_h * e_h, limit * limit)
        tr[RewardTerm.TRACKING_V] = -cf[CfgFloat.W_V] * min(e_v * e_v, limit * limit)
        tr[RewardTerm.EFFORT] = -cf[CfgFloat.W_EFFORT] * (a0 * a0 + a1 * a1)
        tr[RewardTerm.SURVIVAL] = 0.0
    tr[RewardTerm.ACTION_RATE] = -cf[CfgFloat.W_ACTION_RATE] * 0.25 * (abs(da0) + abs(da1))
    departure = cf[CfgFloat.W_DEPARTURE_LUMP] + cf[CfgFloat.W_DEPARTURE] * steps_left
    tr[RewardTerm.DEPARTURE] = -departure if code else 0.0
    return tr[0] + tr[1] + tr[2] + tr[3] + tr[4] + tr[5]


@njit(cache=True, inline="always")
def _step_row(r, actions, x, ri, rf, measured, obs, reward, terms, ended, fi, ff, keys, sched_t, sched_lv, pf_coef,
              dist, ci, cf, packed, lin_a, lin_b, etd, x_trim, u_trim, inv_scales, w):  # fmt: skip
    """One row's control period; ``w`` (7, n) is scratch for the integrator."""
    xr, rir, rfr, fir, ffr, key = x[r], ri[r], rf[r], fi[r], ff[r], keys[r]
    dt = cf[CfgFloat.CONTROL_DT]
    a0 = _normalized_input(actions, r, 0, rfr, ci, cf)
    a1 = _normalized_input(actions, r, 1, rfr, ci, cf)
    step = rir[RowInt.STEPS]
    t0 = step * dt
    rfr[RowFloat.U_CMD0] = u_trim[0] + a0 * cf[CfgFloat.HALF0]
    rfr[RowFloat.U_CMD1] = u_trim[1] + a1 * cf[CfgFloat.HALF1]
    u = rfr[RowFloat.U_APP0 : RowFloat.U_APP1 + 1]
    u[0], u[1] = rfr[RowFloat.U_CMD0], rfr[RowFloat.U_CMD1]
    apply_row(Target.ACTUATOR, t0, u, fir, ffr, key, step)
    u[0] = min(max(u[0], cf[CfgFloat.U_LO0]), cf[CfgFloat.U_HI0])
    u[1] = min(max(u[1], cf[CfgFloat.U_LO1]), cf[CfgFloat.U_HI1])
    if ci[CfgInt.PLANT] == 0 and ci[CfgInt.INTEGRATOR] == 1:
        _integrate_etd_row(xr, u, packed, t0, cf[CfgFloat.SIM_DT], ci[CfgInt.N_SUBSTEPS], dist[r], etd, w[0], w[1],
                           w[2], w[3], w[4], w[5], w[6])  # fmt: skip
    elif ci[CfgInt.PLANT] == 0:
        _integrate_row(xr, u, packed, t0, cf[CfgFloat.SIM_DT], ci[CfgInt.N_SUBSTEPS], dist[r], w[0], w[1], w[2], w[3],
                       w[4])  # fmt: skip
    else:
        _integrate_linear_row(xr, u, lin_a, lin_b, x_trim, u_trim, t0, cf[CfgFloat.SIM_DT], ci[CfgInt.N_SUBSTEPS],
                              dist[r], w[0], w[1], w[2], w[3], w[4])  # fmt: skip
    step += 1
    rir[RowInt.STEPS] = step
    t = rfr[RowFloat.TIME] = step * dt
    advance_row(fir, ffr, key, step, dt)
    # the command level in force over the step, then one exact step of the prefilter
    k = _level_index(sched_t, r, t0, cf[CfgFloat.LEVEL_TOL])
    pc = pf_coef[r]
    for c in range(2):
        level = sched_lv[r, k, c] if k >= 0 else 0.0
        rfr[RowFloat.LEVEL_H + c] = level
        y, d = rfr[RowFloat.REF_H + 2 * c], rfr[RowFloat.REF_H_DOT + 2 * c]
        rfr[RowFloat.REF_H + 2 * c] = pc[Prefilter.AD00] * y + pc[Prefilter.AD01] * d + pc[Prefilter.BD0] * level
        rfr[RowFloat.REF_H_DOT + 2 * c] = pc[Prefilter.AD10] * y + pc[Prefilter.AD11] * d + pc[Prefilter.BD1] * level
    # the acceleration jumps at a switch: the level at t is the one the next step holds
    _reference_acceleration(rfr, pc, sched_lv, r, _level_index(sched_t, r, t, cf[CfgFloat.LEVEL_TOL]))
    code = _departure(xr, cf, packed)
    rir[RowInt.DEPARTURE] = code
    ih, iv, limit = ci[CfgInt.I_H], ci[CfgInt.I_V], cf[CfgFloat.OBS_LIMIT]
    e_h = (xr[ih] - x_trim[ih] - rfr[RowFloat.REF_H]) / cf[CfgFloat.SCALE_H]
    e_v = (xr[iv] - x_trim[iv] - rfr[RowFloat.REF_V]) / cf[CfgFloat.SCALE_V]
    e_h = e_h if math.isfinite(e_h) else limit
    e_v = e_v if math.isfinite(e_v) else limit
    da0, da1 = a0 - rfr[RowFloat.LAST_A0], a1 - rfr[RowFloat.LAST_A1]
    reward[r] = _score(terms[r], e_h, e_v, a0, a1, da0, da1, code, rir[RowInt.MAX_STEPS] - step, ci, cf)
    rfr[RowFloat.LAST_A0], rfr[RowFloat.LAST_A1] = a0, a1
    ended[r, 0] = code != _D_NONE
    ended[r, 1] = code == _D_NONE and step >= rir[RowInt.MAX_STEPS]
    if code:
        return
    mr = measured[r]
    _measure_row(xr, mr, fir, ffr, key, step, t)
    rfr[RowFloat.RATE_Y_H] = (mr[ih] - rfr[RowFloat.PREV_Y_H]) / dt
    rfr[RowFloat.RATE_Y_V] = (mr[iv] - rfr[RowFloat.PREV_Y_V]) / dt
    rfr[RowFloat.PREV_Y_H], rfr[RowFloat.PREV_Y_V] = mr[ih], mr[iv]
    integral = ci[CfgInt.INTEGRAL]
    if integral:
        y = mr if integral == 1 else xr  # "measured" integrates what the sensors read
        # rectangle rule over the control period, on the error at its end
        rfr[RowFloat.INT_H] += dt * (y[ih] - x_trim[ih] - rfr[RowFloat.REF_H])
        rfr[RowFloat.INT_V] += dt * (y[iv] - x_trim[iv] - rfr[RowFloat.REF_V])
    _observe_row(mr, rfr, fir, ffr, x_trim, ci, cf, inv_scales, obs[r])


_CHUNK = 64  # rows per task of the parallel loop; each task allocates its integrator scratch once


@njit(cache=True, inline="always")
def _finite(live, actions):
    """Whether the actions of every row with ``live[r]`` are finite (the other rows' are not used)."""
    for r in range(actions.shape[0]):
        if live[r]:
            for i in range(actions.shape[1]):
                if not math.isfinite(actions[r, i]):
                    return False
    return True


@njit(cache=True, parallel=True, error_model="numpy")
def step_rows(live, actions, x, ri, rf, measured, obs, reward, terms, ended, fi, ff, keys, sched_t, sched_lv, pf_coef,
              dist, ci, cf, packed, lin_a, lin_b, etd, x_trim, u_trim, inv_scales):  # fmt: skip
    """Advance every row with ``live[r]`` by one control period (see the module docstring), in place.

    Returns False, having changed nothing, if an action of a live row is not finite. ``ended[r]``
    becomes (terminated, truncated) of the row's step. The loop is a numba ``prange`` over
    chunks of rows: numba's parallel lowering is faster even on one thread (it proves the
    arrays do not alias), and a scratch per chunk rather than per row keeps the working set
    small. A row's arithmetic does not depend on its chunk or thread.
    """
    if not _finite(live, actions):
        return False
    n = x.shape[0]
    for c in prange((n + _CHUNK - 1) // _CHUNK):
        w = np.empty((7, x.shape[1]))
        for r in range(c * _CHUNK, min(n, (c + 1) * _CHUNK)):
            if live[r]:
                _step_row(r, actions, x, ri, rf, measured, obs, reward, terms, ended, fi, ff, keys, sched_t,
                          sched_lv, pf_coef, dist, ci, cf, packed, lin_a, lin_b, etd, x_trim, u_trim, inv_scales,
                          w)  # fmt: skip
    return True


@njit(cache=True, error_model="numpy")
def step_rows_serial(live, actions, x, ri, rf, measured, obs, reward, terms, ended, fi, ff, keys, sched_t, sched_lv,
                     pf_coef, dist, ci, cf, packed, lin_a, lin_b, etd, x_trim, u_trim, inv_scales):  # fmt: skip
    """:func:`step_rows` without a parallel region (a single env): no thread pool, safe to fork after.

    A separate function, not the same one compiled twice: numba's on-disk cache keys on the
    function, not on the ``parallel`` flag.
    """
    if not _finite(live, actions):
        return False
    w = np.empty((7, x.shape[1]))
    for r in range(x.shape[0]):
        if live[r]:
            _step_row(r, actions, x, ri, rf, measured, obs, reward, terms, ended, fi, ff, keys, sched_t, sched_lv,
                      pf_coef, dist, ci, cf, packed, lin_a, lin_b, etd, x_trim, u_trim, inv_scales, w)  # fmt: skip
    return True


@njit(cache=True)
def draw_rows(rows, fi, ff, keys):
    """Start the fault slots of the freshly reset ``rows`` (:func:`hv_envs.core.faults.draw_row`)."""
    for k in range(rows.shape[0]):
        r = rows[k]
        draw_row(fi[r], ff[r], keys[r])


@njit(cache=True)
def observe_rows(rows, x, rf, measured, obs, fi, ff, keys, sched_t, sched_lv, pf_coef, ci, cf, x_trim, inv_scales):
    """Measure and observe the freshly reset ``rows`` (time 0, step 0, the prefilter at rest)."""
    for k in range(rows.shape[0]):
        r = rows[k]
        _reference_acceleration(rf[r], pf_coef[r], sched_lv, r, _level_index(sched_t, r, 0.0, cf[CfgFloat.LEVEL_TOL]))
        _measure_row(x[r], measured[r], fi[r], ff[r], keys[r], 0, 0.0)
        rf[r, RowFloat.PREV_Y_H] = measured[r, ci[CfgInt.I_H]]
        rf[r, RowFloat.PREV_Y_V] = measured[r, ci[CfgInt.I_V]]
        _observe_row(measured[r], rf[r], fi[r], ff[r], x_trim, ci, cf, inv_scales, obs[r])
