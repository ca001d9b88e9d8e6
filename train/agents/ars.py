"""Augmented Random Search for a linear residual on ``lqr_integral``, every candidate a row of one batch.

    python -m train.agents.ars --env HypersonicActuatorFault-v0 [--iterations 150] [--seed 0] [--out DIR] [--resume]

ARS (Mania, Guy and Recht 2018, "Simple random search provides a competitive approach to
reinforcement learning", V1-t) perturbs the weights ``M`` of a linear policy along ``K`` random
directions, flies ``M + sigma d_k`` and ``M - sigma d_k``, and steps along the differences of the
returns of the best ``b`` directions, scaled by their standard deviation. Here the policy is the
residual of :class:`train.agents.residual.ResidualLaw` (``a = clip(M [z; 1], -1, 1)`` with ``z`` the
agent's observation normalized by statistics of the base law's own flights, fixed at the first
iteration), so ``M = 0`` is exactly ``lqr_integral`` and every candidate stays near a stabilizing
law. Two choices make it cheap and its gradient sharp on this benchmark:

* every candidate of an iteration is a row of one :class:`~hv_envs.envs.vector.HypersonicVectorEnv`
  (``2 K E`` rows, ``E`` episodes per direction), stepped together;
* the ``+`` and ``-`` rows of a direction fly the same training episode (same seed: the same fault
  set, fault draws and command from :class:`train.agents.training_env.TrainingSampler`): common random
  numbers, so a return difference measures the direction, not the draw.

Checkpoints are chosen on the validation set (:mod:`train.agents.validation`), like every agent of the
campaign; the run directory holds ``policy.npz`` (last), ``best/policy.npz`` (lowest validation
score), ``validation.csv``, ``progress.csv`` and ``config.json``.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import hv_envs
from baselines.policy import rows_matvec
from train.agents.residual import SERVO_BASES, Law, ResidualAgent, make_law
from train.agents.training_env import TrainingSampler
from train.agents.validation import ValidationLog, append_row, first_episodes, validation_score
from train.eval.provenance import git_revision

__all__ = [
    "ARSArgs",
    "BASES",
    "LinearResidual",
    "load_policy",
    "train",
]

#: The base laws that read the reference's rate and acceleration (the servos' feedforward).
REFERENCE_BASES = (*SERVO_BASES, "active_ftc")
#: What an ARS linear policy can act on.
BASES = ("lqr_integral", "lqr_dead_reckoning", *REFERENCE_BASES, "none")


@dataclass
class ARSArgs:
    """Arguments of one ARS run (defaults: the campaign's recipe)."""

    env: str = "HypersonicActuatorFault-v0"
    iterations: int = 150
    directions: int = 32
    top: int = 16
    episodes: int = 2
    """Training episodes per direction (each flown by its + and - rows)."""
    step_size: float = 0.005
    noise: float = 0.005
    """Perturbation scale of the weights (normalized features): about 0.02 of residual action (20 ft of target)."""
    ref_bound: float = 1.0
    """Authority on the integrator's input (scaled units; 0.3 in the ablation: far less gain, see the campaign)."""
    input_bound: float = 0.2
    base: str = "lqr_integral"
    """The law the linear policy acts on: a residual on ``"lqr_integral"``, ``"lqr_dead_reckoning"``
    (:class:`baselines.dead_reckoning.DeadReckoningLQR`), a servo of
    :data:`train.agents.residual.SERVO_BASES` (:class:`train.agents.residual.ServoLaw`) or
    ``"active_ftc"`` (:class:`train.agents.residual.FTCLaw`), or ``"none"`` (pure RL, ``M = 0`` holds trim)."""
    innovations: bool = False
    """Observe :meth:`train.agents.residual.ResidualLaw.innovation` (measured minus predicted h, V change); a pure
    policy (``base="none"``) also the dead-reckoned error integral (:class:`train.agents.residual.DirectLaw`)."""
    episode_s: float | None = None
    """Training episode length, s (``None``: 60 s rigid, 100 s flexible, the campaign's recipe)."""
    seed: int = 0
    validate_every: int = 5
    out: str | None = None
    resume: bool = False

    def __post_init__(self) -> None:
        for name in ("iterations", "directions", "top", "episodes", "validate_every"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        if self.top > self.directions:
            raise ValueError(f"top={self.top} must be <= directions={self.directions}")
        for name in ("step_size", "noise"):
            if not (np.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {getattr(self, name)!r}")
        if self.episode_s is not None and not (np.isfinite(self.episode_s) and self.episode_s > 0):
            raise ValueError(f"episode_s must be a finite number > 0 or None, got {self.episode_s!r}")
        if self.base not in BASES:
            raise ValueError(f"base={self.base!r} is not allowed; allowed: {list(BASES)}")
        if self.base == "active_ftc" and self.innovations:
            raise ValueError("innovations=True is not allowed with base='active_ftc' (the FTC corrects h, V itself)")
        if self.env not in hv_envs.ENV_IDS:
            raise ValueError(f"env={self.env!r} is not a hv_envs id; allowed: {sorted(hv_envs.ENV_IDS)}")


class LinearResidual:
    """``a = clip(M [(o - mean) / std; 1], -1, 1)``: SB3's ``predict`` on the agent's observation."""

    def __init__(self, weights: np.ndarray, mean: np.ndarray, std: np.ndarray) -> None:
        self.weights, self.mean, self.std = (np.asarray(v, dtype=float) for v in (weights, mean, std))

    def features(self, obs: np.ndarray) -> np.ndarray:
        z = (np.asarray(obs, dtype=float) - self.mean) / self.std
        return np.concatenate([z, np.ones((z.shape[0], 1))], axis=1)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.clip(rows_matvec(self.weights, self.features(obs)), -1.0, 1.0), None


def _env_kwargs(args: ARSArgs) -> dict[str, Any]:
    """The RL env kwargs of the id; a servo base also reads the reference's rate and acceleration."""
    from baselines.linear import reference_env_kwargs
    from train.agents.sb3 import default_env_kwargs

    servo = reference_env_kwargs(2) if args.base in REFERENCE_BASES else {}
    return {**default_env_kwargs(args.env), **servo}


def episode_seconds(env_id: str, episode_s: float | None = None) -> float:
    """An ARS run's training episode length (s): ``episode_s``, else 100 on a flexible id and 60 on a rigid one."""
    if episode_s is not None:
        return float(episode_s)
    return 100.0 if env_id.startswith("Flexible") else 60.0


def _fly(venv: Any, law: Law, policies: list[LinearResidual], seeds: list[int]) -> tuple[np.ndarray, int]:
    """One episode per row, row ``i`` with policy ``policies[i]`` and seed ``seeds[i]``; (returns, env steps)."""
    n = len(seeds)
    law.reset(n)
    weights = np.stack([p.weights for p in policies])  # (N, act, feat)
    mean, std = policies[0].mean, policies[0].std

    def act(obs: np.ndarray, starts: np.ndarray) -> np.ndarray:
        z = np.concatenate([(law.observe(obs) - mean) / std, np.ones((n, 1))], axis=1)
        return law.act(obs, np.clip(np.einsum("naf,nf->na", weights, z), -1.0, 1.0))

    returns, steps = np.zeros(n), 0
    for reward, _, _, running in first_episodes(venv, act, seeds):
        returns += np.where(running, reward, 0.0)
        steps += int(running.sum())
    return returns, steps


def _statistics(venv: Any, law: Law, seeds: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard deviation of the agent's observation over the base law's training flights."""
    n = len(seeds)
    law.reset(n)
    seen: list[np.ndarray] = []

    def act(obs: np.ndarray, starts: np.ndarray) -> np.ndarray:
        seen.append(law.observe(obs).astype(float))  # what the agent sees before this step
        return law.act(obs, np.zeros((n, law.n_act)))

    total, total_sq, count = 0.0, 0.0, 0
    for k, (*_, running) in enumerate(first_episodes(venv, act, seeds)):
        total = total + seen[k][running].sum(0)
        total_sq = total_sq + (seen[k][running] ** 2).sum(0)
        count += int(running.sum())
    mean = total / count
    return mean, np.maximum(np.sqrt(np.maximum(total_sq / count - mean**2, 0.0)), 1e-3)


def save_policy(path: Path, policy: LinearResidual, law: dict[str, Any]) -> None:
    """``policy.npz``: weights, normalization and the law's description (base, bounds, innovations)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, weights=policy.weights, mean=policy.mean, std=policy.std, **law)


def load_policy(path: Path, env: gym.Env) -> ResidualAgent:
    """A saved ``policy.npz`` on ``env`` as a leaderboard policy (SB3's ``predict``).

    Raises
    ------
    ValueError
        Naming the file, if it is not an ``.npz`` archive, lacks an array, or holds arrays whose
        shapes do not fit the law it describes on ``env``.
    """
    try:
        with np.load(Path(path), allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except (OSError, ValueError, EOFError) as err:
        why = f"{type(err).__name__}: {err}"
        raise ValueError(f"policy {str(path)!r} is not a readable ARS policy.npz ({why})") from None
    bounds = () if str(arrays.get("base", "")) == "none" else ("ref_bound", "input_bound")  # a residual's law
    missing = [k for k in ("weights", "mean", "std", *bounds) if k not in arrays]
    if missing:
        raise ValueError(f"policy {str(path)!r}: the archive lacks the arrays {missing}")
    law = make_law(env, {k: v.item() for k, v in arrays.items() if k not in ("weights", "mean", "std")})
    n_obs, n_act = law.n_obs, law.n_act
    shapes = {"weights": (n_act, n_obs + 1), "mean": (n_obs,), "std": (n_obs,)}
    wrong = {k: arrays[k].shape for k, shape in shapes.items() if arrays[k].shape != shape}
    if wrong:
        raise ValueError(f"policy {str(path)!r}: arrays of shapes {wrong} do not fit its law on {env.spec.id} "
                         f"(weights {shapes['weights']}, mean and std {shapes['mean']})")  # fmt: skip
    return ResidualAgent(LinearResidual(arrays["weights"], arrays["mean"], arrays["std"]), law, lambda o: o)


def train(args: ARSArgs) -> Path:
    """Run ARS; return the run directory."""
    kind = "linear" if args.base == "none" else "residual"
    out = Path(args.out or Path("runs") / "ars" / f"ars_{kind}_{args.env}_s{args.seed}")
    out.mkdir(parents=True, exist_ok=True)
    env_kwargs = _env_kwargs(args)
    bounds = _law_description(args)
    law = make_law(gym.make(args.env, **env_kwargs), bounds)
    sampler = TrainingSampler(hv_envs.ENV_IDS[args.env].target, episode_seconds(args.env, args.episode_s))
    n_rows = 2 * args.directions * args.episodes
    venv = gym.make_vec(
        args.env, num_envs=n_rows, vectorization_mode="vector_entry_point", episode_sampler=sampler, **env_kwargs
    )
    state_path = out / "state.npz"
    config = {
        "args": {**asdict(args), "algo": "ars"},
        "env_kwargs": env_kwargs,
        "residual": None if args.base == "none" else bounds,
        "law": bounds,
        "package_version": hv_envs.__version__,
        "git_revision": git_revision(),
    }
    wall, steps, start = 0.0, 0, 0
    if args.resume and state_path.is_file():
        state = np.load(state_path)
        policy = LinearResidual(state["weights"], state["mean"], state["std"])
        start, steps, wall = int(state["iteration"]), int(state["steps"]), float(state["wall"])
    else:
        if args.base == "none":  # trim-hold flights never move the input entries: their std would be the floor
            mean, std = np.zeros(law.n_obs), np.ones(law.n_obs)  # the env's observation is scaled already
        else:
            mean, std = _statistics(
                venv, law, [int(s) for s in np.random.default_rng([args.seed, 0]).integers(2**31, size=n_rows)]
            )
        policy = LinearResidual(np.zeros((law.n_act, law.n_obs + 1)), mean, std)
        for name in ("validation.csv", "progress.csv"):
            (out / name).unlink(missing_ok=True)
    validation = _Validator(args.env, env_kwargs, out, bounds)
    started = time.perf_counter()
    if start == 0:
        validation(policy, 0, steps)
    for iteration in range(start, args.iterations):
        rng = np.random.default_rng([args.seed, iteration + 1])
        deltas = rng.standard_normal((args.directions, *policy.weights.shape))
        episode_seeds = rng.integers(2**31, size=(args.directions, args.episodes))
        candidates, seeds = [], []
        for k in range(args.directions):
            for sign in (1.0, -1.0):
                for e in range(args.episodes):
                    candidates.append(
                        LinearResidual(policy.weights + sign * args.noise * deltas[k], policy.mean, policy.std)
                    )
                    seeds.append(int(episode_seeds[k, e]))
        returns, flown = _fly(venv, law, candidates, seeds)
        steps += flown
        r = returns.reshape(args.directions, 2, args.episodes).mean(axis=2)  # (K, +/-)
        best = np.argsort(-r.max(axis=1))[: args.top]
        sigma_r = float(np.std(r[best])) or 1.0
        step = (r[best, 0] - r[best, 1])[:, None, None] * deltas[best]
        policy = LinearResidual(
            policy.weights + args.step_size / (args.top * sigma_r) * step.sum(0), policy.mean, policy.std
        )
        elapsed = wall + time.perf_counter() - started
        progress = {"iteration": iteration + 1, "timesteps": steps, "mean_return": float(r.mean())}
        append_row(out / "progress.csv", {**progress, "best_return": float(r.max()), "wall_s": elapsed})
        if (iteration + 1) % args.validate_every == 0 or iteration + 1 == args.iterations:
            validation(policy, iteration + 1, steps)
        save_policy(out / "policy.npz", policy, bounds)
        np.savez(state_path, weights=policy.weights, mean=policy.mean, std=policy.std, iteration=iteration + 1,
                 steps=steps, wall=elapsed)  # fmt: skip
    venv.close()
    wall += time.perf_counter() - started
    config.update({"num_timesteps": steps, "wall_time_s": wall, "env_steps_per_s": steps / wall if wall else None})
    (out / "config.json").write_text(json.dumps(config, indent=2, sort_keys=True, default=str))
    if (out / "best").is_dir():
        (out / "best" / "config.json").write_text(json.dumps(config, indent=2, sort_keys=True, default=str))
    return out


def _law_description(args: ARSArgs) -> dict[str, Any]:
    if args.base == "none":
        return {"base": "none", "innovations": True} if args.innovations else {"base": "none"}
    bounds: dict[str, Any] = {"ref_bound": args.ref_bound, "input_bound": args.input_bound}
    if args.innovations:
        bounds["innovations"] = True
    return bounds if args.base == "lqr_integral" else {"base": args.base, **bounds}


class _Validator:
    """The campaign's validation rule (:class:`~train.agents.validation.ValidationLog`) for an ARS policy."""

    def __init__(self, env_id: str, env_kwargs: dict[str, Any], out: Path, bounds: dict) -> None:
        self.env_id, self.env_kwargs, self.bounds = env_id, env_kwargs, bounds
        self.law = make_law(gym.make(env_id, **env_kwargs), bounds)
        self.log = ValidationLog(out)

    def __call__(self, policy: LinearResidual, iteration: int, steps: int) -> None:
        agent = ResidualAgent(policy, self.law, lambda o: o)
        result = validation_score(self.env_id, self.env_kwargs, lambda o, s: agent.predict(o, episode_start=s)[0])
        row = {"timesteps": steps, **result, "iteration": iteration}
        self.log.record(row, lambda directory: save_policy(directory / "policy.npz", policy, self.bounds))
        print(f"iteration {iteration}: {steps} steps, validation {result['score']:.4f}", flush=True)


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    defaults = ARSArgs()
    parser = argparse.ArgumentParser(prog="python -m train.agents.ars", description=__doc__.splitlines()[0])
    parser.add_argument("--env", default=defaults.env, choices=sorted(hv_envs.ENV_IDS), metavar="ID")
    for name in ("iterations", "directions", "top", "episodes", "seed", "validate_every"):
        parser.add_argument(f"--{name.replace('_', '-')}", type=int, default=getattr(defaults, name))
    for name in ("step_size", "noise", "ref_bound", "input_bound"):
        parser.add_argument(f"--{name.replace('_', '-')}", type=float, default=getattr(defaults, name))
    parser.add_argument(
        "--episode-s", type=float, default=None, help="training episode length, s (default: 60 rigid, 100 flexible)"
    )
    parser.add_argument("--base", default=defaults.base, choices=BASES, help="law the policy acts on")
    parser.add_argument("--innovations", action="store_true", help="observe the h, V innovations")
    parser.add_argument("--out", default=None, help="run directory (default: runs/ars/ars_<kind>_<env>_s<seed>)")
    parser.add_argument("--resume", action="store_true", help="continue from the run directory's state.npz")
    a = vars(parser.parse_args(argv))
    print(f"saved to {train(ARSArgs(**a))}")


if __name__ == "__main__":
    main()
