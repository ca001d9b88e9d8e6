"""Checkpoint selection on a validation set that the leaderboard never flies.

Every ``eval_freq`` steps of a training, :class:`ValidationCallback` flies the validation
scenarios of the env id's fault target (``validation_*``, family ``"validation"`` in
:data:`hv_envs.faults.SCENARIOS`, seeds :data:`VALIDATION_SEEDS`) with the leaderboard's batched
evaluator (:func:`train.eval.runner.fly`), scores them with its rule (:mod:`train.eval.scoring`:
mean over scenarios of the mean episode score, a departure counts as
:data:`~hv_envs.metrics.DEPARTURE_SCORE`), appends the result to ``validation.csv`` and keeps the
best model in ``best/``. The rule a card states: *the shipped checkpoint is the one with the
lowest validation score*, so no choice is made on the test scenarios.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

import hv_envs
from train.eval.runner import Episode, fly
from train.eval.scoring import scenario_means, suite_score

__all__ = [
    "VALIDATION_SEEDS",
    "VALIDATION_SETS",
    "ValidationCallback",
    "ValidationLog",
    "append_row",
    "first_episodes",
    "validation_score",
]

#: Validation scenarios per fault target (disjoint from every leaderboard scenario).
VALIDATION_SETS: dict[str, tuple[str, ...]] = {
    "sensor": (
        "validation_nominal",
        "validation_sensor_gain",
        "validation_sensor_bias_h",
        "validation_sensor_gain_all",
        "validation_sensor_gain_long",
    ),
    "actuator": ("validation_nominal", "validation_actuator_gain"),
}
#: Seeds of the validation episodes (the leaderboard flies 0-2).
VALIDATION_SEEDS = (1000, 1001, 1002)

#: ``act(observations (N, m), episode_starts (N,)) -> actions (N, 2)``: a batched policy.
BatchedAct = Callable[[np.ndarray, np.ndarray], np.ndarray]


def append_row(path: Path, row: dict[str, Any]) -> None:
    """Append ``row`` to a CSV file (header on the first row).

    Raises
    ------
    ValueError
        If the file's header names other columns (e.g. a run resumed after its validation set
        changed): appending would shift the columns under the header.
    """
    new = not path.is_file()
    if not new:
        with path.open(newline="") as handle:
            header = next(csv.reader(handle), [])
        if header != list(row):
            raise ValueError(
                f"{path} has columns {header}, this row has {list(row)}: start a new run directory, or move the "
                "run to the current validation set first (python -m train.agents.revalidate)"
            )
    with path.open("a", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(row))
        if new:
            writer.writeheader()
        writer.writerow(row)


def first_episodes(
    venv: Any, act: BatchedAct, seed: list[int], options: dict[str, Any] | None = None
) -> Iterator[tuple[np.ndarray, np.ndarray, dict[str, Any], np.ndarray]]:
    """Fly every row of a batched env through its first episode after ``reset(seed, options)``.

    Yields ``(reward, terminated, info, running)`` after each step, ``running`` marking the rows
    that were still in their first episode during it; finished rows get a zero action (their
    autoreset is ignored) until the last row ends.
    """
    obs, _ = venv.reset(seed=seed, options=options)
    n = len(seed)
    running, starts = np.ones(n, dtype=bool), np.ones(n, dtype=bool)
    while running.any():
        actions = np.asarray(act(obs, starts), dtype=np.float32).reshape(n, -1)
        starts = np.zeros(n, dtype=bool)
        obs, reward, terminated, truncated, info = venv.step(np.where(running[:, None], actions, 0.0))
        yield reward, terminated, info, running.copy()
        running &= ~(terminated | truncated)


class _Batched:
    """A batched ``act(observations, episode_starts)`` behind SB3's ``predict`` (what the evaluator calls)."""

    def __init__(self, act: BatchedAct) -> None:
        self.act = act

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return self.act(observation, episode_start), None


def validation_score(
    env_id: str, env_kwargs: dict[str, Any], act: BatchedAct, seeds: tuple[int, ...] = VALIDATION_SEEDS
) -> dict[str, float]:
    """Fly every validation scenario of ``env_id`` on ``seeds`` at once (:func:`train.eval.runner.fly`); the scores.

    Returns
    -------
    dict
        ``score`` (the leaderboard's rule over the validation scenarios, :mod:`train.eval.scoring`),
        ``departures`` (fraction of episodes) and one ``score/<scenario>`` per scenario.
    """
    scenarios = VALIDATION_SETS[hv_envs.ENV_IDS[env_id].target]
    kwargs = {k: v for k, v in env_kwargs.items() if k not in ("episode_sampler", "scenario", "episode_s")}
    episodes = [Episode(s, seed) for s in scenarios for seed in seeds]
    results = fly(_Batched(act), env_id, kwargs, episodes)
    records = [{"scenario": e.scenario, "seed": e.seed, **r} for e, r in zip(episodes, results, strict=True)]
    out = {f"score/{s}": m for s, m in scenario_means(records).items()}
    out["score"] = suite_score(records)
    out["departures"] = float(np.mean([r["departed"] for r in records]))
    return out


class ValidationLog:
    """A run's ``validation.csv`` and ``best/`` (with ``selection.json``): the one place the rule is applied.

    Parameters
    ----------
    out : Path
        Run directory. A resumed run keeps the best score already in its CSV.
    """

    def __init__(self, out: Path) -> None:
        self.path, self.best_dir = Path(out) / "validation.csv", Path(out) / "best"
        self.rows: list[dict[str, str]] = []
        if self.path.is_file():
            with self.path.open() as handle:
                self.rows = list(csv.DictReader(handle))
        self.best = min((float(r["score"]) for r in self.rows), default=float("inf"))

    def record(self, row: dict[str, Any], save_best: Callable[[Path], None]) -> bool:
        """Append ``row`` (with a ``score``); if it is the lowest so far, ``save_best(best_dir)``. True if it was."""
        append_row(self.path, row)
        if row["score"] >= self.best:
            return False
        self.best = row["score"]
        self.best_dir.mkdir(parents=True, exist_ok=True)
        save_best(self.best_dir)
        selection = {"rule": "lowest validation score", **row, "seeds": list(VALIDATION_SEEDS)}
        (self.best_dir / "selection.json").write_text(json.dumps(selection, indent=2))
        return True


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
        self.eval_freq, self.save_best = int(eval_freq), save_best
        self.log = ValidationLog(out)
        self._next = int(self.log.rows[-1]["timesteps"]) + self.eval_freq if self.log.rows else 0

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            self._next = self.num_timesteps + self.eval_freq
            self.validate()
        return True

    def validate(self) -> dict[str, float]:
        """Score the current policy now; save it if it is the best so far."""
        result = validation_score(self.env_id, self.env_kwargs, self.make_act(self.model))
        self.log.record({"timesteps": int(self.num_timesteps), **result}, self.save_best)
        self.logger.record("validation/score", result["score"])
        return result
