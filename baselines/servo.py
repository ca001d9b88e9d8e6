r"""Two-degree-of-freedom servo: model-inversion feedforward of the reference, LQR feedback, anti-windup.

``lqr_integral`` is one degree of freedom: the reference reaches it only through the integral of
the tracking error, so its slowest closed-loop modes (-0.105 +/- 0.179j, -0.167 +/- 0.163j,
-0.21 1/s) lag a reference whose prefilter is as slow (seed 001: wn = 0.1 rad/s). The servo adds
the state and input that hold the output on the reference
(:class:`baselines.linear.ReferenceFeedforward`, from the prefilter's output and its derivatives
as the env observes them),

.. math::

    x^* = \sum_i \Pi_i r^{(i)}, \qquad u^* = \sum_i \Gamma_i r^{(i)}, \qquad
    u = u^* - K_x (x - x^*) - K_i \xi,

with ``xi`` the integral of the measured tracking error under conditional integration
(:func:`baselines.linear.conditional_integration`). The feedforward is an input of the loop:
the loop itself (eigenvalues, margins, what a fault does to its stability) is the feedback's
alone (:func:`baselines.linear.sampled_servo_loop`).

Two feedbacks:

* ``lqr_integral``'s gains exactly (``lqr_servo``).
* :func:`robust_servo_gains` (``robust_servo``), a multi-model LQR over seed 001's sensor fault
  set: ``lqr_integral``'s gains do not keep the sampled loop stable for every sensor gain
  ``f in [0.4, 1]`` on the rigid channels (spectral radius 1.22 at ``f_theta = f_q = 0.4``, the
  others 1; 26 % of uniform draws unstable): its elevator law leans on the difference of large
  alpha and theta gains, which unequal sensor gains unbalance, and a feedforward excites that
  loop far more than the 1-DOF law does.

What was chosen on what (validation scenarios, seeds 1000-1002, never the leaderboard's):

* the order: 2 (``r, r_dot, r_ddot``) against 1: the lower validation score, for both gain sets;
* the lag on ``r_ddot`` (:class:`baselines.linear.ReferenceFeedforward`): the smallest of 0,
  0.1, 0.25, 0.5, 1, 2 s with which both gain sets fly every validation episode, the sensor and
  actuator sets plus :data:`HARD_ACTUATOR_VALIDATION` (added because the un-lagged second order
  departs under a deep actuator loss about zero): 1 s;
* the robust design's barrier weight :data:`ROBUST_BARRIER`: the best validation score of
  10, 1, 0.1, 0.01. The box is seed 001's and the weights are ``lqr_integral``'s: nothing else
  is tuned.
"""

from __future__ import annotations

from itertools import product
from pathlib import Path
from typing import Any

import numpy as np
from scipy.linalg import solve_discrete_lyapunov

from baselines.dead_reckoning import AnalyticRedundancy, DeadReckoner, require_h_v
from baselines.design_store import DesignStore, design_key
from baselines.linear import (
    ReferenceFeedforward,
    ScaledPlant,
    conditional_integration,
    reference_env_kwargs,
    zero_order_hold,
)
from baselines.lqr import RIGID_STATES, LQRIntegralPolicy, integral_lqr_gains
from baselines.policy import rows_matvec
from hv_envs.faults import FaultSpec, Scenario
from hv_envs.faults.scenarios import HELD_OUT_COMMAND

__all__ = [
    "ACCELERATION_LAG_S",
    "HARD_ACTUATOR_VALIDATION",
    "ROBUST_BARRIER",
    "SENSOR_FAULT_BOUNDS",
    "DeadReckoningServoPolicy",
    "LQRServoPolicy",
    "cached_robust_servo_gains",
    "robust_servo_gains",
    "sensor_box_loops",
    "ship_used",
]

#: A deeper actuator loss than ``validation_actuator_gain`` (about zero, as the held-out ``actuator_gain`` tiers):
#: the validation scenario the lag on the reference acceleration is chosen on, besides the env ids' own sets.
HARD_ACTUATOR_VALIDATION = Scenario(
    "validation_actuator_gain_hard",
    "Validation: Phi and elevator effectiveness drawn in [0.56, 0.59] (about zero), a climb or descent of "
    "800-1200 ft and 80-120 ft/s",
    "validation",
    faults=(FaultSpec("actuator", "all", "gain", bounds=(0.56, 0.59), about="zero"),),
    command=HELD_OUT_COMMAND,
)
#: Seed 001's sensor fault set, per rigid channel (the design scenario of the sensor ids).
SENSOR_FAULT_BOUNDS = (0.4, 1.0)
#: Weight of the vertices' mean cost in :func:`robust_servo_gains`.
ROBUST_BARRIER = 0.01
#: Weight of the integrals in the robust design's ``Q`` (``lqr_integral``'s).
ROBUST_INTEGRAL_WEIGHT = 1.0
#: Time constant of the lag on the reference acceleration (:class:`LQRServoPolicy`), s: the smallest of
#: 0, 0.1, 0.25, 0.5, 1, 2 s with which both gain sets fly every validation episode (module docstring).
ACCELERATION_LAG_S = 1.0


def sensor_box_loops(
    plant: ScaledPlant, dt: float, bounds: tuple[float, float] = SENSOR_FAULT_BOUNDS
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The sampled servo loop at every vertex of a sensor-gain box on the rigid channels, as ``M = A_v - G K E_v``.

    Returns ``(a, g, e)``, shapes ``(V, n + p, n + p)``, ``(n + p, m)`` and ``(V, n + p)``:
    the loop with ``u = -K E_v z`` (``z = [x, xi]``, ``E_v = diag(f_v, 1)``) is ``z+ = (a_v - g K E_v) z``
    (zero-order-hold plant, rectangle-rule integral of the measured error, as
    :func:`baselines.linear.sampled_servo_loop`). The elastic channels keep gain 1: the robust
    gains do not feed them back.
    """
    n, m = plant.B.shape
    p = plant.C.shape[0]
    phi, gam = zero_order_hold(plant.A, plant.B, dt)
    a, e = [], []
    for corner in product(bounds[::-1], repeat=RIGID_STATES):
        f = np.ones(n)
        f[:RIGID_STATES] = corner
        a.append(np.block([[phi, np.zeros((n, p))], [dt * plant.C * f, np.eye(p)]]))
        e.append(np.concatenate([f, np.ones(p)]))
    return np.array(a), np.vstack([gam, np.zeros((p, m))]), np.array(e)


#: Largest loop order solved by the Kronecker form in :func:`_batched_dlyap` (above it Bartels-Stewart is faster).
_KRONECKER_MAX_ORDER = 8


def _batched_dlyap(m: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``P_v = M_v' P_v M_v + W_v`` for a batch of loops ``(V, k, k)``."""
    v, k, _ = m.shape
    if k > _KRONECKER_MAX_ORDER:
        return np.array([solve_discrete_lyapunov(mv.T, wv) for mv, wv in zip(m, w, strict=True)])
    kron = np.einsum("vij,vkl->vikjl", m.transpose(0, 2, 1), m.transpose(0, 2, 1)).reshape(v, k * k, k * k)
    vec = np.linalg.solve(np.eye(k * k)[None] - kron, w.reshape(v, k * k, 1))
    return vec.reshape(v, k, k)


def _cost(k: np.ndarray, loops: tuple[np.ndarray, np.ndarray, np.ndarray], q: np.ndarray, dt: float):
    """Mean over the loops of ``trace P_v`` (the sampled LQR cost from a unit initial covariance) and its gradient.

    ``inf`` if a loop is not strictly stable. Gradient of ``trace P`` with ``P = M'PM + W``,
    ``L = M L M' + I``: ``2 dt K E L E - 2 G' P M L E`` (``R = I``).
    """
    a, g, e = loops
    ke = k[None] * e[:, None, :]
    m = a - np.einsum("ij,vjk->vik", g, ke)
    if np.max(np.abs(np.linalg.eigvals(m))) >= 1.0:
        return np.inf, np.zeros_like(k)
    w = dt * (q[None] + np.einsum("vji,vjk->vik", ke, ke))
    p = _batched_dlyap(m, w)
    ell = _batched_dlyap(m.transpose(0, 2, 1), np.broadcast_to(np.eye(m.shape[1]), m.shape))
    grad = 2 * dt * np.einsum("vij,vjk->vik", ke, ell) - 2 * np.einsum("ji,vjk,vkl,vlm->vim", g, p, m, ell)
    return float(np.mean(np.trace(p, axis1=1, axis2=2))), np.mean(grad * e[:, None, :], axis=0)


def _bfgs(fun: Any, z: np.ndarray, iterations: int = 400) -> np.ndarray:
    """BFGS with Armijo backtracking in which an unstable vertex (``inf``) is a rejected step: it stays stable."""
    f, g = fun(z)
    h = np.eye(z.size)
    for _ in range(iterations):
        d = -h @ g
        if g @ d >= 0:
            h, d = np.eye(z.size), -g
        step = 1.0
        while True:
            trial = z + step * d
            f_trial, g_trial = fun(trial)
            if np.isfinite(f_trial) and f_trial <= f + 1e-4 * step * (g @ d):
                break
            step *= 0.5
            if step < 1e-12:
                return z
        s, y = trial - z, g_trial - g
        z, f, g = trial, f_trial, g_trial
        if np.linalg.norm(g) < 1e-6 * max(1.0, abs(f)):
            return z
        if s @ y > 1e-12:
            rho, eye = 1.0 / (s @ y), np.eye(z.size)
            h = (eye - rho * np.outer(s, y)) @ h @ (eye - rho * np.outer(y, s)) + rho * np.outer(s, s)
    return z


def robust_servo_gains(
    plant: ScaledPlant,
    dt: float,
    bounds: tuple[float, float] = SENSOR_FAULT_BOUNDS,
    barrier: float = ROBUST_BARRIER,
    q_int: float = ROBUST_INTEGRAL_WEIGHT,
) -> tuple[np.ndarray, np.ndarray]:
    r"""Multi-model LQR: ``lqr_integral``'s weights, the sampled loop kept stable over a sensor-gain box.

    Minimizes

    .. math::

        J(K) = J_I(K) + \beta \, \frac{1}{V} \sum_v J_v(K), \qquad J_v = \operatorname{tr} P_v,\;
        P_v = M_v' P_v M_v + dt\,(Q + E_v K' K E_v),

    over the gains ``K = [Kx, Ki]`` on the rigid states and the integrals (elastic gains 0),
    ``J_I`` at ``F = I`` and ``J_v`` at the ``2^5`` vertices of ``bounds`` on the rigid channels
    (:func:`sensor_box_loops`), ``Q = diag(I_rigid, 0_elastic, I)`` and ``R = I`` as
    ``lqr_integral``. Each ``J_v`` is infinite where its loop is unstable, so the vertex terms
    are barriers: as ``beta`` falls the gains approach the best nominal cost the box admits.
    The sampled loop is affine in ``F``, but the solver found no common quadratic Lyapunov
    function of the vertices for these gains (its LMI reported infeasible; not a proof that none
    exists), so stability inside the box is a dense check, not a proof: the tests take every
    vertex and a 4^5 grid.

    Two continuations, each warm-started and kept stable by the line search: the box grows
    from ``[1, 1]`` (``lqr_integral``'s gains) to ``bounds`` in steps of 0.05 with the mean
    vertex cost alone, then ``beta`` falls from 10 to ``barrier`` by factors of about 3.

    Returns
    -------
    kx, ki : ndarray, shapes (m, n) and (m, p)
    """
    if not (0 < bounds[0] <= bounds[1] == 1.0):
        raise ValueError(f"bounds={bounds!r} is not allowed; allowed: (lo, 1.0) with 0 < lo <= 1")
    if not (np.isfinite(barrier) and barrier > 0):
        raise ValueError(f"barrier={barrier!r} is not allowed; allowed: a finite number > 0")
    n, m = plant.B.shape
    p = plant.C.shape[0]
    kx, ki = integral_lqr_gains(plant, q_int)
    free = np.r_[np.arange(RIGID_STATES), np.arange(n, n + p)]
    z = np.hstack([kx, ki])[:, free].ravel()
    q = np.diag(np.r_[np.ones(RIGID_STATES), np.zeros(n - RIGID_STATES), q_int * np.ones(p)])

    def gains(zz: np.ndarray) -> np.ndarray:
        k = np.zeros((m, n + p))
        k[:, free] = zz.reshape(m, -1)
        return k

    def objective(zz: np.ndarray, terms: list[tuple[float, Any]]) -> tuple[float, np.ndarray]:
        total, grad = 0.0, np.zeros((m, n + p))
        for weight, loops in terms:
            c, gr = _cost(gains(zz), loops, q, dt)
            total, grad = total + weight * c, grad + weight * gr
        return total, grad[:, free].ravel()

    for lo in np.round(np.arange(0.95, bounds[0] - 1e-9, -0.05), 2).tolist() + [bounds[0]]:
        box = sensor_box_loops(plant, dt, (lo, 1.0))
        z = _bfgs(lambda zz, box=box: objective(zz, [(1.0, box)]), z)
    nominal = sensor_box_loops(plant, dt, (1.0, 1.0))
    for beta in (10.0, 3.0, 1.0, 0.3, 0.1, 0.03, barrier):
        if beta < barrier:
            continue
        z = _bfgs(lambda zz, beta=beta: objective(zz, [(1.0, nominal), (beta, box)]), z)
    k = gains(z)
    return k[:, :n], k[:, n:]


#: The robust gains: shipped in ``baselines/servo_designs/``, cached, or searched (:mod:`baselines.design_store`).
_STORE = DesignStore("servo", ("kx", "ki"))


def cached_robust_servo_gains(env: Any) -> tuple[np.ndarray, np.ndarray]:
    """:func:`robust_servo_gains` for ``env``'s vehicle and control period: shipped, cached on disk, or computed.

    The search takes 15 s on the rigid vehicle and 45 s on the flexible one. The gains the
    leaderboard flies ship as ``baselines/servo_designs/<vehicle>_robust_servo.npz``, keyed by
    the code (``linear``, ``lqr``, this module), the model and the control period
    (:mod:`baselines.design_store`).
    """
    from baselines import linear, lqr

    plant = ScaledPlant.from_env(env)
    dt = float(env.unwrapped.control_dt)
    key = design_key((Path(linear.__file__), Path(lqr.__file__), Path(__file__)), plant, dt)

    def search() -> dict[str, np.ndarray]:
        kx, ki = robust_servo_gains(plant, dt)
        return {"kx": kx, "ki": ki}

    gains = _STORE.get(f"{env.unwrapped.vehicle.name}_robust_servo.npz", key, search)
    return gains["kx"], gains["ki"]


def ship_used() -> list[Path]:
    """Write the robust gains this process has used into the package; return the paths."""
    return _STORE.ship_used()


class LQRServoPolicy(LQRIntegralPolicy):
    """State feedback with integral action plus the model-inversion feedforward, conditional integration.

    Measures every state (``observation="full"``) and reads the reference derivatives up to
    ``order`` from the observation (the acceleration through the feedforward's lag,
    :class:`baselines.linear.ReferenceFeedforward`).

    Parameters
    ----------
    env : gymnasium.Env
        Full observation with the reference derivatives (:func:`baselines.linear.reference_env_kwargs`).
    order : {1, 2}
        1: ``r, r_dot``; 2: ``r, r_dot, r_ddot``.
    gains : (ndarray, ndarray) or None
        ``(Kx, Ki)`` on the scaled state and integral; ``None``: ``lqr_integral``'s.
    acceleration_lag_s : float, s
        Time constant of the lag on ``r_ddot`` (order 2), >= 0.
    name : str
        Leaderboard name.
    """

    def __init__(
        self,
        env: Any,
        order: int = 2,
        gains: tuple[np.ndarray, np.ndarray] | None = None,
        acceleration_lag_s: float = ACCELERATION_LAG_S,
        name: str = "lqr_servo",
    ) -> None:
        if isinstance(order, bool) or order not in (1, 2):
            raise ValueError(f"order={order!r} is not allowed; allowed: 1 (r, r_dot) or 2 (r, r_dot, r_ddot)")
        super().__init__(env, name=name)
        if gains is not None:
            kx, ki = (np.asarray(g, dtype=float) for g in gains)
            if kx.shape != self.kx.shape or ki.shape != self.ki.shape:
                raise ValueError(f"gains have shapes {kx.shape}, {ki.shape}; allowed: {self.kx.shape}, {self.ki.shape}")
            self.kx, self.ki = kx, ki
        self.required_env_kwargs = {"observation": "full", **reference_env_kwargs(order)}
        self.feedforward = ReferenceFeedforward(env, ScaledPlant.from_env(env), order, acceleration_lag_s)

    def _initial_state(self, n: int) -> dict[str, np.ndarray]:
        return {"integral": np.zeros((n, self._p)), "acceleration": np.zeros((n, self._p))}

    def _act(self, observation: np.ndarray, state: dict[str, np.ndarray]) -> np.ndarray:
        x = self.scaled_state(observation)
        derivs, state["acceleration"] = self.feedforward.terms(observation, state["acceleration"])
        x_star, u_star = self.feedforward.evaluate(derivs)
        command = u_star - rows_matvec(self.kx, x - x_star) - rows_matvec(self.ki, state["integral"])
        increment = self._dt * self.scaled_error(observation)
        state["integral"] = conditional_integration(state["integral"], increment, command, -self.ki)
        return np.clip(command, -1.0, 1.0)


class DeadReckoningServoPolicy(LQRServoPolicy):
    """The servo with its integrators on dead-reckoned h and V: ``lqr_dead_reckoning``'s correction, 2-DOF.

    A sensor gain ``f`` on h or V makes any servo that holds the MEASURED output on the reference
    fly the true one at ``r / f``: exact measured tracking scores 0.372 on ``seed000_sensor_gain``
    (``lqr_integral``'s 0.363 is its lag, not robustness). The integrators here take the measured
    error minus the innovation of the analytic redundancies
    (:class:`baselines.dead_reckoning.DeadReckoner`: measured minus dead-reckoned change of h and
    V), so the loop settles on the TRUE reference under an h, V gain or bias, as
    ``lqr_dead_reckoning`` does; the proportional action and the feedforward are the servo's.
    It inherits the dead reckoning's assumptions: healthy alpha, theta, q sensors (a drifting
    alpha reads as a climb) and the linear V redundancy's drift away from trim (nominal tracking
    a few times the plain servo's).

    Chosen on the sensor validation set (seeds 1000-1002, the rigid and the flexible vehicle),
    against ``lqr_integral``'s gains and against correcting the h, V states of the feedback by
    the innovation too: ``robust_servo``'s gains, integrators only (mean validation score 0.0997
    rigid, 0.0981 flexible; ``lqr_integral``'s gains 0.1008 / 0.0999; corrected states 0.136 /
    0.125 with ``lqr_integral``'s gains, a departure with the robust ones).

    Parameters
    ----------
    env : gymnasium.Env
        Full observation with the reference derivatives (:func:`baselines.linear.reference_env_kwargs`).
    name : str
        Leaderboard name.
    """

    def __init__(self, env: Any, name: str = "dead_reckoning_servo") -> None:
        super().__init__(env, gains=cached_robust_servo_gains(env), name=name)
        require_h_v(self.outputs, "DeadReckoningServoPolicy")
        self.redundancy = AnalyticRedundancy(env)

    def _initial_state(self, n: int) -> dict[str, np.ndarray]:
        return {**super()._initial_state(n), "first": np.full((n, 2), np.nan), "predicted": np.zeros((n, 2))}

    def _act(self, observation: np.ndarray, state: dict[str, np.ndarray]) -> np.ndarray:
        x = self.scaled_state(observation)
        reckoner = DeadReckoner.over(self.redundancy, self._dt, state)
        innovation = reckoner.innovation(x)
        derivs, state["acceleration"] = self.feedforward.terms(observation, state["acceleration"])
        x_star, u_star = self.feedforward.evaluate(derivs)
        command = u_star - rows_matvec(self.kx, x - x_star) - rows_matvec(self.ki, state["integral"])
        u = np.clip(command, -1.0, 1.0)
        reckoner.advance(x, u)
        increment = self._dt * (self.scaled_error(observation) - innovation)
        state["integral"] = conditional_integration(state["integral"], increment, command, -self.ki)
        return u
