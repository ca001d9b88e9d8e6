"""Regenerate the papers' figures from our models and controllers, and check their claims.

    python -m train.reproduce seed000 | seed001 | all [--seeds N] [--out DIR]

``seed000`` (Gao, Lin, Cao): Figs. 1–4, altitude and velocity tracking and their errors under
``F = diag(0.5, 0.5)``. ``seed001`` (Hu et al.): Figs. 4–9, tracking, alpha and theta, and the
inputs, fuzzy reliable against nominal, under actuator faults and under sensor faults. Each
writes PNGs and ``report.md`` into ``results/reproduce/<seed>/``: every claim of the paper
with the number that supports or contradicts it on our model.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import hv_envs  # noqa: F401
from train.evaluate import run_episode

ROOT = Path(__file__).resolve().parent.parent

#: Seed 000's printed reference model A_m (Section 4).
SEED000_PRINTED_AM = np.array(
    [
        [0, 0, -7702, 7702, 0],
        [-3.162, -0.62, 18253.45, -21295.5, -441.1],
        [1.434, 1.633, 0.881, -1.055, 0.949],
        [0, 0, 0, 0, 1],
        [-0.0334, 0.0156, 210.91, -236.47, -8.23],
    ]
)


def best_spectral_abscissa(plant: Any, am: np.ndarray, bm: np.ndarray, f: np.ndarray, starts: int = 4) -> float:
    """Smallest spectral abscissa of (19) that a Nelder-Mead search over all (K, L) finds.

    Seed 000's observer (``y_hat = C x_hat``); starts from the LQR/Kalman pair, perturbed with
    a fixed seed. A value above 0 means no stabilizing gains were found (not a proof).
    """
    from scipy.optimize import minimize

    from baselines.observer_ftc import closed_loop, lqr_gain

    n, m = plant.B.shape
    p = plant.C.shape[0]
    k0 = -lqr_gain(plant.A, plant.B, np.eye(n), np.eye(m))
    l0 = lqr_gain(plant.A.T, plant.C.T, np.eye(n), np.eye(p)).T

    def abscissa(z: np.ndarray) -> float:
        at, _ = closed_loop(plant, am, bm, f, z[: m * n].reshape(m, n), z[m * n :].reshape(n, p))
        return float(np.max(np.linalg.eigvals(at[: 2 * n, : 2 * n]).real))

    rng = np.random.default_rng(0)
    base = np.concatenate([k0.ravel(), l0.ravel()])
    best = abscissa(base)
    for _ in range(starts):
        z0 = base * (1 + 0.5 * rng.standard_normal(base.size)) + 0.3 * rng.standard_normal(base.size)
        best = min(best, minimize(abscissa, z0, method="Nelder-Mead", options={"maxiter": 6000}).fun)
    return float(best)


def _fly(env_id: str, policy: Any, seed: int, **kwargs: Any) -> tuple[Any, dict[str, Any], gym.Env]:
    env = gym.make(env_id, **kwargs)
    log, trace = run_episode(env, policy, seed, trace_every=1)
    return log, trace, env


def _episode_row(log: Any) -> dict[str, float]:
    from hv_envs.metrics import episode_metrics

    return episode_metrics(log)


def _plot_tracking(runs: dict[str, tuple[Any, dict[str, Any]]], path_prefix: Path, titles: list[str]) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    for j, (channel, symbol, unit) in enumerate((("altitude", "h", "ft"), ("velocity", "V", "ft/s"))):
        for kind in ("tracking", "error"):
            fig, ax = plt.subplots(figsize=(6.4, 3.6))
            drawn_ref = False
            for name, (log, trace) in runs.items():
                t = np.asarray(trace["t"])
                y, ref = np.asarray(trace["y"])[:, j], np.asarray(trace["y_ref"])[:, j]
                if kind == "tracking":
                    if not drawn_ref:
                        ax.plot(t, ref, "k--", lw=1, label="reference")
                        drawn_ref = True
                    ax.plot(t, y, lw=1, label=name + (" (departed)" if log.terminated else ""))
                else:
                    ax.plot(t, y - ref, lw=1, label=name + (" (departed)" if log.terminated else ""))
            ax.set_xlabel("t (s)")
            ax.set_ylabel(f"{'d' if kind == 'tracking' else 'error of '}{symbol} ({unit})")
            index = 2 * (kind == "error") + j
            ax.set_title(titles[index], fontsize=9)
            ax.legend(fontsize=7)
            fig.tight_layout()
            path = Path(f"{path_prefix}_{channel}_{kind}.png")
            fig.savefig(path, dpi=90)
            plt.close(fig)
            written.append(path)
    return written


def seed000(out: Path, seeds: int) -> Path:
    """Figs. 1–4 of seed 000 and the report."""
    from baselines.lqr import LQRIntegralPolicy
    from baselines.observer_ftc import ObserverFTCPolicy, design_observer_ftc, stability_range

    out.mkdir(parents=True, exist_ok=True)
    env = gym.make("HypersonicSensorFault-v0")
    ftc = design_observer_ftc(env)
    nominal = design_observer_ftc(env, f_design=(1.0, 1.0))
    policies = {
        "observer FTC (F_d = 0.5)": ObserverFTCPolicy(env, ftc),
        "observer FTC + feedforward": ObserverFTCPolicy(env, ftc, feedforward=True),
        "observer nominal (F = I)": ObserverFTCPolicy(env, nominal),
    }
    lqr_env = gym.make("HypersonicSensorFault-v0", observation="full")
    rows: dict[str, dict[str, list[dict[str, float]]]] = {}
    runs = {}
    for scenario in ("seed000_sensor_gain_calm", "seed000_sensor_gain"):
        rows[scenario] = {}
        for name, policy in [*policies.items(), ("LQR + integral (full state)", LQRIntegralPolicy(lqr_env))]:
            kwargs = {"observation": "full"} if name.startswith("LQR") else {}
            metrics = []
            for seed in range(seeds):
                log, trace, _ = _fly("HypersonicSensorFault-v0", policy, seed, scenario=scenario, **kwargs)
                metrics.append(_episode_row(log))
                if seed == 0 and scenario == "seed000_sensor_gain_calm":
                    runs[name] = (log, trace)
            rows[scenario][name] = metrics
    figures = _plot_tracking(
        runs,
        out / "fig",
        [
            "Fig. 1: altitude tracking, F = diag(0.5, 0.5)",
            "Fig. 2: velocity tracking, F = diag(0.5, 0.5)",
            "Fig. 3: altitude tracking error",
            "Fig. 4: velocity tracking error",
        ],
    )
    am_eig = np.linalg.eigvals(SEED000_PRINTED_AM)
    factors = np.round(np.arange(0.3, 1.31, 0.02), 2)
    _, ok_ftc = stability_range(ftc.plant, ftc.result, factors)
    _, ok_nom = stability_range(nominal.plant, nominal.result, factors)
    diag_ftc = [f for i, f in enumerate(factors) if ok_ftc[i, i]]
    diag_nom = [f for i, f in enumerate(factors) if ok_nom[i, i]]
    v = ftc.result.verification
    search = best_spectral_abscissa(ftc.plant, ftc.result.gains["Am"], ftc.result.gains["Bm"], np.diag([0.5, 0.5]))
    from baselines.exceptions import SynthesisInfeasible
    from baselines.observer_ftc import theorem2

    try:
        theorem2(ftc.plant, ftc.result.gains["Am"], ftc.result.gains["Bm"], np.diag([0.5, 0.5]), eta=0.8)
        at_08 = "feasible"
    except SynthesisInfeasible as err:
        at_08 = f"infeasible (status {err.status!r})"

    def summary(metrics: list[dict[str, float]]) -> str:
        dep = sum(m["departed"] for m in metrics)
        flown = [m for m in metrics if not m["departed"]]
        if not flown:
            return f"departed {dep}/{len(metrics)} (first at {min(m['departure_time_s'] for m in metrics):.1f} s)"
        return (
            f"nMAE h {np.mean([m['nmae_h'] for m in flown]):.3f}, V {np.mean([m['nmae_V'] for m in flown]):.3f}; "
            f"peak |e_h| {np.max([m['peak_error_h'] for m in flown]):.0f} ft, |e_V| "
            f"{np.max([m['peak_error_V'] for m in flown]):.1f} ft/s; departed {dep}/{len(metrics)}"
        )

    lines = [
        "# Seed 000 (Gao, Lin, Cao) on hv-ftc-bench",
        "",
        "Regenerated by `python -m train.reproduce seed000`. Plant: the rigid CRM (`HypersonicSensorFault-v0`, "
        "nonlinear), sensor fault F = diag(0.5, 0.5) on h and V, seed 000's step-and-switch scaled to +/-1000 ft and "
        "+/-100 ft/s about trim (switch at 250 s), prefilter zeta = 0.95, wn = 0.03 rad/s, 500 s, "
        f"{seeds} seeds (the scenario has no random element, so the seeds agree).",
        "",
        "| claim of the paper | on our model |",
        "|---|---|",
        f"| A_m (printed) is Hurwitz | **no**: its eigenvalues are {', '.join(f'{e:.4g}' for e in am_eig)} |",
        "| Theorem 2's LMIs (25)–(26) give K, L for F = 0.5 I, eta = 0.8 | **no**: re-derived (5 corrections, "
        f"`baselines/observer_ftc.py`), at eta = 0.8 they are {at_08}; with eta minimized, "
        f"`SynthesisInfeasible`: {ftc.theorem2_failure.split(':')[0]} |",
        "| eta = 0.8 is attainable for (20) | **no** for any design: x~ contains x_m, and a reference model with unit "
        "DC gain has a norm of at least 1 from delta to x_m |",
        "| seed 000's observer (y_hat = C x_hat) gives a stable loop (19) at F = 0.5 I | **no** stabilizing gains "
        f"found: Theorem 1 with block-diagonal P and the LQR K is infeasible, and a Nelder-Mead search over all "
        f"(K, L) from 5 starts ends at spectral abscissa {search:+.3f} (`best_spectral_abscissa`) |",
        f"| our certified route (fault-aware observer y_hat = F_d C x_hat, K = LQR, L from Theorem 1 with block-"
        f"diagonal P, observer poles in |s| < 10) | certified eta = {ftc.result.certificate['eta']:.1f}; H-infinity "
        f"norm computed without LMI {v['hinf_norm']:.1f}; Theorem 1 with full P {v['theorem1_eta']:.1f}; closed loop "
        f"(19) max real part {v['closed_loop_max_real']:.4f} |",
        "| Remark 3: the same controller works for F = I and F != I | **no**: the F_d = 0.5 design keeps (19) "
        f"Hurwitz only for f in [{min(diag_ftc):.2f}, {max(diag_ftc):.2f}] (f_h = f_V); the nominal design only for "
        f"f in [{min(diag_nom):.2f}, {max(diag_nom):.2f}] |",
        "",
        "Tracking on the nonlinear vehicle (true errors; nMAE = mean |e| / commanded change, 2000 ft and 200 ft/s):",
        "",
        "| controller | without the disturbance | with seed 000's omega(t) |",
        "|---|---|---|",
    ]
    for name in rows["seed000_sensor_gain_calm"]:
        calm, disturbed = summary(rows["seed000_sensor_gain_calm"][name]), summary(rows["seed000_sensor_gain"][name])
        lines.append(f"| {name} | {calm} | {disturbed} |")
    lines += [
        "",
        '"The closed-loop control system has satisfactory altitude and velocity tracking in the sensor fault case" '
        "(Figs. 1–4): on our model it holds only without seed 000's disturbance (read with angular entries in "
        "deg/s). With it, every observer-based design departs within seconds (table): with h and V as the only "
        "measurements of an airframe with an unstable pole at +1.69 rad/s (and the right-half-plane transmission "
        "zero near +3.31 rad/s that DESIGN.md reports), the estimates of alpha, theta and q do not follow a 1 rad/s "
        "disturbance. The full-state LQR with integral action flies it, but its integrators act on measured errors, "
        "so the true outputs settle at twice the command (its nMAE in the table).",
        "",
    ]
    return _write_report(out, lines, "Figures (seed 0, without the disturbance)", figures)


def ts_fit(ts: Any, out: Path, n_grid: int = 27) -> tuple[list[str], Path]:
    """How well the blended T-S model reproduces the nonlinear vector field over the premise box.

    On an ``n_grid x n_grid`` grid of (V, alpha) with the other states chosen as at the rule
    points (level flight, static elastic deflection), the relative error
    ``|A_h z - f(z)| / |f(z)|`` of the scaled drift; returns table lines and a heat map.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from baselines.fuzzy.takagi_sugeno import ALPHA_BOUNDS_DEG, V_BOUNDS_FTPS, _static_elastic

    vs = np.linspace(*V_BOUNDS_FTPS, n_grid)
    alphas = np.linspace(*ALPHA_BOUNDS_DEG, n_grid)
    err = np.full((n_grid, n_grid), np.nan)
    for i, v in enumerate(vs):
        for j, a in enumerate(alphas):
            x = ts.x_trim.copy()
            x[1], x[2], x[3] = v, np.radians(a), np.radians(a)
            if len(x) > 5:
                x[5:] = _static_elastic(ts.vehicle, x, ts.u_trim)
            exact, blended = ts.vector_field_error(x)
            norm = np.linalg.norm(exact)
            if norm > 1e-9:
                err[j, i] = np.linalg.norm(blended - exact) / norm
    fig, ax = plt.subplots(figsize=(5.5, 4))
    mesh = ax.pcolormesh(vs, alphas, err, shading="auto", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label="relative error of the drift")
    pts = ts.points
    ax.plot(pts[:, 1], np.degrees(pts[:, 2]), "r+", label="rule points")
    ax.set_xlabel("V (ft/s)")
    ax.set_ylabel("alpha (deg)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    path = out / "fig_ts_model_fit.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    finite = err[np.isfinite(err)]
    at_rules = max(
        float(
            np.linalg.norm(np.subtract(*reversed(ts.vector_field_error(p))))
            / max(np.linalg.norm(ts.vector_field_error(p)[0]), 1e-9)
        )
        for p in ts.points
    )
    lines = [
        f"T-S model fit over the premise box ({n_grid} x {n_grid} grid of V and alpha, other states as at the rule "
        "points): relative error of the blended drift, `fig_ts_model_fit.png`.",
        "",
        "| statistic | relative error |",
        "|---|---|",
        *[
            f"| {name} | {value:.3f} |"
            for name, value in (
                ("median", float(np.median(finite))),
                ("90th percentile", float(np.percentile(finite, 90))),
                ("max", float(np.max(finite))),
                ("largest at the rule points", at_rules),
            )
        ],
        "",
    ]
    return lines, path


def seed001(out: Path, seeds: int) -> Path:
    """Figs. 4–9 of seed 001 and the report."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from baselines.fuzzy.policy import FuzzyPDCPolicy, cached_design

    out.mkdir(parents=True, exist_ok=True)
    cases = {
        "actuator": ("FlexibleHypersonicActuatorFault-v0", "seed001_actuator_gain", "Figs. 4-6"),
        "sensor": ("FlexibleHypersonicSensorFault-v0", "seed001_sensor_gain", "Figs. 7-9"),
    }
    design_env = gym.make("FlexibleHypersonicActuatorFault-v0")
    reliable = cached_design(design_env, "actuator")
    nominal = cached_design(design_env, "nominal")
    policies = {
        "fuzzy reliable (Theorem 1)": FuzzyPDCPolicy(design_env, reliable, "reliable"),
        "fuzzy nominal": FuzzyPDCPolicy(design_env, nominal, "nominal"),
    }
    results: dict[str, dict[str, list[dict[str, float]]]] = {}
    figures = []
    for case, (env_id, scenario, figs) in cases.items():
        results[case] = {}
        traces = {}
        for name, policy in policies.items():
            metrics = []
            for seed in range(seeds):
                log, trace, _ = _fly(env_id, policy, seed, scenario=scenario)
                metrics.append(_episode_row(log))
                if seed == 0:
                    traces[name] = (log, trace)
            results[case][name] = metrics
        fig, axes = plt.subplots(3, 2, figsize=(9, 7.5))
        for name, (log, trace) in traces.items():
            t = np.asarray(trace["t"])
            y, ref, u = np.asarray(trace["y"]), np.asarray(trace["y_ref"]), np.asarray(trace["u"])
            axes[0, 0].plot(t, y[:, 1], label=name)
            axes[0, 1].plot(t, y[:, 0], label=name)
            axes[1, 0].plot(t, np.degrees(log.alpha_dev), label=name)
            axes[2, 0].plot(t, u[:, 0], label=name)
            axes[2, 1].plot(t, np.degrees(u[:, 1]), label=name)
        _, first_trace = next(iter(traces.values()))
        ref = np.asarray(first_trace["y_ref"])
        axes[0, 0].plot(np.asarray(first_trace["t"]), ref[:, 1], "k--", lw=1)
        axes[0, 1].plot(np.asarray(first_trace["t"]), ref[:, 0], "k--", lw=1)
        axes[1, 1].axis("off")
        for ax, label in zip(
            axes.flat, ["dV (ft/s)", "dh (ft)", "alpha - trim (deg)", "", "Phi", "delta_e (deg)"], strict=True
        ):
            ax.set_ylabel(label)
        axes[0, 0].legend(fontsize=7)
        fig.suptitle(f"seed 001 {figs}: {case} faults ({scenario}), seed 0", fontsize=10)
        fig.tight_layout()
        path = out / f"fig_{case}_faults.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        figures.append(path)

    from baselines.fuzzy.reliable import closed_loop_check

    check = closed_loop_check(reliable)
    fit_lines, fit_figure = ts_fit(reliable.ts, out)
    figures.append(fit_figure)
    fast_env = gym.make(cases["actuator"][0], scenario=cases["actuator"][1], control_dt=0.01)
    fast_log, _ = run_episode(fast_env, FuzzyPDCPolicy(fast_env, reliable, "reliable"), 0)
    fast = _episode_row(fast_log)

    def mean(case: str, name: str, key: str) -> float:
        return float(np.mean([m[key] for m in results[case][name]]))

    lines = [
        "# Seed 001 (Hu, Gao, Karimi, Wu, Hu) on hv-ftc-bench",
        "",
        "Regenerated by `python -m train.reproduce seed001`. Plant: CRM flexible (calibrated; the published coupling "
        "table is not reproduced), nonlinear, 2 elastic modes; seed 001's climb (+100 ft/s, +1000 ft through "
        f"zeta = 0.9, wn = 0.1 rad/s); {seeds} seeds, fault factors drawn per seed in the design bounds.",
        "",
        f"Theorem 1 (actuator faults in [0.6, 1], rho = 2, Omega = 1e-4 I): certified, Lemma 3 relaxation max "
        f"eigenvalue {reliable.result.verification['lemma3_max_eig']:.3g}, solve {reliable.result.solve_time_s:.1f} s. "
        "Theorem 2 (sensor faults in [0.4, 1], rho = 2.5, Omega = 1e-6 I): **no certificate found** (Clarabel reports "
        "infeasible or fails for every eps of the grid, even for bounds [0.95, 1]); the sensor-fault case below is "
        "therefore flown by the Theorem 1 controller and the nominal one.",
        "",
        *fit_lines,
        "| case | controller | nMAE h | nMAE V | peak abs(e_h) (ft) | peak abs(e_V) (ft/s) | departures "
        "| max abs(alpha - trim) (deg) | saturation |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for case in cases:
        for name in policies:
            dep = sum(m["departed"] for m in results[case][name])
            lines.append(
                f"| {case} | {name} | {mean(case, name, 'nmae_h'):.3f} | {mean(case, name, 'nmae_V'):.3f} | "
                f"{mean(case, name, 'peak_error_h'):.0f} | {mean(case, name, 'peak_error_V'):.1f} | {dep}/{seeds} | "
                f"{mean(case, name, 'max_alpha_dev_deg'):.2f} | "
                f"{mean(case, name, 'saturation_fraction'):.2f} |"
            )
    better = {
        case: mean(case, "fuzzy reliable (Theorem 1)", "score") < mean(case, "fuzzy nominal", "score") for case in cases
    }
    lines += [
        "",
        "| claim of the paper | on our model |",
        "|---|---|",
        f"| under the same actuator faults the reliable controller tracks better than the nominal one (Fig. 4) | "
        f"**{'holds' if better['actuator'] else 'does not hold'}**: score "
        f"{mean('actuator', 'fuzzy reliable (Theorem 1)', 'score'):.3f} against "
        f"{mean('actuator', 'fuzzy nominal', 'score'):.3f} |",
        f"| under the same sensor faults the reliable controller tracks better (Fig. 7) | not testable as stated "
        f"(Theorem 2 has no certificate); the Theorem 1 controller scores "
        f"{mean('sensor', 'fuzzy reliable (Theorem 1)', 'score'):.3f} against the nominal "
        f"{mean('sensor', 'fuzzy nominal', 'score'):.3f} |",
        f"| alpha stays within about 0.8 deg of trim (Fig. 5) | reliable: max "
        f"{mean('actuator', 'fuzzy reliable (Theorem 1)', 'max_alpha_dev_deg'):.2f} deg, nominal: "
        f"{mean('actuator', 'fuzzy nominal', 'max_alpha_dev_deg'):.2f} deg (mean over seeds of the episode maximum) |",
        f"| the inputs are smooth and bounded (Fig. 6) | **no**: the LMI gains are unbounded and, at the 0.05 s "
        f"control period, the PDC law saturates the inputs in "
        f"{mean('actuator', 'fuzzy reliable (Theorem 1)', 'saturation_fraction'):.0%} of the steps (reliable); at a "
        f"0.01 s control period still {fast['saturation_fraction']:.0%} (score {fast['score']:.3f}, seed 0): the "
        f"gains, not the sampling, make it chatter; the slowest local closed-loop pole over the fault grid is at "
        f"{check['local_max_real']:.4f} rad/s, so the climb is hardly tracked |",
        "",
    ]
    return _write_report(out, lines, "Figures", figures)


def _write_report(out: Path, lines: list[str], label: str, figures: list[Path]) -> Path:
    """Close a report with its list of figures and write ``out/report.md``."""
    report = out / "report.md"
    report.write_text("\n".join([*lines, f"{label}: " + ", ".join(f"`{p.name}`" for p in figures), ""]))
    return report


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("paper", choices=["seed000", "seed001", "all"])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "reproduce")
    args = parser.parse_args(argv)
    for paper in ("seed000", "seed001") if args.paper == "all" else (args.paper,):
        report = {"seed000": seed000, "seed001": seed001}[paper](args.out / paper, args.seeds)
        print(f"wrote {report}")


if __name__ == "__main__":
    main()
