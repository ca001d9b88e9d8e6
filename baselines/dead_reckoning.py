r"""LQR whose integrators act on dead-reckoned altitude and airspeed: sensor gains and biases on h, V leave no offset.

What it measures: the full state (``observation="full"``), and its own applied actions.

``lqr_integral`` integrates the *measured* tracking error, so a gain ``f`` on the altitude
sensor makes the loop settle at ``f (h - h*) = dh_ref``: a true offset of ``(1/f - 1) dh_ref``
(seed 000's ``F``, eq. (8); 1000 ft for ``f = 0.5`` and a 1000 ft command). This law keeps the
LQR's gains and its proportional action on the measurements, and feeds its integrators the error of
*dead-reckoned* outputs instead: each channel's measurement at the episode's start plus the
integral of its rate predicted by an analytic redundancy of the model (:class:`AnalyticRedundancy`):

* kinematics, ``h_dot = V sin(theta - alpha)``, from the measured pitch and angle of attack
  (the V deviation, under 2 % of V_trim, is neglected);
* the airspeed row of the scaled linearization, ``V_dot = a_V . x + b_V . u``, from the measured
  state and the applied input.

Written as the integrator's input, ``e_meas - nu`` with the *innovation* ``nu`` = measured minus
dead-reckoned change: with healthy angle sensors and a gain ``f`` on a channel, ``nu = (f - 1)``
times its true change, and a bias ``b`` gives ``nu = b``; either way the loop settles on the TRUE
reference. Nothing is tuned: the correction's weight is 1 by this derivation.

The same redundancies, windowed and as ratios, drive :class:`baselines.active.SensorGainEstimatingLQR`.

**Diagnosis** (:class:`baselines.policy.DiagnosingPolicy`): a channel whose innovation exceeds
:data:`INNOVATION_THRESHOLD` is reported faulty (the first to cross it, latched). From then on
its innovations are explained by least squares as a bias (``nu = b``), a gain
(``nu = (f - 1)`` times the dead-reckoned change) or a drift (``nu = c + r t``, its extra
parameter penalized): the best is the kind reported, with its size in the sensor's units.

Assumptions, and what it cannot do: a bias present from the episode's start is taken for the
initial altitude (the dead reckoning starts from the first measurement); the alpha, theta, q
sensors and the actuators are healthy: a gain on every channel (seed 001's sensor fault)
distorts the predicted rates, and a drifting alpha sensor is read as a climb the integrators
fight until the vehicle departs (``sensor_drift_alpha_medium`` on the leaderboard); the linear V
redundancy drifts away from trim, an error the V integrator then holds (``nu`` integrates the
model's error), so tracking without faults is slightly worse than ``lqr_integral``'s.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from baselines.linear import ScaledPlant
from baselines.lqr import LQRIntegralPolicy
from baselines.policy import no_diagnosis, rows_matvec

__all__ = [
    "INNOVATION_THRESHOLD",
    "AnalyticRedundancy",
    "DeadReckoner",
    "DeadReckoningLQR",
    "bias_gain_residuals",
    "require_h_v",
]

#: The innovation ``[h, V]`` (scaled units: 1000 ft, 100 ft/s) beyond which :class:`DeadReckoningLQR` reports a
#: sensor fault: twice the largest of the validation episodes without a sensor fault (``validation_nominal``, seeds
#: 1000-1049, and the stretches before the onsets of ``validation_sensor_bias_h`` and
#: ``validation_actuator_stuck_elevator``, on both vehicles: the linear airspeed redundancy's drift in a climb).
INNOVATION_THRESHOLD = (0.02, 0.08)
#: Sensor fault kinds the innovations tell apart once a channel has alarmed (:meth:`DeadReckoningLQR.diagnosis`).
INNOVATION_KINDS = ("bias", "gain", "drift")


class AnalyticRedundancy:
    """Predicted rates of the scaled altitude and airspeed from the rest of the state (module docstring).

    Parameters
    ----------
    env : gymnasium.Env
        The env whose linearization and trim define the redundancies.

    Attributes
    ----------
    outputs : list of int
        Indices of ``h`` and ``V`` in the vehicle's state (and in the LQR's scaled state).
    """

    def __init__(self, env: Any) -> None:
        base = env.unwrapped
        states = base.vehicle.state_names
        plant = ScaledPlant.from_env(env)
        trim = base.trim_point.x
        self.outputs = [states.index("h"), states.index("V")]
        ih, iv = self.outputs
        self._theta, self._alpha = states.index("theta"), states.index("alpha")
        self._v_trim = trim[iv] / plant.Tx[ih, ih]  # V_trim in scaled altitude units per s
        self._gamma_trim = trim[self._theta] - trim[self._alpha]
        self._angle_scale = plant.Tx[self._theta, self._theta]  # rad per scaled angle unit
        self._a_v, self._b_v = plant.A[iv], plant.B[iv]

    def rates(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Predicted ``[h_dot, V_dot]``, scaled units per s, ``(K, n), (K, m) -> (K, 2)``.

        ``x`` is the scaled state deviation (:class:`~baselines.linear.ScaledPlant`), ``u``
        the normalized applied input.
        """
        x, u = np.atleast_2d(x), np.atleast_2d(u)
        gamma = self._gamma_trim + self._angle_scale * (x[:, self._theta] - x[:, self._alpha])
        v_dot = rows_matvec(self._a_v[None], x)[:, 0] + rows_matvec(self._b_v[None], u)[:, 0]
        return np.stack([self._v_trim * np.sin(gamma), v_dot], axis=1)


def require_h_v(outputs: tuple[str, ...], who: str) -> None:
    """Raise unless the integrated outputs are ``("h", "V")``, the channels the redundancies predict."""
    if tuple(outputs) != ("h", "V"):
        raise ValueError(f"{who} integrates h and V, this vehicle's outputs are {tuple(outputs)}")


class DeadReckoner:
    """Innovations of ``N`` rows: measured ``[h, V]`` minus the first measurement plus the integrated prediction.

    Parameters
    ----------
    redundancy : AnalyticRedundancy
        The predicted rates.
    dt : float, s
        Integration step (the control period).
    """

    def __init__(self, redundancy: AnalyticRedundancy, dt: float) -> None:
        self.redundancy = redundancy
        self.dt = float(dt)
        self.first = np.zeros((0, 2))
        self.predicted = np.zeros((0, 2))

    @classmethod
    def over(cls, redundancy: AnalyticRedundancy, dt: float, state: dict[str, np.ndarray]) -> DeadReckoner:
        """A dead reckoner on a policy state's ``"first"`` and ``"predicted"`` arrays ``(N, 2)``, updated in place."""
        reckoner = cls(redundancy, dt)
        reckoner.first, reckoner.predicted = state["first"], state["predicted"]
        return reckoner

    def reset(self, n: int, rows: np.ndarray | None = None) -> None:
        """Restart the dead reckoning of ``rows`` (all rows if ``None``) of a batch of ``n``."""
        if self.first.shape[0] != n or rows is None:
            self.first, self.predicted = np.full((n, 2), np.nan), np.zeros((n, 2))
        else:
            self.first[rows], self.predicted[rows] = np.nan, 0.0

    def innovation(self, x: np.ndarray, rows: np.ndarray | slice = slice(None)) -> np.ndarray:
        """``(K, n) -> (K, 2)`` for the scaled states ``x`` of ``rows``; a row's first call anchors it."""
        measured = x[:, self.redundancy.outputs]
        first = self.first[rows]
        unset = np.isnan(first[:, 0])
        if unset.any():
            first = np.where(unset[:, None], measured, first)
            self.first[rows] = first
        return measured - first - self.predicted[rows]

    def advance(self, x: np.ndarray, u: np.ndarray) -> None:
        """Integrate every row's predicted rates over one step with its scaled state ``x`` and input ``u``."""
        unset = np.isnan(self.first[:, 0])  # a row not yet observed is anchored before it moves
        if unset.any():
            self.first[unset] = x[unset][:, self.redundancy.outputs]
        self.predicted += self.dt * self.redundancy.rates(x, u)


class DeadReckoningLQR(LQRIntegralPolicy):
    """``lqr_integral``'s gains, its integrators on dead-reckoned h and V (module docstring).

    Parameters
    ----------
    env : gymnasium.Env
        Full observation (``observation="full"``).
    name : str
        Leaderboard name.
    """

    def __init__(self, env: Any, name: str = "lqr_dead_reckoning") -> None:
        super().__init__(env, name=name)
        require_h_v(self.outputs, "DeadReckoningLQR")
        self.redundancy = AnalyticRedundancy(env)

    def _initial_state(self, n: int) -> dict[str, np.ndarray]:
        return {
            "integral": np.zeros((n, self._p)),
            "first": np.full((n, 2), np.nan),
            "predicted": np.zeros((n, 2)),
            "alarm": np.full(n, -1, dtype=np.int64),  # the channel that alarmed (-1: none)
            "sums": np.zeros((n, 8)),  # least-squares sums of the alarmed channel's innovations since its alarm
        }

    def _act(self, observation: np.ndarray, state: dict[str, np.ndarray]) -> np.ndarray:
        x = self.scaled_state(observation)
        reckoner = DeadReckoner.over(self.redundancy, self._dt, state)
        innovation = reckoner.innovation(x)
        self._watch(state, innovation, state["predicted"])
        u = np.clip(-rows_matvec(self.kx, x) - rows_matvec(self.ki, state["integral"]), -1.0, 1.0)
        reckoner.advance(x, u)
        state["integral"] = state["integral"] + self._dt * (self.scaled_error(observation) - innovation)
        return u

    def _watch(self, state: dict[str, np.ndarray], innovation: np.ndarray, predicted: np.ndarray) -> None:
        """Alarm on a channel's innovation, then add each alarmed row's sample to its least-squares sums."""
        ratio = np.abs(innovation) / np.asarray(INNOVATION_THRESHOLD)
        fresh = (state["alarm"] < 0) & (ratio.max(axis=1) > 1.0)
        state["alarm"][fresh] = np.argmax(ratio[fresh], axis=1)
        rows = np.flatnonzero(state["alarm"] >= 0)
        if not rows.size:
            return
        c = state["alarm"][rows]
        nu, change = innovation[rows, c], predicted[rows, c]
        t = state["sums"][rows, 0] * self._dt  # time since the alarm
        state["sums"][rows] += np.stack([np.ones_like(nu), nu, nu**2, change * nu, change**2, t, t**2, t * nu], axis=1)

    def diagnosis(self) -> dict[str, np.ndarray]:
        """Every row's sensor fault estimate (:data:`baselines.policy.DIAGNOSIS_KEYS`; module docstring)."""
        state = self.state
        n = 0 if state is None else len(state["alarm"])
        out = no_diagnosis(n)
        rows = np.flatnonzero(state["alarm"] >= 0) if n else np.zeros(0, dtype=np.int64)
        if not rows.size:
            return out
        c = state["alarm"][rows]
        kind, size = _explain(state["sums"][rows], np.asarray(INNOVATION_THRESHOLD)[c])
        scale = 1.0 / self.tx_inv[np.asarray(self.redundancy.outputs)[c]]
        out["detected"][rows], out["target"][rows] = True, "sensor"
        out["channel"][rows], out["kind"][rows] = np.array(["h", "V"], dtype=object)[c], kind
        out["size"][rows] = np.where(kind == "gain", size, size * scale)
        return out


def bias_gain_residuals(
    n: np.ndarray, s_nu: np.ndarray, s_nu2: np.ndarray, s_pnu: np.ndarray, s_p2: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least squares of a bias, ``nu = b``, and of a gain, ``nu = (f - 1) p``, from the sums of the samples.

    The arguments are ``n`` (> 0), ``sum nu``, ``sum nu^2``, ``sum p nu`` and ``sum p^2``, any
    shape. Returns the bias fit's and the gain fit's sums of squared residuals and ``f - 1``; a
    gain without a change (``sum p^2 = 0``) cannot be fitted: its sum is ``inf``.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        gain = s_pnu / s_p2
        return s_nu2 - s_nu**2 / n, np.where(s_p2 > 0, s_nu2 - s_pnu * gain, np.inf), gain


def _explain(sums: np.ndarray, threshold: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per row, the kind (:data:`INNOVATION_KINDS`) and size (scaled units; a gain's factor) that best explain it.

    ``sums`` ``(R, 8)`` are ``n, sum nu, sum nu^2, sum p nu, sum p^2, sum t, sum t^2, sum t nu``
    (``p`` the dead-reckoned change, ``t`` the time since the alarm); each model's sum of squares
    is penalized by ``(threshold / 4)^2 log n`` per parameter (``threshold`` ``(R,)``, the alarmed
    channel's). A model that cannot be fitted (no change, a single time) is never the best.
    """
    n, s_nu, s_nu2, s_pnu, s_p2, s_t, s_t2, s_tnu = sums.T
    penalty = (threshold / 4.0) ** 2 * np.log(np.maximum(n, 2.0))
    det = n * s_t2 - s_t**2
    bias_sse, gain_sse, gain = bias_gain_residuals(n, s_nu, s_nu2, s_pnu, s_p2)
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = (n * s_tnu - s_t * s_nu) / det
        intercept = (s_nu - slope * s_t) / n
        cost = np.stack([
            bias_sse + penalty,
            gain_sse + penalty,
            np.where(det > 0, s_nu2 - intercept * s_nu - slope * s_tnu + 2 * penalty, np.inf),
        ], axis=1)  # fmt: skip
    best = np.argmin(cost, axis=1)  # the order of INNOVATION_KINDS: bias, gain, drift
    size = np.choose(best, [s_nu / n, 1.0 + np.nan_to_num(gain), np.nan_to_num(slope)])
    return np.asarray(INNOVATION_KINDS, dtype=object)[best], size
