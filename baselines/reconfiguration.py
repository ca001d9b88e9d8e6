r"""The servo re-designed for an actuator fault, and the batched policy that switches each row's design.

An actuator fault is accommodated through its *model* (:class:`ActuatorModel`), per input ``j``
in the action's normalized units (``u = u_trim + half_range * a``): the deviation the input
applies is ``theta0_j + theta1_j a_j`` (``theta1``: effectiveness, 0 for a stuck input;
``theta0``: a bias, the held deviation of a stuck input, or the trim a gain about zero loses),
within ``+/- limit_j`` about trim and at most ``rate_j`` per second. The design
(:func:`design_servo`) is :mod:`baselines.servo`'s two-degree-of-freedom servo on the model:

* the plant's input matrix becomes ``B diag(theta1)``, without the stuck inputs;
* an input with a rate limit becomes a state driven by its rate, ``a_j' = w_j``: the design
  weighs ``a_j`` by ``1 / limit_j^2`` and ``w_j`` by ``1 / rate_j^2``, so the pitch-unstable airframe
  is stabilized by the inputs that can move (a 0.1 deg/s elevator cannot);
* ``R = diag(1 / limit_j^2)``: a unit of effort is the range that is left;
* with one input left, only the airspeed is integrated (one input holds one integrator; with
  ``Phi`` alone the altitude is a zero at +0.01 rad/s away from an integrator);
* the feedforward (:func:`baselines.linear.feedforward_gains`) is the model inversion of that
  plant, plus the state and input that cancel the offsets ``B theta0`` (a stuck elevator's
  moment is trimmed out by ``Phi``).

``Q = diag(I_rigid, 0_elastic, q_int I)`` as ``lqr_integral``; with a healthy model the design is
``lqr_servo`` exactly. :func:`sampled_loop` is the 20 Hz closed loop as the policy flies it, for
certifying each design for the fault it is designed for.

:class:`ReconfigurableServo` flies a design per row and switches a row's design bumplessly (its
integrators are set so that the new law gives the input in force): the fault-aware oracle
(:mod:`baselines.oracle`) takes the model from the env's ground truth, the active FTC
(:mod:`baselines.active_actuator`) from its estimates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from baselines.linear import ScaledPlant, conditional_integration, feedforward_gains, lqr_gain, zero_order_hold
from baselines.lqr import RIGID_STATES
from baselines.servo import LQRServoPolicy

__all__ = ["ActuatorModel", "ReconfigurableServo", "ServoDesign", "design_servo", "sampled_loop"]

#: Resolution of the model's sizes in the designs' cache key (normalized units): a gain schedule over a grid.
GRID = 0.01
#: The design of a model whose elevator (the input with the largest pitching moment) is stuck or has a range or rate
#: limit, where the inputs left cannot follow the full servo: the reference alone fed forward (its rate and
#: acceleration ask for more pitch authority than the elevator has at a command step), the integrals' weight and
#: every input's effort weight scaled (0.1, 30: a slower tracking loop that leaves the inputs their range) and a
#: reserve of each range for the stabilizing feedback. Chosen against the full servo's design on the validation
#: scenarios (seeds 1000-1009) ``validation_actuator_limit_elevator`` and ``validation_actuator_rate_elevator`` (where
#: the full design departs), ``validation_actuator_stuck_elevator`` and ``validation_actuator_jam_elevator`` (where
#: both fly, this one as well or better, and the active FTC, which cannot tell a very slow elevator from a stuck one
#: at first, flies the rate-limited one as stuck only with it); a limited Phi keeps the full design
#: (``validation_actuator_limit_Phi``, ``validation_actuator_rate_Phi``, where it tracks better). The effort weight 30
#: against 10: the oracle's and the active FTC's one and two departures of the flexible
#: ``validation_actuator_rate_elevator`` go, at some tracking on the range-limited elevator (its validation mean
#: over the four elevator scenarios and both vehicles 0.147 against 0.256 for the oracle, 0.203 against 0.429 for
#: the FTC; a weight of 0.03 on the integrals did as well for the oracle, 0.149).
LIMITED = {"order": 0, "q_int": 0.1, "effort": 30.0, "reserve": 0.2}
#: The rate and reduced range a re-designed law commands, as a share of the model's (the env's limiter never binds).
MARGIN = 0.98


@dataclass(frozen=True)
class ActuatorModel:
    """The inputs a design assumes, per input in normalized units (module docstring).

    Attributes
    ----------
    effectiveness : tuple of float
        ``theta1``, in [0, 2]; 0: the input is stuck (not used).
    offset : tuple of float
        ``theta0``, normalized deviation applied whatever the command.
    limit : tuple of float
        Reachable deviation about trim, share of the half range, in (0, 1].
    rate : tuple of float
        Largest rate, normalized units per s, > 0 (``inf``: none).
    """

    effectiveness: tuple[float, ...] = (1.0, 1.0)
    offset: tuple[float, ...] = (0.0, 0.0)
    limit: tuple[float, ...] = (1.0, 1.0)
    rate: tuple[float, ...] = (math.inf, math.inf)

    def __post_init__(self) -> None:
        m = len(self.effectiveness)
        for name in ("effectiveness", "offset", "limit", "rate"):
            value = tuple(float(v) for v in getattr(self, name))
            if len(value) != m:
                raise ValueError(f"ActuatorModel.{name} has {len(value)} entries, effectiveness has {m}")
            object.__setattr__(self, name, value)
        checks = (
            ("effectiveness", lambda v: 0.0 <= v <= 2.0),
            ("offset", math.isfinite),
            ("limit", lambda v: 0.0 < v <= 1.0),
            ("rate", lambda v: v > 0.0),
        )
        for name, ok in checks:
            if not all(ok(v) for v in getattr(self, name)):
                raise ValueError(f"ActuatorModel.{name}={getattr(self, name)!r} is not allowed (see its docstring)")
        if not any(v > 0.0 for v in self.effectiveness):
            raise ValueError("ActuatorModel.effectiveness: every input is stuck; no design flies without an input")

    @classmethod
    def nominal(cls, m: int = 2) -> ActuatorModel:
        """The fault-free model of ``m`` inputs."""
        return cls((1.0,) * m, (0.0,) * m, (1.0,) * m, (math.inf,) * m)

    def key(self) -> tuple[float, ...]:
        """The model on the design grid (:data:`GRID`; rates to two significant digits): the cache key."""
        snap = [round(v / GRID) * GRID for v in (*self.effectiveness, *self.offset, *self.limit)]
        rates = [v if math.isinf(v) else float(f"{v:.2g}") for v in self.rate]
        return tuple(round(v, 6) for v in snap) + tuple(rates)

    def snapped(self) -> ActuatorModel:
        """The model the design of :meth:`key` is computed for."""
        m = len(self.effectiveness)
        k = self.key()
        limit = tuple(max(v, GRID) for v in k[2 * m : 3 * m])
        return ActuatorModel(k[:m], k[m : 2 * m], limit, k[3 * m :])


@dataclass(frozen=True, eq=False)
class ServoDesign:
    """One re-designed servo in uniform shapes (``n`` states, ``m`` inputs, ``p`` outputs, feedforward order ``o``).

    The law (:meth:`ReconfigurableServo._law`), with ``z = [x, a_prev]`` (the state and the last
    command), ``r_i`` the scaled reference derivatives and ``xi`` the integrals:
    ``z* = sum_i pi[i] r_i + z_offset``, ``v* = sum_i gamma[i] r_i + v_offset``,
    ``v = v* - kz (z - z*) - ki xi``; ``v`` is the command of an input without a rate limit and the
    rate of one with it.

    Attributes
    ----------
    model : ActuatorModel
    kz : ndarray, shape (m, n + m)
    ki : ndarray, shape (m, p)
    pi : ndarray, shape (o + 1, n + m, p)
    gamma : ndarray, shape (o + 1, m, p)
    z_offset : ndarray, shape (n + m,)
    v_offset : ndarray, shape (m,)
    used, rated : ndarray of bool, shape (m,)
        Inputs the design moves; those of them moved through their rate.
    integrated : ndarray of bool, shape (p,)
    reserve : float
        Share of each input's range kept for the feedback of the states other than the outputs
        (the tracking part of ``v`` is clipped to the rest), in [0, 1).
    """

    model: ActuatorModel
    kz: np.ndarray
    ki: np.ndarray
    pi: np.ndarray
    gamma: np.ndarray
    z_offset: np.ndarray
    v_offset: np.ndarray
    used: np.ndarray
    rated: np.ndarray
    integrated: np.ndarray
    reserve: float = 0.0


def _augmented(plant: ScaledPlant, model: ActuatorModel, integrated: np.ndarray):
    """The design plant: states ``[x, a_rated]``, inputs ``[a_free, w_rated]``, outputs the integrated ones."""
    theta1 = np.asarray(model.effectiveness)
    used = theta1 > 0
    rated = used & np.isfinite(model.rate)
    free = used & ~rated
    b = plant.B * theta1
    n, r = plant.A.shape[0], int(rated.sum())
    a = np.block([[plant.A, b[:, rated]], [np.zeros((r, n + r))]])
    bb = np.block([[b[:, free], np.zeros((n, r))], [np.zeros((r, int(free.sum()))), np.eye(r)]])
    c = np.hstack([plant.C[integrated], np.zeros((int(integrated.sum()), r))])
    return a, bb, c, free, rated


def design_servo(plant: ScaledPlant, model: ActuatorModel, q_int: float = 1.0, order: int = 2) -> ServoDesign:
    """The servo re-designed for ``model`` (module docstring); a stuck or limited elevator gets :data:`LIMITED`.

    Parameters
    ----------
    plant : ScaledPlant
    model : ActuatorModel
    q_int : float
        Weight of the integrals in ``Q`` (``lqr_integral``'s: 1).
    order : int
        Highest reference derivative fed forward (``pi``, ``gamma`` have ``order + 1`` terms,
        the ones above :data:`LIMITED`'s order zero for a limited model).

    Raises
    ------
    ValueError
        If ``model`` has another number of inputs than the plant, or ``q_int`` is not > 0.
    """
    n, m = plant.B.shape
    p = plant.C.shape[0]
    if len(model.effectiveness) != m:
        raise ValueError(f"model has {len(model.effectiveness)} inputs, the plant {m}")
    if not (math.isfinite(q_int) and q_int > 0):
        raise ValueError(f"q_int={q_int!r} is not allowed; allowed: a finite number > 0")
    used = np.asarray(model.effectiveness) > 0
    integrated = np.ones(p, dtype=bool) if used.all() else np.arange(p) == 1  # one input: the airspeed only
    pitch = int(np.argmax(np.abs(plant.B[RIGID_STATES - 1])))  # the input with the largest pitching moment (q row)
    limited = model.effectiveness[pitch] == 0.0 or model.limit[pitch] < 1.0 or math.isfinite(model.rate[pitch])
    cautious = LIMITED if limited else {"order": order, "q_int": 1.0, "effort": 1.0, "reserve": 0.0}
    a, b, c, free, rated = _augmented(plant, model, integrated)
    k_states, k_in, q_out = a.shape[0], b.shape[1], int(integrated.sum())
    limit, rate = np.asarray(model.limit), np.asarray(model.rate)
    a_aug = np.block([[a, np.zeros((k_states, q_out))], [c, np.zeros((q_out, q_out))]])
    b_aug = np.vstack([b, np.zeros((q_out, k_in))])
    q_int = q_int * cautious["q_int"]
    weights = np.r_[(np.arange(n) < RIGID_STATES).astype(float), limit[rated] ** -2.0, q_int * np.ones(q_out)]
    r_weights = cautious["effort"] * np.r_[limit[free] ** -2.0, rate[rated] ** -2.0]
    k = lqr_gain(a_aug, b_aug, np.diag(weights), np.diag(r_weights))
    pi_a, gamma_a = feedforward_gains(a, b, c, order)
    theta0 = np.asarray(model.offset)
    rhs = np.r_[-(plant.B @ theta0), np.zeros(int(rated.sum()) + q_out)]
    offsets = np.linalg.solve(np.block([[a, b], [c, np.zeros((q_out, k_in))]]), rhs)
    # back into uniform shapes: states [x, a_prev (m)], inputs in their own order, outputs (p)
    z_rows = np.r_[np.arange(n), n + np.flatnonzero(rated)]
    v_rows = np.r_[np.flatnonzero(free), np.flatnonzero(rated)]
    kz, ki = np.zeros((m, n + m)), np.zeros((m, p))
    kz[np.ix_(v_rows, z_rows)] = k[:, :k_states]
    ki[np.ix_(v_rows, np.flatnonzero(integrated))] = k[:, k_states:]
    pi, gamma = np.zeros((order + 1, n + m, p)), np.zeros((order + 1, m, p))
    pi[np.ix_(range(order + 1), z_rows, np.flatnonzero(integrated))] = pi_a
    gamma[np.ix_(range(order + 1), v_rows, np.flatnonzero(integrated))] = gamma_a
    pi[cautious["order"] + 1 :], gamma[cautious["order"] + 1 :] = 0.0, 0.0
    z_offset, v_offset = np.zeros(n + m), np.zeros(m)
    z_offset[z_rows], v_offset[v_rows] = offsets[:k_states], offsets[k_states:]
    return ServoDesign(model, kz, ki, pi, gamma, z_offset, v_offset, used, rated, integrated, cautious["reserve"])


def sampled_loop(plant: ScaledPlant, design: ServoDesign, dt: float, effectiveness: np.ndarray | None = None):
    """Transition matrix of the design's law flown at ``dt`` on the plant held by a zero-order hold.

    The plant's input is ``diag(effectiveness) a_k`` (the design model's by default; offsets, the
    reference and the feedforward are inputs of the loop and do not change it); ``a_k = v_k``
    for an input without a rate limit and ``a_{k-1} + dt v_k`` for one with it;
    ``xi_{k+1} = xi_k + dt C x_k`` on the integrated outputs. State ``[x_k, a_{k-1}, xi_k]``
    restricted to what feeds back: the rated inputs' ``a`` and the integrated outputs' ``xi``
    (a stuck input's held command and an unused integral are constants outside the loop). With
    a healthy design it is :func:`baselines.linear.sampled_servo_loop`'s loop.
    """
    n, m = plant.B.shape
    theta1 = np.asarray(design.model.effectiveness if effectiveness is None else effectiveness, dtype=float)
    phi, gam = zero_order_hold(plant.A, plant.B * theta1, dt)
    rated, integrated = np.flatnonzero(design.rated), np.flatnonzero(design.integrated)
    kz = design.kz[:, np.r_[np.arange(n), n + rated]]
    ki = design.ki[:, integrated]
    # a_k = S z_k - T (kz z_k + ki xi_k), z = [x, a_prev of the rated inputs]
    s = np.zeros((m, n + rated.size))
    s[rated, n + np.arange(rated.size)] = 1.0
    t = np.diag(np.where(design.rated, dt, design.used.astype(float)))
    a_of_state = np.hstack([s - t @ kz, -t @ ki])
    top = np.hstack([phi, np.zeros((n, rated.size + integrated.size))]) + gam @ a_of_state
    bottom = np.hstack([dt * plant.C[integrated], np.zeros((integrated.size, rated.size)), np.eye(integrated.size)])
    return np.vstack([top, a_of_state[rated], bottom])


class ReconfigurableServo(LQRServoPolicy):
    """:class:`~baselines.servo.LQRServoPolicy` with one :class:`ServoDesign` per row, switched bumplessly.

    Subclasses decide each row's model in :meth:`_reconfigure` (called every step before the
    law) through :meth:`assign`. Designs are computed once per model on the grid
    (:meth:`ActuatorModel.key`) and kept; a row's design is an index into them.

    Parameters
    ----------
    env : gymnasium.Env
        Full observation with the reference derivatives (:data:`~baselines.servo.LQRServoPolicy`'s).
    q_int : float
        Integral weight of every design.
    name : str
        Leaderboard name.
    """

    def __init__(self, env: Any, q_int: float = 1.0, name: str = "reconfigurable_servo") -> None:
        super().__init__(env, name=name)
        base = env.unwrapped
        self.plant = ScaledPlant.from_env(env)
        self.q_int = q_int
        self._m = self.plant.B.shape[1]
        vehicle, trim, half = base.vehicle, base.trim_point.u, np.asarray(base.action_half_range)
        # the vehicle's own input range in action units (Phi >= 0.05 binds before the action's -1)
        self._range = (np.maximum(-1.0, (np.asarray(vehicle.input_lower) - trim) / half),
                       np.minimum(1.0, (np.asarray(vehicle.input_upper) - trim) / half))  # fmt: skip
        n = self.plant.A.shape[0]
        # the columns of the feedback that a design's reserve is kept for: every state but the outputs
        self._inner = np.ones(n + self._m)
        self._inner[list(base.vehicle.output_states)] = 0.0
        self._keys: dict[tuple[Any, ...], int] = {}
        self.designs: list[ServoDesign] = []
        self._stack: dict[str, np.ndarray] = {}
        self.design_index(ActuatorModel.nominal(self._m))  # index 0: every row starts healthy

    def design_index(self, model: ActuatorModel) -> int:
        """The index of ``model``'s design (computed on the grid if new)."""
        key = model.key()
        if key not in self._keys:
            self.add_design(key, self._design(model.snapped()))
        return self._keys[key]

    def add_design(self, key: tuple[Any, ...], design: ServoDesign) -> int:
        """Keep ``design`` under ``key`` (a model's :meth:`ActuatorModel.key`, or a subclass's own); its index."""
        if key in self._keys:
            raise ValueError(f"key={key!r} already has design {self._keys[key]}")
        self._keys[key] = len(self.designs)
        self.designs.append(design)
        fields = ("kz", "ki", "pi", "gamma", "z_offset", "v_offset", "used", "rated", "integrated", "reserve")
        self._stack = {f: np.stack([getattr(d, f) for d in self.designs]) for f in fields}
        limit = np.array([d.model.limit for d in self.designs])
        limit = np.where(limit < 1.0, limit * MARGIN, limit)
        self._stack["upper"] = np.minimum(limit, self._range[1])
        self._stack["lower"] = np.maximum(-limit, self._range[0])
        self._stack["rate"] = np.array([d.model.rate for d in self.designs]) * MARGIN * self._dt
        self._stack["theta0"] = np.array([d.model.offset for d in self.designs])
        self._stack["theta1"] = np.array([d.model.effectiveness for d in self.designs])
        return self._keys[key]

    def _design(self, model: ActuatorModel) -> ServoDesign:
        """The design flown for ``model`` (on the grid)."""
        return design_servo(self.plant, model, self.q_int, self.feedforward.order)

    def _initial_state(self, n: int) -> dict[str, np.ndarray]:
        return {
            **super()._initial_state(n),
            "design": np.zeros(n, dtype=np.int64),
            "command": np.zeros((n, self._m)),
            "previous": np.zeros(n, dtype=np.int64),
        }

    def _reconfigure(
        self, observation: np.ndarray, x: np.ndarray, error: np.ndarray, state: dict[str, np.ndarray]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Pick every row's model (:meth:`assign`) and return the state and tracking error the law flies on.

        ``x`` ``(N, n)`` and ``error`` ``(N, p)`` are the scaled measurements; the base class
        keeps them and the healthy design.
        """
        return x, error

    def assign(self, state: dict[str, np.ndarray], rows: np.ndarray, models: list[ActuatorModel]) -> None:
        """Give ``rows`` the designs of ``models``; a row whose design changes switches bumplessly in this step."""
        state["design"][rows] = [self.design_index(model) for model in models]

    def _act(self, observation: np.ndarray, state: dict[str, np.ndarray]) -> np.ndarray:
        x, error = self._reconfigure(observation, self.scaled_state(observation), self.scaled_error(observation), state)
        derivs, state["acceleration"] = self.feedforward.terms(observation, state["acceleration"])
        d = {key: value[state["design"]] for key, value in self._stack.items()}
        z = np.hstack([x, state["command"]])
        z_star = sum(np.einsum("nij,nj->ni", d["pi"][:, i], r) for i, r in enumerate(derivs)) + d["z_offset"]
        v_star = sum(np.einsum("nij,nj->ni", d["gamma"][:, i], r) for i, r in enumerate(derivs)) + d["v_offset"]
        stabilizing = np.einsum("nij,nj->ni", d["kz"] * self._inner, z - z_star)
        feedback = v_star - np.einsum("nij,nj->ni", d["kz"], z - z_star)
        switched = np.flatnonzero(state["design"] != state["previous"])
        if switched.size:
            self._bumpless(state, d, feedback, switched)
            state["previous"][switched] = state["design"][switched]
        unclipped = feedback - np.einsum("nij,nj->ni", d["ki"], state["integral"])
        track = unclipped + stabilizing
        share = (1.0 - d["reserve"])[:, None]
        clipped = (d["reserve"] > 0)[:, None] & ~d["rated"]
        v = np.where(clipped, np.clip(track, share * d["lower"], share * d["upper"]) - stabilizing, unclipped)
        command = self._command(v, state["command"], d)
        tracking = track / (share * np.where(track > 0, d["upper"], -d["lower"]))
        total = v / np.where(v > 0, d["upper"], -d["lower"])
        saturation = np.where(d["rated"], v * self._dt / d["rate"], np.where(clipped, tracking, total))
        increment = self._dt * error * d["integrated"]
        state["integral"] = conditional_integration(
            state["integral"], increment, np.where(d["used"], saturation, 0.0), -d["ki"]
        )
        state["command"] = command
        return np.clip(command, -1.0, 1.0)

    def _command(self, v: np.ndarray, last: np.ndarray, d: dict[str, np.ndarray]) -> np.ndarray:
        """The commands: ``v`` within the range, a rated input moved by ``v`` within its rate, a stuck one held."""
        rated = last + np.clip(v * self._dt, -d["rate"], d["rate"])
        command = np.clip(np.where(d["rated"], rated, v), d["lower"], d["upper"])
        return np.where(d["used"], command, last)

    def _bumpless(self, state: dict[str, np.ndarray], d: dict[str, np.ndarray], feedback: np.ndarray,
                  rows: np.ndarray) -> None:  # fmt: skip
        """Set the switching rows' integrals so that the new law asks for the input the old one did (least squares).

        The input the old law asked for is the deviation its model gave the last command,
        ``theta0 + theta1 a``; the new law's command gives it under the new model: a fault's
        offset is compensated at once, and the rated inputs are held (zero rate).
        """
        old = self._stack["theta0"][state["previous"]] + self._stack["theta1"][state["previous"]] * state["command"]
        for i in rows:
            ki = d["ki"][i]
            wanted = (old[i] - d["theta0"][i]) / np.where(d["used"][i], d["theta1"][i], 1.0)
            target = np.where(d["rated"][i], 0.0, wanted)
            use = d["used"][i] & (np.abs(ki).sum(axis=1) > 0)
            cols = d["integrated"][i]
            xi = np.zeros(ki.shape[1])
            if use.any() and cols.any():
                xi[cols] = np.linalg.lstsq(ki[np.ix_(use, cols)], (feedback[i] - target)[use], rcond=None)[0]
            state["integral"][i] = xi
