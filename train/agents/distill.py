"""A recurrent residual that infers a sensor fault's effect from history, taught by DAgger.

    python -m train.agents.distill --env HypersonicSensorFault-v0 [--seed S] [--iterations N] [--out DIR]
        [--history-only | --innovation-steps] [--episode-s S]

The agent is sb3-contrib's ``RecurrentPPO`` (``MlpLstmPolicy``) as a residual on ``lqr_integral``
(:mod:`train.agents.residual`); its first two actions shift the LQR integrators' input. The shift that
undoes a sensor gain is the innovation of :class:`baselines.dead_reckoning.DeadReckoner`
(measured minus dead-reckoned change of h and V since the episode's start; with it the law *is*
``lqr_dead_reckoning``): a sum over the whole episode that no single observation holds. The
agent sees the env's observation, the law's integral and the innovation's last step (measured
minus predicted rate, ``innovation_steps``) — **not** the innovation: it must keep the sum in
its LSTM. It is taught to by DAgger (Ross, Gordon and Bagnell 2011): iteration 0
flies the target shift itself, every later one flies the LSTM's own shift; every step of each
row's first episode is labelled with the innovation of the inputs actually flown (the law's
reckoner), the data aggregated, and the actor's mean regressed on all of it by truncated back-propagation through
time. The residual inputs are taught zero. What the agent has inferred is then its output:
:func:`inference_error` compares it with the innovation of the same flight. An interrupted run
(Ctrl-C at once, SIGTERM at the next iteration's start) saves its model and says in ``config.json``
where it stopped; it does not resume.

Each iteration is scored on the validation set (:mod:`train.agents.validation`), iteration 0's row
before any training (the zero residual: ``lqr_integral``); the lowest score is kept in ``best/``.
The run directory is laid out as ``python -m train.agents.sb3``'s (``config.json``, ``validation.csv``,
``best/``, ``model.zip``, ``obs_normalization.json``): the zoo and ``train.leaderboard.seeds ship`` read it.
No reward is used: RL fine-tuning of the distilled agent (RecurrentPPO's own updates) is not
done here. Settings: ``train/hyperparams/distill.yml``.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import hv_envs
from train.agents.stopping import StopRequest
from train.eval.provenance import git_revision

__all__ = ["INFERENCE_SCENARIOS", "DistillArgs", "InnovationLabels", "distill", "inference_error", "main", "run_config"]

#: Test scenarios on which :func:`inference_error` compares the agent's shift with the innovation.
INFERENCE_SCENARIOS = ("nominal", "seed000_sensor_gain", "seed001_sensor_gain")


@dataclass
class DistillArgs:
    """Arguments of one distillation run."""

    env: str = "HypersonicSensorFault-v0"
    """Registered hv_envs id with a sensor fault target."""
    seed: int = 0
    """Seed of torch/numpy and (plus the rank) of every training env."""
    iterations: int | None = None
    """DAgger iterations (default: the file's ``distill.iterations``)."""
    out: str | None = None
    """Run directory; default runs/distill/recurrent_ppo_residual_<env>_s<seed>."""
    config: str | None = None
    """Hyper-parameter file; default train/hyperparams/distill.yml."""
    innovation_steps: bool | None = None
    """Observe the innovation's last step (``ResidualLaw(innovation_steps=...)``); None: the file's."""
    episode_s: float | None = None
    """Training episode length (s), each row flying one per iteration; None: the file's."""


def _vec_env_wrapper() -> type:
    from stable_baselines3.common.vec_env import VecEnvWrapper

    return VecEnvWrapper


class InnovationLabels(_vec_env_wrapper()):
    """Strips the innovation columns of a :class:`~train.agents.residual.ResidualVecEnv` and keeps them as labels.

    The wrapped env's law must have ``innovations=True`` (the last two observation columns);
    the agent sees the rest, ``labels`` holds the innovation of the latest observation (N, 2).
    """

    def __init__(self, venv: Any) -> None:
        from gymnasium import spaces

        if not getattr(venv.law, "innovations", False):
            raise ValueError("InnovationLabels needs a ResidualVecEnv whose law has innovations=True")
        n = venv.observation_space.shape[0] - 2
        super().__init__(venv, observation_space=spaces.Box(-np.inf, np.inf, (n,), np.float32))
        self.labels = np.zeros((venv.num_envs, 2))

    def reset(self) -> np.ndarray:
        return self._split(self.venv.reset())

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        for info in infos:
            if "terminal_observation" in info:
                info["terminal_observation"] = info["terminal_observation"][:-2]
        return self._split(obs), rewards, dones, infos

    def _split(self, obs: np.ndarray) -> np.ndarray:
        self.labels = np.asarray(obs[:, -2:], dtype=float)
        return obs[:, :-2]


def _target(labels: np.ndarray, ref_bound: float, n_act: int) -> np.ndarray:
    """The residual action that makes the law ``lqr_dead_reckoning``: shift = innovation, inputs 0."""
    out = np.zeros((labels.shape[0], n_act), dtype=np.float32)
    out[:, : labels.shape[1]] = np.clip(labels / ref_bound, -1.0, 1.0)
    return out


def _rollout(model: Any, venv: Any, steps: int, expert: bool) -> dict[str, np.ndarray]:
    """Fly ``steps`` steps from a reset of every row: observations, labels, and the first-episode mask, (N, T, .).

    Only each row's first episode is kept (``mask``): a sequence then never restarts inside, so
    the LSTM runs over whole chunks at once.
    """
    labels_env = venv.venv  # VecNormalize -> InnovationLabels
    venv.reset()
    raw = venv.get_original_obs()
    n = raw.shape[0]
    running, starts = np.ones(n, dtype=bool), np.ones(n, dtype=bool)
    memory = None
    ref_bound = labels_env.venv.law.ref_bound
    obs, labels, mask = [], [], []
    for _ in range(steps):
        target = _target(labels_env.labels, ref_bound, venv.action_space.shape[0])
        obs.append(raw.copy())
        labels.append(target)
        mask.append(running.copy())
        if expert:
            action = target
        else:
            action, memory = model.predict(
                venv.normalize_obs(raw), state=memory, episode_start=starts, deterministic=True
            )
        _, _, dones, _ = venv.step(action)
        raw = venv.get_original_obs()
        starts = dones.astype(bool)
        running &= ~starts
    return {k: np.stack(v, axis=1) for k, v in (("obs", obs), ("labels", labels), ("mask", mask))}


def _actor_mean(policy: Any, obs: Any, state: tuple[Any, Any]) -> tuple[Any, tuple[Any, Any]]:
    """The actor's mean action over whole sequences ``obs`` (K, L, m) from LSTM ``state``: (K * L, n_act)."""
    import torch as th

    features = policy.extract_features(obs.reshape(-1, obs.shape[2]), policy.pi_features_extractor)
    no_starts = th.zeros(features.shape[0])
    latent, state = policy._process_sequence(features, state, no_starts, policy.lstm_actor)
    return policy.action_net(policy.mlp_extractor.forward_actor(latent)), state


def _fit(
    model: Any, data: list[dict[str, np.ndarray]], normalize: Any, settings: dict[str, Any], lr: float, rng
) -> float:
    """Regress the actor's mean on the aggregated labels by truncated BPTT; return the last tenth's mean loss.

    ``settings["gradient_steps"]`` Adam steps, one per ``chunk`` steps of a batch of
    ``batch_sequences`` whole sequences drawn from all iterations' data, each batch flown chunk
    by chunk with the LSTM state carried (detached) from one chunk to the next; the loss is the
    squared error over the steps of each row's first episode.
    """
    import torch as th

    policy = model.policy
    obs = th.as_tensor(np.concatenate([normalize(d["obs"]) for d in data]))  # (S, T, m)
    target = th.as_tensor(np.concatenate([d["labels"] for d in data]))
    mask = th.as_tensor(np.concatenate([d["mask"] for d in data]).astype(np.float32))
    n_seq, length = obs.shape[:2]
    chunk, batch = int(settings["chunk"]), min(int(settings["batch_sequences"]), n_seq)
    critic = ("lstm_critic", "value_net", "mlp_extractor.value", "vf_features_extractor", "log_std")
    actor = [p for name, p in policy.named_parameters() if not name.startswith(critic)]
    optimizer = th.optim.Adam(actor, lr=lr)
    hidden = policy.lstm_actor.hidden_size
    losses: list[float] = []
    updates = int(settings["gradient_steps"])
    while len(losses) < updates:
        rows = th.as_tensor(rng.choice(n_seq, size=batch, replace=False))
        state = (th.zeros(1, batch, hidden), th.zeros(1, batch, hidden))
        for t0 in range(0, length, chunk):
            weight = mask[rows, t0 : t0 + chunk].reshape(-1, 1)
            if float(weight.sum()) == 0.0:
                break  # every row of the batch has ended its first episode
            mean, state = _actor_mean(policy, obs[rows, t0 : t0 + chunk], state)
            loss = _masked_mse(mean, target[rows, t0 : t0 + chunk], weight)
            optimizer.zero_grad()
            loss.backward()
            th.nn.utils.clip_grad_norm_(actor, 1.0)
            optimizer.step()
            state = (state[0].detach(), state[1].detach())
            losses.append(float(loss.detach()))
    return float(np.mean(losses[-max(updates // 10, 1) :]))


def _mse(model: Any, data: dict[str, np.ndarray], normalize: Any, rows: int = 32) -> float:
    """The actor's mean squared error over the first episodes of ``rows`` sequences of one rollout (no update)."""
    import torch as th

    obs = th.as_tensor(normalize(data["obs"][:rows]))
    hidden = model.policy.lstm_actor.hidden_size
    state = (th.zeros(1, obs.shape[0], hidden), th.zeros(1, obs.shape[0], hidden))
    weight = th.as_tensor(data["mask"][:rows].astype(np.float32)).reshape(-1, 1)
    with th.no_grad():
        mean, _ = _actor_mean(model.policy, obs, state)
        return float(_masked_mse(mean, th.as_tensor(data["labels"][:rows]), weight))


def _masked_mse(mean: Any, target: Any, weight: Any) -> Any:
    """Squared error of ``mean`` (K * L, n) against ``target`` (K, L, n), averaged over the steps ``weight`` keeps."""
    error = (mean - target.reshape(mean.shape)) ** 2
    return (error * weight).sum() / (weight.sum() * error.shape[1])


def open_forget_gates(lstm: Any, bias: float) -> None:
    """Set the forget gates' bias of ``lstm`` so the cell state starts as a near-perfect integrator.

    The innovation is a sum over the whole episode (1200-2000 steps); a cell keeps its value for
    about ``1 / (1 - sigmoid(bias))`` steps (bias 9: 8100), and the 100-step chunks of truncated
    back-propagation cannot teach a longer memory than they see (Jozefowicz, Zaremba and
    Sutskever 2015 open the gates for the same reason, with bias 1).
    """
    import torch as th

    h = lstm.hidden_size
    with th.no_grad():
        for name, parameter in lstm.named_parameters():
            if name.startswith("bias_"):
                parameter[h : 2 * h] = bias if name.startswith("bias_ih") else 0.0


def _settings(args: DistillArgs) -> dict[str, Any]:
    from train.agents.sb3 import HYPERPARAMS_DIR, TrainArgs, load_hyperparams

    path = Path(args.config) if args.config else HYPERPARAMS_DIR / "distill.yml"
    return load_hyperparams(TrainArgs(env=args.env, config=str(path)))


def _set_episode_length(hp: dict[str, Any], episode_s: float, control_dt: float) -> None:
    """Training episodes of ``episode_s`` seconds: the training distribution's and the rollout's length."""
    steps = round(episode_s / control_dt)
    if not (math.isfinite(episode_s) and steps >= 1):
        raise ValueError(f"episode_s={episode_s!r} is not allowed; allowed: at least one control period")
    (wrapper,) = [w for w in hp["env_wrapper"] if "train.agents.training_env.TrainingDistribution" in w]
    wrapper["train.agents.training_env.TrainingDistribution"]["episode_s"] = float(episode_s)
    hp["distill"]["rollout_steps"] = steps


def _set_aside_unfinished(out: Path) -> None:
    """A finished run is refused; an interrupted one moves to ``out/interrupted``.

    A distillation takes minutes and does not resume: it starts over, keeping what the
    interrupted attempt wrote (its ``config.json`` says where it stopped).
    """
    config = out / "config.json"
    if config.is_file() and json.loads(config.read_text()).get("finished"):
        raise ValueError(f"out={str(out)!r} holds a finished run; choose another directory")
    leftovers = [p for p in (out / "validation.csv", out / "best", config) if p.exists()]
    if leftovers:
        (out / "interrupted").mkdir(parents=True, exist_ok=True)
        for path in leftovers:
            path.rename(out / "interrupted" / path.name)
    out.mkdir(parents=True, exist_ok=True)


def run_config(
    args: DistillArgs, hyperparams: dict[str, Any], env_kwargs: dict[str, Any], residual: dict[str, Any]
) -> dict[str, Any]:
    """What a run's ``config.json`` records before it starts (train.agents.sb3's layout, plus ``method``)."""
    return {
        "args": {**asdict(args), "algo": "recurrent_ppo"},
        "hyperparams": hyperparams,
        "env_kwargs": env_kwargs,
        "residual": residual,
        "method": "DAgger distillation of the dead-reckoning innovation (train.agents.distill)",
        "package_version": hv_envs.__version__,
        "git_revision": git_revision(),
        "finished": False,
    }


def _write_config(config: dict[str, Any], out: Path) -> None:
    for directory in (out, out / "best"):
        if directory.is_dir():
            (directory / "config.json").write_text(json.dumps(config, indent=2, sort_keys=True, default=str))


def distill(args: DistillArgs) -> Path:
    """Run one distillation; return the run directory."""
    import torch as th
    from sb3_contrib import RecurrentPPO
    from stable_baselines3.common.utils import set_random_seed
    from stable_baselines3.common.vec_env import VecNormalize

    from train.agents.residual import ResidualLaw, ResidualVecEnv, zero_last_layer
    from train.agents.sb3 import (
        _save_run,
        _wrappers,
        default_env_kwargs,
        make_batched_act,
        make_vec_env,
        parse_hyperparameter,
    )
    from train.agents.validation import ValidationLog, validation_score

    if args.env not in hv_envs.ENV_IDS or hv_envs.ENV_IDS[args.env].target != "sensor":
        raise ValueError(f"env={args.env!r} is not allowed; allowed: the sensor-fault ids")
    hp = _settings(args)
    if args.episode_s is not None:
        _set_episode_length(hp, args.episode_s, gym.make(args.env).unwrapped.task.control_dt)
    raw_hp = json.loads(json.dumps(hp, default=str))
    settings = dict(hp.pop("distill"))
    iterations = int(args.iterations if args.iterations is not None else settings["iterations"])
    residual = dict(hp.pop("residual"))
    if args.innovation_steps is not None:
        residual["innovation_steps"] = args.innovation_steps
    n_envs = int(hp.pop("n_envs"))
    wrappers = _wrappers(hp.pop("env_wrapper", None))
    env_kwargs = {**default_env_kwargs(args.env), **hp.pop("env_kwargs", {})}
    out = Path(args.out or Path("runs") / "distill" / f"recurrent_ppo_residual_{args.env}_s{args.seed}")
    _set_aside_unfinished(out)

    set_random_seed(args.seed)
    th.set_num_threads(1)
    venv = make_vec_env(args.env, n_envs, args.seed, env_kwargs, wrappers, batched=True)
    law = ResidualLaw(gym.make(args.env, **env_kwargs), innovations=True, **residual)
    venv = VecNormalize(InnovationLabels(ResidualVecEnv(venv, law)), gamma=float(hp.get("gamma", 0.99)))
    model = RecurrentPPO("MlpLstmPolicy", venv, seed=args.seed, device="cpu", verbose=0,
                         **{k: parse_hyperparameter(v) for k, v in hp.items()})  # fmt: skip
    zero_last_layer(model)  # the agent starts as exactly lqr_integral
    if settings.get("forget_bias") is not None:
        open_forget_gates(model.policy.lstm_actor, float(settings["forget_bias"]))
    log = ValidationLog(out)
    rng = np.random.default_rng(args.seed)
    data: list[dict[str, np.ndarray]] = []
    config = run_config(args, raw_hp, env_kwargs, residual)
    _write_config(config, out)
    steps, started, iteration = 0, time.perf_counter(), 0

    with StopRequest() as stop:  # also over the final save: a SIGTERM there waits for it
        try:
            for iteration in range(iterations + 1):
                if stop.requested:
                    raise KeyboardInterrupt
                result = validation_score(args.env, env_kwargs, make_batched_act(model, args.env, env_kwargs, residual))
                log.record({"timesteps": steps, "iteration": iteration, **result}, lambda d: _save_run(model, d))
                print(f"iteration {iteration}: validation {result['score']:.4f} after {steps} env steps", flush=True)
                if iteration == iterations:
                    config["finished"] = True
                    break
                venv.training = iteration == 0  # observation statistics from the target's own flights, then frozen
                data.append(_rollout(model, venv, int(settings["rollout_steps"]), expert=iteration == 0))
                venv.training = False
                unseen = _mse(model, data[-1], venv.normalize_obs)
                steps += n_envs * int(settings["rollout_steps"])
                lr = float(settings["learning_rate"]) * (1.0 - 0.9 * iteration / max(iterations - 1, 1))
                loss = _fit(model, data, venv.normalize_obs, settings, lr, rng)
                n_seq = sum(d["obs"].shape[0] for d in data)
                print(f"  mse on the new flights {unseen:.2e}; fit on {n_seq} sequences: mse {loss:.2e}", flush=True)
        except KeyboardInterrupt:  # Ctrl-C, or a SIGTERM seen at the iteration's start
            print(f"interrupted in iteration {iteration}; saving", flush=True)
            config["stopped_in_iteration"] = iteration
        finally:
            wall = time.perf_counter() - started
            model.num_timesteps = steps
            _save_run(model, out)
            config.update(num_timesteps=steps, wall_time_s=wall, env_steps_per_s=steps / wall)
            _write_config(config, out)
    return out


class _ShiftRecorder:
    """A distilled agent flying a batch, recording its integrator shift and the innovation it stands for."""

    def __init__(self, model_path: Path, env: gym.Env, residual: dict[str, float]) -> None:
        from train.agents.residual import ResidualLaw
        from train.leaderboard.registry import ZooAgent

        self.agent = ZooAgent(model_path, env=env)
        self.law = ResidualLaw(env, innovations=True, **residual)  # the agent's law, plus the innovation
        self.memory: Any = None
        self.shifts: list[np.ndarray] = []
        self.innovations: list[np.ndarray] = []

    def act(self, obs: np.ndarray, starts: np.ndarray) -> np.ndarray:
        if self.law.z.shape[0] != obs.shape[0] or starts.all():
            self.law.reset(obs.shape[0])
        seen = self.law.observe(obs)
        residual, self.memory = self.agent.model.predict(
            self.agent.normalize(seen[:, :-2]), state=self.memory, episode_start=starts, deterministic=True
        )
        scale = np.array([1000.0, 100.0])  # the innovation's scaled units: ft, ft/s
        self.shifts.append(self.law.ref_bound * np.clip(residual[:, :2], -1.0, 1.0) * scale)
        self.innovations.append(seen[:, -2:] * scale)
        return self.law.act(obs, residual)


def inference_error(
    model_path: Path, scenarios: tuple[str, ...] = INFERENCE_SCENARIOS, seeds: tuple[int, ...] = (0, 1, 2)
) -> dict[str, dict[str, float]]:
    """How well a distilled agent's shift matches the innovation it must infer, on test scenarios.

    Flies each scenario's seeds as one batched env with the agent in control (the leaderboard's
    episodes) and compares, at every step, the agent's integrator shift (``ref_bound * a_ref``)
    with the dead-reckoning innovation of the same flight (the shift ``lqr_dead_reckoning``
    would apply). Returns per scenario the RMS of both and of their difference, for h (ft) and
    V (ft/s), over the steps flown before each row's first episode ends.
    """
    from train.agents.validation import first_episodes

    config = json.loads((Path(model_path).parent / "config.json").read_text())
    env_id, env_kwargs = config["args"]["env"], config["env_kwargs"]
    out: dict[str, dict[str, float]] = {}
    for scenario in scenarios:
        recorder = _ShiftRecorder(Path(model_path), gym.make(env_id, **env_kwargs), config["residual"])
        kwargs = {**env_kwargs, "scenario": scenario}
        venv = gym.make_vec(env_id, len(seeds), vectorization_mode="vector_entry_point", **kwargs)
        mask = np.stack([r for *_, r in first_episodes(venv, recorder.act, list(seeds))], axis=1)[..., None]
        venv.close()
        shift, innovation = np.stack(recorder.shifts, axis=1), np.stack(recorder.innovations, axis=1)
        out[scenario] = {}
        for name, value in (("innovation", innovation), ("shift", shift), ("error", shift - innovation)):
            rms = np.sqrt((value**2 * mask).sum(axis=(0, 1)) / mask.sum())
            out[scenario].update({f"{name}_h_ft": float(rms[0]), f"{name}_V_ftps": float(rms[1])})
    return out


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog="python -m train.agents.distill", description=__doc__.splitlines()[0])
    parser.add_argument("--env", default=DistillArgs.env)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--iterations", type=int, default=None)
    parser.add_argument("--out", default=None)
    parser.add_argument("--config", default=None)
    steps = parser.add_mutually_exclusive_group()
    steps.add_argument("--history-only", dest="innovation_steps", action="store_const", const=False,
                       help="withhold the innovation's last step: raw observations only")  # fmt: skip
    steps.add_argument("--innovation-steps", dest="innovation_steps", action="store_const", const=True,
                       help="observe the innovation's last step")  # fmt: skip
    parser.add_argument("--episode-s", type=float, default=None, help="training episode length (s)")
    a = parser.parse_args(argv)
    print(distill(DistillArgs(a.env, a.seed, a.iterations, a.out, a.config, a.innovation_steps, a.episode_s)))


if __name__ == "__main__":
    main()
