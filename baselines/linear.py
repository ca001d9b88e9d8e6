r"""Linear tools every design shares: the scaled plant, LQR and Kalman gains, the servo's feedforward, sampled loops.

The raw linearization of the vehicle spans 1e-7 to 1e4; every design here works in scaled
coordinates ``x = Tx x_s``, ``u = Tu u_s``, ``y = Ty y_s`` (state scales and action
half-ranges of the env), in which one unit is a typical deviation of each quantity.

Model-inversion feedforward (:func:`feedforward_gains`): for ``x' = A x + B u``, ``y = C x``
with as many inputs as outputs, the state and input that hold ``y = r`` exactly are

.. math::

    x^* = \sum_{i=0}^{N} \Pi_i r^{(i)}, \qquad u^* = \sum_{i=0}^{N} \Gamma_i r^{(i)},

    A \Pi_0 + B \Gamma_0 = 0,\ C \Pi_0 = I; \qquad
    A \Pi_i + B \Gamma_i = \Pi_{i-1},\ C \Pi_i = 0 \quad (i \ge 1),

so that ``x*' - A x* - B u* = Pi_N r^(N+1)``: exact when ``r^(N+1) = 0``. Each step solves one
linear system with the Rosenbrock matrix ``[[A, B], [C, 0]]``, which is invertible iff the plant
has no transmission zero at ``s = 0``. :class:`ReferenceFeedforward` evaluates ``x*``, ``u*`` from the
reference derivatives the env observes (``ref_*``, ``ref_rate_*``, ``ref_acc_*``), and
:func:`conditional_integration` is the anti-windup every servo here uses.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import eig, expm, solve_continuous_are, solve_discrete_are

from baselines.policy import ObservationReader, rows_matvec

__all__ = [
    "REFERENCE_ENTRIES",
    "ReferenceFeedforward",
    "ScaledPlant",
    "balancing_transform",
    "conditional_integration",
    "discrete_kalman_gain",
    "feedforward_gains",
    "gain_margin_ceiling",
    "lqr_gain",
    "reference_env_kwargs",
    "sampled_servo_loop",
    "spectral_radius",
    "transmission_zeros",
    "zero_order_hold",
]


@dataclass(frozen=True, eq=False)
class ScaledPlant:
    """Scaled linearization ``x_s' = A x_s + B u_s``, ``y_s = C x_s`` and its scalings."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    Tx: np.ndarray
    Tu: np.ndarray
    Ty: np.ndarray

    @classmethod
    def from_env(cls, env: Any) -> ScaledPlant:
        """Scale the env's own linearization by its state scales and action half-ranges."""
        base = env.unwrapped
        lm = base.linear_model
        tx = np.diag(base.vehicle.state_scales)
        tu = np.diag(base.action_half_range)
        out = list(base.vehicle.output_states)
        ty = tx[np.ix_(out, out)]
        a = np.linalg.solve(tx, lm.A @ tx)
        b = np.linalg.solve(tx, lm.B @ tu)
        c = np.linalg.solve(ty, lm.C @ tx)
        return cls(a, b, c, tx, tu, ty)

    @property
    def scaling(self) -> dict[str, np.ndarray]:
        """``Tx``, ``Tu``, ``Ty`` as a dict (physical = T @ scaled)."""
        return {"Tx": self.Tx, "Tu": self.Tu, "Ty": self.Ty}


def lqr_gain(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Continuous LQR gain ``K`` (``u = -K x``) from the Riccati equation."""
    p = solve_continuous_are(a, b, q, r)
    return np.linalg.solve(r, b.T @ p)


def transmission_zeros(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Finite transmission zeros of a square ``(A, B, C)``: the finite eigenvalues of the Rosenbrock pencil, rad/s."""
    n, m = b.shape
    p = c.shape[0]
    pencil_a = np.block([[a, b], [c, np.zeros((p, m))]])
    pencil_b = np.block([[np.eye(n), np.zeros((n, m))], [np.zeros((p, n + m))]])
    zeros = eig(pencil_a, pencil_b, right=False)
    return zeros[np.isfinite(zeros)]


def feedforward_gains(a: np.ndarray, b: np.ndarray, c: np.ndarray, order: int) -> tuple[np.ndarray, np.ndarray]:
    """``Pi_i``, ``Gamma_i`` of the model-inversion feedforward up to the ``order``-th reference derivative.

    Parameters
    ----------
    a, b, c : ndarray, shapes (n, n), (n, m), (m, n)
        A square plant (as many outputs as inputs).
    order : int
        Highest derivative of the reference fed forward (0: the reference only).

    Returns
    -------
    pi : ndarray, shape (order + 1, n, m)
        ``x* = sum_i pi[i] r^(i)``.
    gamma : ndarray, shape (order + 1, m, m)
        ``u* = sum_i gamma[i] r^(i)``.

    Raises
    ------
    ValueError
        If ``order`` is not an integer >= 0, the plant is not square, or it has a transmission
        zero at ``s = 0`` (the Rosenbrock matrix is singular: no input holds a constant output).
    """
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 0:
        raise ValueError(f"order={order!r} is not allowed; allowed: an integer >= 0")
    n, m = b.shape
    if c.shape != (m, n):
        raise ValueError(f"c has shape {c.shape}; a square plant with b of shape {b.shape} needs c of shape {(m, n)}")
    rosenbrock = np.block([[a, b], [c, np.zeros((m, m))]])
    if np.linalg.cond(rosenbrock) > 1e12:
        raise ValueError(
            f"the plant has a transmission zero at s = 0 (zeros {np.sort_complex(transmission_zeros(a, b, c))}): "
            "no constant input holds a constant output"
        )
    pi, gamma = np.zeros((order + 1, n, m)), np.zeros((order + 1, m, m))
    rhs = np.vstack([np.zeros((n, m)), np.eye(m)])
    for i in range(order + 1):
        solution = np.linalg.solve(rosenbrock, rhs)
        pi[i], gamma[i] = solution[:n], solution[n:]
        rhs = np.vstack([pi[i], np.zeros((m, m))])
    return pi, gamma


def zero_order_hold(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``(Phi, Gamma)`` of ``x' = A x + B u`` with ``u`` held over ``dt`` seconds: ``x+ = Phi x + Gamma u``."""
    n, m = b.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = a, b
    exp = expm(block * dt)
    return exp[:n, :n], exp[:n, n:]


def sampled_servo_loop(
    plant: ScaledPlant,
    kx: np.ndarray,
    ki: np.ndarray,
    dt: float,
    sensor_gain: np.ndarray | None = None,
    input_gain: np.ndarray | None = None,
) -> np.ndarray:
    """Transition matrix of a state feedback with integral action as the policies run it at ``dt``.

    Plant held by a zero-order hold with its input scaled by ``input_gain`` (actuator
    effectiveness, shape (m,)); measurement ``F x`` with ``F = diag(sensor_gain)`` (shape (n,));
    ``u_k = -Kx F x_k - Ki xi_k`` and the rectangle rule ``xi_{k+1} = xi_k + dt C F x_k`` on
    the measured error. State ``[x, xi]``. The reference and the feedforward are inputs of this
    loop, so they do not change it.
    """
    n, m = plant.B.shape
    f = np.eye(n) if sensor_gain is None else np.diag(np.asarray(sensor_gain, dtype=float))
    g = np.eye(m) if input_gain is None else np.diag(np.asarray(input_gain, dtype=float))
    phi, gam = zero_order_hold(plant.A, plant.B @ g, dt)
    p = plant.C.shape[0]
    return np.block([[phi - gam @ kx @ f, -gam @ ki], [dt * plant.C @ f, np.eye(p)]])


def spectral_radius(matrix: np.ndarray) -> float:
    """Largest eigenvalue modulus of a square matrix (below 1: the sampled loop is stable)."""
    return float(np.max(np.abs(np.linalg.eigvals(matrix))))


def discrete_kalman_gain(phi: np.ndarray, h: np.ndarray, q: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Steady-state Kalman filter of ``x+ = Phi x + w``, ``y = H x + v`` (``E ww' = Q``, ``E vv' = R``).

    Returns
    -------
    gain : ndarray, shape (n, p)
        The measurement-update gain ``M = P H' (H P H' + R)^-1``: ``x_post = x_prior + M (y - H x_prior)``.
    prior_covariance : ndarray, shape (n, n)
        ``P``, the stabilizing solution of the filter's discrete Riccati equation.
    """
    p = solve_discrete_are(phi.T, h.T, q, r)
    return np.linalg.solve(h @ p @ h.T + r, h @ p).T, p


def balancing_transform(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Balancing similarity ``T`` (``x = T z``) of a stable ``(a, b, c)``.

    Conditions LMIs and Riccati equations whose matrices span many decades: a similarity
    changes neither the norm nor the feasibility of a bounded-real LMI with a full (or
    conformally block-diagonal) ``P``.
    """
    from scipy.linalg import cholesky, solve_continuous_lyapunov, svd

    wc = solve_continuous_lyapunov(a, -b @ b.T)
    wo = solve_continuous_lyapunov(a.T, -c.T @ c)
    lc = cholesky(0.5 * (wc + wc.T), lower=True)
    lo = cholesky(0.5 * (wo + wo.T), lower=True)
    _, sv, vt = svd(lo.T @ lc)
    return lc @ vt.T @ np.diag(sv**-0.5)


def gain_margin_ceiling(plant: ScaledPlant) -> tuple[float, float, float]:
    """``(p, z, (z/p)^2)``: the RHP pole, the real RHP transmission zero of ``(A, B, C)`` and the ceiling they set.

    For one real RHP pole ``p`` and one real RHP zero ``z > p``, no LTI controller keeps the
    loop stable for every scalar gain in ``[1, k]`` with ``k > (z/p)^2`` (the two interpolation
    points of Nevanlinna-Pick: Khargonekar & Tannenbaum 1985): it bounds the range of a common
    sensor gain ``f_h = f_V``; above 2 it does not rule out ``f in [0.5, 1]``.
    """
    zeros = transmission_zeros(plant.A, plant.B, plant.C)
    rhp_zero = float(np.max(zeros.real[(zeros.real > 0) & (np.abs(zeros.imag) < 1e-9)]))
    rhp_pole = float(np.max(np.linalg.eigvals(plant.A).real))
    return rhp_pole, rhp_zero, (rhp_zero / rhp_pole) ** 2


#: Observation entries of the reference and its derivatives, by order: the env's ``ref_*``, ``ref_rate_*``
#: (``reference_rate=True``) and ``ref_acc_*`` (``reference_acceleration=True``).
REFERENCE_ENTRIES = (("ref_h", "ref_V"), ("ref_rate_h", "ref_rate_V"), ("ref_acc_h", "ref_acc_V"))
_ORDER_KWARGS = ({}, {"reference_rate": True}, {"reference_acceleration": True})


def _check_order(order: int) -> None:
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or not 0 <= order < len(REFERENCE_ENTRIES):
        raise ValueError(f"order={order!r} is not allowed; allowed: 0 (r), 1 (r, r_dot) or 2 (r, r_dot, r_ddot)")


def reference_env_kwargs(order: int) -> dict[str, bool]:
    """The env kwargs that put the reference derivatives up to ``order`` into the observation."""
    _check_order(order)
    out: dict[str, bool] = {}
    for kwargs in _ORDER_KWARGS[: order + 1]:
        out.update(kwargs)
    return out


class ReferenceFeedforward:
    """``x*``, ``u*`` of the reference read from the observation (module docstring), batched over rows.

    With ``order=2`` the acceleration enters through a first-order lag of ``acceleration_lag_s``
    whose state the policy keeps per row (:meth:`terms`): the prefilter's ``r_ddot`` jumps at
    every command step, and its exact inverse asks for a step of alpha and theta and a jump of
    the elevator; the lag phases the term in and leaves the feedforward exact once the jump is past.

    Parameters
    ----------
    env : gymnasium.Env
        The env the policy flies; its observation must carry the derivatives up to ``order``
        (:func:`reference_env_kwargs`).
    plant : ScaledPlant
        The design model: ``x*`` and ``u*`` are in its scaled coordinates.
    order : {0, 1, 2}
        Highest reference derivative fed forward.
    acceleration_lag_s : float, s
        Time constant of the lag on ``r_ddot`` (order 2), >= 0 (0: none).

    Raises
    ------
    ValueError
        If ``order`` is not 0, 1 or 2, the lag is negative, or the observation lacks an entry the order needs.
    """

    def __init__(self, env: Any, plant: ScaledPlant, order: int, acceleration_lag_s: float = 0.0) -> None:
        _check_order(order)
        if not (np.isfinite(acceleration_lag_s) and acceleration_lag_s >= 0):
            raise ValueError(f"acceleration_lag_s={acceleration_lag_s!r} is not allowed; allowed: a finite number >= 0")
        self.order = order
        self.reader = ObservationReader(env)
        names = REFERENCE_ENTRIES[: order + 1]
        missing = [name for pair in names for name in pair if not self.reader.has(name)]
        if missing:
            raise ValueError(
                f"a feedforward of order {order} reads {missing}, which the observation lacks: make the env with "
                f"{reference_env_kwargs(order)}"
            )
        self.pi, self.gamma = feedforward_gains(plant.A, plant.B, plant.C, order)
        # x* and u* as one product each: [Pi_0 Pi_1 ...] on [r, r_dot, ...]
        self._pi, self._gamma = np.hstack(self.pi), np.hstack(self.gamma)
        self._names = tuple(name for pair in names for name in pair)
        p = plant.C.shape[0]
        self._ty_inv = np.tile(1.0 / np.diag(plant.Ty), order + 1)
        self._p = p
        dt = env.unwrapped.control_dt
        self._decay = float(np.exp(-dt / acceleration_lag_s)) if acceleration_lag_s > 0 else 0.0

    def derivatives(self, observation: np.ndarray) -> list[np.ndarray]:
        """Scaled ``r, r_dot, ...`` up to the order as observed, each ``(N, p)`` (output scale per s^i)."""
        stacked = self.reader.read(observation, self._names) * self._ty_inv
        return [stacked[:, i * self._p : (i + 1) * self._p] for i in range(self.order + 1)]

    def terms(self, observation: np.ndarray, lagged: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
        """The derivatives fed forward this step and the new state of the lag (``lagged``, ``(N, p)``, 0 at a start)."""
        derivs = self.derivatives(observation)
        if self.order < 2:
            return derivs, lagged
        lagged = self._decay * lagged + (1.0 - self._decay) * derivs[2]
        return [*derivs[:2], lagged], lagged

    def evaluate(self, derivs: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """``(x*, u*)`` of given scaled reference derivatives, shapes ``(N, n)`` and ``(N, m)``."""
        stacked = np.concatenate(derivs, axis=1)
        return rows_matvec(self._pi, stacked), rows_matvec(self._gamma, stacked)


def conditional_integration(
    integral: np.ndarray, increment: np.ndarray, command: np.ndarray, integral_gain: np.ndarray
) -> np.ndarray:
    """The integral after one step, each channel frozen in a row while it would deepen a saturation.

    Parameters
    ----------
    integral : ndarray, shape (N, p)
        Every row's integral.
    increment : ndarray, shape (N, p)
        Its increment this step (``dt`` times the error).
    command : ndarray, shape (N, m)
        The unclipped command in normalized units (saturated where ``|v| > 1``).
    integral_gain : ndarray, shape (m, p) or (N, m, p)
        ``d command / d integral`` (``-Ki`` for ``u = ... - Ki xi``; one per row for a scheduled gain).

    Returns
    -------
    ndarray, shape (N, p)
        Channel ``j`` of a row is integrated unless, for some input ``k`` saturated in that row,
        ``integral_gain[k, j] * increment[j]`` has the sign of ``command[k]``.
    """
    push = np.asarray(integral_gain) * increment[:, None, :]  # (N, m, p): each channel's push on each input
    high, low = (command > 1.0)[:, :, None], (command < -1.0)[:, :, None]
    freeze = ((high & (push > 0)) | (low & (push < 0))).any(axis=1)
    return integral + np.where(freeze, 0.0, increment)
