"""Checkpoint selection on a validation set that the leaderboard never flies.

Every ``eval_freq`` steps of a training, :class:`ValidationCallback` flies the validation
scenarios of the env id's fault target (``validation_*``, family ``"validation"`` in
:data:`hv_envs.faults.SCENARIOS`, seeds :data:`VALIDATION_SEEDS`) as the rows of one batched
vector env, scores them with the leaderboard's rule (mean over scenarios of the mean episode
score, nMAE of the TRUE errors, a departure counts as :data:`~hv_envs.metrics.DEPARTURE_SCORE`),
appends the result to ``validation.csv`` and keeps the best model in ``best/``. The rule a card
states: *the shipped checkpoint is the one with the lowest validation score*, so no choice is
made on the test scenarios.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import hv_envs  # noqa: F401  (registers the ids)
from hv_envs.faults import SCENARIOS
from hv_envs.metrics import DEPARTURE_SCORE, commanded_change, nmae

__all__ = ["VALIDATION_SEEDS", "VALIDATION_SETS", "ValidationCallback", "validation_score"]

#: Validation scenarios per fault target (disjoint from every leaderboard scenario).
VALIDATION_SETS: dict[str, tuple[str, ...]] = {
    "sensor": ("validation_nominal", "validation_sensor_gain", "validation_sensor_bias_h"),
    "actuator": ("validation_nominal", "validation_actuator_gain"),
}
#: Seeds of the validation episodes (the leaderboard flies 0-2).
VALIDATION_SEEDS = (1000, 1001, 1002)

#: ``act(observations (N, m), episode_starts (N,)) -> actions (N, 2)``: a batched policy.
BatchedAct = Callable[[np.ndarray, np.ndarray], np.ndarray]


def target_of(env_id: str) -> str:
    """The fault target of an env id (``"actuator"`` or ``"sensor"``)."""
    return "actuator" if "Actuator" in env_id else "sensor"


def validation_score(
    env_id: str, env_kwargs: dict[str, Any], act: BatchedAct, seeds: tuple[int, ...] = VALIDATION_SEEDS
) -> dict[str, float]:
    """Fly every validation scenario of ``env_id`` on ``seeds`` at once; return the scores.

    Returns
    -------
    dict
        ``score`` (the leaderboard's rule over the validation scenarios), ``departures``
        (fraction of episodes) and one ``score/<scenario>`` per scenario.
    """
    for name in VALIDATION_SETS[target_of(env_id)]:
        if SCENARIOS[name].family != "validation":  # pragma: no cover - a guard on the table above
            raise ValueError(f"{name} is not a validation scenario")
    names = [s for s in VALIDATION_SETS[target_of(env_id)] for _ in seeds]
    row_seeds = [seed for _ in VALIDATION_SETS[target_of(env_id)] for seed in seeds]
    kwargs = {k: v for k, v in env_kwargs.items() if k not in ("episode_sampler", "scenario", "episode_s")}
    venv = gym.make_vec(env_id, num_envs=len(names), vectorization_mode="vector_entry_point", **kwargs)
    base = venv.unwrapped if hasattr(venv, "unwrapped") else venv
    obs, info = venv.reset(seed=row_seeds, options={"rows": [{"scenario": n} for n in names]})
    outputs = list(base.vehicle.output_states)
    trim = base.trim_point.x[outputs]
    n = len(names)
    running, departed = np.ones(n, dtype=bool), np.zeros(n, dtype=bool)
    errors, commands, lengths = [], [], np.zeros(n, dtype=int)
    starts = np.ones(n, dtype=bool)
    while running.any():
        actions = np.asarray(act(obs, starts), dtype=np.float32).reshape(n, -1)
        starts[:] = False
        obs, _, terminated, truncated, info = venv.step(np.where(running[:, None], actions, 0.0))
        errors.append(np.where(running[:, None], info["state"][:, outputs] - trim - info["reference"], 0.0))
        commands.append(np.where(running[:, None], info["command"], 0.0))
        lengths += running
        departed |= running & terminated
        running &= ~(terminated | truncated)
    venv.close()
    error, command = np.stack(errors, axis=1), np.stack(commands, axis=1)  # (N, T, 2)
    scores = np.empty(n)
    for i in range(n):
        if departed[i]:
            scores[i] = DEPARTURE_SCORE
        else:
            steps = lengths[i]
            scores[i] = float(np.mean(nmae(error[i, :steps], commanded_change(command[i, :steps]))))
    out: dict[str, float] = {}
    for name in VALIDATION_SETS[target_of(env_id)]:
        out[f"score/{name}"] = float(np.mean(scores[[k for k, s in enumerate(names) if s == name]]))
    out["score"] = float(np.mean([out[f"score/{s}"] for s in VALIDATION_SETS[target_of(env_id)]]))
    out["departures"] = float(np.mean(departed))
    return out


def _callback_base() -> type:
    from stable_baselines3.common.callbacks import BaseCallback

    return BaseCallback


class ValidationCallback(_callback_base()):
    """Score the policy on the validation set every ``eval_freq`` env steps; keep the best.

    Parameters
    ----------
    env_id : str
        The id being trained.
    env_kwargs : dict
        Its gym.make kwargs (the training's).
    make_act : callable
        ``make_act(model) -> act``: the batched policy to fly (the model behind the training's
        observation normalization and, for a residual agent, its base law).
    out : Path
        Run directory: ``validation.csv`` and ``best/`` go there.
    eval_freq : int
        Env steps between validations.
    save_best : callable
        ``save_best(directory)`` writes the model and its normalization into ``directory``.
    """

    def __init__(
        self,
        env_id: str,
        env_kwargs: dict[str, Any],
        make_act: Callable[[Any], BatchedAct],
        out: Path,
        eval_freq: int,
        save_best: Callable[[Path], None],
    ) -> None:
        super().__init__(verbose=0)
        self.env_id, self.env_kwargs, self.make_act = env_id, env_kwargs, make_act
        self.path = Path(out) / "validation.csv"
        self.best_dir = Path(out) / "best"
        self.eval_freq, self.save_best = int(eval_freq), save_best
        self.best = float("inf")
        self._next = 0
        if self.path.is_file():  # a resumed run keeps its best so far
            with self.path.open() as handle:
                rows = list(csv.DictReader(handle))
            if rows:
                self.best = min(float(r["score"]) for r in rows)
                self._next = int(rows[-1]["timesteps"]) + self.eval_freq

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            self._next = self.num_timesteps + self.eval_freq
            self.validate()
        return True

    def validate(self) -> dict[str, float]:
        """Score the current policy now; save it if it is the best so far."""
        result = validation_score(self.env_id, self.env_kwargs, self.make_act(self.model))
        row = {"timesteps": int(self.num_timesteps), **result}
        new = not self.path.is_file()
        with self.path.open("a", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=list(row))
            if new:
                writer.writeheader()
            writer.writerow(row)
        self.logger.record("validation/score", result["score"])
        if result["score"] < self.best:
            self.best = result["score"]
            self.best_dir.mkdir(parents=True, exist_ok=True)
            self.save_best(self.best_dir)
            (self.best_dir / "selection.json").write_text(
                json.dumps({"rule": "lowest validation score", **row, "seeds": list(VALIDATION_SEEDS)}, indent=2)
            )
        return result
