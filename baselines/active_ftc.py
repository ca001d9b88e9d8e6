r"""Active FTC for sensor and actuator faults: the actuator FTC, dead-reckoned h, V where a sensor fault explains them.

What it measures: the full state (``observation="full"``) with the reference derivatives, and
its own commands. Nothing else: no truth.

Three parts, each a policy of its own elsewhere, here in one loop:

* **Actuator faults**: :class:`baselines.active_actuator.ActuatorFTC` as it is (applied inputs
  estimated through the ZOH model, CUSUM, the bank of fault models, the servo re-designed).
* **Altitude and airspeed sensor faults**: the dead reckoning of ``lqr_dead_reckoning``
  (:class:`baselines.dead_reckoning.DeadReckoner`), its airspeed redundancy fed the input the
  actuator belief expects from the command (the command itself would read a loss of
  effectiveness as an airspeed sensor fault). Per channel, its innovation ``nu`` (measured minus
  dead-reckoned change) corrects the integrators' input, ``e - nu``, so that the loop settles on
  the TRUE reference, as the dead-reckoning laws do; but only once ``nu`` has crossed
  :data:`~baselines.dead_reckoning.INNOVATION_THRESHOLD`, and only while one of the two faults
  the correction is derived for explains it: since the alarm, the least-squares fit of a bias,
  ``nu = b``, or of a gain, ``nu = (f - 1) p`` (``p`` the dead-reckoned change, ``f`` within
  :data:`GAIN_RANGE`), leaves a residual rms of at most :data:`EXPLAINED_RMS` thresholds. What
  else the innovation shows is not that channel's fault, and the measured output is flown as
  the actuator FTC flies it: a drifting angle of attack reads in the kinematics as a climb that
  grows as ``t^2`` (``dead_reckoning_servo`` departs on it), sensor noise as a scatter, an
  unmodelled airspeed disturbance as a wandering airspeed redundancy. An altitude correction
  also stops the actuator identification, as the kinematic check does (below): an h, V gain is
  otherwise read as an elevator failure.
* **Gains on every channel** (seed 001's sensor fault, ``alpha``, ``theta``, ``q`` too): once the
  kinematic check of the actuator FTC flags the sensors (``theta' = q``, ``h' = V sin(theta -
  alpha)``), the row's healthy design takes ``robust_servo``'s gains (optimized over measured-state
  gains in [0.4, 1], :func:`baselines.servo.robust_servo_gains`), switched bumplessly; faults it
  then identifies on an input re-design the servo as before. Flown from the start, those gains
  depart on the range-limited elevator (2 of the 10 rigid ``validation_actuator_limit_elevator``
  episodes), which ``lqr_integral``'s fly.

**Diagnosis** (:class:`baselines.policy.DiagnosingPolicy`): the actuator FTC's where it
identified an input; else the channel whose correction is flown (``"sensor"``, ``"h"`` or
``"V"``, ``"gain"`` or ``"bias"``, the factor or the bias in the sensor's units, ft or ft/s);
else, where the kinematics flagged the sensors, a sensor fault of unknown channel.

The constants were chosen on the validation scenarios (seeds 1000-1009, never flown by the
leaderboard; ``python benchmarks/ftc_validation.py --policy active_ftc`` prints them).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from baselines.active_actuator import ActuatorFTC
from baselines.dead_reckoning import INNOVATION_THRESHOLD, DeadReckoner, bias_gain_residuals, require_h_v
from baselines.servo import cached_robust_servo_gains

__all__ = ["EXPLAINED_RMS", "GAIN_RANGE", "ActiveFTC", "explained"]

#: Largest residual rms, in units of the channel's innovation threshold, of the bias or gain fit that lets the
#: dead reckoning correct a channel: of 0.1, 0.25, 0.5, 1 and 4, 0.25 had the lowest mean validation score on both
#: vehicles, and none departed (``docs/fault_tolerance.md``).
EXPLAINED_RMS = 0.25
#: Sensor gains the gain fit may explain an innovation with (the suite's sensor gains lie in [0.4, 1]).
GAIN_RANGE = (0.3, 1.5)
#: Fewest samples since a channel's alarm before its fit is trusted.
MIN_FIT_SAMPLES = 5
#: Key of the robust healthy design among the servo's designs.
ROBUST_KEY = ("robust_servo",)


def explained(sums: np.ndarray, threshold: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Whether a bias or a gain explains each channel's innovations, which, and its size.

    Parameters
    ----------
    sums : ndarray, shape (..., 5)
        ``n, sum nu, sum nu^2, sum p nu, sum p^2`` since the channel's alarm (scaled units).
    threshold : ndarray, shape (...) or broadcastable
        The channel's innovation threshold (scaled units).

    Returns
    -------
    ok : ndarray of bool, shape (...)
        A fit of :data:`MIN_FIT_SAMPLES` or more samples leaves an rms of at most
        :data:`EXPLAINED_RMS` thresholds.
    gain : ndarray of bool, shape (...)
        The better fit is the gain's (else the bias's).
    size : ndarray, shape (...)
        The gain's factor ``f`` or the bias ``b`` (scaled units).
    """
    n, s_nu, s_nu2, s_pnu, s_p2 = np.moveaxis(sums, -1, 0)
    count = np.maximum(n, 1.0)
    bias_sse, gain_sse, change = bias_gain_residuals(count, s_nu, s_nu2, s_pnu, s_p2)
    factor = 1.0 + np.nan_to_num(change)
    gain_sse = np.where((factor >= GAIN_RANGE[0]) & (factor <= GAIN_RANGE[1]), gain_sse, np.inf)
    gain = gain_sse < bias_sse
    rms = np.sqrt(np.maximum(np.minimum(bias_sse, gain_sse), 0.0) / count)
    ok = (n >= MIN_FIT_SAMPLES) & (rms <= EXPLAINED_RMS * threshold)
    return ok, gain, np.where(gain, factor, s_nu / count)


class ActiveFTC(ActuatorFTC):
    """Active FTC for sensor and actuator faults (module docstring).

    Parameters
    ----------
    env : gymnasium.Env
        Full observation with the reference derivatives (``lqr_servo``'s env kwargs).
    name : str
        Leaderboard name.
    """

    def __init__(self, env: Any, name: str = "active_ftc") -> None:
        super().__init__(env, name=name)
        require_h_v(self.outputs, "ActiveFTC")
        kx, ki = cached_robust_servo_gains(env)
        healthy = self.designs[0]
        kz = healthy.kz.copy()
        kz[:, : kx.shape[1]] = kx
        self._robust = self.add_design(ROBUST_KEY, dataclasses.replace(healthy, kz=kz, ki=np.array(ki, dtype=float)))
        self._threshold_h_v = np.asarray(INNOVATION_THRESHOLD, dtype=float)

    def _initial_state(self, n: int) -> dict[str, np.ndarray]:
        return {
            **super()._initial_state(n),
            "first": np.full((n, 2), np.nan),
            "predicted": np.zeros((n, 2)),
            "alarmed": np.zeros((n, 2), dtype=bool),
            "fit": np.zeros((n, 2, 5)),  # explained()'s sums per channel since its alarm
            "corrected": np.zeros((n, 2), dtype=bool),
            "fit_gain": np.zeros((n, 2), dtype=bool),  # the better fit is the gain's (explained())
            "fit_size": np.zeros((n, 2)),
        }

    def _act(self, observation: np.ndarray, state: dict[str, np.ndarray]) -> np.ndarray:
        command = super()._act(observation, state)
        # the period's predicted rates, with the input the actuator belief expects the command to apply
        applied = self._predicted(state, np.arange(len(command)), command)
        DeadReckoner.over(self._kinematics, self._dt, state).advance(state["x_prev"], applied)
        return command

    def _reconfigure(
        self, observation: np.ndarray, x: np.ndarray, error: np.ndarray, state: dict[str, np.ndarray]
    ) -> tuple[np.ndarray, np.ndarray]:
        x, error = super()._reconfigure(observation, x, error, state)
        innovation = DeadReckoner.over(self._kinematics, self._dt, state).innovation(x)
        corrected = self._correct(state, innovation)
        state["sensors_ok"] &= ~corrected[:, 0]
        state["design"][~state["sensors_ok"] & (state["design"] == 0)] = self._robust
        return x, error - innovation * corrected

    def _correct(self, state: dict[str, np.ndarray], innovation: np.ndarray) -> np.ndarray:
        """``(N, 2)``: the channels whose innovation a bias or a gain explains (module docstring)."""
        state["alarmed"] |= np.abs(innovation) > self._threshold_h_v
        change = state["predicted"]
        samples = np.stack([np.ones_like(innovation), innovation, innovation**2, change * innovation, change**2], -1)
        state["fit"] += samples * state["alarmed"][..., None]
        ok, state["fit_gain"], state["fit_size"] = explained(state["fit"], self._threshold_h_v)
        state["corrected"] = state["alarmed"] & ok
        return state["corrected"]

    def diagnosis(self) -> dict[str, np.ndarray]:
        """Every row's fault estimate (:data:`baselines.policy.DIAGNOSIS_KEYS`; module docstring)."""
        out = super().diagnosis()
        state = self.state
        if state is None or not len(out["detected"]):
            return out
        gain, size = state["fit_gain"], state["fit_size"]
        scale = 1.0 / self.tx_inv[np.asarray(self._kinematics.outputs)]  # ft, ft/s per scaled unit
        rows = np.flatnonzero(~out["detected"] & (state["corrected"].any(axis=1) | ~state["sensors_ok"]))
        out["detected"][rows], out["target"][rows] = True, "sensor"
        known = rows[state["corrected"][rows].any(axis=1)]
        c = np.argmax(state["corrected"][known], axis=1)  # the first corrected channel
        is_gain = gain[known, c]
        out["channel"][known] = np.array(["h", "V"], dtype=object)[c]
        out["kind"][known] = np.where(is_gain, "gain", "bias").astype(object)
        out["size"][known] = np.where(is_gain, size[known, c], size[known, c] * scale[c])
        return out
