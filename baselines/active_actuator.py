r"""Active FTC for actuator faults: estimate the applied inputs, detect, isolate, re-design the servo.

What it measures: the full state (``observation="full"``) with the reference derivatives, and
its own commands (what the env applies when the actuators are healthy). Nothing else: no truth.

**Estimation.** Over a control period the plant held by a zero-order hold moves as
``x_{k+1} = Phi x_k + G u_k`` (the scaled linearization; :func:`baselines.linear.zero_order_hold`),
so the input the actuators *applied* is estimated from two measured states by least squares,
``u_hat_k = G^+ (x_{k+1} - Phi x_k)`` (``G^+`` the pseudo-inverse of the rows the inputs act on
within a period: airspeed, angle of attack, pitch rate and the elastic states; not altitude and
pitch, whose measurement's steps would read as inputs). Its residual against the input the current belief predicts from
the command, ``e = u_hat - u_pred`` (the command itself while no fault is believed), is the
linearization's error and the disturbance when the actuators do what they are told.

**Detection.** A CUSUM per input on the residual, ``s_k = max(0, s_{k-1} + |e_k| - drift)``,
alarms at ``s_k > threshold`` (:data:`DETECTION`: drift and threshold per input, chosen on the
validation scenarios; module constants' docstrings say which). The change time is the last step
the sum was zero.

**Isolation and size** (:func:`identify`). From the change time on, the commanded and the
estimated applied inputs of the alarmed input are explained by each fault model of the bank,
by least squares: stuck at ``c`` (a constant), moving at a rate (a line), a range limit
(``clip(a, -L, L)``, ``L`` the largest estimate) and an affine gain ``theta0 + theta1 a``; the
model with the smallest penalized sum of squares wins if it explains at least
:data:`EXPLAINED` of what the healthy model leaves, else the alarm is dismissed (a sensor fault
or a disturbance, not an actuator's). A stuck input whose held value differs from the command
at the change time is jammed (``stuck_offset``); a gain whose factor is near one is a bias.

**Reconfiguration.** The row's :class:`~baselines.reconfiguration.ActuatorModel` becomes the
identified fault and the servo its design (:class:`~baselines.reconfiguration.ReconfigurableServo`,
bumpless): a stuck input is left out and its position trimmed out (``Phi`` flies the stuck
elevator), a range- or rate-limited input is designed for; a gain or a bias keeps the healthy
design, as the oracle does (:mod:`baselines.oracle`), and its estimate refines by recursive
least squares with forgetting. The residual is then taken against the identified model, so a
wrong model alarms again and is identified again from the samples since the last switch.

**Diagnosis** (:class:`baselines.policy.DiagnosingPolicy`): per row, detected (a fault
identified), ``"actuator"``, the input, the kind and its size in the env's units (the held
position for a stuck input, the share of the range for a limit, the rate per second, the
factor of a gain, the bias).

**Sensor consistency.** The estimate rests on healthy sensors; two kinematic redundancies that
involve no input, ``theta' = q`` and ``h' = V sin(theta - alpha)``, check them every period
(:data:`KINEMATICS`). Once they disagree in a row, its identification stops there (what was
identified stays): a sensor fault would be read as an actuator's.

Assumptions: one input at a time is faulty, and the linear model holds near trim (full
deflections leave the failures out of the bank, :data:`SATURATED`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from baselines.dead_reckoning import AnalyticRedundancy
from baselines.linear import zero_order_hold
from baselines.policy import no_diagnosis
from baselines.reconfiguration import ActuatorModel, ReconfigurableServo

__all__ = ["DETECTION", "EXPLAINED", "ActuatorFTC", "identify"]

#: CUSUM drift and threshold per vehicle and input (``Phi``, ``delta_e``), normalized input units.
DETECTION = {
    "crm_rigid": {"drift": (0.08, 0.009), "threshold": (0.28, 0.025)},
    "crm_flexible": {"drift": (0.08, 1e-4), "threshold": (0.28, 5e-4)},
}
#: Share of the healthy model's residual a fault model must explain for an alarm to be a fault.
EXPLAINED = 0.9
#: Fewest samples since the change time to identify from, per input (``Phi``, ``delta_e``: a Phi fault is slow to
#: matter and its estimate noisier, an elevator fault departs within seconds); most samples kept (5 s: a stuck
#: input's onset in them).
MIN_SAMPLES, WINDOW = (20, 4), 100
#: The inputs whose identified fault re-designs the servo: the elevator's (``Phi`` flies without it). A ``Phi`` fault
#: is diagnosed, once, and its size refined, but flown with the healthy design: the servo flies every Phi fault of the
#: validation set, and the estimate of Phi (a weak pitching moment, a slow airspeed) is too noisy near saturation to
#: be trusted with a design (with Phi re-designs the FTC departed on 2 of 10 ``validation_actuator_gain`` episodes on
#: the flexible vehicle, on a rate limit it found late in the flight). Only an input that is re-designed for may be
#: found stuck (no design here flies without Phi).
RECONFIGURED = (False, True)
#: How much less a failure (stuck, rate, range) must leave than the best loss or bias to be preferred: while the
#: loop holds the moment balance, a compensated loss of effectiveness and a stuck surface give the same samples.
DECISIVE = 0.5
#: A command this close to the end of its range makes the bank leave the failures out (the manoeuvre is beyond the
#: linear model the estimate rests on: a sensor fault's violent response read as a failure).
SATURATED = 0.98
#: Smallest loss of effectiveness the bank reports (below it, the linear model's error).
MILD = 0.05
#: Kinds after which an input is not trusted again (:func:`identify`'s ``latched``).
LATCHED = ("stuck", "stuck_offset", "rate_limit", "limit")
#: Bound on the trace of the gain's RLS covariance (no windup while a saturated command excites nothing).
RLS_TRACE = 2e3
#: Rates the bank's rate model is fitted over, normalized units per s.
RATE_GRID = np.geomspace(1e-4, 2.0, 60)
#: Fewest samples since a gain or bias was identified before the input is identified again (a loss under way is
#: refined by the RLS; four samples cannot tell a failure from it).
REFRESH = 20
#: Forgetting factor of the gain's recursive least squares, per control period.
FORGETTING = 0.995
#: Largest kinematic residuals of sensors the estimate trusts: ``theta' - q`` (deg/s) and ``h' - V sin(theta - alpha)``
#: (1000 ft/s), scaled units. About ten times the largest of the validation scenarios without a sensor fault
#: (``validation_nominal`` and every ``validation_actuator_*``, seeds 1000-1009: 0.00044 and 0.00123); every sensor
#: fault of the validation set but an h or V gain alone crosses one of them.
KINEMATICS = (0.004, 0.01)
#: Kinds of the bank, as codes in the state.
KINDS = ("", "stuck", "stuck_offset", "rate_limit", "limit", "gain", "bias")
#: Codes of the held kinds and of the affine kinds (a gain or a bias).
HELD, AFFINE = (KINDS.index("stuck"), KINDS.index("stuck_offset")), (KINDS.index("gain"), KINDS.index("bias"))
#: The share of an identified rate the re-designed law commands (a rate estimated a little high would make the
#: limiter lag the law's own position).
RATE_SHARE = 0.8


def _either(codes: np.ndarray, pair: tuple[int, int]) -> np.ndarray:
    """Where ``codes`` is one of the two kind codes of ``pair`` (``np.isin`` for two, without its overhead)."""
    return (codes == pair[0]) | (codes == pair[1])


def _push(window: np.ndarray, rows: np.ndarray, value: np.ndarray) -> None:
    """Shift the windows ``(N, WINDOW, m)`` of ``rows`` by one sample and put ``value`` ``(K, m)`` last, in place."""
    if rows.size == window.shape[0]:  # every row (sorted and unique): shift without gathering
        window[:, :-1] = window[:, 1:]
        window[:, -1] = value
    else:
        window[rows] = np.roll(window[rows], -1, axis=1)
        window[rows, -1] = value


def _change_point(before: np.ndarray, after: np.ndarray) -> tuple[float, float, int]:
    """Least squares of a change at a point: ``before`` is the residual up to it, ``after - c`` from it on.

    Returns ``(sse, c, change point)``, the change point at least :data:`MIN_SAMPLES` (the
    elevator's) from the end.
    """
    k = len(after)
    head = np.r_[0.0, np.cumsum(before**2)][:-1]  # sse of the samples before each change point
    tail_sum, tail_sq = np.cumsum(after[::-1])[::-1], np.cumsum((after**2)[::-1])[::-1]
    count = k - np.arange(k)
    sse = head + tail_sq - tail_sum**2 / count
    tau = int(np.argmin(sse[: max(1, k - MIN_SAMPLES[-1] + 1)]))
    return float(sse[tau]), float(tail_sum[tau] / count[tau]), tau


def _scaled(a: np.ndarray, d: np.ndarray, trim: float, dt: float, ramp: bool) -> tuple[float, float]:
    """Least squares of a loss of effectiveness of the total input from a change point on: ``(sse, factor at the end)``.

    ``d + trim = f(t) (a + trim)`` from the change point on (``d = a`` before it), ``f`` a
    constant or, with ``ramp``, a line in time (a loss under way). Every change point is solved at
    once from suffix sums of the normal equations (a line in time from the change point spans the
    same regressors as one in absolute time, so its fit and its value at the end are the same).
    """
    k, total, applied = len(d), a + trim, d + trim
    n_tau = max(1, k - MIN_SAMPLES[-1] + 1)
    head = np.r_[0.0, np.cumsum((d - a) ** 2)][:n_tau]
    time = np.arange(k) * dt
    columns = [total, time * total] if ramp else [total]

    def suffix(values: np.ndarray) -> np.ndarray:
        return np.cumsum(values[::-1])[::-1][:n_tau]

    gram = np.array([[suffix(u * v) for v in columns] for u in columns])  # (q, q, n_tau)
    moments = np.array([suffix(u * applied) for u in columns])  # (q, n_tau)
    energy = suffix(applied**2)
    if ramp:
        det = gram[0, 0] * gram[1, 1] - gram[0, 1] ** 2
        solvable = det > 1e-12 * np.maximum(gram[0, 0] * gram[1, 1], 1e-300)
        det = np.where(solvable, det, 1.0)
        coef = np.array([gram[1, 1] * moments[0] - gram[0, 1] * moments[1],
                         gram[0, 0] * moments[1] - gram[0, 1] * moments[0]]) / det  # fmt: skip
        factor = coef[0] + coef[1] * time[-1]
    else:
        solvable = gram[0, 0] > 0
        coef = (moments[0] / np.where(solvable, gram[0, 0], 1.0))[None]
        factor = coef[0]
    sse = head + energy - np.sum(coef * moments, axis=0)
    for tau in np.flatnonzero(~solvable):  # rank-deficient tails: the minimum-norm solution
        x = np.stack(columns, axis=1)[tau:]
        c = np.linalg.lstsq(x, applied[tau:], rcond=None)[0]
        sse[tau] = head[tau] + float(np.sum((applied[tau:] - x @ c) ** 2))
        factor[tau] = float(c[0] + (c[1] * time[-1] if ramp else 0.0))
    best = int(np.lexsort((factor, sse))[0])
    return float(sse[best]), float(factor[best])


def _rate(a: np.ndarray, d: np.ndarray, dt: float) -> tuple[float, float]:
    """Least squares over a grid of rates of the limiter ``u_k = u_{k-1} + clip(a_k - u_{k-1}, +/- r dt)``."""
    rates = RATE_GRID
    u = np.full(rates.size, d[0])
    sse = np.zeros(rates.size)
    for ak, dk in zip(a[1:], d[1:], strict=True):
        u = u + np.clip(ak - u, -rates * dt, rates * dt)
        sse += (dk - u) ** 2
    best = int(np.argmin(sse))
    return float(sse[best]), float(rates[best])


def identify(
    command: np.ndarray,
    applied: np.ndarray,
    believed: np.ndarray,
    dt: float,
    noise: float,
    trim: float = 0.0,
    stuck: bool = True,
    latched: bool = False,
) -> tuple[str, float, float]:
    """The fault model of the bank that best explains one input's recent samples (module docstring).

    Each model's sum of squares is penalized by ``noise^2 log K`` per parameter (BIC); the best
    must leave at most ``1 - EXPLAINED`` of what the current belief leaves, else no fault is
    identified.

    Parameters
    ----------
    command, applied, believed : ndarray, shape (K,)
        The commanded input, the estimated applied input and what the current belief predicted
        from the command, normalized units, oldest first.
    dt : float, s
        Control period.
    noise : float
        Standard deviation of the estimate when healthy, normalized units.
    trim : float
        The input's trim in the same units (``u_trim / half_range``): a loss of effectiveness
        scales the total input.
    stuck : bool
        Whether the input may be stuck (in the bank).
    latched : bool
        Whether the input is already found stuck or limited: then only those models are in the
        bank (a surface found failed is not trusted again; held, any surface is stuck).

    Returns
    -------
    kind : str
        One of :data:`KINDS` (``""``: no fault model explains the samples).
    size : float
        The held position (stuck), the rate per second, the limit (share of the range), the
        factor (gain) or the offset (bias), normalized units.
    offset : float
        ``theta0`` of the affine model (gain, bias), the held position (stuck), else 0.
    """
    a, d = np.asarray(command, dtype=float), np.asarray(applied, dtype=float)
    penalty = noise**2 * math.log(max(len(d), 2))
    stuck_sse, held, tau = _change_point(d - a, d)
    bias_sse, bias, _ = _change_point(d - a, d - a)
    gain_sse, factor = _scaled(a, d, trim, dt, ramp=False)
    ramp_sse, ramped = _scaled(a, d, trim, dt, ramp=True)
    rate_sse, rate = _rate(a, d, dt)
    saturated = np.abs(a) > np.abs(d) + 3 * noise  # the samples the limit held: their level is the limit
    bound = float(np.mean(np.abs(d[saturated])) if saturated.any() else np.max(np.abs(d)))
    fits = {
        "bias": (bias_sse + 2 * penalty, bias, bias),
        "gain": (gain_sse + 2 * penalty, factor, (factor - 1.0) * trim),
        "ramp": (ramp_sse + 3 * penalty, ramped, (ramped - 1.0) * trim),
        "stuck": (stuck_sse + 2 * penalty, held, held),
        "rate_limit": (rate_sse + penalty, rate, 0.0),
        "limit": (float(np.sum((d - np.clip(a, -bound, bound)) ** 2)) + penalty, bound, 0.0),
    }
    fits = {name: fit for name, fit in fits.items() if name not in ("gain", "ramp") or fit[1] < 1.0 + MILD}  # losses
    if not stuck or np.ptp(a[tau:]) < 3 * noise:  # a command that has not moved cannot tell stuck from a bias
        del fits["stuck"]
    if np.max(np.abs(a)) >= SATURATED:  # full deflections: the linear estimate is no evidence of a failure
        fits = {name: fit for name, fit in fits.items() if name not in LATCHED}
    if latched:
        fits = {name: fit for name, fit in fits.items() if name in ("stuck", "rate_limit", "limit")}
    if not fits:
        return "", 0.0, 0.0
    kind = min(fits, key=lambda name: fits[name][0])
    mild = [name for name in ("bias", "gain", "ramp") if name in fits]
    if kind in LATCHED and mild and fits[kind][0] > DECISIVE * min(fits[name][0] for name in mild):
        kind = min(mild, key=lambda name: fits[name][0])  # a failure must explain far more than a loss would
    cost, size, offset = fits[kind]
    if cost > (1.0 - EXPLAINED) * float(np.sum((d - np.asarray(believed)) ** 2)):
        return "", 0.0, 0.0
    if kind == "rate_limit" and rate * len(d) * dt < 3 * noise and stuck:  # it has not moved: it is held
        kind, size, offset = "stuck", d[-MIN_SAMPLES[-1] :].mean(), d[-MIN_SAMPLES[-1] :].mean()
    if kind == "stuck" and np.min(np.abs(size - a[max(0, tau - 1) : tau + 2])) > 3 * noise:  # held off the command
        kind = "stuck_offset"
    if kind == "ramp":  # a loss of effectiveness under way, reported at its latest factor
        kind = "gain"
    if kind == "gain" and abs(size - 1.0) < MILD:
        return "", 0.0, 0.0
    return kind, float(size), float(offset)


class ActuatorFTC(ReconfigurableServo):
    """Active actuator FTC: input estimation, CUSUM detection, a bank of fault models, the re-designed servo.

    Parameters
    ----------
    env : gymnasium.Env
        Full observation with the reference derivatives (``lqr_servo``'s env kwargs).
    drift, threshold : tuple of float or None
        CUSUM drift and threshold per input, normalized units (``None``: the vehicle's
        :data:`DETECTION`).
    name : str
        Leaderboard name.

    Raises
    ------
    ValueError
        If a drift or threshold is not a positive finite number per input.
    """

    def __init__(
        self,
        env: Any,
        drift: tuple[float, ...] | None = None,
        threshold: tuple[float, ...] | None = None,
        name: str = "active_actuator_ftc",
    ) -> None:
        super().__init__(env, name=name)
        tuned = DETECTION[env.unwrapped.vehicle.name]
        drift = tuned["drift"] if drift is None else drift
        threshold = tuned["threshold"] if threshold is None else threshold
        for label, value in (("drift", drift), ("threshold", threshold)):
            value = np.asarray(value, dtype=float)
            if value.shape != (self._m,) or not (np.all(np.isfinite(value)) and np.all(value > 0)):
                raise ValueError(f"{label}={tuple(value.tolist())!r} is not allowed; allowed: {self._m} numbers > 0")
        self._drift, self._threshold = np.asarray(drift, dtype=float), np.asarray(threshold, dtype=float)
        base = env.unwrapped
        self.inputs = tuple(base.vehicle.input_names)
        self._u_trim = np.asarray(base.trim_point.u, dtype=float)
        self._half = np.asarray(base.action_half_range, dtype=float)
        self._phi, gamma = zero_order_hold(self.plant.A, self.plant.B, self._dt)
        # the rows the inputs act on within a period: not the altitude and the pitch angle (a step of their
        # measurement, a bias at its onset, would read as an input)
        rows = np.ones(gamma.shape[0], dtype=bool)
        rows[[self.states.index("h"), self.states.index("theta")]] = False
        self._inverse = np.zeros(gamma.shape[::-1])
        self._inverse[:, rows] = np.linalg.pinv(gamma[rows])
        self._noise = 0.25 * self._drift  # the estimate's healthy scatter the bank's penalty weighs
        self._kinematics = AnalyticRedundancy(env)

    def _initial_state(self, n: int) -> dict[str, np.ndarray]:
        m = self._m
        return {
            **super()._initial_state(n),
            "x_prev": np.full((n, self.plant.A.shape[0]), np.nan),
            "cusum": np.zeros((n, m)),
            "since": np.zeros((n, m), dtype=np.int64),  # samples since the change time
            "window_a": np.zeros((n, WINDOW, m)),
            "window_d": np.zeros((n, WINDOW, m)),
            "window_p": np.zeros((n, WINDOW, m)),
            "fresh": np.zeros((n, m), dtype=np.int64),  # samples since the input's last identification
            "kind": np.zeros((n, m), dtype=np.int64),
            "size": np.full((n, m), np.nan),
            "theta": np.tile(np.array([0.0, 1.0]), (n, m, 1)),  # belief: applied = theta0 + theta1 a
            "rls": np.tile(np.eye(2) * 1e3, (n, m, 1, 1)),
            "reported": np.zeros((n, m), dtype=bool),
            "sensors_ok": np.ones(n, dtype=bool),
        }

    def _reconfigure(
        self, observation: np.ndarray, x: np.ndarray, error: np.ndarray, state: dict[str, np.ndarray]
    ) -> tuple[np.ndarray, np.ndarray]:
        started = np.isfinite(state["x_prev"][:, 0])
        if started.any():
            rows = np.flatnonzero(started)
            state["sensors_ok"][rows] &= self._consistent(state["x_prev"][rows], x[rows])
            last = np.clip(state["command"][rows], -1.0, 1.0)
            moved = x[rows] - np.einsum("ij,nj->ni", self._phi, state["x_prev"][rows])
            applied = np.einsum("ij,nj->ni", self._inverse, moved)
            self._observe(state, rows, last, applied)
        state["x_prev"] = x.copy()
        return x, error

    def _consistent(self, before: np.ndarray, after: np.ndarray) -> np.ndarray:
        """``(K,)``: whether two measured states agree with the kinematics (module docstring), each row alone.

        ``theta' = q`` (trapezoid rule over the period) and ``h' = V sin(theta - alpha)``
        (:class:`baselines.dead_reckoning.AnalyticRedundancy`), in scaled units per s.
        """
        theta, q = self.states.index("theta"), self.states.index("q")
        pitch = (after[:, theta] - before[:, theta]) / self._dt - 0.5 * (after[:, q] + before[:, q])
        climb = (after[:, 0] - before[:, 0]) / self._dt - self._kinematics.rates(
            0.5 * (after + before), np.zeros((len(after), self._m))
        )[:, 0]
        return (np.abs(pitch) < KINEMATICS[0]) & (np.abs(climb) < KINEMATICS[1])

    def _predicted(self, state: dict[str, np.ndarray], rows: np.ndarray, last: np.ndarray) -> np.ndarray:
        """The applied input the belief expects from the last command, ``(K, m)``."""
        kind = state["kind"][rows]
        theta = state["theta"][rows]
        affine = theta[..., 0] + theta[..., 1] * last
        held = _either(kind, HELD)
        bound = np.where(kind == KINDS.index("limit"), state["size"][rows], np.inf)
        return np.where(held, theta[..., 0], np.clip(affine, -bound, bound))

    def _observe(self, state: dict[str, np.ndarray], rows: np.ndarray, last: np.ndarray, applied: np.ndarray) -> None:
        """One sample of every started row: windows, CUSUM, the gain's RLS, and the alarms' identification."""
        predicted = self._predicted(state, rows, last)
        for key, value in (("window_a", last), ("window_d", applied), ("window_p", predicted)):
            _push(state[key], rows, value)
        state["fresh"][rows] += 1
        residual = np.abs(applied - predicted)
        cusum = np.maximum(0.0, state["cusum"][rows] + residual - self._drift)
        state["since"][rows] = np.where(cusum > 0, state["since"][rows] + 1, 0)
        state["cusum"][rows] = cusum
        self._refine_gains(state, rows, last, applied)
        watched = np.asarray(RECONFIGURED) | ~state["reported"][rows]  # a diagnosed Phi fault is not identified again
        watched &= state["sensors_ok"][rows, None]
        mild = _either(state["kind"][rows], AFFINE)
        watched &= ~mild | (state["fresh"][rows] >= REFRESH)
        alarms = np.argwhere((cusum > self._threshold) & (state["since"][rows] >= np.asarray(MIN_SAMPLES)) & watched)
        for i, j in alarms:
            self._isolate(state, int(rows[i]), int(j))

    def _refine_gains(self, state: dict[str, np.ndarray], rows: np.ndarray, last: np.ndarray, applied: np.ndarray):
        """RLS with forgetting on ``applied = theta0 + theta1 a`` for the inputs believed to have a gain or a bias."""
        affine = _either(state["kind"][rows], AFFINE)
        if not affine.any():
            return
        i, j = np.nonzero(affine)
        r = rows[i]
        phi = np.stack([np.ones(i.size), last[i, j]], axis=1)
        p = state["rls"][r, j]
        gain = np.einsum("kab,kb->ka", p, phi) / (FORGETTING + np.einsum("ka,kab,kb->k", phi, p, phi))[:, None]
        theta = state["theta"][r, j]
        theta = theta + gain * (applied[i, j] - np.einsum("ka,ka->k", phi, theta))[:, None]
        state["theta"][r, j] = theta
        p = (p - np.einsum("ka,kb,kbc->kac", gain, phi, p)) / FORGETTING
        state["rls"][r, j] = p / np.maximum(1.0, np.trace(p, axis1=1, axis2=2) / RLS_TRACE)[:, None, None]
        code = state["kind"][r, j]
        state["size"][r, j] = np.where(code == KINDS.index("gain"), theta[:, 1], theta[:, 0])

    def _isolate(self, state: dict[str, np.ndarray], row: int, j: int) -> None:
        """Identify input ``j`` of ``row`` from its samples since its last identification and re-design."""
        k = min(int(state["fresh"][row, j]), WINDOW)
        window = [state[key][row, -k:, j] for key in ("window_a", "window_d", "window_p")]
        latched = KINDS[state["kind"][row, j]] in LATCHED
        trim = self._u_trim[j] / self._half[j]
        kind, size, offset = identify(*window, self._dt, self._noise[j], trim, RECONFIGURED[j], latched)
        state["cusum"][row, j], state["since"][row, j] = 0.0, 0
        others = np.delete(state["kind"][row], j)
        if not kind or (kind.startswith("stuck") and _either(others, HELD).any()):  # one input at a time is lost
            return
        state["kind"][row, j], state["size"][row, j] = KINDS.index(kind), size
        state["theta"][row, j] = (offset, 0.0 if kind.startswith("stuck") else (size if kind == "gain" else 1.0))
        state["rls"][row, j] = np.eye(2) * 1e3
        state["reported"][row, j], state["fresh"][row, j] = True, 0
        if not RECONFIGURED[j]:
            return
        if kind != "gain" and kind != "bias":  # the law holds or moves the input from where it is
            state["command"][row, j] = np.clip(window[1][-1], -size, size) if kind == "limit" else window[1][-1]
        self.assign(state, np.array([row]), [self._model(state, row)])

    def _model(self, state: dict[str, np.ndarray], row: int) -> ActuatorModel:
        """The design model of a row's identified faults (a gain or a bias keeps the healthy design)."""
        m = self._m
        theta1, theta0, limit, rate = np.ones(m), np.zeros(m), np.ones(m), np.full(m, math.inf)
        for j in np.flatnonzero(RECONFIGURED):
            kind, size = KINDS[state["kind"][row, j]], state["size"][row, j]
            if kind.startswith("stuck"):
                theta1[j], theta0[j] = 0.0, size
            elif kind == "limit":
                limit[j] = min(max(size, 1e-3), 1.0)
            elif kind == "rate_limit":
                rate[j] = max(size * RATE_SHARE, 1e-4)
        return ActuatorModel(tuple(theta1), tuple(theta0), tuple(limit), tuple(rate))

    def diagnosis(self) -> dict[str, np.ndarray]:
        """Every row's fault estimate (:data:`baselines.policy.DIAGNOSIS_KEYS`), sizes in the env's units."""
        state = self.state
        n = 0 if state is None else state["kind"].shape[0]
        out = no_diagnosis(n)
        if not n:
            return out
        reported = state["reported"]
        rows = np.flatnonzero(reported.any(axis=1))
        if not rows.size:
            return out
        j = reported.shape[1] - 1 - np.argmax(reported[rows, ::-1], axis=1)  # the last input reported
        codes, size = state["kind"][rows, j], state["size"][rows, j]
        out["detected"][rows], out["target"][rows] = True, "actuator"
        out["channel"][rows] = np.asarray(self.inputs, dtype=object)[j]
        out["kind"][rows] = np.asarray(KINDS, dtype=object)[codes]
        out["size"][rows] = self._env_units(codes, size, j)
        return out

    def _env_units(self, codes: np.ndarray, size: np.ndarray, j: np.ndarray) -> np.ndarray:
        """Sizes in normalized units of inputs ``j`` with kind ``codes`` as the env reports the faults' values."""
        scaled = _either(codes, (KINDS.index("rate_limit"), KINDS.index("bias")))
        return np.where(_either(codes, HELD), self._u_trim[j] + self._half[j] * size,
                        np.where(scaled, self._half[j] * size, size))  # fmt: skip
