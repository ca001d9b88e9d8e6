"""The main job: every baseline and every zoo agent on the standard scenario suite.

    python -m train.leaderboard [--suite default|full|smoke] [--policy NAME ...] [--workers N]
                                [--executor local|ray|serial] [--fresh]

Writes ``LEADERBOARD.md`` (ranked tables), ``results/leaderboard/episodes.{csv,json}``
(per-episode records with package version, env ids, seeds and git revision) and PNG plots
(tracking responses with fault onsets; score against fault severity). Each finished episode
is appended to ``runs/leaderboard/<suite>/episodes.jsonl`` at once, so an interrupted run
started again finishes only the remaining episodes (``--fresh`` starts over).

Add a policy with ``--policy module:factory`` (``factory(env)`` returns an object with SB3's
``predict``) or ``--policy path/to/model.zip``; it gets its rows next to the built-ins.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import json
import math
import textwrap
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import hv_envs
from hv_envs.faults import SCENARIOS
from hv_envs.metrics import DEPARTURE_SCORE, cvar, degradation_ratio, departure_rate, stratified_bootstrap_ci
from hv_envs.models.vehicle import make_vehicle
from train.eval.runner import Job, evaluate
from train.leaderboard.registry import BUILTIN, TRACKS, PolicySpec, policy_spec, zoo_specs

_CHECKOUT = Path(__file__).resolve().parents[2]
#: Where outputs go by default: the repository root in a source checkout, the working directory
#: for an installed package (never into site-packages).
ROOT = _CHECKOUT if (_CHECKOUT / "pyproject.toml").is_file() else Path.cwd()

#: Env id per vehicle and fault target (nominal scenarios use the sensor id).
ENV_FOR = {
    ("crm_rigid", "sensor"): "HypersonicSensorFault-v0",
    ("crm_rigid", "actuator"): "HypersonicActuatorFault-v0",
    ("crm_flexible", "sensor"): "FlexibleHypersonicSensorFault-v0",
    ("crm_flexible", "actuator"): "FlexibleHypersonicActuatorFault-v0",
}

#: Version of the scenario suite, recorded in every record and in LEADERBOARD.md. 1: fixed-size
#: held-out faults (seeds replayed one episode); 2: held-out faults calibrated by effect on
#: lqr_integral, with sizes, onsets and commands drawn per seed, information tracks.
SUITE_VERSION = 2

#: Held-out scenarios of the default suite: the medium tier of every tiered kind, every single-tier
#: kind, and the three tiers of the actuator loss for the severity plot (the full suite flies all).
_DEFAULT_HELD_OUT = (
    "sensor_bias_h_medium",
    "sensor_drift_V_medium",
    "sensor_noise_h_medium",
    "sensor_noise_V_medium",
    "sensor_noise_alpha_q_medium",
    "sensor_drift_alpha_medium",
    "sensor_drift_q_medium",
    "actuator_gain_easy",
    "actuator_gain_medium",
    "actuator_gain_hard",
    "actuator_limit_Phi_medium",
    "combined_medium",
    "actuator_rate_Phi",
    "actuator_stuck_elevator",
    "actuator_stuck_offset_elevator",
    "actuator_limit_elevator",
    "actuator_rate_elevator",
    "sensor_frozen_h",
    "midflight_actuator_loss",
)
_LEADERBOARD_SCENARIOS = tuple(sorted(n for n, s in SCENARIOS.items() if s.family != "validation"))


@dataclass(frozen=True)
class Suite:
    """Scenarios per vehicle and the evaluation seeds.

    A deterministic scenario (:attr:`hv_envs.faults.Scenario.random` false: nothing drawn per
    episode) is flown on the first seed only; the others replay it bit for bit.
    """

    name: str
    seeds: tuple[int, ...]
    scenarios: dict[str, tuple[str, ...]]

    def seeds_for(self, scenario: str) -> tuple[int, ...]:
        """Seeds flown on ``scenario``: all of them, or the first for a deterministic scenario."""
        return self.seeds if SCENARIOS[scenario].random else self.seeds[:1]


SUITES = {
    "default": Suite(
        "default",
        (0, 1, 2),
        {
            "crm_rigid": (
                "nominal",
                "seed000_sensor_gain",
                "seed000_sensor_gain_calm",
                "seed001_sensor_gain",
                "seed001_actuator_gain",
                *_DEFAULT_HELD_OUT,
            ),
            # seed 000 is a rigid-vehicle paper; its 500 s scenarios are left to --suite full here
            "crm_flexible": ("nominal", "seed001_sensor_gain", "seed001_actuator_gain", *_DEFAULT_HELD_OUT),
        },
    ),
    "full": Suite(
        "full", tuple(range(10)), {"crm_rigid": _LEADERBOARD_SCENARIOS, "crm_flexible": _LEADERBOARD_SCENARIOS}
    ),
    "smoke": Suite("smoke", (0,), {"crm_rigid": ("nominal", "sensor_bias_h_medium")}),
}


def _target(scenario: str) -> str:
    faults = SCENARIOS[scenario].faults
    return "actuator" if faults and all(f.target == "actuator" for f in faults) else "sensor"


def observable(scenario: str, track: str, vehicle: str) -> bool:
    """Whether a policy of ``track`` can see the scenario's faults at all.

    The ``outputs`` track measures h and V only: a scenario whose every fault corrupts another
    sensor (alpha, q) changes nothing it observes, so it is not flown there.
    """
    faults = SCENARIOS[scenario].faults
    if track != "outputs" or not faults:
        return True
    outputs = {make_vehicle(vehicle).state_names[i] for i in make_vehicle(vehicle).output_states}
    return any(f.target == "actuator" or f.channel in outputs | {"all"} for f in faults)


def build_jobs(suite: Suite, policies: list[str]) -> list[Job]:
    """Every (policy, env, scenario, seed) of the suite that the policy can fly and observe."""
    jobs = []
    for name in policies:
        spec = policy_spec(name)
        for vehicle, scenarios in suite.scenarios.items():
            if vehicle not in spec.vehicles:
                continue
            for scenario in scenarios:
                if not observable(scenario, spec.track, vehicle):
                    continue
                env_id = ENV_FOR[(vehicle, _target(scenario))]
                if spec.env_ids is not None and env_id not in spec.env_ids:
                    # a zoo agent flies every scenario of its vehicle, on the id it was trained on
                    env_id = spec.env_ids[0]
                jobs.extend(
                    Job(name, env_id, scenario, seed, dict(spec.env_kwargs)) for seed in suite.seeds_for(scenario)
                )
    return jobs


def default_policies() -> list[str]:
    """Built-in baselines plus every zoo agent."""
    return list(BUILTIN) + list(zoo_specs())


# ---------------------------------------------------------------------------------- output


def _fmt(x: float, digits: int = 3) -> str:
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


def summarize(records: list[dict[str, Any]]) -> dict[tuple[str, str], dict[str, Any]]:
    """Aggregate per (vehicle, policy).

    ``score``: mean over the scenarios of each scenario's mean score (every scenario weighs the
    same); ``ci``: its stratified bootstrap CI (:func:`hv_envs.metrics.stratified_bootstrap_ci`:
    a deterministic scenario's single episode is held fixed); ``episodes``: the number of
    independent episodes behind it (deterministic scenarios are flown once); ``cvar``: mean of
    the worst 20 % of episodes; ``departure_rate``; ``degradation``: held-out score over the
    same policy's nominal score; ``recovery_s``: mean recovery time (s) over the held-out episodes
    with a mid-flight onset that recovered, ``recovered``: the fraction that did.
    """
    groups: dict[tuple[str, str], list[dict[str, Any]]] = defaultdict(list)
    for r in records:
        groups[(r["vehicle"], r["policy"])].append(r)
    out = {}
    for key, rows in groups.items():
        # a fixed order (scenario, seed), not the store's: the bootstrap CI must not depend on what flew first
        rows = sorted(rows, key=lambda r: (r["scenario"], r["seed"]))
        by_scenario: dict[str, list[float]] = defaultdict(list)
        for r in rows:
            by_scenario[r["scenario"]].append(r["score"])
        families = {}
        for family in ("nominal", "design", "held_out"):
            fam = [float(np.mean(v)) for sc, v in by_scenario.items() if SCENARIOS[sc].family == family]
            families[family] = float(np.mean(fam)) if fam else float("nan")
        midflight = [r["recovery_time_s"] for r in rows if r["family"] == "held_out" and _midflight(r)]
        recovered = [t for t in midflight if not math.isnan(t)]
        out[key] = {
            "episodes": len(rows),
            "score": float(np.mean([np.mean(v) for v in by_scenario.values()])),
            "ci": stratified_bootstrap_ci(list(by_scenario.values())),
            "cvar": cvar(np.array([r["score"] for r in rows])),
            "departure_rate": departure_rate(np.array([r["departed"] for r in rows])),
            "degradation": degradation_ratio(
                [r["score"] for r in rows if r["family"] == "held_out"],
                [r["score"] for r in rows if r["family"] == "nominal"],
            ),
            "recovery_s": float(np.mean(recovered)) if recovered else float("nan"),
            "recovered": len(recovered) / len(midflight) if midflight else float("nan"),
            "effort": float(np.mean([r["effort"] for r in rows])),
            "saturation": float(np.mean([r["saturation_fraction"] for r in rows])),
            **families,
        }
    return out


def _midflight(record: dict[str, Any]) -> bool:
    """Whether the episode's scenario has a fault that starts after t = 0 (fixed or drawn onset)."""
    return any(f.onset_s > 0 or f.onset_range_s is not None for f in SCENARIOS[record["scenario"]].faults)


def _track_table(rows: list[tuple[str, dict[str, Any]]]) -> list[str]:
    lines = [
        "| rank | policy | score [95 % CI] (independent episodes) | CVaR 20 % | departures | degradation | "
        "recovery s (recovered) | nominal | design faults | held-out faults | effort | saturation |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for rank, (policy, s) in enumerate(rows, 1):
        lines.append(
            f"| {rank} | `{policy}` | {_fmt(s['score'])} [{_fmt(s['ci'][0])}, {_fmt(s['ci'][1])}] ({s['episodes']}) | "
            f"{_fmt(s['cvar'])} | {s['departure_rate']:.0%} | {_fmt(s['degradation'], 2)}x | "
            f"{_fmt(s['recovery_s'], 1)} ({_fmt_fraction(s['recovered'])}) | {_fmt(s['nominal'])} | "
            f"{_fmt(s['design'])} | {_fmt(s['held_out'])} | {_fmt(s['effort'])} | {_fmt(s['saturation'], 2)} |"
        )
    return lines


def _fmt_fraction(x: float) -> str:
    return "–" if math.isnan(x) else f"{x:.0%}"


def write_markdown(records: list[dict[str, Any]], suite: Suite, path: Path, specs: dict[str, PolicySpec]) -> None:
    """LEADERBOARD.md: per vehicle, one ranked table per information track, then score per scenario."""
    summary = summarize(records)
    lines = [
        "# hv-ftc-bench leaderboard",
        "",
        f"Suite `{suite.name}` version {SUITE_VERSION}: seeds {list(suite.seeds)}; hv-ftc-bench "
        f"{hv_envs.__version__}. Regenerate with `make leaderboard` (`python -m train.leaderboard --suite "
        f"{suite.name}`).",
        "",
        "Score = mean over the scenarios of the mean over their episodes of (nMAE_h + nMAE_V) / 2, the mean "
        "absolute TRUE tracking error over the commanded change; a departure counts as "
        f"{DEPARTURE_SCORE:g} (1000 %), below any flown episode. Lower is better. 95 % CI: stratified "
        "percentile bootstrap over each scenario's independent episodes (a deterministic scenario, marked "
        "below, is flown once: its seeds would replay it bit for bit); the number of independent episodes "
        "behind each CI is in brackets. CVaR: mean of the worst 20 % of episodes (the worst case over the "
        "draws). Degradation: held-out score / the same policy's nominal score. Recovery: time after a "
        "mid-flight onset until the true error stays within 5 % of the commanded change (mean over the "
        "episodes that recovered; the fraction that did in brackets). Held-out scenarios draw the fault size "
        "in the tier's band, the onset in a window and the command's size and sign per seed. Integrators of "
        'every policy work on measured errors (the env\'s default `integral="measured"`).',
        "",
        "Information tracks are ranked separately, so that no policy is ranked against one that sees more: "
        + "; ".join(f"**{t}**: {text}" for t, text in TRACKS.items())
        + ". Scenarios whose faults only corrupt sensors a track does not read are not flown in that track.",
        "",
    ]
    for vehicle in suite.scenarios:
        vehicle_rows = {p: v for (veh, p), v in summary.items() if veh == vehicle}
        if not vehicle_rows:
            continue
        lines += [f"## {make_vehicle(vehicle).label}", ""]
        for track in TRACKS:
            rows = sorted(
                ((p, v) for p, v in vehicle_rows.items() if specs[p].track == track), key=lambda kv: kv[1]["score"]
            )
            if rows:
                lines += [f"### Track `{track}`: {TRACKS[track]}", "", *_track_table(rows), ""]
        policies = sorted(vehicle_rows, key=lambda p: (list(TRACKS).index(specs[p].track), vehicle_rows[p]["score"]))
        lines += [
            "Score per scenario (departed episodes / episodes in brackets when any; `–`: not flown in this track):",
            "",
            "| scenario | tier | episodes | " + " | ".join(f"`{p}` ({specs[p].track})" for p in policies) + " |",
            "|---|---|---|" + "---|" * len(policies),
        ]
        for scenario in suite.scenarios[vehicle]:
            sc = SCENARIOS[scenario]
            cells = []
            for p in policies:
                sel = [r for r in records if r["vehicle"] == vehicle and r["policy"] == p and r["scenario"] == scenario]
                if not sel:
                    cells.append("–")
                    continue
                dep = sum(r["departed"] for r in sel)
                flown = [r["score"] for r in sel if not r["departed"]]
                text = _fmt(float(np.mean(flown))) if flown else "departed"
                cells.append(text + (f" ({dep}/{len(sel)})" if dep and flown else ""))
            episodes = "1 (deterministic)" if not sc.random else str(len(suite.seeds_for(scenario)))
            lines.append(f"| {scenario} | {sc.severity or ''} | {episodes} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += ["## Policies", ""]
    for name in sorted({r["policy"] for r in records}):
        lines.append(f"- `{name}` (track `{specs[name].track}`): {specs[name].description}")
    lines += [
        "",
        "Plots: `results/leaderboard/tracking_*.png` (first seed, true h and V against the reference, fault "
        "onsets dotted) and `results/leaderboard/severity_*.png` (score against the severity tier); per-episode "
        "records with package version, suite version, env ids, seeds and git revision: "
        "`results/leaderboard/episodes.{csv,json}`.",
        "",
    ]
    path.write_text("\n".join(lines))


def write_records(records: list[dict[str, Any]], directory: Path) -> None:
    """Per-episode CSV and JSON (traces left out)."""
    directory.mkdir(parents=True, exist_ok=True)
    flat = [{k: v for k, v in r.items() if k != "trace"} for r in records]
    (directory / "episodes.json").write_text(json.dumps(flat, indent=1, sort_keys=True, default=str))
    keys = sorted({k for r in flat for k in r} - {"key", "env_kwargs"})
    with (directory / "episodes.csv").open("w", newline="") as handle:
        writer = csv.DictWriter(
            handle,
            fieldnames=["policy", "env_id", "scenario", "seed"]
            + [k for k in keys if k not in ("policy", "env_id", "scenario", "seed")]
            + ["env_kwargs"],
        )
        writer.writeheader()
        for r in flat:
            writer.writerow({**{k: r.get(k) for k in keys}, "env_kwargs": json.dumps(r["env_kwargs"], sort_keys=True)})


def _clip_to_view(values: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Keep a diverging curve from squashing the others: clip at 5x the reference's range."""
    bound = 5 * (np.max(np.abs(reference)) + 1)
    return np.clip(values, -bound, bound)


def _tracking_plot(sel: list[dict[str, Any]], title: str, path: Path) -> None:
    """True (solid) and measured (dotted, where a sensor fault makes them differ) h and V per policy."""
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    from hv_envs.rendering import FAULT_ONSET_COLOR

    fig, axes = plt.subplots(2, 1, figsize=(9, 5), sharex=True, layout="constrained")
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    handles = [Line2D([], [], color="k", ls="--", lw=1, label="reference")]
    onsets: set[float] = set()
    any_measured = any_departed = False
    longest = max(sel, key=lambda r: len(r["trace"]["t"]))["trace"]  # a departed flight cuts its reference short
    for j, ax in enumerate(axes):
        ax.plot(longest["t"], np.array(longest["y_ref"])[:, j], "k--", lw=1)
    for i, r in enumerate(sorted(sel, key=lambda r: r["policy"])):
        tr, color = r["trace"], colors[i % len(colors)]
        t, y, ref = np.array(tr["t"]), np.array(tr["y"]), np.array(tr["y_ref"])
        measured = np.array(tr.get("y_measured", tr["y"]))
        for j, ax in enumerate(axes):
            ax.plot(t, _clip_to_view(y[:, j], ref[:, j]), color=color, lw=1.1)
            if not np.allclose(measured[:, j], y[:, j]):
                ax.plot(t, _clip_to_view(measured[:, j], ref[:, j]), color=color, lw=0.9, ls=":")
                any_measured = True
            if r["departed"]:
                ax.plot(t[-1], _clip_to_view(y[-1:, j], ref[:, j])[0], "x", color=color, ms=8, mew=2)
                any_departed = True
        label = textwrap.fill(r["policy"] + (" (departed)" if r["departed"] else ""), 40)  # a .zip path is long
        handles.append(Line2D([], [], color=color, lw=1.1, label=label))
        onsets.update(tr["fault_onsets"])
    for onset in sorted(onsets):
        for ax in axes:
            ax.axvline(onset, color=FAULT_ONSET_COLOR, ls=":", lw=1.2)
    if any_measured:
        handles.append(Line2D([], [], color="0.3", ls=":", lw=0.9, label="measured by the sensors (dotted)"))
    if any_departed:
        handles.append(Line2D([], [], color="0.3", ls="", marker="x", mew=2, label="departure (end of flight)"))
    if onsets:
        when = ", ".join(f"{o:g}" for o in sorted(onsets))
        handles.append(Line2D([], [], color=FAULT_ONSET_COLOR, ls=":", lw=1.2, label=f"fault onset (t = {when} s)"))
    axes[0].set_ylabel("Δh from trim (ft)")
    axes[1].set_ylabel("ΔV from trim (ft/s)")
    axes[1].set_xlabel("time (s)")
    fig.suptitle(title, fontsize=10)
    fig.legend(handles=handles, loc="outside right upper", fontsize=7)  # beside the axes, never on the data
    fig.savefig(path, dpi=80)
    plt.close(fig)


def _severity_plot(records: list[dict[str, Any]], vehicle: str, bases: list[str], path: Path) -> None:
    """Mean score per severity tier; a departure scores DEPARTURE_SCORE, drawn as a line."""
    import matplotlib.pyplot as plt

    tiers = ("easy", "medium", "hard")
    fig, axes = plt.subplots(1, len(bases), figsize=(4 * len(bases) + 2, 3.6), squeeze=False, layout="constrained")
    for ax, base in zip(axes[0], bases, strict=True):
        for policy in sorted({r["policy"] for r in records if r["vehicle"] == vehicle}):
            means = []
            for tier in tiers:
                sc = [
                    r["score"]
                    for r in records
                    if r["vehicle"] == vehicle and r["policy"] == policy and r["scenario"] == f"{base}_{tier}"
                ]
                means.append(np.mean(sc) if sc else np.nan)
            ax.plot(tiers, means, marker="o", label=textwrap.fill(policy, 40))
        ax.axhline(DEPARTURE_SCORE, color="k", ls="--", lw=0.8, label=f"departure (score {DEPARTURE_SCORE:g})")
        ax.set_yscale("log")
        ax.set_title(base, fontsize=9)
        ax.set_xlabel("fault severity tier")
        ax.set_ylabel(f"mean score (log; lower is better, {DEPARTURE_SCORE:g} = departure)", fontsize=8)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right upper", fontsize=7)
    fig.savefig(path, dpi=80)
    plt.close(fig)


def write_plots(records: list[dict[str, Any]], suite: Suite, directory: Path) -> list[Path]:
    """Tracking responses (seed = the suite's first) and score against severity tier."""
    import matplotlib

    matplotlib.use("Agg")

    written = []
    first_seed = suite.seeds[0]
    for vehicle, scenarios in suite.scenarios.items():
        for scenario in scenarios:
            sel = [
                r
                for r in records
                if r["vehicle"] == vehicle and r["scenario"] == scenario and r["seed"] == first_seed and "trace" in r
            ]
            if not sel:
                continue
            path = directory / f"tracking_{vehicle}_{scenario}.png"
            _tracking_plot(sel, f"{vehicle}: {scenario} (seed {first_seed})", path)
            written.append(path)
        tiers = ("easy", "medium", "hard")
        bases = sorted({SCENARIOS[s].name.rsplit("_", 1)[0] for s in scenarios if SCENARIOS[s].severity})
        bases = [b for b in bases if all(f"{b}_{t}" in scenarios for t in tiers)]
        if not bases:
            continue
        path = directory / f"severity_{vehicle}.png"
        _severity_plot(records, vehicle, bases, path)
        written.append(path)
    return written


# ---------------------------------------------------------------------------------- main


def _load_done(path: Path) -> dict[str, dict[str, Any]]:
    """The records of a JSONL store, by key; a line cut by a crash mid-write is skipped."""
    done = {}
    if path.is_file():
        for line in path.read_text().splitlines():
            if line.strip():
                try:
                    record = json.loads(line)
                except json.JSONDecodeError:  # a line cut by a crash: its episode is flown again
                    continue
                done[record["key"]] = record
    return done


def repair_store(path: Path) -> int:
    """Make a JSONL store safe to append to: drop a torn last line; return the number of bytes dropped.

    A crash mid-write leaves the last line without its newline; the next run's first record
    would then be written onto it, and both would be lost. The torn line's episode is flown
    again on resume.
    """
    if not path.is_file():
        return 0
    data = path.read_bytes()
    if not data or data.endswith(b"\n"):
        return 0
    keep = data.rfind(b"\n") + 1  # 0 if the store is one torn line
    with path.open("r+b") as handle:
        handle.truncate(keep)
    return len(data) - keep


def _append_record(handle: Any, record: dict[str, Any]) -> None:
    """One record, one line, flushed at once (what a crash can cut is only this line)."""
    handle.write(json.dumps(record, sort_keys=True, default=str) + "\n")
    handle.flush()


def run(
    suite_name: str = "default",
    policies: list[str] | None = None,
    executor: str = "local",
    workers: int | None = None,
    fresh: bool = False,
    out_dir: Path | None = None,
    markdown: Path | None = None,
    progress: bool = True,
    max_jobs: int | None = None,
    state_dir: Path | None = None,
) -> list[dict[str, Any]]:
    """Run (or resume) a suite and write every output; return the records.

    Outputs go to ``LEADERBOARD.md`` and ``results/leaderboard/`` for the default suite, and
    to ``LEADERBOARD_<suite>.md`` and ``results/leaderboard_<suite>/`` otherwise. A run on a
    subset of the policies (``--policy X``) writes its own table and records under
    ``results/leaderboard[_<suite>]/partial/<policies>/`` and never touches the committed
    LEADERBOARD.md (unless ``out_dir`` / ``markdown`` say otherwise). The incremental store is
    ``runs/leaderboard/<suite>/episodes.jsonl`` (or ``state_dir``); its records are keyed by the
    policy's content and the env configuration (:attr:`train.eval.runner.Job.key`), so a changed
    policy re-flies and an unchanged one reuses its episodes (the count is printed).
    ``max_jobs`` stops after that many new episodes (used to test interruption).
    """
    if suite_name not in SUITES:
        raise ValueError(f"suite={suite_name!r} is unknown; allowed: {sorted(SUITES)}")
    suite = SUITES[suite_name]
    policies = policies or default_policies()
    specs = {name: policy_spec(name) for name in policies}
    jobs = build_jobs(suite, policies)
    state_dir = state_dir or ROOT / "runs" / "leaderboard" / suite_name
    state_dir.mkdir(parents=True, exist_ok=True)
    store = state_dir / "episodes.jsonl"
    if fresh and store.exists():
        store.unlink()
    repair_store(store)
    done = _load_done(store)
    todo = [j for j in jobs if j.key not in done]
    if progress:
        print(f"leaderboard[{suite_name}]: {len(jobs) - len(todo)} of {len(jobs)} episodes reused from {store}")
    if max_jobs is not None:
        todo = todo[:max_jobs]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(
            total=len(jobs),
            initial=len(jobs) - len([j for j in jobs if j.key not in done]),
            unit="episode",
            desc=f"leaderboard[{suite_name}]",
        )

    with store.open("a") as handle:

        def on_record(record: dict[str, Any]) -> None:
            _append_record(handle, record)
            done[record["key"]] = record
            if bar is not None:
                bar.update(1)

        evaluate(todo, executor=executor, workers=workers, trace_every=10, on_record=on_record)
    if bar is not None:
        bar.close()
    # a record is the episode of its content; the job names the policy it is shown under
    found = [j for j in jobs if j.key in done]
    records = sorted(
        ({**done[j.key], "policy": j.policy, "suite": suite_name, "suite_version": SUITE_VERSION} for j in found),
        key=lambda r: (r["key"], r["policy"]),
    )
    if len(records) < len(jobs):
        return records  # interrupted on purpose (max_jobs): outputs are written by the run that completes
    suffix = "" if suite_name == "default" else f"_{suite_name}"
    default_out = ROOT / "results" / f"leaderboard{suffix}"
    default_markdown = ROOT / f"LEADERBOARD{suffix}.md"
    if set(policies) != set(default_policies()):
        default_out = default_out / "partial" / _slug(policies)
        default_markdown = default_out / "LEADERBOARD.md"
    out_dir = out_dir or default_out
    out_dir.mkdir(parents=True, exist_ok=True)
    write_records(records, out_dir)
    write_plots(records, suite, out_dir)
    write_markdown(records, suite, markdown or default_markdown, specs)
    return records


def _worker_count(text: str) -> int:
    """``--workers``: an integer >= 1 (the rule of :func:`train.eval.runner.evaluate`, checked at parse time)."""
    try:
        workers = int(text)
    except ValueError:
        workers = None
    if workers is None or workers < 1:
        raise argparse.ArgumentTypeError(f"workers={text!r} is not allowed; allowed: an integer >= 1")
    return workers


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``python -m train.leaderboard`` (every flag documented)."""
    parser = argparse.ArgumentParser(
        prog="python -m train.leaderboard",
        description=__doc__.splitlines()[0],
        epilog="Loading a .zip policy (and its vecnormalize.pkl) unpickles arbitrary Python objects, which can run "
        "code: only pass models you trust, as stable-baselines3 warns for its own load().",
    )
    parser.add_argument("--suite", default="default", choices=sorted(SUITES), help="scenario suite (default: default)")
    parser.add_argument(
        "--policy",
        action="append",
        help="policy to evaluate, repeatable: a built-in or zoo/<name>, module:factory, a SB3 model .zip "
        "(WARNING: a .zip is unpickled and can run code; load only files you trust), or 'all' for every built-in "
        "and zoo agent next to the others (default: all built-ins and zoo agents)",
    )
    parser.add_argument(
        "--executor", default="local", choices=["local", "ray", "serial"], help="where episodes run (default: local)"
    )
    parser.add_argument(
        "--workers", type=_worker_count, default=None, help="local worker processes, >= 1 (default: the number of CPUs)"
    )
    parser.add_argument("--fresh", action="store_true", help="ignore episodes recorded by an earlier run")
    parser.add_argument(
        "--out-dir",
        type=Path,
        default=None,
        help="directory for episodes.{csv,json} and the plots (default: results/leaderboard[_<suite>])",
    )
    parser.add_argument(
        "--markdown", type=Path, default=None, help="ranked tables to write (default: LEADERBOARD[_<suite>].md)"
    )
    parser.add_argument(
        "--state-dir",
        type=Path,
        default=None,
        help="directory of the resumable episode store episodes.jsonl (default: runs/leaderboard/<suite>)",
    )
    return parser


def _slug(policies: list[str]) -> str:
    """A directory name for a subset of policies: readable, and unique by a hash of the exact list."""
    readable = "+".join("".join(c if c.isalnum() or c in "-_" else "-" for c in p) for p in sorted(policies))
    digest = hashlib.sha256("\n".join(sorted(policies)).encode()).hexdigest()[:8]
    return f"{readable[:60]}-{digest}"


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    args = build_parser().parse_args(argv)
    started = time.perf_counter()
    policies = args.policy
    if policies:
        policies = list(dict.fromkeys(default_policies() + policies)) if "all" in policies else policies
        policies = [p for p in policies if p != "all"]
    try:
        records = run(
            args.suite,
            policies,
            args.executor,
            args.workers,
            args.fresh,
            args.out_dir,
            args.markdown,
            state_dir=args.state_dir,
        )
    except KeyboardInterrupt:
        print("interrupted: every finished episode is in the store; run the same command again to finish")
        raise SystemExit(130) from None
    print(f"{len(records)} episodes, wall time {time.perf_counter() - started:.1f} s")


if __name__ == "__main__":
    main()
