"""The one aggregation rule: an episode's score, a scenario's mean, a family's and a suite's mean of scenario means.

An episode's score is :func:`hv_envs.metrics.episode_metrics`'s ``score`` (the mean nMAE of the
TRUE h and V errors over the commanded change; a departure counts
:data:`~hv_envs.metrics.DEPARTURE_SCORE`). A scenario scores the mean over its episodes; a family
(nominal, design, held-out) or a whole suite scores the mean over its scenarios, so every
scenario weighs the same whatever its number of episodes. The runner, validation, the zoo cards
and the leaderboard all aggregate through these functions.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable
from typing import Any

import numpy as np

from hv_envs.faults import SCENARIOS

__all__ = ["FAMILIES", "family_means", "iqm", "iqm_ci", "scenario_means", "scenario_scores", "suite_score"]

#: The families a leaderboard scores (``validation`` is never flown by it).
FAMILIES = ("nominal", "design", "held_out")


def scenario_scores(records: Iterable[dict[str, Any]]) -> dict[str, list[float]]:
    """Episode scores per scenario, each list in seed order (a fixed order: bootstraps must not depend on the store)."""
    out: dict[str, list[float]] = {}
    for r in sorted(records, key=lambda r: (r["scenario"], r["seed"])):
        out.setdefault(r["scenario"], []).append(float(r["score"]))
    return out


def scenario_means(records: Iterable[dict[str, Any]]) -> dict[str, float]:
    """Mean episode score per scenario."""
    return {s: float(np.mean(v)) for s, v in scenario_scores(records).items()}


def suite_score(records: Iterable[dict[str, Any]]) -> float:
    """Mean over the scenarios of their mean episode score (NaN without records)."""
    means = list(scenario_means(records).values())
    return float(np.mean(means)) if means else float("nan")


def family_means(records: Iterable[dict[str, Any]], families: tuple[str, ...] = FAMILIES) -> dict[str, float]:
    """:func:`suite_score` of each family's scenarios (NaN for a family without records)."""
    means = scenario_means(records)
    out = {}
    for family in families:
        chosen = [m for s, m in means.items() if SCENARIOS[s].family == family]
        out[family] = float(np.mean(chosen)) if chosen else float("nan")
    return out


def iqm(values: np.ndarray) -> float:
    """Interquartile mean over training runs (``rliable``'s ``aggregate_iqm``: 25 % cut each side; the mean for < 4)."""
    from rliable import metrics

    return float(metrics.aggregate_iqm(np.asarray(values, dtype=float).reshape(-1, 1)))


def iqm_ci(values: np.ndarray, level: float = 0.95, n_resamples: int = 2000, seed: int = 0) -> tuple[float, float]:
    """Percentile bootstrap CI of the IQM over ``values`` (one per training run), from ``rliable``, fixed seed.

    ``rliable`` (Agarwal et al. 2021) is the library made for this: its stratified bootstrap over
    runs, here with one task.
    """
    from rliable import library, metrics

    values = np.asarray(values, dtype=float)
    if len(values) < 2:
        return (float(values[0]), float(values[0])) if len(values) else (float("nan"), float("nan"))
    with warnings.catch_warnings():  # arch 7 announces its move to numpy Generators; the seeded RandomState stays
        warnings.simplefilter("ignore", FutureWarning)
        _, ci = library.get_interval_estimates(
            {"runs": values.reshape(-1, 1)},
            lambda scores: np.array([metrics.aggregate_iqm(scores)]),
            reps=n_resamples,
            confidence_interval_size=level,
            random_state=np.random.RandomState(seed),
        )
    return float(ci["runs"][0, 0]), float(ci["runs"][1, 0])
