r"""LQG servo on the measured h and V only: a steady-state Kalman filter with disturbance states, the servo's law.

The outputs track (seed 000's problem) measures ``y_F = F C x`` (h and V through sensor gains
``F``, eq. (10)) and nothing else. The estimator is a discrete steady-state Kalman filter at the
control period on the scaled linearization augmented with two first-order Gauss-Markov
disturbance states ``d`` on ``h_dot`` and ``V_dot``,

.. math::

    \begin{bmatrix} x \\ d \end{bmatrix}' = \begin{bmatrix} A & E \\ 0 & -I/\tau \end{bmatrix}
    \begin{bmatrix} x \\ d \end{bmatrix} + \begin{bmatrix} B \\ 0 \end{bmatrix} u + w, \qquad
    y_F = F_d C x + v,

held by a zero-order hold (the env holds the action over the step). ``d`` stands for seed 000's
``omega(t)`` (eq. (6); its h_dot and V_dot entries, 2 sin t ft/s and 3 cos t ft/s^2, give the
states' standard deviations) and for every other slow mismatch: without it the filter attributes
the disturbance to the states and the loop departs within seconds once ``omega(t)`` blows.
``F_d`` is the sensor gain the filter assumes: ``I`` (fault-unaware) or seed 000's design point
``0.5 I`` (the knowledge ``observer_ftc`` is given).

The law is the servo's (:mod:`baselines.servo`): ``u = u* - Kx (x_hat - x*) - Ki xi`` with
``lqr_integral``'s gains, the first-order feedforward ``x*, u*`` of the reference and its rate,
and ``xi`` the integral of ``F_d^-1 y_F - r`` (the output as the filter's sensor model reads it),
with conditional integration.

What was chosen on what: the filter's weights (:data:`MEASUREMENT_NOISE`, :data:`STATE_NOISE`)
on the sensor ids' validation set (seeds 1000-1002), flying each design on the case it is built
for (``F_d = I`` on ``validation_nominal``, ``F_d = 0.5 I`` on ``validation_sensor_gain``, seed
000's fault and disturbance at other sizes), over 1, 3, 10, 30 ft on h and 0.3, 1, 3 deg/s on
alpha and theta (q_dot's 5 deg/s^2 is not from that scan) with 1000 ft/s on V (the V weight of
the widest band of sensor gain the sampled loop survives, :func:`sampled_lqg_loop`, in a scan
of 1 to 3000 ft/s): the lowest scores, which are also the widest band. The filter that keeps
that band trusts h and hardly weighs V.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from baselines.linear import (
    ReferenceFeedforward,
    ScaledPlant,
    conditional_integration,
    discrete_kalman_gain,
    zero_order_hold,
)
from baselines.lqr import integral_lqr_gains
from baselines.policy import ClassicalPolicy, ObservationReader, rows_matvec

__all__ = [
    "DISTURBANCE_AMPLITUDES",
    "FilterBank",
    "MMAE_GRID",
    "MMAE_INITIAL",
    "LQGServoDesign",
    "LQGServoPolicy",
    "MultipleModelLQGPolicy",
    "design_lqg_servo",
    "sampled_lqg_loop",
]

#: Amplitudes of seed 000's omega(t) on h_dot (ft/s) and V_dot (ft/s^2), Section 4: the size of the disturbance
#: states' random walk per unit of its 1 rad/s frequency.
DISTURBANCE_AMPLITUDES = (2.0, 3.0)
#: Correlation time of the disturbance states, s (seed 000's omega(t) has a period of 2 pi s).
CORRELATION_TIME_S = 1.0
#: Standard deviations of the measurement noise the filter assumes on h (ft) and V (ft/s).
MEASUREMENT_NOISE = (1.0, 1000.0)
#: Sensor gains of the bank's members (:class:`MultipleModelLQGPolicy`): each member's loop is stable for f_h / F
#: in [0.86, 1.54] (:func:`sampled_lqg_loop`), so with a ratio of 1.43 between neighbours every f in [0.5, 1]
#: lies inside some member's band with 10 % to spare.
MMAE_GRID = (0.5, 0.7, 1.0)
#: The member flown at the start: the middle one, whose band is nearest to both ends of [0.5, 1].
MMAE_INITIAL = 1
#: White process noise the filter assumes on alpha_dot, theta_dot (deg/s) and q_dot (deg/s^2), per sqrt(Hz).
STATE_NOISE = (3.0, 3.0, 5.0)


@dataclass(frozen=True, eq=False)
class LQGServoDesign:
    """The filter and the law, in the plant's scaled coordinates (``x_e = [x, d]``).

    Attributes
    ----------
    plant : ScaledPlant
    f_design : ndarray, shape (p,)
        Sensor gains the filter assumes (``F_d`` diagonal).
    kx, ki : ndarray, shapes (m, n) and (m, p)
        Feedback gains on the state estimate and on the integral (``lqr_integral``'s).
    phi, gamma : ndarray, shapes (n + p, n + p) and (n + p, m)
        The augmented model sampled at ``dt`` with a zero-order hold.
    h : ndarray, shape (p, n + p)
        Its measurement matrix ``[F_d C, 0]``.
    gain : ndarray, shape (n + p, p)
        Steady-state Kalman measurement-update gain.
    dt : float, s
    """

    plant: ScaledPlant
    f_design: np.ndarray
    kx: np.ndarray
    ki: np.ndarray
    phi: np.ndarray
    gamma: np.ndarray
    h: np.ndarray
    gain: np.ndarray
    dt: float


def design_lqg_servo(
    env: Any,
    f_design: tuple[float, float] = (1.0, 1.0),
    disturbance_amplitudes: tuple[float, float] = DISTURBANCE_AMPLITUDES,
    correlation_time_s: float = CORRELATION_TIME_S,
    measurement_noise: tuple[float, float] = MEASUREMENT_NOISE,
    state_noise: tuple[float, float, float] = STATE_NOISE,
) -> LQGServoDesign:
    """The LQG servo for ``env``'s vehicle (module docstring).

    Parameters
    ----------
    env : gymnasium.Env
        Its linearization, scalings and control period define the design.
    f_design : (float, float)
        Sensor gains on h and V the filter assumes, each in (0, 2].
    disturbance_amplitudes : (float, float)
        Standard deviations of the h_dot (ft/s) and V_dot (ft/s^2) disturbance states.
    correlation_time_s : float, s
        Their correlation time: first-order Gauss-Markov processes ``d' = -d / tau + w``. A pure
        random walk would make a pitch offset and a constant (h_dot, V_dot) disturbance the same
        output (unobservable at s = 0 from h and V), and the filter would keep a mode on the
        unit circle.
    measurement_noise : (float, float)
        Standard deviations of the h (ft) and V (ft/s) measurement noise the filter assumes, > 0.
    state_noise : (float, float, float)
        White process noise on alpha_dot (deg/s), theta_dot (deg/s) and q_dot (deg/s^2), per sqrt(Hz), >= 0.

    Raises
    ------
    ValueError
        For a gain, amplitude, time or noise level outside its range.
    """
    _check_positive("f_design", f_design, upper=2.0)
    _check_positive("disturbance_amplitudes", disturbance_amplitudes)
    _check_positive("measurement_noise", measurement_noise)
    if not (np.isfinite(correlation_time_s) and correlation_time_s > 0):
        raise ValueError(f"correlation_time_s={correlation_time_s!r} is not allowed; allowed: a finite number > 0")
    noise = np.asarray(state_noise, dtype=float)
    if noise.shape != (3,) or not np.all(np.isfinite(noise)) or np.any(noise < 0):
        raise ValueError(f"state_noise={state_noise!r} is not allowed; allowed: three finite numbers >= 0")
    base = env.unwrapped
    plant = ScaledPlant.from_env(env)
    kx, ki = integral_lqr_gains(plant)
    dt = base.control_dt
    n, m = plant.B.shape
    outputs = list(base.vehicle.output_states)
    p = len(outputs)
    entry = np.zeros((n, p))
    entry[outputs, np.arange(p)] = 1.0  # d enters h_dot and V_dot, in scaled output units per s
    a_e = np.block([[plant.A, entry], [np.zeros((p, n)), -np.eye(p) / correlation_time_s]])
    b_e = np.vstack([plant.B, np.zeros((p, m))])
    phi, gamma = zero_order_hold(a_e, b_e, dt)
    f_d = np.asarray(f_design, dtype=float)
    h = np.hstack([f_d[:, None] * plant.C, np.zeros((p, p))])
    ty = np.diag(plant.Ty)
    angles = [base.vehicle.state_names.index(name) for name in ("alpha", "theta", "q")]
    white = np.zeros(n)
    white[angles] = np.radians(noise) / np.diag(plant.Tx)[angles]
    walk = 2.0 * (np.asarray(disturbance_amplitudes) / ty) ** 2 / correlation_time_s  # stationary std = amplitude
    q = np.diag(np.concatenate([white**2, walk]) * dt)
    r = np.diag((np.asarray(measurement_noise, dtype=float) / ty) ** 2)
    gain, _ = discrete_kalman_gain(phi, h, q, r)
    return LQGServoDesign(plant, f_d, kx, ki, phi, gamma, h, gain, dt)


def _check_positive(name: str, values: tuple[float, float], upper: float = np.inf) -> None:
    v = np.asarray(values, dtype=float)
    if v.shape != (2,) or not np.all(np.isfinite(v)) or np.any(v <= 0) or np.any(v > upper):
        raise ValueError(f"{name}={values!r} is not allowed; allowed: two finite numbers in (0, {upper:g}]")


def sampled_lqg_loop(design: LQGServoDesign, f: np.ndarray) -> np.ndarray:
    """Transition matrix of the LQG servo as it flies, for true sensor gains ``f`` on h and V (shape (p,)).

    Plant: the scaled linearization held by a zero-order hold; controller: the filter's
    measurement update, the law and the time update, with the rectangle-rule integral of
    ``F_d^-1 y``. State ``[x, x_hat_prior, xi]``; the reference and the feedforward are inputs.
    """
    plant = design.plant
    n, m = plant.B.shape
    p = plant.C.shape[0]
    ne = n + p
    phi_p, gam_p = zero_order_hold(plant.A, plant.B, design.dt)
    measure = np.asarray(f, dtype=float)[:, None] * plant.C  # y = f C x
    post_x = np.eye(ne) - design.gain @ design.h  # x_post = post_x x_prior + M y
    k_e = np.hstack([design.kx, np.zeros((m, p))])
    u_prior, u_y, u_xi = -k_e @ post_x, -k_e @ design.gain @ measure, -design.ki
    rows_x = np.hstack([phi_p + gam_p @ u_y, gam_p @ u_prior, gam_p @ u_xi])
    rows_e = np.hstack(
        [design.phi @ design.gain @ measure + design.gamma @ u_y, design.phi @ post_x + design.gamma @ u_prior,
         design.gamma @ u_xi]
    )  # fmt: skip
    rows_i = np.hstack([design.dt * measure / design.f_design[:, None], np.zeros((p, ne)), np.eye(p)])
    return np.vstack([rows_x, rows_e, rows_i])


class LQGServoPolicy(ClassicalPolicy):
    """The LQG servo as a policy on the outputs track (module docstring).

    Needs ``observation="outputs"`` and ``reference_rate=True``.

    Parameters
    ----------
    env : gymnasium.Env
    design : LQGServoDesign
        From :func:`design_lqg_servo` on the same vehicle.
    name : str
        Leaderboard name.
    """

    required_env_kwargs = {"observation": "outputs", "reference_rate": True}

    def __init__(self, env: Any, design: LQGServoDesign, name: str = "lqg_servo") -> None:
        super().__init__()
        base = env.unwrapped
        if base.observation_mode != "outputs":
            raise ValueError(f"LQGServoPolicy needs observation='outputs', got observation={base.observation_mode!r}")
        self.name = name
        self.design = design
        self.reader = ObservationReader(env)
        self.outputs = tuple(base.vehicle.state_names[i] for i in base.vehicle.output_states)
        self.feedforward = ReferenceFeedforward(env, design.plant, order=1)
        self._ty_inv = 1.0 / np.diag(design.plant.Ty)
        self._n = design.plant.A.shape[0]

    def _initial_state(self, n: int) -> dict[str, np.ndarray]:
        return {"estimate": np.zeros((n, self.design.phi.shape[0])), "integral": np.zeros((n, len(self.outputs)))}

    def _act(self, observation: np.ndarray, state: dict[str, np.ndarray]) -> np.ndarray:
        d = self.design
        y = self.reader.measured(observation, self.outputs) * self._ty_inv
        prior = state["estimate"]
        post = prior + rows_matvec(d.gain, y - rows_matvec(d.h, prior))
        command, state["integral"] = self.law(observation, y, post[:, : self._n], state["integral"], d.kx, d.ki,
                                              d.f_design)  # fmt: skip
        u = np.clip(command, -1.0, 1.0)
        state["estimate"] = rows_matvec(d.phi, post) + rows_matvec(d.gamma, u)
        return u

    def law(
        self,
        observation: np.ndarray,
        y: np.ndarray,
        x_hat: np.ndarray,
        integral: np.ndarray,
        kx: np.ndarray,
        ki: np.ndarray,
        f_design: np.ndarray,
        hold: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """One step of the servo's law for every row: the unclipped command and the integral after the step.

        ``u = u* - Kx (x_hat - x*) - Ki xi``, ``xi`` integrating ``y / F_d - r`` under conditional
        integration. ``kx``, ``ki`` and ``f_design`` are one for all rows or one per row (a bank
        flying different members); ``hold = (rows, command)`` first re-sets those rows' integral
        (per-row ``ki``) so that their command is the given one: a bumpless switch of member.
        """
        derivs = self.feedforward.derivatives(observation)
        x_star, u_star = self.feedforward.evaluate(derivs)
        proportional = u_star - rows_matvec(kx, x_hat - x_star)
        if hold is not None and np.any(hold[0]):
            rows, held = hold
            integral = integral.copy()
            integral[rows] = np.linalg.solve(ki[rows], (proportional[rows] - held[rows])[..., None])[..., 0]
        command = proportional - rows_matvec(ki, integral)
        increment = self.design.dt * (y / f_design - derivs[0])
        return command, conditional_integration(integral, increment, command, -ki)


class FilterBank:
    """The steady-state Kalman filters of several LQG designs on one plant, run side by side on the same y and u.

    The designs differ in their sensor model and gain (``h``, ``gain``); they share the sampled
    augmented model (``phi``, ``gamma``), which does not depend on the sensor gain.

    Parameters
    ----------
    designs : list of LQGServoDesign
        From :func:`design_lqg_servo` (or a design derived from one) on the same vehicle.
    """

    def __init__(self, designs: list[LQGServoDesign]) -> None:
        if not designs:
            raise ValueError("designs must hold at least one LQGServoDesign, got none")
        self.designs = designs
        self.h = np.array([d.h for d in designs])  # (J, p, ne)
        self.gain = np.array([d.gain for d in designs])  # (J, ne, p)
        self.phi, self.gamma = designs[0].phi, designs[0].gamma

    def initial(self, n: int) -> np.ndarray:
        """Every member's estimate at trim, shape ``(n, J, ne)``."""
        return np.zeros((n, len(self.designs), self.phi.shape[0]))

    def update(self, prior: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Measurement update of every member: innovations ``(N, J, p)`` and posteriors ``(N, J, ne)``."""
        innovation = y[:, None, :] - np.einsum("jpk,njk->njp", self.h, prior)
        return innovation, prior + np.einsum("jkp,njp->njk", self.gain, innovation)

    def predict(self, post: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Time update of every member over one control period with the applied input ``u`` ``(N, m)``."""
        return np.einsum("kl,njl->njk", self.phi, post) + rows_matvec(self.gamma, u)[:, None, :]


class MultipleModelLQGPolicy(ClassicalPolicy):
    """A bank of LQG servos over a grid of sensor gains ``F``, one flown at a time, chosen by innovation likelihood.

    Every member's filter runs on the measurement and the applied input; each step the
    log-posterior of member ``j`` gains its innovation's Gaussian log-likelihood
    ``-1/2 nu' S^-1 nu`` with one covariance for every member, ``S = diag(likelihood_noise)^2``
    (the ``log det S`` term is then the same for all and drops out), is normalized and floored
    at ``log(floor)`` (no member dies, so a fault that changes is followed). The flown member
    changes only when another's posterior exceeds it by the factor ``hysteresis``. The law is
    the flown member's (:class:`LQGServoPolicy`); the integral is shared and integrates
    ``y / F_s - r`` with ``F_s`` the flown member's gain.

    Parameters
    ----------
    env : gymnasium.Env
    designs : list of LQGServoDesign
        The members (same plant and gains, filters at different ``F``).
    initial : int
        Index of the member flown at the start (the prior is uniform).
    likelihood_noise : (float, float), ft and ft/s
        Standard deviations of the h and V innovations in the likelihood (``S``, shared).
    floor : float
        Smallest posterior probability of a member, in (0, 1 / len(designs)).
    hysteresis : float
        Posterior ratio that switches the flown member, >= 1.
    name : str
        Leaderboard name.
    """

    required_env_kwargs = {"observation": "outputs", "reference_rate": True}

    def __init__(
        self,
        env: Any,
        designs: list[LQGServoDesign],
        initial: int,
        likelihood_noise: tuple[float, float] = (10.0, 3.0),
        floor: float = 1e-3,
        hysteresis: float = 10.0,
        name: str = "lqg_mmae",
    ) -> None:
        super().__init__()
        if not 0 < floor < 1.0 / len(designs):
            raise ValueError(f"floor={floor!r} is not allowed; allowed: in (0, {1.0 / len(designs):g})")
        if not hysteresis >= 1.0:
            raise ValueError(f"hysteresis={hysteresis!r} is not allowed; allowed: a ratio >= 1")
        if not 0 <= initial < len(designs):
            raise ValueError(f"initial={initial!r} is not allowed; allowed: an index in [0, {len(designs)})")
        self.name = name
        self.designs = designs
        self.members = [LQGServoPolicy(env, d, name=f"{name}[{i}]") for i, d in enumerate(designs)]
        self.initial = initial
        self._log_floor, self._log_hysteresis = np.log(floor), np.log(hysteresis)
        self.bank = FilterBank(designs)
        _check_positive("likelihood_noise", likelihood_noise)
        self._s_inv = np.diag((np.diag(designs[0].plant.Ty) / np.asarray(likelihood_noise, dtype=float)) ** 2)
        self._f = np.array([d.f_design for d in designs])  # (J, p)

    def _initial_state(self, n: int) -> dict[str, np.ndarray]:
        j, p = self._f.shape
        return {
            "estimates": self.bank.initial(n),
            "log_posterior": np.full((n, j), -np.log(j)),
            "flown": np.full(n, self.initial, dtype=int),
            "integral": np.zeros((n, p)),
        }

    def _act(self, observation: np.ndarray, state: dict[str, np.ndarray]) -> np.ndarray:
        ref = self.members[0]
        d0 = self.designs[0]
        y = ref.reader.measured(observation, ref.outputs) * ref._ty_inv
        innovation, post = self.bank.update(state["estimates"], y)
        state["log_posterior"] = self._update_posterior(state["log_posterior"], innovation)
        state["flown"] = self._switch(state["flown"], state["log_posterior"])
        flown = state["flown"]
        x_hat = post[np.arange(len(y)), flown, : ref._n]
        command, state["integral"] = ref.law(observation, y, x_hat, state["integral"], d0.kx, d0.ki, self._f[flown])
        u = np.clip(command, -1.0, 1.0)
        state["estimates"] = self.bank.predict(post, u)
        return u

    def _update_posterior(self, log_posterior: np.ndarray, innovation: np.ndarray) -> np.ndarray:
        """Bayes' rule with the innovations' likelihoods, normalized, floored (a member never dies)."""
        quad = np.einsum("njp,pq,njq->nj", innovation, self._s_inv, innovation)
        updated = log_posterior - 0.5 * quad
        updated -= np.logaddexp.reduce(updated, axis=1, keepdims=True)
        updated = np.maximum(updated, self._log_floor)
        return updated - np.logaddexp.reduce(updated, axis=1, keepdims=True)

    def _switch(self, flown: np.ndarray, log_posterior: np.ndarray) -> np.ndarray:
        """The most probable member where it beats the flown one by the hysteresis ratio; else the flown one."""
        best = np.argmax(log_posterior, axis=1)
        rows = np.arange(len(flown))
        beats = log_posterior[rows, best] - log_posterior[rows, flown] > self._log_hysteresis
        return np.where(beats, best, flown)
