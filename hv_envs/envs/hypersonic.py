"""The hypersonic fault-tolerant tracking env: the one-row view of the batched task core."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from hv_envs.core import OBS_LIMIT, BatchCore, EpisodeSampler, TaskConfig, resolve_scenario
from hv_envs.core.config import Envelope, RewardWeights, check_keywords
from hv_envs.core.episode import check_sampler
from hv_envs.envs.task_view import TaskView, real_array
from hv_envs.faults import FaultSpec, Scenario
from hv_envs.tasks import Command, Disturbance

__all__ = ["Envelope", "HypersonicEnv", "RewardWeights"]


class HypersonicEnv(TaskView, gym.Env[np.ndarray, np.ndarray]):
    """Altitude and airspeed tracking of a hypersonic vehicle under sensor and actuator faults.

    ## Description

    The vehicle (default: the rigid Parker et al. control-oriented model, seed 000's eqs. (1)–(5)
    with ``g`` restored) starts in trimmed level flight at 85,000 ft and 7702.08 ft/s and must
    follow altitude and airspeed step commands passed through a second-order prefilter, while
    the scenario's faults corrupt its sensors (what the policy observes) or its actuators
    (between the commanded and the applied input). The open-loop airframe is unstable
    (short-period pole near +1.69 rad/s).

    The ``Flexible*`` ids fly ``vehicle="crm_flexible"``: **CRM flexible (calibrated; the
    published coupling table is not reproduced)**, the same vehicle with two elastic modes
    (state ``[h, V, alpha, theta, q, eta1, eta1_dot, eta2, eta2_dot]``; ``"crm_flexible_3mode"``
    adds a third), whose coupling coefficients are a documented calibration that trims exactly
    at the published point (``docs/flexible_model.md``).

    ## Action Space

    ``Box(-1, 1, (2,), float32)``, mapped to input deviations from trim:
    ``u = u_trim + a_n * [phi_range, delta_e_range]``, then actuator faults, then the physical
    limits Phi in [0.05, 1.2] and delta_e in [-30, 30] deg. With ``action_mode="absolute"``
    (default) the normalized input ``a_n`` is the action; with ``"incremental"`` the action is a
    rate: ``a_n = clip(a_n,prev + action_rate_per_s * control_dt * a, -1, 1)`` from ``a_n = 0``
    (trim) at reset, and the observation carries ``a_n`` (the ``last_action`` block). Actions
    outside [-1, 1] are clipped; a non-finite action raises ``ValueError``.

    | Num | Action | Min | Max | Unit |
    |-----|--------|-----|-----|------|
    | 0 | Phi - Phi_trim (fuel-to-air ratio) | -phi_range | +phi_range | - |
    | 1 | delta_e - delta_e_trim (trailing-edge down +) | -delta_e_range_deg | +delta_e_range_deg | deg |

    ## Observation Space

    ``Box(-1000, 1000, (n,), float32)``; every entry is a deviation divided by its scale
    (entries are clipped to +/-1000). ``env.unwrapped.observation_names`` lists them.

    | Entries | Observation | Scale |
    |---------|-------------|-------|
    | measured | h, V (``"outputs"``) or every state (``"full"``) as the sensors read them, minus trim | below |
    | 2 | reference ``y_ref`` (prefilter output) minus trim: h, V | 1000 ft, 100 ft/s |
    | 2 | measured tracking error ``y_meas - y_ref``: h, V | 1000 ft, 100 ft/s |
    | 2 (optional) | integral of the tracking error (``integral``) | 10 s x the channel scale |
    | 2 (optional) | last normalized input ``a_n`` (``include_last_action=True``; always with incremental actions) | 1 |
    | 2 (optional) | reference rate ``dy_ref/dt`` (``reference_rate=True``): h, V | 100 ft/s, 10 ft/s^2 |
    | 2 (optional) | reference acceleration (``reference_acceleration=True``): h, V | 10 ft/s^2, 1 ft/s^3 |
    | 2 (optional) | measured output rate, over one ``control_dt`` (``output_rates=True``): h, V | 100 ft/s, 10 ft/s^2 |

    Scales of the measured states: h 1000 ft, V 100 ft/s, alpha and theta 1 deg, q 1 deg/s,
    eta 0.1 ft, eta_dot 2 ft/s.
    The reference acceleration is exact at the observation's time ``t``:
    ``wn^2 (level - y_ref) - 2 zeta wn dy_ref/dt`` with the command level in force from ``t`` on
    (the one the next step holds: at a command switch it jumps at the switch).
    ``info["reference"]``, ``info["reference_rate"]`` and ``info["reference_acceleration"]``
    carry the three, observed or not (ft, ft/s, ft/s^2 for h; ft/s, ft/s^2, ft/s^3 for V).
    ``integral="measured"`` (default) integrates the measured error, as a real controller can;
    a gain fault ``f`` on an output then makes the TRUE output settle at ``command / f``.
    ``integral="true_sensed"`` is seed 001's modelling: the integral of the TRUE error is a
    state that passes through the output's sensor gain faults (taken about zero).

    ## Rewards

    ``reward="tracking"`` (default): every flown step earns
    ``1 - w_h min(|e_h| / 1000 ft, 1) - w_V min(|e_V| / 100 ft/s, 1) - w_rate mean|a_n - a_n,prev| / 2``
    (weights 0.45, 0.45, 0.1: in [0, 1]) with the TRUE errors ``e``; a departure ends the
    episode with ``-5`` (five times the worst per-step cost) and forfeits the survival term of
    every step left. The return is then a clipped, linear, time-weighted tracking error, the
    form of the leaderboard's nMAE, and it penalises moving the inputs, not holding them away
    from trim (a new speed needs a new Phi). ``reward="quadratic"`` is v0's reward:
    ``-(w_h (e_h / 1000 ft)^2 + w_V (e_V / 100 ft/s)^2) - w_effort |a|^2`` plus
    ``-departure_per_step * steps_left`` on departure. Weights: :class:`RewardWeights` (a dict
    overrides the reward's defaults); the terms are in ``info["reward_terms"]`` and sum to the
    reward.

    ## Starting State

    The trim point, exactly (no random initial state); the prefilter at rest. Randomness comes
    only from the scenario: fault factors drawn in their bounds, random walks, sensor noise,
    randomized command levels, each from its own stream of ``self.np_random``.

    ## Episode End

    Terminated on departure: alpha, dynamic pressure, altitude or airspeed outside the
    :class:`Envelope`, or a non-finite state; ``info["termination"]`` names the reason and the
    observation stays finite. Truncated when the scenario's ``duration_s`` (or ``episode_s``)
    has elapsed.

    ## Faults

    ``scenario`` names a preset of ``hv_envs.faults.SCENARIOS`` (or is a ``Scenario`` or its
    dict); ``faults`` replaces its fault list with ``FaultSpec`` objects or dicts. The ground
    truth is in ``info["faults"]``, never in the observation: per expanded fault its target,
    channel, kind, ``severity`` and ``active`` as APPLIED (sensor faults at the time of the
    measurement, actuator faults at the start of the step that just ran, so an actuator fault
    reads inactive at reset) and its current ``value`` (factor, size or held value).

    ## Arguments

    | Argument | Default | Meaning |
    |----------|---------|---------|
    | ``vehicle`` | ``"crm_rigid"`` | a key of ``hv_envs.models.VEHICLES`` |
    | ``scenario`` | ``"nominal"`` | preset name, ``Scenario`` or dict |
    | ``faults`` | ``None`` | replaces the scenario's faults |
    | ``command`` | ``None`` | replaces the scenario's ``Command`` (or dict) |
    | ``disturbance`` | ``None`` | replaces the scenario's ``Disturbance`` (or dict or preset name) |
    | ``episode_s`` | ``None`` | replaces the scenario's duration, s |
    | ``control_dt`` | 0.05 | control period, s |
    | ``sim_dt`` | see ``integrator`` | integration step, s; ``control_dt`` must be a whole multiple |
    | ``integrator`` | see below | ``"rk4"`` or ``"etdrk4"`` |
    | ``observation`` | ``"outputs"`` | ``"outputs"`` (h, V) or ``"full"`` (all states) |
    | ``integral`` | ``"measured"`` | ``"measured"``, ``"true_sensed"`` or ``"none"`` |
    | ``include_last_action`` | ``False`` | append the last normalized input to the observation |
    | ``reference_rate`` | ``False`` | append the prefilter's rates (a feedforward) |
    | ``reference_acceleration`` | ``False`` | append the prefilter's accelerations (after the rates) |
    | ``output_rates`` | ``False`` | append the measured outputs' rates |
    | ``action_mode`` | ``"absolute"`` | ``"absolute"`` or ``"incremental"`` (the action moves the input) |
    | ``action_rate_per_s`` | 2.0 | incremental actions: normalized input change per s at ``|a| = 1`` |
    | ``plant`` | ``"nonlinear"`` | ``"linear"`` integrates the trim linearization (seed 000's setting) |
    | ``reward`` | ``"tracking"`` | ``"tracking"`` (clipped linear, action rate) or ``"quadratic"`` (v0) |
    | ``reward_weights`` | the reward's | dataclass or dict (overrides the reward's defaults) |
    | ``envelope`` | ``Envelope()`` | dataclass or dict |
    | ``phi_range`` | 0.25 | action half-range of Phi |
    | ``delta_e_range_deg`` | 15.0 | action half-range of delta_e, deg |
    | ``trim_h_ft``, ``trim_V_ftps`` | 85,000, 7702.0808 | trim condition |
    | ``episode_sampler`` | ``None`` | ``sampler(rng) -> options``: draws each episode's reset options |
    | ``render_mode`` | ``None`` | ``"rgb_array"``: strip chart of h, V, inputs and fault onsets |

    ``integrator``: ``"rk4"`` (default for the rigid vehicle) is classical RK4 with sub-steps of the
    vehicle's ``default_sim_dt``; ``"etdrk4"`` (default with elastic modes) propagates the modes'
    linear part exactly (Cox and Matthews' ETDRK4), one step per ``control_dt`` by default, as
    accurate against ``solve_ivp`` as RK4 with 10 sub-steps (``docs/flexible_model.md``).

    ``reset(options=...)`` accepts ``scenario``, ``faults``, ``command``, ``disturbance`` and
    ``episode_s`` for that episode only. Without options, an ``episode_sampler`` (e.g.
    ``train.agents.training_env.TrainingSampler``) draws them from a seed taken from ``np_random``.
    Every keyword is validated at construction (``ValueError`` naming it).

    ## Version History

    * v0: initial release; the changes made before the first tagged release are in ``CHANGELOG.md``.

    ## Example

    >>> import gymnasium as gym
    >>> import hv_envs
    >>> env = gym.make("HypersonicSensorFault-v0")
    >>> obs, info = env.reset(seed=123)
    >>> obs
    array([0., 0., 0., 0., 0., 0., 0., 0.], dtype=float32)
    >>> env.unwrapped.observation_names
    ('meas_h', 'meas_V', 'ref_h', 'ref_V', 'err_h', 'err_V', 'int_err_h', 'int_err_V')
    >>> obs, reward, terminated, truncated, info = env.step([0.0, 0.0])
    >>> round(float(info["reference"][0]), 4), info["faults"][0]["value"], info["termination"]
    (0.0011, 0.5, None)
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        scenario: str | Scenario | dict[str, Any] = "nominal",
        faults: Sequence[FaultSpec | dict[str, Any]] | None = None,
        command: Command | dict[str, Any] | None = None,
        disturbance: Disturbance | dict[str, Any] | str | None = None,
        episode_s: float | None = None,
        episode_sampler: EpisodeSampler | None = None,
        render_mode: str | None = None,
        **task: Any,
    ) -> None:
        # the task keywords (vehicle, control_dt, ..., see the table above) are TaskConfig's, validated there
        check_keywords(task, ("scenario", "faults", "command", "disturbance", "episode_s", "episode_sampler",
                              "render_mode"))  # fmt: skip
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode={render_mode!r} is not allowed; allowed: {self.metadata['render_modes']}")
        self.render_mode = render_mode
        self.task = TaskConfig.from_kwargs(**task)
        self.episode_sampler = check_sampler(episode_sampler)
        self.core = BatchCore(self.task, 1, parallel=False)
        self._base = resolve_scenario(scenario, faults, command, disturbance, episode_s)
        self.core.plan(self._base)  # validates the fault channels against this vehicle now
        layout = self.task.layout
        self.observation_space = spaces.Box(-OBS_LIMIT, OBS_LIMIT, (layout.size,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (len(self.vehicle.input_names),), np.float32)
        self._chart = None

    @property
    def scenario(self) -> Scenario:
        """The scenario of the current episode (after overrides; the base one before any reset)."""
        plan = self.core.plans[0]
        return self._base if plan is None else plan.scenario

    def action_to_input(self, action: np.ndarray) -> np.ndarray:
        """Commanded physical input ``[Phi, delta_e rad]`` for a normalized action (clipped)."""
        return self.trim_point.u + np.clip(action, -1.0, 1.0) * self.action_half_range

    def input_to_action(self, u: np.ndarray) -> np.ndarray:
        """Normalized action for a physical input ``[Phi, delta_e rad]`` (clipped to [-1, 1])."""
        return np.clip((np.asarray(u) - self.trim_point.u) / self.action_half_range, -1.0, 1.0).astype(np.float32)

    # ------------------------------------------------------------------ gymnasium API

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        kept = self._np_random, self._np_random_seed
        super().reset(seed=seed)
        try:
            self.core.reset_rows([0], [self.np_random], self._base, [options or None], self.episode_sampler)
        except Exception:  # bad options: the generator stays the one the running episode draws from
            self._np_random, self._np_random_seed = kept
            raise
        info = self.core.row_info(0)
        if self.render_mode is not None:
            self._chart = _new_chart(self, [f["onset_s"] for f in info["faults"]])
            self._record(info)
        return self.core.obs[0].copy(), info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        core = self.core
        if not core.started:
            raise gym.error.ResetNeeded("Cannot call env.step() before calling env.reset()")
        a = real_array(action)
        shaped = a.shape == self.action_space.shape
        if shaped:
            core.actions[0] = a  # clipped to [-1, 1] inside the kernel (documented)
        if not (shaped and core.step()):  # the kernel checks finiteness before it moves the row
            raise ValueError(
                f"action must be a finite array of shape {self.action_space.shape} of real numbers, got {action!r}"
            )
        terminated, truncated = bool(core.ended[0, 0]), bool(core.ended[0, 1])
        info = core.row_info(0)
        if self._chart is not None and not terminated:
            self._record(info)
        return core.obs[0].copy(), float(core.reward[0]), terminated, truncated, info

    def _record(self, info: dict[str, Any]) -> None:
        self._chart.append(info["time_s"], info["state"], self.core.measured[0].copy(), info["reference"],
                           info["u_applied"])  # fmt: skip

    def render(self) -> np.ndarray | None:
        """Strip chart of h and V against the reference, the inputs and the fault onsets."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' to gym.make")
            return None
        if self._chart is None:
            raise gym.error.ResetNeeded("call reset() before render()")
        return self._chart.frame()

    def config(self) -> dict[str, Any]:
        """The resolved configuration of this env, as plain data (for logs and results)."""
        task = self.task
        return {
            "vehicle": self.vehicle.name,
            "scenario": self._base.to_dict(),
            "control_dt": task.control_dt,
            "sim_dt": task.sim_dt,
            "integrator": task.integrator,
            "observation": task.observation,
            "integral": task.integral,
            "include_last_action": task.include_last_action,
            "reference_rate": task.reference_rate,
            "output_rates": task.output_rates,
            "reference_acceleration": task.reference_acceleration,
            "action_mode": task.action_mode,
            "action_rate_per_s": task.action_rate_per_s,
            "plant": task.plant,
            "reward": task.reward,
            "reward_weights": asdict(task.reward_weights),
            "envelope": asdict(task.envelope),
            "action_half_range": task.action_half_range.tolist(),
            "trim_state": self.trim_point.x.tolist(),
            "trim_input": self.trim_point.u.tolist(),
        }


def _new_chart(env: HypersonicEnv, onsets: list[float]) -> Any:
    from hv_envs.rendering import StripChart

    return StripChart(env.vehicle, env.trim_point, env.scenario, onsets)
