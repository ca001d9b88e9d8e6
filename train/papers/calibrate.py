"""Calibrate the held-out suite by effect: the fault-unaware reference against its fault-free twin.

    python -m train.papers.calibrate [--vehicle crm_rigid ...] [--scenario NAME ...] [--seeds 0 1 2]
                              [--workers N] [--json PATH]

For every held-out scenario and vehicle this flies ``lqr_integral`` (designed on the fault-free
linearization) on seeds 0, 1, 2 and on the *fault-free twin* of the scenario (the same command
and disturbance, the faults removed; the env draws the command from its own stream, so the twin
of a seed flies the same command). It prints the mean score, the ratio to the twin's score, the
departures, and whether the tier bites (:data:`TIER_RATIO`: easy >= 1.2, medium >= 2, hard >= 5
or a departure), and a fingerprint per seed (the drawn fault values and onsets, the command
levels, the score) that shows the seeds are different episodes.

Where the reference departs on a hard tier, a fault-AWARE LQR (``LQRIntegralPolicy`` designed
with the fault's effect on ``B``, switched in at the drawn onset) flies the same episodes when the
scenario has such a check (:data:`AWARE`): evidence that the fault is recoverable in principle.

The fault draws come from the env's seeded generators; rerun this command after any change to
the fault runtime (the scores move, the tiers must still bite: ``tests/train/test_calibrate.py``).
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import math
from dataclasses import replace
from functools import cache
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import hv_envs
from baselines.lqr import LQRIntegralPolicy
from baselines.policy import ClassicalPolicy
from hv_envs.faults import SCENARIOS, FaultSpec, Scenario
from hv_envs.metrics import episode_metrics
from train.eval.runner import run_episode

__all__ = ["AWARE", "TIER_RATIO", "calibrate", "held_out_scenarios", "main"]

#: Smallest ratio of the reference's score under the fault to its fault-free score, per tier.
TIER_RATIO = {"easy": 1.2, "medium": 2.0, "hard": 5.0}

VEHICLE_ENV = {v: hv_envs.env_id_for(v, "sensor") for v in ("crm_rigid", "crm_flexible")}


def held_out_scenarios() -> list[str]:
    """Names of the held-out scenarios, in registry order."""
    return [name for name, s in SCENARIOS.items() if s.family == "held_out"]


class BumplessLQR(LQRIntegralPolicy):
    """An LQR with integral action that starts from the integral state matching the input in force.

    :meth:`match` sets the integral so that ``-Kx x - Ki z`` equals the last action on the inputs
    the design uses (least squares): a switch to this controller mid-flight does not kick the
    vehicle with the step ``-Kx x`` of a zero integral.
    """

    def __init__(self, env: Any, **kw: Any) -> None:
        super().__init__(env, **kw)
        self._start = np.zeros(self._p)
        self._used = np.flatnonzero(np.abs(self.kx).sum(axis=1) > 0)

    def _initial_state(self, n: int) -> dict[str, np.ndarray]:
        return {"integral": np.tile(self._start, (n, 1))}

    def match(self, observation: np.ndarray, action: np.ndarray) -> None:
        """Take the integral state that reproduces ``action`` at ``observation`` (one row)."""
        x = self.scaled_state(np.atleast_2d(observation))[0]
        rows = self._used
        rhs = -self.kx[rows] @ x - np.asarray(action, dtype=float).reshape(-1)[rows]
        self._start = np.linalg.lstsq(self.ki[rows], rhs, rcond=None)[0]


class SwitchAtOnset(ClassicalPolicy):
    """Fly ``before`` until ``onset_s``, then ``after`` (bumpless): an oracle that knows the fault and its onset."""

    def __init__(self, env: Any, before: Any, after: BumplessLQR, onset_s: float) -> None:
        super().__init__()
        self._before, self._after, self._onset, self._dt = before, after, onset_s, env.unwrapped.control_dt
        self.name = "fault_aware_lqr"

    def _initial_state(self, n: int) -> dict[str, np.ndarray]:
        if n != 1:
            raise ValueError(f"SwitchAtOnset flies one episode at a time (its onset is that episode's), got {n} rows")
        return {"step": np.zeros(1, dtype=np.int64), "last": np.zeros((1, 2))}

    def _act(self, observation: np.ndarray, state: dict[str, np.ndarray]) -> np.ndarray:
        step = int(state["step"][0])
        t = step * self._dt
        if t < self._onset:
            action, _ = self._before.predict(observation, episode_start=np.array([step == 0]))
        else:
            switching = t - self._dt < self._onset
            if switching:
                self._after.match(observation[0], state["last"][0])
            action, _ = self._after.predict(observation, episode_start=np.array([switching]))
        state["step"] += 1
        state["last"] = np.asarray(action, dtype=float).reshape(1, -1)
        return action


def _input_gains(faults: list[dict[str, Any]], names: tuple[str, ...]) -> tuple[float, ...]:
    """Effectiveness per input after the onset: 0 where stuck, the drawn gain where a gain fault acts."""
    gains = dict.fromkeys(names, 1.0)
    for fault in faults:
        if fault["target"] != "actuator":
            continue
        if fault["kind"] in ("stuck", "stuck_offset"):
            gains[fault["channel"]] = 0.0
        elif fault["kind"] == "gain":
            gains[fault["channel"]] *= fault["value"]
    return tuple(gains[n] for n in names)


#: Scenarios with a fault-aware check, and how the re-designed LQR differs from the reference
#: beyond the input effectiveness it takes from the fault (0 for a stuck input, the drawn gain):
#: a stuck elevator leaves one input, which cannot hold two integrators (integrate V only); a
#: small elevator range or rate, or a frozen altitude, asks for slower integral action.
AWARE: dict[str, dict[str, Any]] = {
    "actuator_stuck_elevator": {"integrated": ("V",)},
    "actuator_stuck_offset_elevator": {"integrated": ("V",)},
    "actuator_gain_hard": {},
    "midflight_actuator_loss": {},
    "actuator_limit_elevator": {"q_int": 0.1},
    "actuator_rate_elevator": {"q_int": 0.1},
    "sensor_frozen_h": {"q_int": 0.1},
}


def _probe(base: str, suffix: str, *faults: FaultSpec) -> Scenario:
    return replace(SCENARIOS[base], name=f"{base}__{suffix}", faults=faults, severity=None)


def probes() -> list[Scenario]:
    """Smaller (or larger) faults than the single-tier scenarios, showing why they have one tier.

    Not registered and never on the leaderboard: ``--probes`` flies them beside the suite.
    """
    late = {"onset_range_s": SCENARIOS["actuator_stuck_elevator"].faults[0].onset_range_s}
    return [
        _probe("actuator_stuck_elevator", "3s", FaultSpec("actuator", "delta_e", "stuck", duration_s=3.0, **late)),
        _probe("actuator_limit_elevator", "0.12", FaultSpec("actuator", "delta_e", "limit", magnitude=0.12)),
        _probe(
            "actuator_rate_elevator",
            "0.15deg",
            FaultSpec("actuator", "delta_e", "rate_limit", magnitude=float(np.radians(0.15))),
        ),
        _probe(
            "sensor_frozen_h", "15s", FaultSpec("sensor", "h", "frozen", onset_range_s=(20.0, 40.0), duration_s=15.0)
        ),
        _probe(
            "midflight_actuator_loss",
            "0.45",
            FaultSpec("actuator", "all", "gain", magnitude=0.45, about="zero", onset_range_s=(20.0, 40.0), ramp_s=5.0),
        ),
        _probe("actuator_rate_Phi", "0.015", FaultSpec("actuator", "Phi", "rate_limit", magnitude=0.015)),
        _probe("actuator_rate_Phi", "0.002", FaultSpec("actuator", "Phi", "rate_limit", magnitude=0.002)),
    ]


def _aware_policy(env: gym.Env, seed: int, design: dict[str, Any]) -> SwitchAtOnset:
    """The fault-aware LQR for this seed's draws (read from ``info`` at reset, as an oracle would)."""
    base = env.unwrapped
    _, info = env.reset(seed=seed)
    onset = min(f["onset_s"] for f in info["faults"])
    gains = _input_gains(info["faults"], base.vehicle.input_names)
    after = BumplessLQR(env, input_gains=gains, **design)
    return SwitchAtOnset(env, LQRIntegralPolicy(env), after, onset)


def _fingerprint(env: gym.Env, seed: int, score: float) -> str:
    """The seed's draws as ``info`` reports them at reset (fault factors, onsets, command level) and its score."""
    _, info = env.reset(seed=seed)
    faults = ",".join(f"{f['channel']}:{f['kind']}={f['value']:.4g}@{f['onset_s']:.2f}s" for f in info["faults"])
    h, v = info["command"]
    return f"{faults} command=({h:.1f} ft, {v:.1f} ft/s) score={score:.6f}"


@cache
def _twin_score(vehicle: str, twin_json: str, seed: int) -> float:
    """The reference's score on a fault-free twin (shared by every scenario with its command and disturbance)."""
    twin = gym.make(VEHICLE_ENV[vehicle], scenario=Scenario.from_json(twin_json), observation="full")
    score = episode_metrics(run_episode(twin, LQRIntegralPolicy(twin), seed)[0])["score"]
    twin.close()
    return score


def _fly(vehicle: str, scenario: Scenario, seeds: tuple[int, ...], aware: bool) -> dict[str, Any]:
    env = gym.make(VEHICLE_ENV[vehicle], scenario=scenario, observation="full")
    twin = replace(scenario, name="fault_free_twin", description="", faults=(), severity=None).to_json()
    reference = LQRIntegralPolicy(env)
    rows = []
    for seed in seeds:
        log, _ = run_episode(env, reference, seed)
        metrics = episode_metrics(log)
        row = {
            "seed": seed,
            "score": metrics["score"],
            "departed": metrics["departed"],
            "twin_score": _twin_score(vehicle, twin, seed),
            "fingerprint": _fingerprint(env, seed, metrics["score"]),
        }
        if aware:
            aware_log, _ = run_episode(env, _aware_policy(env, seed, AWARE[scenario.name]), seed)
            aware_metrics = episode_metrics(aware_log)
            row["aware_score"], row["aware_departed"] = aware_metrics["score"], aware_metrics["departed"]
        rows.append(row)
    env.close()
    score = float(np.mean([r["score"] for r in rows]))
    twin_score = float(np.mean([r["twin_score"] for r in rows]))
    ratio = score / twin_score
    out = {
        "vehicle": vehicle,
        "scenario": scenario.name,
        "severity": scenario.severity,
        "score": score,
        "twin_score": twin_score,
        "ratio": ratio,
        "departures": sum(r["departed"] for r in rows),
        "episodes": len(rows),
        "bites": scenario.severity is None or ratio >= TIER_RATIO[scenario.severity],
        "distinct_seeds": len({r["fingerprint"] for r in rows}) == len(rows),
        "seeds": rows,
    }
    if aware:
        out["aware_score"] = float(np.mean([r["aware_score"] for r in rows]))
        out["aware_departures"] = sum(r["aware_departed"] for r in rows)
    return out


def calibrate(
    vehicles: tuple[str, ...] = tuple(VEHICLE_ENV),
    scenarios: list[str] | None = None,
    seeds: tuple[int, ...] = (0, 1, 2),
    workers: int = 1,
    aware: bool = True,
    extra: list[Scenario] | None = None,
) -> list[dict[str, Any]]:
    """One row per (vehicle, held-out scenario): the reference's score, its twin's, the ratio, the checks.

    ``extra`` scenarios (e.g. :func:`probes`) are flown after the named ones, without a tier.
    """
    names = held_out_scenarios() if scenarios is None else scenarios
    unknown = [n for n in names if n not in SCENARIOS]
    if unknown:
        raise ValueError(f"scenarios {unknown} are unknown; held-out scenarios: {held_out_scenarios()}")
    for vehicle in vehicles:
        if vehicle not in VEHICLE_ENV:
            raise ValueError(f"vehicle={vehicle!r} is not allowed; allowed: {sorted(VEHICLE_ENV)}")
    flown = [SCENARIOS[n] for n in names] + list(extra or ())
    tasks = [(v, sc, seeds, aware and sc.name in AWARE) for v in vehicles for sc in flown]
    if workers <= 1:
        return [_fly(*task) for task in tasks]
    with cf.ProcessPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(_fly, *zip(*tasks, strict=True)))


def format_table(rows: list[dict[str, Any]]) -> str:
    """Markdown table of :func:`calibrate`'s rows."""
    lines = [
        "| vehicle | scenario | tier | lqr_integral | fault-free twin | ratio | departures | bites | seeds differ "
        "| fault-aware LQR |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        aware = (
            f"{r['aware_score']:.3f} ({r['aware_departures']}/{r['episodes']} departed)" if "aware_score" in r else ""
        )
        lines.append(
            f"| {r['vehicle']} | {r['scenario']} | {r['severity'] or ''} | {r['score']:.4f} | {r['twin_score']:.4f} | "
            f"{r['ratio']:.2f} | {r['departures']}/{r['episodes']} | {'yes' if r['bites'] else 'NO'} | "
            f"{'yes' if r['distinct_seeds'] else 'NO'} | {aware} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog="python -m train.papers.calibrate", description=__doc__.splitlines()[0])
    parser.add_argument(
        "--vehicle", action="append", choices=sorted(VEHICLE_ENV), help="vehicle (repeat); default both"
    )
    parser.add_argument("--scenario", action="append", help="held-out scenario (repeat); default every one")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="evaluation seeds")
    parser.add_argument("--workers", type=int, default=2, help="local processes (>= 1)")
    parser.add_argument("--no-aware", action="store_true", help="skip the fault-aware LQR checks")
    parser.add_argument("--probes", action="store_true", help="also fly the probes: why some kinds have one tier")
    parser.add_argument("--probes-only", action="store_true", help="fly the probes and no held-out scenario")
    parser.add_argument("--fingerprints", action="store_true", help="print each seed's draws and score")
    parser.add_argument("--json", type=Path, default=None, help="also write the rows as JSON here")
    args = parser.parse_args(argv)
    if args.workers < 1:
        parser.error(f"--workers must be >= 1, got {args.workers}")
    rows = calibrate(
        tuple(args.vehicle or VEHICLE_ENV),
        [] if args.probes_only else args.scenario,
        tuple(args.seeds),
        args.workers,
        not args.no_aware,
        probes() if args.probes or args.probes_only else None,
    )
    print(format_table(rows))
    if args.fingerprints:
        for r in rows:
            for s in r["seeds"]:
                print(f"{r['vehicle']} {r['scenario']} seed {s['seed']}: {s['fingerprint']}")
    failed = [f"{r['vehicle']}/{r['scenario']}" for r in rows if not (r["bites"] and r["distinct_seeds"])]
    print(
        f"\n{len(rows) - len(failed)}/{len(rows)} rows bite with distinct seeds"
        + (f"; failing: {failed}" if failed else "")
    )
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1, default=float))
    if any(math.isnan(r["ratio"]) for r in rows):
        raise SystemExit("a ratio is NaN")


if __name__ == "__main__":
    main()
