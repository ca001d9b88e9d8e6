"""A residual agent: RL on top of ``lqr_integral``, acting where the LQR's integrators cannot fight it.

The base law is the leaderboard's ``lqr_integral`` (:class:`baselines.lqr.LQRIntegralPolicy`,
the same gains): ``u = -Kx x_s - Ki z`` with ``z`` the integral of the scaled measured tracking
error. Added to ``u``, a residual fights that integrator (it integrates the offset away), so the
agent acts in two places instead (:class:`ResidualLaw`):

* on the **integrator's input**: ``z += dt (e_s - ref_bound * a_ref)``, which moves the point the
  loop settles at to ``e_meas = ref_bound * a_ref`` (scaled units: 1 = 1000 ft, 100 ft/s), the
  offset a sensor-gain fault needs and the LQR cannot find, since it sees only measurements;
* on the input, bounded: ``u += input_bound * a_u`` (transients, actuator faults).

The agent's action is ``[a_ref_h, a_ref_V, a_Phi, a_delta_e]`` in ``[-1, 1]``; its observation is
the env's plus the law's own integral ``z / 10 s``. With its last layer initialised to zero
(:func:`zero_last_layer`) the agent starts as exactly ``lqr_integral``. One implementation serves
training (:class:`ResidualVecEnv`, an SB3 ``VecEnvWrapper`` over the batched env), validation and
the leaderboard (:class:`ResidualAgent`, SB3's ``predict``).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from baselines.active_ftc import ActiveFTC
from baselines.policy import rows_matvec

__all__ = [
    "OBSERVER_FEATURES",
    "SERVO_BASES",
    "CriticWarmup",
    "DirectLaw",
    "FTCLaw",
    "ResidualAgent",
    "ResidualLaw",
    "ResidualVecEnv",
    "ServoLaw",
    "law_description",
    "make_law",
    "observes_dead_reckoning",
    "zero_last_layer",
]

#: The servos a :class:`ServoLaw` can stand on, and whether each integrates dead-reckoned h and V.
SERVO_BASES = {"lqr_servo": False, "robust_servo": False, "dead_reckoning_servo": True}

#: How cards and leaderboard descriptions name a pure policy with ``innovations=True``.
OBSERVER_FEATURES = "observing the dead reckoning's integral and innovations"


def observes_dead_reckoning(config: dict[str, Any]) -> bool:
    """Whether a run's config (or a card) is a pure policy observing the dead reckoning (:class:`DirectLaw`).

    Read from its law's description (:func:`make_law`'s): no base law, with innovations.
    """
    law = config.get("law") or {}
    return law.get("base") == "none" and bool(law.get("innovations"))


#: Integral entries of the agent's observation: ``z / INTEGRAL_OBS_S``.
INTEGRAL_OBS_S = 10.0


def _require_bounds(ref_bound: float, input_bound: float) -> None:
    """Refuse a residual law's bounds unless both are finite and >= 0."""
    for name, value in (("ref_bound", ref_bound), ("input_bound", input_bound)):
        if not (np.isfinite(value) and value >= 0):
            raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")


def _bounded(residual: np.ndarray, rows: int, n_act: int) -> np.ndarray:
    """The agent's action as ``(rows, n_act)`` floats clipped to [-1, 1]."""
    return np.clip(np.asarray(residual, dtype=float).reshape(rows, n_act), -1.0, 1.0)


class ResidualLaw:
    """The base LQR with the residual's two entry points, for ``N`` rows at once.

    Parameters
    ----------
    env : gymnasium.Env
        A single env of the training's id and kwargs (``observation="full"``): the LQR is
        designed on its linearization and reads its observation layout.
    ref_bound : float
        Largest shift of the integrator's input, scaled units (1 = 1000 ft, 100 ft/s).
    input_bound : float
        Largest residual input, normalized action units.
    innovations : bool
        Append :meth:`innovation` (measured minus predicted ``[h, V]`` change) to the observation.
    dead_reckoning : bool
        Base law ``lqr_dead_reckoning`` (:class:`baselines.dead_reckoning.DeadReckoningLQR`, its
        integrators on dead-reckoned h, V) instead of ``lqr_integral``.
    innovation_steps : bool
        Append the innovation's change over the last step, per second (measured minus predicted
        rate of ``[h, V]``, scaled units per s), before the innovations: the analytic
        redundancies' residual, whose sum over the episode is the innovation — left to an agent
        with memory (:mod:`train.agents.distill`).
    """

    def __init__(
        self,
        env: gym.Env,
        ref_bound: float = 1.0,
        input_bound: float = 0.2,
        innovations: bool = False,
        dead_reckoning: bool = False,
        innovation_steps: bool = False,
    ) -> None:
        from baselines.dead_reckoning import AnalyticRedundancy, DeadReckoner, require_h_v
        from baselines.lqr import LQRIntegralPolicy

        _require_bounds(ref_bound, input_bound)
        base = env.unwrapped
        if base.task.action_mode != "absolute":
            raise ValueError(f"the residual law needs action_mode='absolute', got {base.task.action_mode!r}")
        lqr = LQRIntegralPolicy(env)
        self.kx, self.ki = lqr.kx, lqr.ki
        reader = lqr.reader
        names = reader.names
        self.x_index = [names.index(f"meas_{s}") for s in lqr.states]
        self.e_index = [names.index(f"err_{c}") for c in lqr.outputs]
        self.x_gain = reader.scales[self.x_index] * lqr.tx_inv  # observation -> the LQR's scaled state
        self.e_gain = reader.scales[self.e_index] * lqr.ty_inv
        self.dt = base.control_dt
        self.ref_bound, self.input_bound = float(ref_bound), float(input_bound)
        self.innovations, self.dead_reckoning = bool(innovations), bool(dead_reckoning)
        self.innovation_steps = bool(innovation_steps)
        self._reckons = self.innovations or self.dead_reckoning or self.innovation_steps
        if self._reckons:
            require_h_v(lqr.outputs, "the residual law with innovations, innovation_steps or dead_reckoning")
        self.n_obs = len(names) + len(self.e_index) + 2 * (self.innovations + self.innovation_steps)
        self.n_act = len(self.e_index) + self.kx.shape[0]
        self.z = np.zeros((0, len(self.e_index)))
        self.reckoner = DeadReckoner(AnalyticRedundancy(env), self.dt)
        self.last_innovation = np.zeros((0, 2))

    def reset(self, n: int, rows: np.ndarray | None = None) -> None:
        """Zero the integral (and the innovations) of ``rows`` (all rows if ``None``) of a batch of ``n``."""
        if self.z.shape[0] != n or rows is None:
            self.z, self.last_innovation = np.zeros((n, len(self.e_index))), np.zeros((n, 2))
        else:
            self.z[rows], self.last_innovation[rows] = 0.0, 0.0
        self.reckoner.reset(n, rows)

    def observe(self, obs: np.ndarray, rows: np.ndarray | slice = slice(None)) -> np.ndarray:
        """The agent's observation of ``rows``: the env's, ``z / 10 s``, then what is enabled.

        ``(K, m) -> (K, m + 2)``, plus 2 columns for the innovation steps, plus 2 for
        :meth:`innovation` (last).
        """
        parts = [obs, self.z[rows] / INTEGRAL_OBS_S]
        if self.innovation_steps or self.innovations:
            innovation = self.innovation(obs, rows)
        if self.innovation_steps:
            parts.append((innovation - self.last_innovation[rows]) / self.dt)
        if self.innovations:
            parts.append(innovation)
        return np.concatenate(parts, axis=1).astype(np.float32)

    def innovation(self, obs: np.ndarray, rows: np.ndarray | slice = slice(None)) -> np.ndarray:
        """Measured minus predicted change of ``[h, V]`` since the episode's start, scaled (1000 ft, 100 ft/s).

        The integrated analytic redundancies of :class:`baselines.dead_reckoning.AnalyticRedundancy`.
        With healthy angle sensors and a gain ``f`` on a channel, the channel's innovation is
        ``(f - 1)`` times its true change: exactly the integrator-input shift (``ref_bound * a_ref``)
        that makes the loop settle on the TRUE reference, so a *linear* residual can undo the gain
        (``dead_reckoning=True`` subtracts it in the base law itself: ``lqr_dead_reckoning``).
        ``(K, m) -> (K, 2)``.
        """
        return self.reckoner.innovation(self._scaled_state(obs), rows)

    def _scaled_state(self, obs: np.ndarray) -> np.ndarray:
        return np.asarray(obs, dtype=float)[:, self.x_index] * self.x_gain

    def act(self, obs: np.ndarray, residual: np.ndarray) -> np.ndarray:
        """The env action for the env observation ``obs`` and the agent's action; advances ``z``."""
        residual = _bounded(residual, obs.shape[0], self.n_act)
        x = self._scaled_state(obs)
        p = len(self.e_index)
        u = -rows_matvec(self.kx, x) - rows_matvec(self.ki, self.z) + self.input_bound * residual[:, p:]
        u = np.clip(u, -1.0, 1.0)
        self.advance(obs, u, self.ref_bound * residual[:, :p], x)
        return u.astype(np.float32)

    def advance(self, obs: np.ndarray, u: np.ndarray, shift: np.ndarray | float, x: np.ndarray | None = None) -> None:
        """One step of the law's state: ``z += dt (e_s - shift [- innovation])``, the dead reckoning with ``u``.

        ``obs`` ``(N, m)`` the env observation, ``u`` ``(N, n_u)`` the applied normalized input,
        ``shift`` ``(N, 2)`` (or a scalar) the integrator-input shift (scaled units), ``x`` the scaled state if
        already computed.
        """
        x = self._scaled_state(obs) if x is None else x
        e = np.asarray(obs, dtype=float)[:, self.e_index] * self.e_gain
        if self._reckons:
            innovation = self.reckoner.innovation(x)
            self.last_innovation = innovation
            if self.dead_reckoning:
                shift = shift + innovation
            self.reckoner.advance(x, u)
        self._integrate(self.dt * (e - shift))

    def _integrate(self, increment: np.ndarray) -> None:
        """Add one step's input to the integral (a servo freezes a channel that would deepen a saturation)."""
        self.z = self.z + increment


class ServoLaw(ResidualLaw):
    """:class:`ResidualLaw` on a two-degree-of-freedom servo (:class:`baselines.servo.LQRServoPolicy`).

    The base action is the servo's ``u* - Kx (x - x*) - Ki z`` (its feedforward of the reference
    and its derivatives, its gains), the integral under the servo's conditional integration; the
    agent acts where it acts on ``lqr_integral``: a shift of the integrator's input and a bounded
    input. With a zero residual the law IS the servo.

    Parameters
    ----------
    env : gymnasium.Env
        Full observation with the reference derivatives (:func:`baselines.linear.reference_env_kwargs`).
    base : str
        A key of :data:`SERVO_BASES`.
    ref_bound, input_bound, innovations : see :class:`ResidualLaw`
    """

    def __init__(self, env: gym.Env, base: str, ref_bound: float = 1.0, input_bound: float = 0.2,
                 innovations: bool = False) -> None:  # fmt: skip
        from baselines.servo import LQRServoPolicy, cached_robust_servo_gains

        if base not in SERVO_BASES:
            raise ValueError(f"base={base!r} is not allowed; allowed: {sorted(SERVO_BASES)}")
        super().__init__(env, ref_bound, input_bound, innovations=innovations, dead_reckoning=SERVO_BASES[base])
        gains = None if base == "lqr_servo" else cached_robust_servo_gains(env)
        servo = LQRServoPolicy(env, gains=gains)
        self.kx, self.ki, self.feedforward = servo.kx, servo.ki, servo.feedforward
        self.acceleration = np.zeros((0, len(self.e_index)))
        self._command = np.zeros((0, self.kx.shape[0]))

    def reset(self, n: int, rows: np.ndarray | None = None) -> None:
        """:meth:`ResidualLaw.reset`, and the servo's lag on the reference acceleration."""
        if self.acceleration.shape[0] != n or rows is None:
            self.acceleration = np.zeros((n, len(self.e_index)))
        else:
            self.acceleration[rows] = 0.0
        super().reset(n, rows)

    def act(self, obs: np.ndarray, residual: np.ndarray) -> np.ndarray:
        """The env action for the env observation ``obs`` and the agent's action; advances the law."""
        residual = _bounded(residual, obs.shape[0], self.n_act)
        x = self._scaled_state(obs)
        p = len(self.e_index)
        derivs, self.acceleration = self.feedforward.terms(np.asarray(obs, dtype=float), self.acceleration)
        x_star, u_star = self.feedforward.evaluate(derivs)
        command = u_star - rows_matvec(self.kx, x - x_star) - rows_matvec(self.ki, self.z)
        command = command + self.input_bound * residual[:, p:]
        self._command = command
        u = np.clip(command, -1.0, 1.0)
        self.advance(obs, u, self.ref_bound * residual[:, :p], x)
        return u.astype(np.float32)

    def _integrate(self, increment: np.ndarray) -> None:
        from baselines.linear import conditional_integration

        self.z = conditional_integration(self.z, increment, self._command, -self.ki)


class FTCLaw:
    """:class:`ResidualLaw`'s two entry points on the active FTC (:class:`baselines.active_ftc.ActiveFTC`).

    The base action is ``active_ftc``'s: its fault detection, identification and re-designed servo,
    its sensor corrections. The agent acts where it acts on the other laws, inside the FTC's loop,
    so that the FTC sees its own full command and does not read the residual as a fault:

    * the integrators' input ``e - shift`` with ``shift = ref_bound * a_ref`` (scaled units), after
      the FTC's own sensor correction;
    * ``input_bound * a_u`` added to the law's command before the believed actuator's range and
      hold (a stuck input stays held; a rate-limited one is left to the FTC).

    Its observation is the env's and the FTC's integral ``/ 10 s``, as on the servos. Not the FTC's
    belief of the inputs: its offsets barely move over the training faults (standard deviation
    0.001-0.007 on the rigid actuator id), so the training's normalization blows up the ones the FTC
    identifies on a fault about zero deflection (z-scores of 200), and a residual that observed them
    took a validation score from 0.030 to 0.14 in two ARS iterations. With a zero residual the law IS
    ``active_ftc``.

    Parameters
    ----------
    env : gymnasium.Env
        Full observation with the reference derivatives (:func:`baselines.linear.reference_env_kwargs`).
    ref_bound, input_bound : see :class:`ResidualLaw`
    """

    innovations = False

    def __init__(self, env: gym.Env, ref_bound: float = 1.0, input_bound: float = 0.2) -> None:
        _require_bounds(ref_bound, input_bound)
        self.ftc = _ResidualFTC(env)
        self.ref_bound, self.input_bound = float(ref_bound), float(input_bound)
        self._p, self._m = len(self.ftc.outputs), self.ftc.plant.B.shape[1]
        self.n_obs = int(np.prod(env.observation_space.shape)) + self._p
        self.n_act = self._p + self._m
        self.ftc.restart(0)

    @property
    def z(self) -> np.ndarray:
        """The FTC's integral ``(N, p)``: the batch the law is sized to."""
        return self.ftc.state["integral"]

    def reset(self, n: int, rows: np.ndarray | None = None) -> None:
        """Start the FTC afresh on ``rows`` (all rows if ``None``) of a batch of ``n``."""
        self.ftc.restart(n, None if rows is None else np.asarray(rows))

    def observe(self, obs: np.ndarray, rows: np.ndarray | slice = slice(None)) -> np.ndarray:
        """The agent's observation of ``rows``: the env's and ``z / 10 s``, ``(K, m + p)``."""
        return np.concatenate([obs, self.z[rows] / INTEGRAL_OBS_S], axis=1).astype(np.float32)

    def act(self, obs: np.ndarray, residual: np.ndarray) -> np.ndarray:
        """The env action for the env observation ``obs`` and the agent's action; advances the FTC."""
        residual = _bounded(residual, obs.shape[0], self.n_act)
        self.ftc.shift = self.ref_bound * residual[:, : self._p]
        self.ftc.input_residual = self.input_bound * residual[:, self._p :]
        return self.ftc.predict(obs)[0]


class _ResidualFTC(ActiveFTC):
    """``active_ftc`` with :class:`FTCLaw`'s entry points ``shift`` (N, p) and ``input_residual`` (N, m)."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env, name="active_ftc")
        self.shift: np.ndarray | float = 0.0
        self.input_residual: np.ndarray | float = 0.0

    def _reconfigure(self, observation, x, error, state):
        x, error = super()._reconfigure(observation, x, error, state)
        return x, error - self.shift

    def _command(self, v, last, d):
        return super()._command(v + np.where(d["rated"], 0.0, self.input_residual), last, d)


class DirectLaw:
    """No base law: the agent's action is the env's action (:class:`ResidualLaw`'s interface, for pure RL).

    Parameters
    ----------
    env : gymnasium.Env
        A single env of the training's id and kwargs.
    innovations : bool
        Extend the observation with features of an observer, not a control law: the dead-reckoned
        error integral ``z = integral(e_s - nu) dt`` (``z / 10 s``) and the innovation ``nu``
        (:meth:`ResidualLaw.innovation`, measured minus dead-reckoned ``[h, V]`` change), both
        computed from the measurements and the agent's own applied actions. They make a sensor
        gain on h, V observable to a memoryless policy, which still learns every gain itself
        (``M = 0`` holds trim); the same columns as a ``lqr_dead_reckoning`` residual's.
    """

    def __init__(self, env: gym.Env, innovations: bool = False) -> None:
        self.innovations = bool(innovations)
        self.n_act = int(np.prod(env.action_space.shape))
        # the residual law's scaled reading and integral, its gains never used (no base action)
        self._observer = ResidualLaw(env, 0.0, 0.0, innovations=True, dead_reckoning=True) if innovations else None
        self.n_obs = self._observer.n_obs if self._observer else int(np.prod(env.observation_space.shape))
        self._empty = np.zeros((0, 0))

    @property
    def z(self) -> np.ndarray:
        """The observer's integral ``(N, 2)`` (``(N, 0)`` without innovations): the batch the law is sized to."""
        return self._observer.z if self._observer else self._empty

    def reset(self, n: int, rows: np.ndarray | None = None) -> None:
        """Size the law state to a batch of ``n``; restart the observer on ``rows`` (all if ``None``)."""
        if self._observer:
            self._observer.reset(n, rows)
        else:
            self._empty = np.zeros((n, 0))

    def observe(self, obs: np.ndarray, rows: np.ndarray | slice = slice(None)) -> np.ndarray:
        """The env's observation ``(K, m) -> (K, m)``, with innovations ``(K, m + 4)``."""
        if self._observer:
            return self._observer.observe(obs, rows)
        return np.asarray(obs, dtype=np.float32)

    def act(self, obs: np.ndarray, action: np.ndarray) -> np.ndarray:
        """The agent's action clipped to ``[-1, 1]``, ``(K, n_act)``; advances the observer with it."""
        u = np.clip(np.asarray(action, dtype=float).reshape(obs.shape[0], self.n_act), -1.0, 1.0)
        if self._observer:
            self._observer.advance(obs, u, 0.0)
        return u.astype(np.float32)


Law = ResidualLaw | ServoLaw | FTCLaw | DirectLaw


def make_law(env: gym.Env, law: dict[str, Any]) -> Law:
    """The law a policy acts on, from its saved description (``base`` absent: ``lqr_integral``).

    ``law`` holds ``base`` (``"lqr_integral"``, ``"lqr_dead_reckoning"``, a servo of
    :data:`SERVO_BASES`, ``"active_ftc"`` or ``"none"``), the residual bounds ``ref_bound`` and
    ``input_bound`` (not for ``"none"``) and ``innovations``: what an ARS ``policy.npz`` and an
    SB3 run's ``config.json`` (key ``law``) save.
    """
    base = law.get("base", "lqr_integral")
    if base == "none":
        return DirectLaw(env, innovations=bool(law.get("innovations", False)))
    if base == "active_ftc":
        return FTCLaw(env, float(law["ref_bound"]), float(law["input_bound"]))
    if base in SERVO_BASES:
        return ServoLaw(env, base, float(law["ref_bound"]), float(law["input_bound"]),
                        innovations=bool(law.get("innovations", False)))  # fmt: skip
    return ResidualLaw(
        env,
        ref_bound=float(law["ref_bound"]),
        input_bound=float(law["input_bound"]),
        innovations=bool(law.get("innovations", False)),
        dead_reckoning=base == "lqr_dead_reckoning",
    )


def law_description(residual: dict[str, float] | None, dead_reckoning: bool) -> dict[str, Any] | None:
    """What the agent acts through (:func:`train.agents.residual.make_law`'s description), None: the env directly.

    A residual on ``lqr_integral`` with the ``residual`` bounds, or (``dead_reckoning``) no base law
    and the observer's features in the observation.
    """
    if residual is not None and dead_reckoning:
        raise ValueError("residual and dead_reckoning are not allowed together (a residual's law observes itself)")
    if dead_reckoning:
        return {"base": "none", "innovations": True}
    return None if residual is None else {"base": "lqr_integral", **residual}


def _vec_env_wrapper() -> type:
    from stable_baselines3.common.vec_env import VecEnvWrapper

    return VecEnvWrapper


class ResidualVecEnv(_vec_env_wrapper()):
    """SB3 ``VecEnvWrapper``: the agent's actions go through :class:`ResidualLaw` into the env."""

    def __init__(self, venv: Any, law: ResidualLaw) -> None:
        from gymnasium import spaces

        self.law = law
        obs_space = spaces.Box(-np.inf, np.inf, (law.n_obs,), np.float32)
        act_space = spaces.Box(-1.0, 1.0, (law.n_act,), np.float32)
        super().__init__(venv, observation_space=obs_space, action_space=act_space)
        self._obs: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        self._obs = self.venv.reset()
        self.law.reset(self.num_envs)
        return self.law.observe(self._obs)

    def step_async(self, actions: np.ndarray) -> None:
        self.venv.step_async(self.law.act(self._obs, actions))

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        done_rows = np.flatnonzero(dones)
        for i in done_rows:  # the terminal observation with the integral it ended with
            infos[i]["terminal_observation"] = self.law.observe(infos[i]["terminal_observation"][None], [i])[0]
        if done_rows.size:
            self.law.reset(self.num_envs, done_rows)
        self._obs = obs
        return self.law.observe(obs), rewards, dones, infos


def zero_last_layer(model: Any) -> None:
    """Make an SB3 actor's mean action exactly zero at start (PPO/A2C ``action_net``; SAC/TD3 ``mu``)."""
    import torch

    policy = model.policy
    layers = []
    if hasattr(policy, "action_net"):
        layers.append(policy.action_net)
    actor = getattr(policy, "actor", None)
    if actor is not None:
        mu = getattr(actor, "mu", None)
        layers.append(mu[-2] if isinstance(mu, torch.nn.Sequential) else mu)
        target = getattr(policy, "actor_target", None)
        if target is not None:
            tmu = target.mu
            layers.append(tmu[-2] if isinstance(tmu, torch.nn.Sequential) else tmu)
    if not layers:
        raise ValueError(f"no last actor layer found on {type(policy).__name__}")
    with torch.no_grad():
        for layer in layers:
            layer.weight.zero_()
            layer.bias.zero_()


def _callback_base() -> type:
    from stable_baselines3.common.callbacks import BaseCallback

    return BaseCallback


class CriticWarmup(_callback_base()):
    """Hold the actor's last layer at zero for the first ``steps`` env steps while the critic learns.

    A residual agent starts as its base law; PPO's first updates, driven by an untrained value
    function, would only move it away at random (measured: the validation score of a
    ``lqr_integral`` residual went from 0.107 to 0.157 in the first 200k steps without warm-up).
    """

    def __init__(self, steps: int) -> None:
        super().__init__(verbose=0)
        self.steps = int(steps)

    def _on_rollout_start(self) -> None:
        if self.num_timesteps < self.steps:
            zero_last_layer(self.model)

    def _on_step(self) -> bool:
        return True


class ResidualAgent:
    """A trained residual agent as a leaderboard policy (SB3's ``predict`` on the env's observation).

    Parameters
    ----------
    model : stable_baselines3 model
        The trained agent.
    law : ResidualLaw
        The base law with the training's bounds.
    normalize : callable
        The training's observation normalization (``VecNormalize.normalize_obs``) or identity.

    A recurrent model (sb3-contrib ``RecurrentPPO``) keeps its LSTM states here between calls;
    ``episode_start`` resets them with the law's integral.
    """

    def __init__(self, model: Any, law: ResidualLaw, normalize: Any) -> None:
        self.model, self.law, self.normalize = model, law, normalize
        self._memory: Any = None  # a recurrent model's LSTM states (None for the others)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        batch = obs[None] if single else obs
        n = batch.shape[0]
        starts = np.zeros(n, dtype=bool) if episode_start is None else np.atleast_1d(episode_start).astype(bool)
        if self.law.z.shape[0] != n:
            self.law.reset(n)
            self._memory, starts = None, np.ones(n, dtype=bool)
        elif starts.any():
            self.law.reset(n, np.flatnonzero(starts))
        seen = self.normalize(self.law.observe(batch))
        residual, self._memory = self.model.predict(
            seen, state=self._memory, episode_start=starts, deterministic=deterministic
        )
        action = self.law.act(batch, residual)
        return (action[0] if single else action), None
