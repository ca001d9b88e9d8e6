"""Several training seeds of one recipe: choose the shipped one on validation, report all on the test.

    python -m train.leaderboard.seeds ship runs/campaign/ppo_rigid_sensor_s{0,1,2} --name ppo_rigid_sensor
    python -m train.leaderboard.seeds report runs/campaign/ppo_rigid_sensor_s{0,1,2} [--json out.json]
    python -m train.leaderboard.seeds ablation runs/campaign/ablation_* [--out reports/rl_ablation.md]

Rules (written into every card):

* each seed's checkpoint is its lowest validation score (:mod:`train.agents.validation`, scenarios the
  leaderboard never flies);
* the shipped seed is the one whose selected checkpoint has the lowest validation score;
* every seed's selected checkpoint is then flown on the leaderboard's default suite for its
  vehicle (the test), and the card reports the interquartile mean across seeds with a percentile
  bootstrap CI over seeds next to the shipped seed's score, and the same per family and per
  design scenario as ratios to ``lqr_integral`` flown on the same jobs.
"""

from __future__ import annotations

import argparse
import csv
import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np

import hv_envs
from train import ZOO_DIR
from train.eval.scoring import family_means, iqm, iqm_ci, scenario_means
from train.leaderboard.jobs import Job, evaluate
from train.leaderboard.main import store_path
from train.leaderboard.registry import BUILTIN, PolicySpec, policy_content_hash, policy_spec
from train.leaderboard.suite import DEFAULT_SEEDS, SUITE_VERSION, SUITES, build_jobs

__all__ = ["evaluate_runs", "report", "ship", "shipped_run"]


def validation_rows(run: Path) -> list[dict[str, float]]:
    """The run's ``validation.csv`` as floats."""
    path = run / "validation.csv"
    if not path.is_file():
        raise ValueError(f"run {str(run)!r} has no validation.csv: train it with --eval-freq > 0")
    with path.open() as handle:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(handle)]


def selection(run: Path) -> dict[str, Any]:
    """What the run's validation chose (``best/selection.json``)."""
    path = run / "best" / "selection.json"
    if not path.is_file():
        raise ValueError(f"run {str(run)!r} has no best/selection.json")
    return json.loads(path.read_text())


def shipped_run(runs: list[Path]) -> Path:
    """The run whose selected checkpoint has the lowest validation score (ties: the first)."""
    return min(runs, key=lambda r: selection(r)["score"])


def best_classical(records: dict[str, list[dict[str, Any]]], env_id: str, track: str) -> tuple[str, dict[str, float]]:
    """The classical built-in of ``track`` with the lowest score over the jobs (mean of scenario means), its summary."""
    summaries = {name: _summary(rs, env_id) for name, rs in records.items()
                 if name in BUILTIN and BUILTIN[name].track == track}  # fmt: skip
    name = min(summaries, key=lambda n: summaries[n]["score"])
    return name, summaries[name]


def selected_policy(run: Path) -> str:
    """The leaderboard name of a run's selected checkpoint (an SB3 zip or an ARS ``policy.npz``)."""
    best = run / "best"
    return str(best / "policy.npz") if (best / "policy.npz").is_file() else str(best / "model.zip")


def evaluate_runs(
    runs: list[Path], workers: int = 1, scenarios: tuple[str, ...] | None = None, track: bool = True
) -> dict[str, list[dict[str, Any]]]:
    """Every run's selected checkpoint, ``lqr_integral`` and (``track``) every classical built-in of its track.

    All on the default suite's jobs of the id. ``scenarios``: only these scenarios of the suite
    (the ablation table flies nominal and the design one, against ``lqr_integral`` only).
    """
    out: dict[str, list[dict[str, Any]]] = {}
    first = None
    for run in runs:
        jobs = build_jobs(SUITES["default"], [policy_spec(selected_policy(run))])
        jobs = [j for j in jobs if scenarios is None or j.scenario in scenarios]
        first = first or jobs
        out[str(run)] = evaluate(jobs, workers=workers)
    env_id = json.loads((runs[0] / "config.json").read_text())["args"]["env"]
    out.update(classical_on(first, env_id, policy_spec(selected_policy(runs[0])).track if track else None, workers))
    return out


def classical_on(jobs: list[Job], env_id: str, track: str | None, workers: int = 1) -> dict[str, list[dict[str, Any]]]:
    """``lqr_integral`` and every classical built-in of ``track`` on the (scenario, seed) of ``jobs``, on ``env_id``.

    By name. ``track=None``: ``lqr_integral`` alone. Records of the leaderboard's default store
    with the same keys are reused; the rest fly.
    """
    vehicle = hv_envs.ENV_IDS[env_id].vehicle
    of_track = [spec.name for spec in BUILTIN.values() if spec.track == track and vehicle in spec.vehicles]
    names = ["lqr_integral", *(name for name in of_track if name != "lqr_integral")]
    same = [Job(name, env_id, j.scenario, j.seed, dict(BUILTIN[name].env_kwargs), SUITE_VERSION)
            for name in names for j in jobs]  # fmt: skip
    records = evaluate(same, workers=workers, reuse=store_path("default"))
    return {name: [r for r in records if r["policy"] == name] for name in names}


def _within(fault: Any, trained: Any) -> bool:
    """Whether the training's fault ``trained`` draws every size of ``fault``, from t = 0, constant, permanent."""
    same = ("target", "channel", "kind", "about", "variation", "onset_s", "onset_range_s", "ramp_s", "duration_s")
    if any(getattr(fault, name) != getattr(trained, name) for name in same):
        return False
    if fault.bounds is None and fault.magnitude is None:  # frozen, stuck: no size
        return trained.bounds is None and trained.magnitude is None
    lo, hi = fault.bounds or (fault.magnitude, fault.magnitude)
    t_lo, t_hi = trained.bounds or (trained.magnitude, trained.magnitude)
    return t_lo <= lo and hi <= t_hi


def _covered(scenario: str, env_id: str) -> bool:
    """Whether the training distribution of ``env_id`` contains a scenario's faults.

    Covered: one of the training's fault sets (:data:`train.agents.training_env.TRAINING_FAULTS`)
    has the scenario's faults, channel by channel, with the same kind, reference point
    (``about``), onset and evolution, and draws every size the scenario draws. A gain about zero
    (the whole signal) is not one about trim (the deviation from trim), though both are gains.
    """
    from hv_envs.faults import SCENARIOS
    from train.agents.training_env import TRAINING_FAULTS

    faults = sorted(SCENARIOS[scenario].faults, key=lambda f: (f.target, f.channel, f.kind))
    for trained in TRAINING_FAULTS[hv_envs.ENV_IDS[env_id].target]:
        trained = sorted(trained, key=lambda f: (f.target, f.channel, f.kind))
        if faults and len(faults) == len(trained) and all(map(_within, faults, trained)):
            return True
    return False


def recount_coverage(name: str) -> Path:
    """Re-derive a shipped card's "held-out, covered by training" entries under :func:`_covered`'s rule.

    A card keeps per-seed family means, not scenario means, so its entries can be re-derived only
    where the rule leaves no held-out scenario of the card's suite covered (then they are NaN);
    otherwise the seeds must be flown again (``ship``). Its ratios, IQM and the classical
    policies' entries follow with :func:`refresh_comparisons` (``compare --coverage`` runs both).

    Raises
    ------
    ValueError
        If some held-out scenario of the card's suite is covered: its entries need the seeds' records.
    """
    from hv_envs.faults import SCENARIOS

    card = json.loads((ZOO_DIR / name / "card.json").read_text())
    env_id = card["env_id"]
    flown = {j.scenario for j in build_jobs(SUITES["default"], [policy_spec(f"zoo/{name}")])}
    held_out = sorted(sc for sc in flown if SCENARIOS[sc].family == "held_out")
    covered = [sc for sc in held_out if _covered(sc, env_id)]
    if covered:
        raise ValueError(f"card {name!r}: the held-out scenarios {covered} are covered; re-ship it from its runs")
    for seed in card["summary"]["seeds"].values():
        seed["held_out_covered"] = float("nan")
    path = ZOO_DIR / name / "card.json"
    path.write_text(json.dumps(card, indent=2, sort_keys=True, default=str))
    return path


def _summary(records: list[dict[str, Any]], env_id: str) -> dict[str, float]:
    """Score per family (the leaderboard's mean of scenario means), the id's design scenario, departures."""
    means = scenario_means(records)
    families = {r["scenario"]: r["family"] for r in records}
    out = {"score": float(np.mean(list(means.values()))), **family_means(records)}
    out["design_scenario"] = means.get(hv_envs.ENV_IDS[env_id].scenario, float("nan"))
    covered = [m for sc, m in means.items() if families[sc] == "held_out" and _covered(sc, env_id)]
    out["held_out_covered"] = float(np.mean(covered)) if covered else float("nan")
    out["departures"] = float(np.mean([r["departed"] for r in records]))
    out["design_departures"] = float(
        np.mean([r["departed"] for r in records if r["family"] in ("nominal", "design")] or [np.nan])
    )
    return out


KEYS = ("nominal", "design_scenario", "design", "held_out", "held_out_covered", "score")


def report(runs: list[Path], records: dict[str, list[dict[str, Any]]]) -> dict[str, Any]:
    """Per-seed, IQM (``rliable``) and shipped-seed summaries, and their ratios.

    To ``lqr_integral`` and to the best classical built-in of the agent's track, both flown on the
    same jobs.
    """
    env_id = json.loads((runs[0] / "config.json").read_text())["args"]["env"]
    seeds = {str(r): _summary(records[str(r)], env_id) for r in runs}
    shipped = str(shipped_run(runs))
    out: dict[str, Any] = {"env_id": env_id, "seeds": seeds, "shipped": shipped, "test_seeds": list(DEFAULT_SEEDS)}
    out["validation"] = {str(r): selection(r) for r in runs}
    config = json.loads((runs[0] / "config.json").read_text())
    track = PolicySpec("run", "", config.get("env_kwargs", {})).track  # what the agent observes
    return {**out, **_comparisons(seeds, shipped, records, env_id, track)}


#: The evaluation seeds of the cards written before the default suite flew ten (suite version 2).
_FIRST_CARD_SEEDS = (0, 1, 2)


def refresh_comparisons(name: str, workers: int = 1, flown: dict[tuple, Any] | None = None) -> Path:
    """Re-take a shipped card's ratios: ``lqr_integral`` and every classical built-in of its track on its jobs.

    The card keeps its seeds' test scores (its training runs need not exist here); the classical
    policies fly the same scenarios on the card's evaluation seeds. ``flown`` keeps the classical
    records across calls (the cards of one id share their jobs).
    """
    path = ZOO_DIR / name / "card.json"
    card = json.loads(path.read_text())
    summary = card["summary"]
    seeds = tuple(summary.get("test_seeds", _FIRST_CARD_SEEDS))
    spec = policy_spec(f"zoo/{name}")
    jobs = [j for j in build_jobs(SUITES["default"], [spec]) if j.seed in seeds]
    what = (card["env_id"], spec.track, tuple((j.scenario, j.seed) for j in jobs))
    flown = {} if flown is None else flown
    if what not in flown:
        flown[what] = classical_on(jobs, card["env_id"], spec.track, workers)
    records = flown[what]
    comparisons = _comparisons(summary["seeds"], summary["shipped"], records, card["env_id"], spec.track)
    summary.update(comparisons, test_seeds=list(seeds))
    path.write_text(json.dumps(card, indent=2, sort_keys=True, default=str))
    return path


def _comparisons(
    seeds: dict[str, dict[str, float]],
    shipped: str,
    records: dict[str, list[dict[str, Any]]],
    env_id: str,
    track: str,
) -> dict[str, Any]:
    """IQM over seeds with its CI, every ratio to ``lqr_integral`` and to the best classical built-in of ``track``."""
    lqr = _summary(records["lqr_integral"], env_id)
    best_name, best = best_classical(records, env_id, track)
    out: dict[str, Any] = {"lqr_integral": lqr, "best_classical": {"name": best_name, **best}}
    for key in KEYS:
        values = np.array([seeds[run][key] for run in seeds])
        out.setdefault("iqm", {})[key] = iqm(values)
        out.setdefault("iqm_ci", {})[key] = iqm_ci(values)
        out.setdefault("ratio_iqm", {})[key] = iqm(values) / lqr[key]
        out.setdefault("ratio_shipped", {})[key] = seeds[shipped][key] / lqr[key]
        out.setdefault("ratio_iqm_best", {})[key] = iqm(values) / best[key]
        out.setdefault("ratio_shipped_best", {})[key] = seeds[shipped][key] / best[key]
    for key in ("departures", "design_departures"):
        out[key] = {"shipped": seeds[shipped][key], "lqr_integral": lqr[key], "best_classical": best[key]}
    return out


def _curves(runs: list[Path], shipped: Path, path: Path) -> None:
    """Validation score of every seed (thin), their mean and range (band), the shipped checkpoint (marker)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curves = [validation_rows(r) for r in runs]
    n = min(len(c) for c in curves)
    steps = np.array([row["timesteps"] for row in curves[0][:n]])
    scores = np.array([[row["score"] for row in c[:n]] for c in curves])
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for run, curve in zip(runs, curves, strict=True):
        ax.plot([r["timesteps"] for r in curve], [r["score"] for r in curve], lw=0.8, alpha=0.6, label=run.name)
    ax.fill_between(steps, scores.min(0), scores.max(0), alpha=0.2, color="k", label="range")
    ax.plot(steps, scores.mean(0), color="k", lw=1.5, label="mean")
    chosen = selection(shipped)
    ax.plot([chosen["timesteps"]], [chosen["score"]], "r*", ms=10, label="shipped")
    ax.set_yscale("log")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("validation score (lower is better)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def _fmt(x: float) -> str:
    return "–" if np.isnan(x) else f"{x:.3f}"


def _ratio(x: float) -> str:
    return "–" if np.isnan(x) else f"{x:.2f}x"


def _saved_or_evaluated(runs: list[Path], saved: Path, workers: int) -> dict[str, list[dict[str, Any]]]:
    """The runs' test records: from ``saved`` if it holds them for these selected policies, else flown (and saved).

    Keyed by each run's selected policy's content (weights and the code it runs), so a retrained
    run of the same name is flown again.
    """
    policies = {str(run): policy_content_hash(selected_policy(run)) for run in runs}
    data = json.loads(saved.read_text()) if saved.is_file() else {}
    if data.get("policies") == policies:
        return data["records"]
    records = evaluate_runs(runs, workers)
    saved.write_text(json.dumps({"policies": policies, "records": records}, default=str))
    return records


def ship(runs: list[Path], name: str, workers: int = 1) -> Path:
    """Copy the shipped seed's selected checkpoint into ``train/zoo/<name>``; write its card and curves."""
    shipped = shipped_run(runs)
    config = json.loads((shipped / "config.json").read_text())
    records = _saved_or_evaluated(runs, runs[0].parent / f"{name}_test_records.json", workers)
    summary = report(runs, records)
    target = ZOO_DIR / name
    if target.exists():
        shutil.rmtree(target)
    target.mkdir(parents=True)
    for filename in ("model.zip", "policy.npz", "obs_normalization.json"):
        if (shipped / "best" / filename).is_file():
            shutil.copy(shipped / "best" / filename, target / filename)
    (target / "config.json").write_text(json.dumps(config, indent=2, sort_keys=True, default=str))
    _curves(runs, shipped, target / "learning_curve.png")
    chosen = selection(shipped)
    env_id, algo = config["args"]["env"], config["args"]["algo"]
    residual = config.get("residual")
    base = (config.get("law") or {}).get("base", "lqr_integral")
    kind = f"residual {algo.upper()} on {base}" if residual else algo.upper()
    from train.agents.residual import OBSERVER_FEATURES, observes_dead_reckoning

    kind += f" {OBSERVER_FEATURES}" if observes_dead_reckoning(config) else ""
    training = config.get("method") or "reward 'tracking'"
    card = {
        "algo": algo,
        "env_id": env_id,
        "vehicle": hv_envs.ENV_IDS[env_id].vehicle,
        "env_kwargs": config["env_kwargs"],
        "residual": residual,
        "law": config.get("law"),
        "seed": config["args"]["seed"],
        "seeds": [json.loads((r / "config.json").read_text())["args"]["seed"] for r in runs],
        "timesteps": int(chosen["timesteps"]),
        "run_timesteps": config.get("num_timesteps"),
        "wall_time_s": config.get("wall_time_s"),
        "env_steps_per_s": config.get("env_steps_per_s"),
        "git_revision": config.get("git_revision"),
        "selection": "each seed: lowest validation score; shipped: the seed with the lowest",
        "description": f"{kind} on {env_id} ({training}, faults over the design bounds), validation-selected "
        f"checkpoint at {int(chosen['timesteps'])} steps of seed {config['args']['seed']} (of seeds "
        f"{', '.join(str(json.loads((r / 'config.json').read_text())['args']['seed']) for r in runs)})",
        "summary": summary,
    }
    (target / "card.json").write_text(json.dumps(card, indent=2, sort_keys=True, default=str))
    (target / "README.md").write_text(_card_markdown(name, card, runs))
    return target


_ALGO_SOURCE = {
    "ars": "Augmented Random Search, linear policy (train.agents.ars; Mania, Guy and Recht 2018)",
    "recurrent_ppo": "RecurrentPPO (sb3-contrib)",
}


def rewrite_card(name: str) -> Path:
    """Rewrite a shipped agent's ``README.md`` from its ``card.json`` (no flight)."""
    card = json.loads((ZOO_DIR / name / "card.json").read_text())
    runs = [Path(r) for r in card["summary"]["seeds"]]
    (ZOO_DIR / name / "README.md").write_text(_card_markdown(name, card, runs))
    return ZOO_DIR / name / "README.md"


_OBSERVER = (
    "; its observation adds an observer's outputs, the dead-reckoned error integral and the h, V innovations"
    " (train.agents.residual.DirectLaw), no control law"
)


def _pure_ars(card: dict[str, Any]) -> bool:
    return card["algo"] == "ars" and not card["residual"]


def _algorithm_source(name: str, card: dict[str, Any]) -> str:
    """Who trained the agent: ARS, sb3-contrib, stable-baselines3, or sbx (its run's ``backend``)."""
    if card["algo"] in _ALGO_SOURCE:
        return _ALGO_SOURCE[card["algo"]]
    config = ZOO_DIR / name / "config.json"
    if config.is_file() and json.loads(config.read_text()).get("backend") == "jax":
        return f"{card['algo']} (sbx, SB3's JAX edition; the actor ships as an SB3 zip)"
    return f"{card['algo']} (stable-baselines3)"


def _training_episodes(name: str, card: dict[str, Any]) -> str:
    """``"; training episodes of N s"`` from the shipped run's ``config.json`` (by its trainer's rule), or ``""``.

    An SB3 run's length is its last ``TrainingDistribution`` wrapper's sampler's, as in
    :func:`train.agents.sb3.make_vec_env`; matched by class name, since early runs spell the
    module ``train.training_env``.
    """
    from train.agents.ars import episode_seconds
    from train.agents.training_env import TrainingDistribution, TrainingSampler

    path = ZOO_DIR / name / "config.json"
    if not path.is_file():
        return ""
    config = json.loads(path.read_text())
    if card["algo"] == "ars":
        return f"; training episodes of {episode_seconds(card['env_id'], config['args'].get('episode_s')):g} s"
    wrappers = (config.get("hyperparams") or {}).get("env_wrapper") or []
    samplers = [
        kw for w in wrappers for cls, kw in w.items() if cls.rpartition(".")[2] == TrainingDistribution.__name__
    ]
    return f"; training episodes of {TrainingSampler(**samplers[-1]).episode_s:g} s" if samplers else ""


def _card_markdown(name: str, card: dict[str, Any], runs: list[Path]) -> str:
    from train.agents.residual import observes_dead_reckoning

    s = card["summary"]
    lqr, best = s["lqr_integral"], s.get("best_classical")
    seeds = s.get("test_seeds", _FIRST_CARD_SEEDS)
    lines = [
        f"# Zoo agent `{name}`",
        "",
        card["description"] + ".",
        "",
        f"- algorithm: {_algorithm_source(name, card)}"
        + (f", residual law {card['residual']}" if card["residual"] else "")
        + (", no base law (M = 0 holds trim; the env's own observation scaling)" if _pure_ars(card) else "")
        + (_OBSERVER if observes_dead_reckoning(card) else ""),
        f"- env kwargs: `{json.dumps(card['env_kwargs'])}`",
        f"- training: `python -m train.agents.campaign` ({len(runs)} seeds); shipped seed {card['seed']}: "
        f"{card['run_timesteps']} steps in {(card['wall_time_s'] or 0) / 60:.1f} min "
        f"({(card['env_steps_per_s'] or 0):.0f} env-steps/s, 2 cores shared with the campaign's other runs)"
        + _training_episodes(name, card),
        f"- checkpoint rule: {card['selection']}; the validation scenarios ({', '.join(sorted(k.split('/')[1] for k in s['validation'][s['shipped']] if k.startswith('score/')))}) are not flown by the leaderboard",  # noqa: E501
        f"- git revision at training: {card['git_revision']}",
        "- learning curves of every seed: `learning_curve.png`",
        "",
        f"## Test: leaderboard default suite, seeds {seeds[0]}-{seeds[-1]} (score: lower is better; departure = 10)",
        "",
        "| | nominal | design scenario | design family | held-out family | held-out, covered by training | all |",
        "|---|---|---|---|---|---|---|",
        "| `lqr_integral` | " + " | ".join(_fmt(lqr[k]) for k in KEYS) + " |",
        *(
            [f"| best classical of its track: `{best['name']}` | " + " | ".join(_fmt(best[k]) for k in KEYS) + " |"]
            if best
            else []
        ),
        f"| shipped seed {card['seed']} | " + " | ".join(_fmt(s["seeds"][s["shipped"]][k]) for k in KEYS) + " |",
        "| IQM over seeds [95 % CI] | "
        + " | ".join(
            f"{_fmt(s['iqm'][k])} [{_fmt(s['iqm_ci'][k][0])}, {_fmt(s['iqm_ci'][k][1])}]"
            if not np.isnan(s["iqm"][k])
            else "–"
            for k in KEYS
        )
        + " |",
        "| ratio to lqr_integral, shipped | " + " | ".join(_ratio(s["ratio_shipped"][k]) for k in KEYS) + " |",
        "| ratio to lqr_integral, IQM | " + " | ".join(_ratio(s["ratio_iqm"][k]) for k in KEYS) + " |",
        *(
            [
                "| ratio to the best classical, shipped | "
                + " | ".join(_ratio(s["ratio_shipped_best"][k]) for k in KEYS)
                + " |",
                "| ratio to the best classical, IQM | "
                + " | ".join(_ratio(s["ratio_iqm_best"][k]) for k in KEYS)
                + " |",
            ]
            if best
            else []
        ),
        "",
        f"Departures: shipped {s['departures']['shipped']:.0%} of test episodes "
        f"({s['design_departures']['shipped']:.0%} on the nominal and design families), `lqr_integral` "
        f"{s['departures']['lqr_integral']:.0%} ({s['design_departures']['lqr_integral']:.0%})"
        + (f", `{best['name']}` {best['departures']:.0%} ({best['design_departures']:.0%})." if best else "."),
        "",
        "| seed run | selected at | validation score | nominal | design scenario | held-out | departures |",
        "|---|---|---|---|---|---|---|",
    ]
    for run in runs:
        v, t = s["validation"][str(run)], s["seeds"][str(run)]
        lines.append(
            f"| {run.name} | {int(v['timesteps'])} | {_fmt(v['score'])} | {_fmt(t['nominal'])} | "
            f"{_fmt(t['design_scenario'])} | {_fmt(t['held_out'])} | {t['departures']:.0%} |"
        )
    return "\n".join(lines) + "\n"


def _cell(config: dict[str, Any]) -> tuple[str, str, str]:
    """(reward, observation/action, algorithm) of a run, for the ablation table."""
    from train.agents.residual import observes_dead_reckoning

    kw = config["env_kwargs"]
    rates = "rates" if kw.get("reference_rate") or kw.get("output_rates") else "no rates"
    action = ", incremental" if kw.get("action_mode") == "incremental" else ""
    action += ", reference acceleration" if kw.get("reference_acceleration") else ""
    action += ", dead reckoning" if observes_dead_reckoning(config) else ""
    algo = config["args"]["algo"] + (" residual" if config.get("residual") else "")
    if config["args"]["algo"] == "ars":
        a = config["args"]
        detail = f"linear, {a['directions']} dirs x {a['episodes']} eps, law {config.get('law') or config['residual']}"
        detail += f", {a['episode_s']:g} s episodes" if a.get("episode_s") else ""
    else:
        detail = str(config.get("hyperparams", {}).get("policy_kwargs", ""))
    reward = kw.get("reward", "tracking")
    if config.get("method"):  # trained without the reward (train.agents.distill)
        detail, reward = f"{config['method']}, law {config['residual']}, {detail}", "– (imitation)"
    return reward, f"full, last input, {rates}{action}", f"{algo}: {detail}"


def ablation_table(runs: list[Path], workers: int = 1) -> str:
    """Markdown: one row per run (its selected checkpoint on nominal and the id's design scenario, seeds 0-2).

    ``lqr_integral`` flies the same jobs (one row per id).
    """
    lines = [
        "| run | env id | reward | observation / action | algorithm, policy | steps (selected at) | wall min "
        "(env-steps/s) | validation | test nominal | test design scenario | test departures |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    lqr_rows: dict[str, dict[str, float]] = {}
    for run in runs:
        config = json.loads((run / "config.json").read_text())
        env_id = config["args"]["env"]
        records = evaluate_runs([run], workers, ("nominal", hv_envs.ENV_IDS[env_id].scenario), track=False)
        summary = _summary(records[str(run)], env_id)
        lqr_rows[env_id] = _summary(records["lqr_integral"], env_id)
        reward, obs, algo = _cell(config)
        chosen = selection(run)
        lines.append(
            f"| {run.name} | {env_id} | {reward} | {obs} | {algo} | {config.get('num_timesteps')} "
            f"({int(chosen['timesteps'])}) | {(config.get('wall_time_s') or 0) / 60:.1f} "
            f"({(config.get('env_steps_per_s') or 0):.0f}) | {_fmt(chosen['score'])} | {_fmt(summary['nominal'])} | "
            f"{_fmt(summary['design_scenario'])} | {summary['departures']:.0%} |"
        )
    for env_id, lqr in lqr_rows.items():
        lines.append(
            f"| `lqr_integral` | {env_id} | – | full | – | – | – | – | {_fmt(lqr['nominal'])} | "
            f"{_fmt(lqr['design_scenario'])} | {lqr['departures']:.0%} |"
        )
    return "\n".join(lines) + "\n"


def _pairs(summary: dict[str, Any], shipped: str, over_seeds: str, keys: tuple[str, ...]) -> str:
    nan = float("nan")
    pick = lambda name, k: summary.get(name, {}).get(k, nan)  # noqa: E731
    return ", ".join(f"{_ratio(pick(shipped, k))} / {_ratio(pick(over_seeds, k))}" for k in keys)


def zoo_summary() -> str:
    """Markdown: every zoo agent's shipped seed and IQM against ``lqr_integral``, per id (from the cards)."""
    lines = [
        "| id | agent | nominal (lqr) | design scenario (lqr) | held-out (lqr) | held-out covered by training (lqr) | "
        "ratio to lqr_integral, shipped / IQM: nominal, design, held-out, covered | best classical of its track | "
        "ratio to it, shipped / IQM: the same | departures (lqr, best) | training |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    cards = [json.loads(p.read_text()) | {"name": p.parent.name} for p in sorted(ZOO_DIR.glob("*/card.json"))]
    for card in sorted((c for c in cards if "summary" in c), key=lambda c: (c["env_id"], c["name"])):
        s, lqr = card["summary"], card["summary"]["lqr_integral"]
        shipped = s["seeds"][s["shipped"]]
        keys = ("nominal", "design_scenario", "held_out", "held_out_covered")
        nan = float("nan")
        cells = [f"{_fmt(shipped.get(k, nan))} ({_fmt(lqr.get(k, nan))})" for k in keys]
        best = s.get("best_classical", {"name": "–"})
        ratios = _pairs(s, "ratio_shipped", "ratio_iqm", keys)
        best_ratios = _pairs(s, "ratio_shipped_best", "ratio_iqm_best", keys)
        lines.append(
            f"| {card['env_id']} | `zoo/{card['name']}` | {' | '.join(cells)} | {ratios} | `{best['name']}` | "
            f"{best_ratios} | {s['departures']['shipped']:.0%} ({s['departures']['lqr_integral']:.0%}, "
            f"{s['departures'].get('best_classical', nan):.0%}) | "
            f"{(card['wall_time_s'] or 0) / 60:.1f} min, {(card['env_steps_per_s'] or 0):.0f} env-steps/s |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog="python -m train.leaderboard.seeds", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    s = sub.add_parser("ship", help="ship the validation-chosen seed into train/zoo/<name> with its card")
    s.add_argument("runs", nargs="+", type=Path)
    s.add_argument("--name", required=True)
    s.add_argument("--workers", type=int, default=1)
    r = sub.add_parser("report", help="print the cross-seed report (JSON)")
    r.add_argument("runs", nargs="+", type=Path)
    r.add_argument("--json", type=Path, default=None, help="also write it here")
    r.add_argument("--workers", type=int, default=1)
    b = sub.add_parser("ablation", help="one markdown row per run: its selected checkpoint on the test suite")
    b.add_argument("runs", nargs="+", type=Path)
    b.add_argument("--out", type=Path, default=None, help="also write the table here")
    b.add_argument("--workers", type=int, default=1)
    sub.add_parser("summary", help="print every zoo agent against lqr_integral (markdown, from the cards)")
    c = sub.add_parser("card", help="rewrite a shipped agent's README.md from its card.json")
    c.add_argument("name")
    f = sub.add_parser("compare", help="re-take a shipped card's ratios (lqr_integral, best classical) and its README")
    f.add_argument("--coverage", action="store_true", help="re-derive its held-out coverage first (recount_coverage)")
    f.add_argument("names", nargs="+", help="zoo agent names (train/zoo/<name>)")
    f.add_argument("--workers", type=int, default=1)
    a = parser.parse_args(argv)
    if a.command == "card":
        print(rewrite_card(a.name))
        return
    if a.command == "compare":
        flown: dict[tuple, Any] = {}
        for name in a.names:
            if a.coverage:
                recount_coverage(name)
            print(refresh_comparisons(name, a.workers, flown), rewrite_card(name))
        return
    if a.command == "summary":
        print(zoo_summary())
        return
    if a.command == "ablation":
        table = ablation_table(a.runs, a.workers)
        if a.out:
            a.out.write_text(table)
        print(table)
        return
    if a.command == "ship":
        print(ship(a.runs, a.name, a.workers))
        return
    out = report(a.runs, evaluate_runs(a.runs, a.workers))
    text = json.dumps(out, indent=2, default=str)
    if a.json:
        a.json.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
