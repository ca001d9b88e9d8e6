"""Tracking metrics computed from an episode log on the TRUE tracking error, identical for every policy.

All functions are pure. Units: ft and ft/s for the errors of h and V, s for times; normalized
quantities are fractions (0.05 = 5 %). An :class:`EpisodeLog` is what
``train.eval.runner.run_episode`` records from ``info`` at every step.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = [
    "DEPARTURE_SCORE",
    "METRIC_KEYS",
    "EpisodeLog",
    "SOFT_ENVELOPE",
    "bootstrap_ci",
    "cvar",
    "degradation_ratio",
    "departure_rate",
    "episode_metrics",
    "iae",
    "nmae",
    "recovery_time",
    "rmse",
    "step_response",
    "stratified_bootstrap_ci",
]

#: nMAE charged to a departed episode (1000 % of the commanded change): a departure ranks
#: below any flown episode.
DEPARTURE_SCORE = 10.0

#: Soft envelope for the violation fraction: |alpha - alpha_trim| <= 2 deg (seed 001 keeps
#: alpha within about 0.8 deg of trim) and q_bar within [1500, 2500] lbf/ft^2.
SOFT_ENVELOPE = {"alpha_dev_deg": 2.0, "q_bar_psf": (1500.0, 2500.0)}

#: Settling band: 5 % of the commanded change.
SETTLING_BAND = 0.05

#: The keys of :func:`episode_metrics`, in its order.
METRIC_KEYS = (
    "nmae_h", "nmae_V", "score", "rmse_h", "rmse_V", "iae_h", "iae_V", "peak_error_h", "peak_error_V",
    "settling_s_h", "overshoot_h", "settling_s_V", "overshoot_V", "effort", "smoothness", "saturation_fraction",
    "envelope_violation_fraction", "max_alpha_dev_deg", "departed", "departure_time_s", "recovery_time_s",
)  # fmt: skip


@dataclass
class EpisodeLog:
    """Per-step record of one episode (N control steps after reset).

    Attributes
    ----------
    t : ndarray, shape (N,), s
        Time at the end of each step.
    y : ndarray, shape (N, 2)
        TRUE outputs ``[dh ft, dV ft/s]`` as deviations from trim.
    y_ref : ndarray, shape (N, 2)
        Reference (prefilter output), deviations.
    command : ndarray, shape (N, 2)
        Command level in force during each step, deviations.
    action : ndarray, shape (N, 2)
        Normalized action sent (after the env's clipping to [-1, 1]).
    alpha_dev : ndarray, shape (N,), rad
        Angle of attack minus trim.
    q_bar : ndarray, shape (N,), lbf/ft^2
        Dynamic pressure.
    dt : float, s
        Control period.
    terminated : bool
        Departure.
    termination : str or None
        Departure reason.
    fault_onsets : list of float, s
        Onset times of the scenario's faults.
    """

    t: np.ndarray
    y: np.ndarray
    y_ref: np.ndarray
    command: np.ndarray
    action: np.ndarray
    alpha_dev: np.ndarray
    q_bar: np.ndarray
    dt: float
    terminated: bool = False
    termination: str | None = None
    fault_onsets: list[float] = field(default_factory=list)


def commanded_change(command: np.ndarray) -> np.ndarray:
    """Span of the commanded levels, trim (0) included, per channel; at least 1 (ft or ft/s)."""
    levels = np.vstack([np.zeros((1, command.shape[1])), command])
    return np.maximum(levels.max(axis=0) - levels.min(axis=0), 1.0)


def nmae(error: np.ndarray, change: np.ndarray) -> np.ndarray:
    """Normalized mean absolute error: ``mean |e| / commanded change``, per channel."""
    return np.mean(np.abs(error), axis=0) / change


def rmse(error: np.ndarray) -> np.ndarray:
    """Root-mean-square error per channel (channel units)."""
    return np.sqrt(np.mean(error**2, axis=0))


def iae(error: np.ndarray, dt: float) -> np.ndarray:
    """Integral of the absolute error per channel (channel units x s), rectangle rule."""
    return np.sum(np.abs(error), axis=0) * dt


def step_response(
    t: np.ndarray, y: np.ndarray, command: np.ndarray, dt: float, band: float = SETTLING_BAND
) -> list[dict[str, float]]:
    """Settling time and overshoot of one channel for every command step.

    Parameters
    ----------
    t : ndarray, shape (N,), s
        Time at the end of each step.
    y : ndarray, shape (N,)
        True output of the channel.
    command : ndarray, shape (N,)
        Command level in force during each step.
    dt : float, s
        Control period (a level in force during step ``k`` started at ``t[k] - dt``).
    band : float
        Settling band as a fraction of the step size.

    Returns
    -------
    list of dict
        One per step: ``start_s``, ``size``, ``settling_s`` (time from the step until the
        output stays within the band until the next step; NaN if it never does),
        ``overshoot`` (largest excursion beyond the level, as a fraction of the step, >= 0).
    """
    out = []
    previous = 0.0
    changes = np.flatnonzero(np.asarray(command)[1:] != np.asarray(command)[:-1]) + 1
    edges = [0, *changes.tolist(), len(command)]
    for start, stop in zip(edges[:-1], edges[1:], strict=True):
        level = command[start]
        size = level - previous
        previous = level
        if size == 0:
            continue
        t0 = t[start] - dt
        outside = np.abs(y[start:stop] - level) > band * abs(size)
        if not outside.any():
            settling = 0.0
        elif outside[-1]:
            settling = float("nan")
        else:
            settling = float(t[start + np.flatnonzero(outside)[-1] + 1] - t0)
        overshoot = float(max(0.0, np.max((y[start:stop] - level) * np.sign(size)) / abs(size)))
        out.append({"start_s": float(t0), "size": float(size), "settling_s": settling, "overshoot": overshoot})
    return out


def recovery_time(t: np.ndarray, normalized_error: np.ndarray, onset: float, band: float = SETTLING_BAND) -> float:
    """Recovery time after a fault onset, s: time after ``onset`` until the error stays within ``band``.

    Parameters
    ----------
    t : ndarray, shape (N,), s
        Time at the end of each step.
    normalized_error : ndarray, shape (N, channels)
        TRUE tracking error divided by the commanded change (fraction); the largest channel counts.
    onset : float, s
        Fault onset (the runtime onset, drawn where the scenario has an onset window).
    band : float
        Band as a fraction of the commanded change (default 5 %).

    Returns
    -------
    float, s
        ``t_k - onset`` for the first step ``k`` after which every later step is inside the band
        (0 if the error never leaves it after onset); NaN if it is outside at the end (never
        recovers) or the episode ends before the onset.
    """
    after = t >= onset
    if not after.any():
        return float("nan")
    worst = np.max(np.abs(normalized_error[after]), axis=1)
    outside = worst > band
    if not outside.any():
        return 0.0
    if outside[-1]:
        return float("nan")
    return float(t[after][np.flatnonzero(outside)[-1] + 1] - onset)


def episode_metrics(log: EpisodeLog) -> dict[str, Any]:
    """Every metric of one episode, as a flat dict of floats (NaN where undefined).

    Keys: ``nmae_h``, ``nmae_V``, ``score`` (mean of the two nMAE, or
    :data:`DEPARTURE_SCORE` after a departure), ``rmse_*``, ``iae_*``, ``peak_error_*``,
    ``settling_s_*`` and ``overshoot_*`` (mean over command steps), ``effort`` (mean squared
    action), ``smoothness`` (mean absolute action rate, 1/s), ``saturation_fraction``,
    ``envelope_violation_fraction``, ``max_alpha_dev_deg``, ``departed``, ``departure_time_s``,
    ``recovery_time_s`` (after the first fault onset).
    """
    error = log.y - log.y_ref
    change = commanded_change(log.command)
    n = nmae(error, change)
    out: dict[str, Any] = {"nmae_h": float(n[0]), "nmae_V": float(n[1])}
    out["score"] = DEPARTURE_SCORE if log.terminated else float(np.mean(n))
    for name, values in (("rmse", rmse(error)), ("iae", iae(error, log.dt)), ("peak_error", np.max(np.abs(error), 0))):
        out[f"{name}_h"], out[f"{name}_V"] = float(values[0]), float(values[1])
    for j, channel in enumerate(("h", "V")):
        steps = step_response(log.t, log.y[:, j], log.command[:, j], log.dt)
        # a step that never settles makes the mean NaN: "did not settle" is not averaged away
        out[f"settling_s_{channel}"] = float(np.mean([s["settling_s"] for s in steps])) if steps else float("nan")
        out[f"overshoot_{channel}"] = float(np.mean([s["overshoot"] for s in steps])) if steps else float("nan")
    out["effort"] = float(np.mean(log.action**2))
    out["smoothness"] = float(np.mean(np.abs(np.diff(log.action, axis=0))) / log.dt) if len(log.action) > 1 else 0.0
    out["saturation_fraction"] = float(np.mean(np.any(np.abs(log.action) >= 0.999, axis=1)))
    lo, hi = SOFT_ENVELOPE["q_bar_psf"]
    violation = (
        (np.abs(np.degrees(log.alpha_dev)) > SOFT_ENVELOPE["alpha_dev_deg"]) | (log.q_bar < lo) | (log.q_bar > hi)
    )
    out["envelope_violation_fraction"] = float(np.mean(violation))
    out["max_alpha_dev_deg"] = float(np.max(np.abs(np.degrees(log.alpha_dev))))
    out["departed"] = bool(log.terminated)
    out["departure_time_s"] = float(log.t[-1]) if log.terminated else float("nan")
    onsets = [s for s in log.fault_onsets if s > 0]
    out["recovery_time_s"] = recovery_time(log.t, error / change, min(onsets)) if onsets else float("nan")
    return out


def bootstrap_ci(
    values: np.ndarray, level: float = 0.95, n_resamples: int = 2000, seed: int = 0
) -> tuple[float, float]:
    """Percentile bootstrap confidence interval of the mean (fixed seed: reproducible)."""
    values = np.asarray(values, dtype=float)
    if len(values) == 0:
        return float("nan"), float("nan")
    if len(values) == 1:
        return float(values[0]), float(values[0])
    rng = np.random.default_rng(seed)
    means = rng.choice(values, size=(n_resamples, len(values)), replace=True).mean(axis=1)
    alpha = (1 - level) / 2
    return float(np.quantile(means, alpha)), float(np.quantile(means, 1 - alpha))


def stratified_bootstrap_ci(
    groups: list[np.ndarray], level: float = 0.95, n_resamples: int = 2000, seed: int = 0
) -> tuple[float, float]:
    """Percentile bootstrap CI of the mean over groups of the group means (fixed seed: reproducible).

    Each group (one scenario's independent episodes) is resampled within itself; a group of one
    episode (a deterministic scenario, flown once because its replicates are identical) is held
    fixed, so identical replicates never pass for independent samples. The statistic is the mean
    of the group means: every scenario weighs the same whatever its number of episodes.
    """
    groups = [np.asarray(g, dtype=float) for g in groups if len(g)]
    if not groups:
        return float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    means = np.zeros(n_resamples)
    for g in groups:
        if len(g) == 1:
            means += g[0]
        else:
            means += rng.choice(g, size=(n_resamples, len(g)), replace=True).mean(axis=1)
    means /= len(groups)
    alpha = (1 - level) / 2
    return float(np.quantile(means, alpha)), float(np.quantile(means, 1 - alpha))


def degradation_ratio(fault_scores: np.ndarray, nominal_scores: np.ndarray) -> float:
    """Degradation ratio (dimensionless): mean score under the fault / the same policy's mean nominal score.

    1 = the fault costs nothing, 2 = twice the tracking error; a departure counts
    :data:`DEPARTURE_SCORE` in the fault scores like everywhere else. NaN if either set is empty
    or the nominal mean is not positive (a perfect nominal score leaves no ratio).
    """
    fault_scores, nominal_scores = np.asarray(fault_scores, float), np.asarray(nominal_scores, float)
    if len(fault_scores) == 0 or len(nominal_scores) == 0:
        return float("nan")
    nominal = float(np.mean(nominal_scores))
    return float(np.mean(fault_scores)) / nominal if nominal > 0 else float("nan")


def departure_rate(departed: np.ndarray) -> float:
    """Departure rate (fraction of episodes, 0 to 1) that left the envelope; NaN without episodes."""
    departed = np.asarray(departed, dtype=bool)
    return float(np.mean(departed)) if len(departed) else float("nan")


def cvar(values: np.ndarray, fraction: float = 0.2) -> float:
    """Worst case over the draws: conditional value at risk, the mean of the worst ``fraction`` of the values.

    In the units of ``values`` (scores: fractions of the commanded change); at least one value
    is taken, so ``cvar(x, 0)`` is the single worst episode. Higher is worse.
    """
    values = np.sort(np.asarray(values, dtype=float))[::-1]
    k = max(1, int(np.ceil(fraction * len(values))))
    return float(np.mean(values[:k]))
