r"""Fault-tolerant LQG servo on the measured h and V: a robust loop until the sensor gain is identified, then its LQG.

The outputs track (seed 000's problem, eq. (10)) measures ``y_F = F C x``. No single LQG servo
(:mod:`baselines.lqg`) flies both ``F = I`` and seed 000's ``F = 0.5 I``: each design's sampled
loop is stable only for ``f / F_d`` in about [0.86, 1.54]. ``lqg_mmae``'s innovation likelihood
does not tell the members apart under ``omega(t)``: the filters' disturbance states absorb a gain
error, and on ``validation_sensor_gain`` (true gains 0.43-0.57) the bank's posterior goes to
``F = 1`` within 5 s and the loop departs. This policy identifies the gain instead, from the
input-output relation of the model, while a loop that tolerates every gain of the box flies:

1. **The robust member** (:func:`baselines.lqg_robust.robust_lqg_design`): the LQG servo
   re-tuned so that its sampled loop decays at every ``(f_h, f_V)`` of a grid over
   [0.4, 1.05]^2.
2. **The gain regression** (:class:`GainRegression`): for the zero-order-hold sampled
   linearization ``(Phi, Gamma, C)``, every output obeys

   .. math::

       \det(zI - \Phi)\, y_i = f_i\, C_i \operatorname{adj}(zI - \Phi)\, \Gamma\, u

   whatever the loop, with ``f_i`` its sensor gain. Made proper and stable by an observer-form
   factorization and filtered on both sides by :data:`REGRESSION_SECTIONS` low-passes at
   :data:`REGRESSION_BANDWIDTH`, it reads ``z_i = f_i phi_i``, and the least-squares fit since
   the start gives ``f_hat = sum z phi / sum phi^2`` and its ``R^2 = f_hat sum z phi / sum z^2``.
   The low-passes keep the reference's content and damp ``omega(t)``'s 1 rad/s, which enters
   the relation as an error correlated with ``u`` through the feedback.
3. **Reconfiguration**: the robust member flies until the V channel's fit explains
   :data:`MIN_FIT` of ``sum z^2`` with ``f_hat`` in :data:`PLAUSIBLE_GAINS`; from then on
   the bank member (:data:`MEMBER_GAINS`, LQG servos at ``F = f I``) nearest to ``f_hat`` in
   ``log f`` flies, for the rest of the episode. Every member's filter runs from the start
   (:class:`baselines.lqg.FilterBank`), and the switch is bumpless: the integral is reset so
   that the command does not jump.

Why the V channel alone: under ``omega(t)`` the h channel's fit is corrupted while its ``R^2``
stays high (0.98 at ``f_hat`` 0.22 for a true 0.54 on ``validation_sensor_gain``); V's is not.
The members, like ``lqg_mmae``'s, assume one gain on h and V (seed 000's ``F = 0.5 I``). Why
latched: once the matched loop rejects ``omega(t)``, ``u`` cancels its effect on ``y`` and
the fit drifts toward ``f = 0`` (the closed-loop identification bias); a fault that begins
after the switch is not followed.

What was chosen on what (the sensor ids' validation scenarios ``validation_nominal``,
``validation_sensor_gain`` and ``validation_sensor_gain_calm``, seeds 1000-1002, both vehicles;
``benchmarks/lqg_ftc_validation.py`` flies them, ``docs/fault_tolerance.md`` has the figures):
the robust member's decay rate (:mod:`baselines.lqg_robust`), and :data:`REGRESSION_SECTIONS`
of 1, 2, 3, 5, :data:`REGRESSION_BANDWIDTH` of 0.05, 0.1, 0.2, 0.5 rad/s and :data:`MIN_FIT`
of 0.9, 0.97, 0.99: the setting whose neighbours in corner and share all fly every validation
episode, with the fitted gains nearest the truth. Set a priori: the grid (seed 001's lower bound 0.4 to 5 %
above healthy), the start ``F_d`` (the geometric middle of [0.4, 1.05]), the members
(neighbours within the band of each other) and :data:`PLAUSIBLE_GAINS`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from baselines.linear import discrete_kalman_gain, zero_order_hold
from baselines.lqg import FilterBank, LQGServoDesign, LQGServoPolicy, design_lqg_servo
from baselines.lqg_robust import cached_robust_lqg_design
from baselines.policy import ClassicalPolicy, rows_matvec

__all__ = [
    "MEMBER_GAINS",
    "MIN_FIT",
    "PLAUSIBLE_GAINS",
    "REGRESSION_BANDWIDTH",
    "REGRESSION_SECTIONS",
    "GainRegression",
    "IdentifyingLQGPolicy",
    "build_lqg_ftc",
]

#: The bank's common sensor gains: neighbours within each member's stable band ([0.86, 1.54] x F) of each other.
MEMBER_GAINS = (0.45, 0.55, 0.7, 0.85, 1.0)
#: Corner of each of the regression's low-passes, rad/s.
REGRESSION_BANDWIDTH = 0.1
#: Number of first-order low-passes both sides of the regression pass.
REGRESSION_SECTIONS = 2
#: The share of ``sum z^2`` the V fit must explain before the bank takes over.
MIN_FIT = 0.97
#: Sensor gains a fit may report and be believed.
PLAUSIBLE_GAINS = (0.1, 3.0)


class GainRegression:
    r"""The least-squares sensor gain of one output from its input-output relation (module docstring, part 2).

    Realized without polynomials (their coefficients put ``(z - e^{-a dt})^9``'s roots outside
    the unit circle): for any ``L`` with ``A_0 = Phi - L C_i`` stable, the plant obeys
    ``x = s_u + s_y / f_i`` with ``s_u+ = A_0 s_u + Gamma u`` and ``s_y+ = A_0 s_y + L y_i``
    (from trim), so ``z = y_i - C_i s_y`` equals ``f_i phi`` with ``phi = C_i s_u``. Here
    ``z / phi`` is ``det(zI - Phi) / det(zI - A_0)`` applied to ``y_i`` over
    ``C_i adj(zI - Phi) Gamma / det(zI - A_0)`` applied to ``u``: the same relation. ``L`` is
    the steady-state Kalman gain of the channel alone (unit noises), and both ``z`` and ``phi``
    then pass the same cascade of ``sections`` first-order low-passes at ``bandwidth``, which
    leaves ``z = f_i phi`` exact.

    Parameters
    ----------
    design : LQGServoDesign
        Its plant and control period.
    output : int
        Index of the output (0: h, 1: V).
    bandwidth : float, rad/s
        Corner of each low-pass, > 0.
    sections : int
        Number of low-passes, >= 1.
    """

    def __init__(
        self,
        design: LQGServoDesign,
        output: int,
        bandwidth: float = REGRESSION_BANDWIDTH,
        sections: int = REGRESSION_SECTIONS,
    ) -> None:
        if not (np.isfinite(bandwidth) and bandwidth > 0):
            raise ValueError(f"bandwidth={bandwidth!r} is not allowed; allowed: a finite corner > 0 (rad/s)")
        if isinstance(sections, bool) or not isinstance(sections, int) or sections < 1:
            raise ValueError(f"sections={sections!r} is not allowed; allowed: an integer >= 1")
        plant = design.plant
        if not 0 <= output < plant.C.shape[0]:
            raise ValueError(f"output={output!r} is not allowed; allowed: an index in [0, {plant.C.shape[0]})")
        phi, self.gamma = zero_order_hold(plant.A, plant.B, design.dt)
        self.c = plant.C[[output]]
        n = phi.shape[0]
        update, _ = discrete_kalman_gain(phi, self.c, np.eye(n), np.eye(1))
        self.predictor = phi @ update  # (n, 1)
        self.a0 = phi - self.predictor @ self.c
        self.pole = float(np.exp(-bandwidth * design.dt))
        self.sections = sections
        self.output = output

    def initial(self, n: int) -> dict[str, np.ndarray]:
        """The filters at rest and empty sums for ``n`` rows."""
        k = self.a0.shape[0]
        return {
            "from_u": np.zeros((n, k)),
            "from_y": np.zeros((n, k)),
            "low_pass": np.zeros((n, self.sections, 2)),
            "sums": np.zeros((n, 3)),
        }

    def update(self, state: dict[str, np.ndarray], y: np.ndarray, u: np.ndarray) -> None:
        """Add one step: the scaled outputs ``y`` ``(N, p)`` measured before the input ``u`` ``(N, m)`` was applied."""
        y_i = y[:, self.output]
        pair = np.hstack([y_i[:, None] - rows_matvec(self.c, state["from_y"]), rows_matvec(self.c, state["from_u"])])
        state["from_y"] = rows_matvec(self.a0, state["from_y"]) + y_i[:, None] * self.predictor[:, 0]
        state["from_u"] = rows_matvec(self.a0, state["from_u"]) + rows_matvec(self.gamma, u)
        low = state["low_pass"]
        for k in range(self.sections):  # each section's output is its state: z, phi delayed and smoothed
            low[:, k] = self.pole * low[:, k] + (1.0 - self.pole) * pair
            pair = low[:, k]
        z, phi = pair[:, 0], pair[:, 1]
        state["sums"] += np.stack([z * phi, phi * phi, z * z], axis=1)

    @staticmethod
    def fit(state: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Per row: the gain ``f_hat`` and the share of ``sum z^2`` it explains (0 before any signal)."""
        zp, pp, zz = state["sums"].T
        f_hat = zp / np.where(pp > 0, pp, 1.0)
        return f_hat, f_hat * zp / np.where(zz > 0, zz, 1.0)


class IdentifyingLQGPolicy(ClassicalPolicy):
    """The robust LQG servo until the airspeed sensor's gain is identified, then the bank's LQG at that gain.

    Module docstring. Needs ``observation="outputs"`` and ``reference_rate=True``.

    Parameters
    ----------
    env : gymnasium.Env
    robust : LQGServoDesign
        Flown first (:func:`cached_robust_lqg_design`).
    members : list of LQGServoDesign
        Flown once identified; each at a common gain ``F = f I`` (:func:`baselines.lqg.design_lqg_servo`).
    name : str
        Leaderboard name.
    """

    required_env_kwargs = {"observation": "outputs", "reference_rate": True}

    def __init__(self, env: Any, robust: LQGServoDesign, members: list[LQGServoDesign], name: str = "lqg_ftc") -> None:
        super().__init__()
        gains = np.array([d.f_design for d in members])
        if not members or np.any(gains[:, 0] != gains[:, 1]):
            raise ValueError(f"members have sensor gains {gains.tolist()}; allowed: one or more common gains F = f I")
        self.name = name
        self.designs = [robust, *members]
        self.bank = FilterBank(self.designs)
        self.law = LQGServoPolicy(env, robust)  # the reader, outputs and feedforward shared by every member
        self.regression = GainRegression(robust, output=self.law.outputs.index("V"))
        self._log_gains = np.log(gains[:, 0])
        self._f = np.array([d.f_design for d in self.designs])
        self._kx = np.array([d.kx for d in self.designs])
        self._ki = np.array([d.ki for d in self.designs])

    def _initial_state(self, n: int) -> dict[str, np.ndarray]:
        return {
            "estimates": self.bank.initial(n),
            "flown": np.zeros(n, dtype=int),
            "integral": np.zeros((n, 2)),
            "command": np.zeros((n, self._kx.shape[1])),
            "f_hat": np.full(n, np.nan),
            **self.regression.initial(n),
        }

    def _act(self, observation: np.ndarray, state: dict[str, np.ndarray]) -> np.ndarray:
        law = self.law
        y = law.reader.measured(observation, law.outputs) * law._ty_inv
        _, post = self.bank.update(state["estimates"], y)
        flown = self._reconfigure(state)
        x_hat = post[np.arange(len(y)), flown, : law._n]
        switch = (flown != state["flown"], state["command"])  # bumpless: the integral that gives the last command
        command, state["integral"] = law.law(observation, y, x_hat, state["integral"], self._kx[flown],
                                             self._ki[flown], self._f[flown], hold=switch)  # fmt: skip
        state["flown"] = flown
        u = np.clip(command, -1.0, 1.0)
        state["command"] = command
        state["estimates"] = self.bank.predict(post, u)
        self.regression.update(state, y, u)
        return u

    def _reconfigure(self, state: dict[str, np.ndarray]) -> np.ndarray:
        """The member each row flies: the robust one (0) until its V fit holds, then the nearest, latched."""
        f_hat, explained = GainRegression.fit(state)
        lo, hi = PLAUSIBLE_GAINS
        ready = (state["flown"] == 0) & (explained >= MIN_FIT)
        ready &= (f_hat > lo) & (f_hat < hi)
        state["f_hat"] = np.where(ready, f_hat, state["f_hat"])
        nearest = 1 + np.argmin(np.abs(np.log(np.where(ready, f_hat, 1.0))[:, None] - self._log_gains), axis=1)
        return np.where(ready, nearest, state["flown"])


def build_lqg_ftc(env: Any) -> IdentifyingLQGPolicy:
    """``lqg_ftc`` as the leaderboard flies it: the shipped robust member and the bank at :data:`MEMBER_GAINS`."""
    members = [design_lqg_servo(env, f_design=(f, f)) for f in MEMBER_GAINS]
    return IdentifyingLQGPolicy(env, cached_robust_lqg_design(env), members)
