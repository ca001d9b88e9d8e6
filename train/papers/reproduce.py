"""Regenerate the papers' figures from our models and controllers, and check their claims.

    python -m train.papers.reproduce seed000 | seed001 | references | all [--seeds N] [--out DIR]

``seed000`` (Gao, Lin, Cao): Figs. 1–4, altitude and velocity tracking and their errors under
``F = diag(0.5, 0.5)``. ``seed001`` (Hu et al.): Figs. 4–9, tracking, alpha and theta, and the
inputs, fuzzy reliable against nominal, under actuator faults and under sensor faults. Each
writes PNGs and ``report.md`` into ``results/reproduce/<seed>/``: every claim of the paper
with the number that supports or contradicts it on our model. ``references``: the robust state
feedback (:mod:`baselines.robust`) and the active FTC (:mod:`baselines.active`) against
``lqr_integral``.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import hv_envs  # noqa: F401
from train.eval.runner import run_episode

ROOT = Path(__file__).resolve().parents[2]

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


def _worst_abscissa(z: np.ndarray, plant: Any, am: np.ndarray, bm: np.ndarray, faults: list[np.ndarray]) -> float:
    """Largest real part of the (e0, e_p) block of (19) over ``faults`` for seed 000's observer (y_hat = C x_hat)."""
    from baselines.observer_ftc import closed_loop

    n, m = plant.B.shape
    k, l_gain = z[: m * n].reshape(m, n), z[m * n :].reshape(n, -1)
    return max(
        float(np.max(np.linalg.eigvals(closed_loop(plant, am, bm, f, k, l_gain)[0][: 2 * n, : 2 * n]).real))
        for f in faults
    )


def _box(lo: float, hi: float, k: int) -> list[np.ndarray]:
    values = np.linspace(lo, hi, k)
    return [np.diag([fh, fv]) for fh in values for fv in values]


def continuation_search(
    plant: Any,
    am: np.ndarray,
    bm: np.ndarray,
    boxes: list[tuple[float, float]],
    z0: np.ndarray,
    grid: int = 5,
    restarts: int = 3,
    maxiter: int = 4000,
) -> tuple[np.ndarray, list[float]]:
    """Gains ``(K, L)`` of seed 000's observer (15) and law (16) by Nelder-Mead, warm-started box after box.

    For each ``(lo, hi)`` in turn, minimizes the worst spectral abscissa of (19) over a ``grid x
    grid`` grid of independent ``f_h, f_V`` in ``[lo, hi]`` (three warm-started restarts),
    starting from the previous box's gains; ``z0`` is ``[K.ravel(), L.ravel()]``. A search,
    not a proof: a negative value shows gains exist; a positive one shows nothing.
    """
    from scipy.optimize import minimize

    z, history = np.asarray(z0, dtype=float), []
    for lo, hi in boxes:
        faults = _box(lo, hi, grid if hi > lo else 1)
        for _ in range(restarts):
            res = minimize(
                _worst_abscissa,
                z,
                args=(plant, am, bm, faults),
                method="Nelder-Mead",
                options={"maxiter": maxiter, "xatol": 1e-9, "fatol": 1e-12},
            )
            z = res.x
        history.append(float(res.fun))
    return z, history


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
    """Figs. 1–4 of seed 000, what is and is not possible with (h, V) only, the weighted design, and the report."""
    from baselines.linear import gain_margin_ceiling, lqr_gain
    from baselines.lqr import LQRIntegralPolicy
    from baselines.observer_ftc import WEIGHTED_LQR_Q_OUTPUT, ObserverFTCPolicy, design_observer_ftc, stability_range

    out.mkdir(parents=True, exist_ok=True)
    env = gym.make("HypersonicSensorFault-v0")
    ftc = design_observer_ftc(env)
    nominal = design_observer_ftc(env, f_design=(1.0, 1.0))
    weighted = design_observer_ftc(env, weighted=True, lqr_q_output=WEIGHTED_LQR_Q_OUTPUT)
    plant, am, bm = ftc.plant, ftc.result.gains["Am"], ftc.result.gains["Bm"]
    # seed 000's own observer (y_hat = C x_hat): continuation from the LQR/Kalman pair at F = I down to
    # F = 0.5 I, then over the growing box [0.5, 0.5 + w]^2
    n, m = plant.B.shape
    z0 = np.concatenate(
        [
            -lqr_gain(plant.A, plant.B, np.eye(n), np.eye(m)).ravel(),
            lqr_gain(plant.A.T, plant.C.T, np.eye(n), np.eye(2)).T.ravel(),
        ]
    )
    points = [(f, f) for f in np.round(np.arange(1.0, 0.49, -0.05), 2)]
    z_point, point_history = continuation_search(plant, am, bm, points, z0, restarts=2, maxiter=3000)
    boxes = [(0.5, hi) for hi in (0.5, 0.6, 0.7, 0.8, 0.9, 1.0)]
    z_box, _ = continuation_search(plant, am, bm, boxes, z_point)
    fine = _box(0.5, 1.0, 21)
    searched = _searched_design(ftc, z_box)
    policies = {
        "observer FTC (F_d = 0.5)": ObserverFTCPolicy(env, ftc),
        "observer FTC + feedforward": ObserverFTCPolicy(env, ftc, feedforward=True),
        "observer nominal (F = I)": ObserverFTCPolicy(env, nominal),
        "observer FTC, weighted H-inf (F_d = 0.5)": ObserverFTCPolicy(env, weighted, name="observer_ftc_weighted"),
        "seed 000 observer, searched over [0.5, 1]^2": ObserverFTCPolicy(env, searched, name="searched"),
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
                if seed == 0 and scenario == "seed000_sensor_gain_calm" and "searched" not in name:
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
    from baselines.exceptions import SynthesisInfeasible
    from baselines.observer_ftc import theorem2

    try:
        theorem2(plant, am, bm, np.diag([0.5, 0.5]), eta=0.8)
        at_08 = "feasible"
    except SynthesisInfeasible as err:
        at_08 = f"infeasible (status {err.status!r})"
    pole, zero, ceiling = gain_margin_ceiling(plant)
    box_worst = _worst_abscissa(z_box, plant, am, bm, fine)
    fragility = {g: _worst_abscissa(z_box, replace(plant, B=g * plant.B), am, bm, fine) for g in (0.99, 1.01)}
    searched_policy = policies["seed 000 observer, searched over [0.5, 1]^2"]
    searched_radius = max(
        float(np.max(np.abs(np.linalg.eigvals(searched_policy.sampled_closed_loop(f))))) for f in _box(0.5, 1.0, 6)
    )
    k_searched = searched.result.gains["K"]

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
        "Regenerated by `python -m train.papers.reproduce seed000`. Plant: the rigid CRM (`HypersonicSensorFault-v0`, "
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
        "| eta = 0.8 is attainable for (20) | **no** for any design, and the floors are far above it (table below) |",
        "| seed 000's observer (y_hat = C x_hat) gives a stable loop (19) at F = 0.5 I | **yes, gains exist**: a "
        "Nelder-Mead search warm-started from F = I down to F = 0.5 I (`continuation_search`) reaches spectral "
        f"abscissa {point_history[-1]:+.3f}. The route Theorem 1 with block-diagonal P and the LQR K is infeasible "
        "there: that route fails, not the observer |",
        f"| our certified route (fault-aware observer y_hat = F_d C x_hat, K = LQR, L from Theorem 1 with block-"
        f"diagonal P, observer poles in |s| < 10) | certified eta = {ftc.result.certificate['eta']:.1f}; H-infinity "
        f"norm computed without LMI {v['hinf_norm']:.1f}; Theorem 1 with full P {v['theorem1_eta']:.1f}; closed loop "
        f"(19) max real part {v['closed_loop_max_real']:.4f} |",
        "| Remark 3: the same controller works for F = I and F != I | **not for these designs**: the F_d = 0.5 design "
        f"keeps (19) Hurwitz only for f in [{min(diag_ftc):.2f}, {max(diag_ftc):.2f}] (f_h = f_V); the nominal design "
        f"only for f in [{min(diag_nom):.2f}, {max(diag_nom):.2f}]. {_robust_search_text(box_worst)}; the gain-margin "
        f"ceiling (z/p)^2 = ({zero:.3f}/{pole:.3f})^2 = {ceiling:.2f} of the RHP pole and zero is above the 2 that "
        "f in [0.5, 1] needs, so no impossibility follows from it |",
        f"| fragility of the searched design | its gains are {abs(k_searched[0, 1]):.0f} (Phi) and "
        f"{abs(k_searched[1, 1]):.0f} (delta_e) action units per 100 ft/s of V error, "
        f"{abs(k_searched[0, 0]):.0f} and {abs(k_searched[1, 0]):.0f} per 1000 ft of h (the action range is +/-1); "
        f"an input gain of 0.99 / 1.01 gives worst abscissa {fragility[0.99]:+.3f} / {fragility[1.01]:+.3f} over "
        f"the box; the loop as the policy runs it at 0.05 s (Tustin controller, zero-order-hold plant) has spectral "
        f"radius up to {searched_radius:.3g} over a 6 x 6 grid of the box; on the nonlinear vehicle (table below) it "
        f"{_departure_text(rows, 'seed 000 observer, searched over [0.5, 1]^2')} |",
        "",
        "H-infinity floors at seed 000's unit weighting (DGKF Riccati test, `baselines/lmi/floors.py`; the singular "
        "problem regularized by eps on u and on the measurement, decreasing eps shows the limit): no controller and no "
        "observer reaches the printed eta = 0.8.",
        "",
        "| floor | eps = 1e-2 | eps = 1e-3 | eps = 1e-4 |",
        "|---|---|---|---|",
        *_floor_rows(plant),
        "| reference model: norm from delta to x_m (unit DC gain) | 1 | 1 | 1 |",
        "",
        *_weighted_lines(env, weighted, policies["observer FTC, weighted H-inf (F_d = 0.5)"], rows, seeds),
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
        "deg/s). With it, every observer-based design departs within seconds (table). Robust (h, V)-only designs "
        "exist on the linearization, as shown above, but they need very large gains and depart on the nonlinear "
        "vehicle: with h and V as the only measurements of an airframe with an unstable pole at "
        f"+{pole:.2f} rad/s and a right-half-plane transmission zero at +{zero:.2f} rad/s, the 1 rad/s disturbance "
        "and the command switch saturate the inputs. The full-state LQR with integral action flies it, but its "
        "integrators act on measured errors, so the true outputs settle at twice the command (its nMAE in the table).",
        "",
        *_lqg_lines(ftc, ceiling),
    ]
    return _write_report(out, lines, "Figures (seed 0, without the disturbance)", figures)


#: The scenarios of the LQG section: seed 000's problem with and without omega(t), and no fault (Remark 3).
_LQG_SCENARIOS = ("seed000_sensor_gain_calm", "seed000_sensor_gain", "nominal")


def _lqg_controllers(env: Any, ftc: Any) -> dict[str, Any]:
    """The paper's design and the LQG servos on one env (its plant: nonlinear or the linearization)."""
    from baselines.lqg import MMAE_GRID, MMAE_INITIAL, LQGServoPolicy, MultipleModelLQGPolicy, design_lqg_servo
    from baselines.lqg_ftc import build_lqg_ftc
    from baselines.observer_ftc import ObserverFTCPolicy

    bank = [design_lqg_servo(env, f_design=(f, f)) for f in MMAE_GRID]
    return {
        "seed 000's design (observer_ftc, F_d = 0.5)": ObserverFTCPolicy(env, ftc),
        "LQG servo, F_d = 0.5 I": LQGServoPolicy(env, design_lqg_servo(env, f_design=(0.5, 0.5))),
        "LQG servo, F_d = I": LQGServoPolicy(env, design_lqg_servo(env)),
        f"bank of LQG servos, F in {MMAE_GRID}": MultipleModelLQGPolicy(env, bank, initial=MMAE_INITIAL),
        "lqg_ftc: robust LQG, then the LQG at the identified gain": build_lqg_ftc(env),
    }


def _lqg_lines(ftc: Any, ceiling: float) -> list[str]:
    """Seed 000's problem flown by the LQG servos beside the paper's design, nonlinear and linearized.

    The scenarios are deterministic: one episode each.
    """
    from baselines.linear import spectral_radius
    from baselines.lqg import design_lqg_servo, sampled_lqg_loop

    lines = [
        "LQG servo at seed 000's design point (`baselines/lqg.py`, not in seed 000): a steady-state Kalman filter on "
        "the measured h and V with Gauss-Markov disturbance states on h_dot and V_dot (seed 000's omega amplitudes, "
        "2 ft/s and 3 ft/s^2), built for F_d = 0.5 I (what the paper's design knows), lqr_integral's gains and the "
        "first-order feedforward. Beside it the paper's design, the same LQG built for F_d = I, and a bank of LQG "
        "servos that picks its member by innovation likelihood (`MultipleModelLQGPolicy`), and `lqg_ftc`. One "
        "episode each (the "
        "scenarios draw nothing); plant `nonlinear` is the CRM, `linear` its trim linearization (seed 000's setting).",
        "",
        "| controller | plant | " + " | ".join(_LQG_SCENARIOS) + " |",
        "|---|---|" + "---|" * len(_LQG_SCENARIOS),
    ]
    for plant in ("nonlinear", "linear"):
        env = gym.make("HypersonicSensorFault-v0", plant=plant, reference_rate=True)
        for name, policy in _lqg_controllers(env, ftc).items():
            cells = []
            for scenario in _LQG_SCENARIOS:
                log, _, _ = _fly("HypersonicSensorFault-v0", policy, 0, scenario=scenario, plant=plant,
                                 reference_rate=True)  # fmt: skip
                cells.append(_flight_text([_episode_row(log)]))
            lines.append(f"| {name} | {plant} | " + " | ".join(cells) + " |")
    env = gym.make("HypersonicSensorFault-v0", reference_rate=True)
    design = design_lqg_servo(env, f_design=(0.5, 0.5))
    ratios = np.round(np.arange(0.30, 2.501, 0.01), 2)
    stable = [r for r in ratios if spectral_radius(sampled_lqg_loop(design, np.array([0.5 * r, 0.5]))) < 1]
    growth = {
        r: np.log(spectral_radius(sampled_lqg_loop(design, np.array([0.5 * r, 0.5 * r])))) / env.unwrapped.control_dt
        for r in (0.5, 0.7, 0.8, 1.6, 2.0)
    }
    lines += [
        "",
        f"The LQG's sampled loop (zero-order-hold plant, the filter and law as they run) is stable for f_h / F_d in "
        f"[{min(stable):.2f}, {max(stable):.2f}] and any f_V / F_d in [0.5, 2] (the filter that keeps this band "
        "weighs V at 1000 ft/s, so V reaches the loop only through its integrator): a factor "
        f"{max(stable) / min(stable):.2f}, short of the 2 between F = 0.5 I and F = I, so neither fixed design flies "
        "the other's case. Outside the band the loop diverges at "
        + ", ".join(f"{g:+.2f} 1/s (f/F_d = {r:g})" for r, g in growth.items())
        + ". The bank must therefore pick its member before the wrong one's divergence grows. It does without the "
        "disturbance (the table: no fault and seed 000's fault, neither told), not under seed 000's omega(t), which "
        "swamps the evidence: a filter that keeps the band follows the measured h to a foot whatever its F "
        "(its h innovations are the same for every member), so only V's prediction errors carry F, and under "
        "omega(t) (3 ft/s^2 on V_dot at 1 rad/s) they were 1-4 ft/s for every member during the first 15 s when "
        "the bank was designed (not recomputed here). This is what stops the bank; the gain-margin ceiling "
        f"(z/p)^2 = {ceiling:.2f} of the LTI problem does not forbid a fixed controller for [0.5, 1]. "
        "`lqg_ftc` (`baselines/lqg_ftc.py`) flies one that is stable on a dense grid over [0.4, 1.05]^2 while it "
        "fits the V sensor's gain to the model's input-output relation, then the LQG servo at that gain: it flies "
        "both cases unaided.",
        "",
    ]
    return lines


def _robust_search_text(worst: float) -> str:
    """What the box search shows, whatever its sign."""
    if worst < 0:
        return (
            "**On the linearization such a controller exists**: seed 000's own observer structure, searched over "
            f"growing boxes up to [0.5, 1]^2 (`continuation_search`), keeps (19) Hurwitz with worst spectral abscissa "
            f"{worst:+.3f} on a 21 x 21 grid of independent f_h, f_V"
        )
    return (
        "The box search (`continuation_search`) ends at worst spectral abscissa "
        f"{worst:+.3f} on a 21 x 21 grid of [0.5, 1]^2: it found no robust gains (which proves nothing)"
    )


def _searched_design(template: Any, z: np.ndarray) -> Any:
    """An :class:`ObserverFTCDesign` with searched gains for seed 000's observer (uncertified: a search result)."""
    from baselines.lmi import SynthesisResult

    plant = template.plant
    n, m = plant.B.shape
    g = template.result.gains
    gains = dict(g, K=z[: m * n].reshape(m, n), L=z[m * n :].reshape(n, -1), F_obs=np.eye(2))
    result = SynthesisResult(
        method="continuation_search",
        gains=gains,
        certificate={},
        verification={},
        status="search",
        compile_time_s=0.0,
        solve_time_s=0.0,
        scaling=plant.scaling,
        citation="Nelder-Mead search, train/reproduce.py",
        notes=("uncertified",),
    )
    return replace(template, result=result)


def _departure_text(rows: dict[str, dict[str, list[dict[str, float]]]], name: str) -> str:
    parts = []
    for scenario, label in (("seed000_sensor_gain_calm", "without omega"), ("seed000_sensor_gain", "with omega")):
        metrics = rows[scenario][name]
        dep = [m for m in metrics if m["departed"]]
        parts.append(
            f"departs {len(dep)}/{len(metrics)} {label}"
            + (f" (at {min(m['departure_time_s'] for m in dep):.1f} s)" if dep else "")
        )
    return ", ".join(parts)


def _floor_rows(plant: Any) -> list[str]:
    from baselines.lmi.floors import hinf_filter_floor, hinf_output_feedback_floor

    f = np.diag([0.5, 0.5])
    n = plant.A.shape[0]
    eps_values = (1e-2, 1e-3, 1e-4)
    ctrl = [hinf_output_feedback_floor(plant.A, np.eye(n), plant.B, np.eye(n), f @ plant.C, e) for e in eps_values]
    filt = [hinf_filter_floor(plant.A, np.eye(n), np.eye(n), f @ plant.C, e) for e in eps_values]
    return [
        "| any LTI controller on F [h, V], omega -> x (the omega part of e_p and of x~) | "
        + " | ".join(f"{v:.1f}" for v in ctrl)
        + " |",
        "| any observer gain, omega -> e0 = x - x_hat | " + " | ".join(f"{v:.1f}" for v in filt) + " |",
    ]


def _weighted_lines(env: Any, design: Any, policy: Any, rows: dict[str, Any], seeds: int) -> list[str]:
    """The physically weighted design: certificate, independent norms, f-range, sampled loop, flights."""
    from baselines.lmi import sigma_max
    from baselines.observer_ftc import WEIGHTED_LQR_Q_OUTPUT, closed_loop, disturbance_weight, stability_range

    r, plant = design.result, design.plant
    g = r.gains
    n = plant.A.shape[0]
    at, bt = closed_loop(plant, g["Am"], g["Bm"], g["F"], g["K"], g["L"], f_design=g["F_obs"])
    bt = bt @ np.block([[disturbance_weight(plant), np.zeros((n, 2))], [np.zeros((2, n)), np.eye(2)]])
    ct = np.hstack([np.zeros((2, n)), plant.C, np.zeros((2, n))])
    sweep = max(sigma_max(at, bt, ct, np.zeros((2, bt.shape[1])), w) for w in np.logspace(-4, 3, 2000))
    factors = np.round(np.arange(0.40, 0.6001, 0.002), 3)
    _, ok = stability_range(plant, r, factors)
    diag = [f for i, f in enumerate(factors) if ok[i, i]]
    radius = float(np.max(np.abs(np.linalg.eigvals(policy.sampled_closed_loop(0.5 * np.eye(2))))))
    calm, windy = rows["seed000_sensor_gain_calm"], rows["seed000_sensor_gain"]
    name = "observer FTC, weighted H-inf (F_d = 0.5)"
    return [
        "Physically weighted design (`design_observer_ftc(weighted=True)`, not in seed 000): omega weighted by seed "
        "000's amplitudes (2 ft/s, 3 ft/s^2, 0.3 deg/s, 0.3 deg/s, 0.5 deg/s^2, `disturbance_weight`), the h and V "
        "tracking errors C e_p as the performance output, the LQR of K = -K_m with Q = I + q C'C, q = "
        f"{WEIGHTED_LQR_Q_OUTPUT:g} (the smallest power of 10 with eta < 10); the same fault-aware observer and "
        "Theorem 1 with block-diagonal P at F_d = 0.5 I.",
        "",
        "| quantity | value |",
        "|---|---|",
        f"| certified eta (block-diagonal P) | {r.certificate['eta']:.3f} |",
        f"| Theorem 1 with a full P on the same gains | {r.verification['theorem1_eta']:.3f} |",
        f"| H-infinity norm, Hamiltonian iteration (`hinf_norm`, no LMI) | {r.verification['hinf_norm']:.3f} at "
        f"{r.verification['hinf_peak_rad_s']:.3g} rad/s |",
        f"| largest singular value on a 2000-point frequency sweep, 1e-4 to 1e3 rad/s | {sweep:.3f} |",
        f"| closed loop (19) max real part at F = 0.5 I | {r.verification['closed_loop_max_real']:.4f} |",
        f"| f_h = f_V for which (19) is Hurwitz (step 0.002) | [{min(diag):.3f}, {max(diag):.3f}] |",
        f"| sampled loop at 0.05 s (Tustin controller, ZOH plant), spectral radius at F = 0.5 I | {radius:.4f} |",
        f"| flight without omega(t), {seeds} seeds | {_flight_text(calm[name])} |",
        f"| flight with seed 000's omega(t), {seeds} seeds | {_flight_text(windy[name])} |",
    ]


def _flight_text(metrics: list[dict[str, float]]) -> str:
    dep = [m for m in metrics if m["departed"]]
    flown = [m for m in metrics if not m["departed"]]
    text = f"departed {len(dep)}/{len(metrics)}"
    if dep:
        saturated = np.mean([m["saturation_fraction"] for m in dep])
        first = min(m["departure_time_s"] for m in dep)
        text += f" (first at {first:.2f} s; inputs saturated on {saturated:.0%} of the steps)"
    if flown:
        text += f"; nMAE h {np.mean([m['nmae_h'] for m in flown]):.3f}, V {np.mean([m['nmae_V'] for m in flown]):.3f}"
    return text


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


#: The seed 001 controllers of the report: (label, case, bounded).
SEED001_CONTROLLERS = (
    ("reliable, bounded", "actuator", True),
    ("nominal, bounded", "nominal", True),
    ("reliable, paper", "actuator", False),
    ("nominal, paper", "nominal", False),
)


def theorem2_intervals(
    env: Any,
    lows: tuple[float, ...] = (0.99, 0.98, 0.95, 0.9, 0.8, 0.6, 0.4),
    rhos: tuple[float, ...] = (2.5, 10.0, 100.0),
) -> tuple[list[str], tuple[float, float] | None]:
    """Theorem 2 on the one-rule model (the linearization at trim) over sensor intervals ``[lo, 1]``.

    One rule is a relaxation of the 9-rule problem (its LMIs are a subset), so an interval it
    cannot certify the T-S design cannot either. Returns table lines and the widest certified
    ``(lo, rho)``.
    """
    from baselines.exceptions import SynthesisInfeasible
    from baselines.fuzzy.reliable import synthesize
    from baselines.fuzzy.takagi_sugeno import TSModel

    ts = TSModel.linear(env)
    eps_grid = tuple(float(e) for e in np.logspace(-2, 0, 9))
    lines = ["| sensor interval | " + " | ".join(f"rho = {r:g}" for r in rhos) + " |", "|---" * (len(rhos) + 1) + "|"]
    widest = None
    for lo in lows:
        cells = []
        for rho in rhos:
            try:
                design = synthesize(ts, "sensor", bounds=(lo, 1.0), rho=rho, eps_grid=eps_grid)
                cells.append(f"certified ({design.result.notes[2]})")
                widest = (lo, rho) if widest is None or lo < widest[0] else widest
            except SynthesisInfeasible:
                cells.append("no certificate")
        lines.append(f"| [{lo:g}, 1] | " + " | ".join(cells) + " |")
    return lines, widest


def _theorem2_on_ts(env: Any, vehicle: str, interval: tuple[float, float]) -> str:
    """Theorem 2 on the 9-rule T-S model at ``[lo, 1]`` and ``rho`` of ``interval``, with its closed-loop check."""
    from baselines.exceptions import SynthesisInfeasible
    from baselines.fuzzy.reliable import closed_loop_check, synthesize
    from baselines.fuzzy.takagi_sugeno import TSModel

    lo, rho = interval
    what = f"the 9-rule {vehicle} T-S design at [{lo:g}, 1], rho = {rho:g}"
    try:
        design = synthesize(
            TSModel.from_env(env),
            "sensor",
            bounds=(lo, 1.0),
            rho=rho,
            eps_grid=tuple(float(e) for e in np.logspace(-2, 0, 9)),
        )
    except SynthesisInfeasible as err:
        return f"{what}: no certificate (status {err.status!r})"
    check = closed_loop_check(design)
    return (
        f"{what}: certified ({design.result.notes[2]}; abs(K_i) up to {check['gain_norm_max']:.1f}, sampled spectral "
        f"radius {check['sampled_spectral_radius']:.4f}, blended max real part {check['blended_max_real']:.4f})"
    )


def seed001(out: Path, seeds: int) -> Path:
    """Figs. 4–9 of seed 001, the bounded designs next to the published ones, and the report."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from baselines.fuzzy.policy import FuzzyPDCPolicy, cached_design
    from baselines.fuzzy.reliable import closed_loop_check

    out.mkdir(parents=True, exist_ok=True)
    vehicles = {"flexible": "FlexibleHypersonicActuatorFault-v0", "rigid": "HypersonicActuatorFault-v0"}
    designs, policies, checks = {}, {}, {}
    for vehicle, env_id in vehicles.items():
        design_env = gym.make(env_id, observation="full")
        for label, case, bounded in SEED001_CONTROLLERS:
            design = cached_design(design_env, case, bounded=bounded)
            designs[(vehicle, label)] = design
            policies[(vehicle, label)] = FuzzyPDCPolicy(design_env, design, label)
            checks[(vehicle, label)] = closed_loop_check(design)
    flights = {
        ("flexible", "actuator"): ("FlexibleHypersonicActuatorFault-v0", "seed001_actuator_gain", "Figs. 4-6"),
        ("flexible", "sensor"): ("FlexibleHypersonicSensorFault-v0", "seed001_sensor_gain", "Figs. 7-9"),
        ("rigid", "actuator"): ("HypersonicActuatorFault-v0", "seed001_actuator_gain", None),
    }
    results: dict[tuple[str, str, str], list[dict[str, float]]] = {}
    figures = []
    for (vehicle, case), (env_id, scenario, figs) in flights.items():
        traces = {}
        for label, _, _ in SEED001_CONTROLLERS:
            metrics = []
            for seed in range(seeds):
                log, trace, _ = _fly(env_id, policies[(vehicle, label)], seed, scenario=scenario, observation="full")
                metrics.append(_episode_row(log))
                if seed == 0 and label != "nominal, paper":
                    traces[label] = (log, trace)
            results[(vehicle, case, label)] = metrics
        if figs is not None:
            figures.append(
                _plot_seed001(
                    plt, traces, out / f"fig_{case}_faults.png", f"seed 001 {figs}: {case} faults ({scenario}), seed 0"
                )
            )
    fit_lines, fit_figure = ts_fit(designs[("flexible", "reliable, paper")].ts, out)
    figures.append(fit_figure)
    paper = designs[("flexible", "reliable, paper")]
    fast_env = gym.make(vehicles["flexible"], scenario="seed001_actuator_gain", control_dt=0.01, observation="full")
    fast = _episode_row(run_episode(fast_env, FuzzyPDCPolicy(fast_env, paper, "reliable"), 0)[0])
    interval_lines, widest = theorem2_intervals(gym.make(vehicles["rigid"], observation="full"))
    t2_rules = (
        "the one-rule relaxation certifies no interval, so neither can the 9-rule design"
        if widest is None
        else "; ".join(_theorem2_on_ts(gym.make(env_id), vehicle, widest) for vehicle, env_id in vehicles.items())
    )

    def mean(vehicle: str, case: str, label: str, key: str) -> float:
        return float(np.mean([m[key] for m in results[(vehicle, case, label)]]))

    bounded = designs[("flexible", "reliable, bounded")].result
    lines = [
        "# Seed 001 (Hu, Gao, Karimi, Wu, Hu) on hv-ftc-bench",
        "",
        "Regenerated by `python -m train.papers.reproduce seed001`. Plant: CRM flexible (calibrated; the published "
        "coupling table is not reproduced), nonlinear, 2 elastic modes, and the rigid CRM; seed 001's climb "
        f"(+100 ft/s, +1000 ft through zeta = 0.9, wn = 0.1 rad/s); {seeds} seeds, fault factors drawn per seed in "
        "the design bounds.",
        "",
        "Two designs of each controller. **paper**: Theorem 1 exactly as published (rho = 2, Omega = 1e-4 I; nominal: "
        "F_a = I). **bounded** (`baselines.fuzzy.reliable.bounded_synthesis`, the leaderboard's default): the same "
        "LMIs plus three standard constraints, each chosen by a rule that uses no flight: a decay rate of 0.1 1/s (the "
        "natural frequency of seed 001's command prefilter), the z-plane region that keeps the loop sampled at 0.05 s "
        "(zero-order hold, rectangle-rule integrators) inside the unit circle at every fault vertex (it contains the "
        "sampled elastic poles, unlike an s-plane disk of 10 rad/s that excludes the 21 and 54 rad/s modes), and the "
        "input ellipsoid X >= I, [[u_max^2, e_k' Y_i], [*, X]] >= 0 with u_max twice the smallest value the LMIs admit "
        f"(flexible: u_max = {bounded.certificate['input_bound']:.1f} scaled action units).",
        "",
        "Designs, verified without the LMI (`closed_loop_check`: all pairs A_i + B_i F K_j, which Lemma 3 does not "
        "require to be stable for i != j, and the blended loop on a 7 x 7 grid of (V, alpha); reliable designs at "
        "actuator factors 0.6, 0.8, 1 per channel, nominal designs at F = I; the loop sampled at 0.05 s, local i = j "
        "and blended):",
        "",
        "| vehicle | design | certificate | abs(K_i) (2-norm) | fastest local pole (rad/s) | largest real part, "
        "pairs A_i + B_i F K_j (1/s) | largest real part, blended (1/s) | sampled spectral radius | stable "
        "(all three) | solve (s) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for (vehicle, label), design in designs.items():
        c, r = checks[(vehicle, label)], design.result
        cert = ", ".join(f"{k} {v:.3g}" for k, v in r.certificate.items())
        lines.append(
            f"| {vehicle} | {label} | {cert} | {c['gain_norm_min']:.1f}-{c['gain_norm_max']:.1f} | "
            f"{c['fastest_local_pole']:.1f} | {c['local_max_real']:.4f} | {c['blended_max_real']:.4f} | "
            f"{c['sampled_spectral_radius']:.4f} | "
            f"{'yes' if c['stable'] else 'no'} | {r.solve_time_s:.1f} |"
        )
    lines += [
        "",
        *fit_lines,
        "Flights (mean over seeds; nMAE = mean abs error / commanded change):",
        "",
        "| vehicle | faults | controller | nMAE h | nMAE V | peak abs(e_h) (ft) | peak abs(e_V) (ft/s) | departures "
        "| max abs(alpha - trim) (deg) | saturation |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for vehicle, case in flights:
        for label, _, _ in SEED001_CONTROLLERS:
            dep = sum(m["departed"] for m in results[(vehicle, case, label)])
            row = [mean(vehicle, case, label, k) for k in ("nmae_h", "nmae_V", "peak_error_h", "peak_error_V")]
            lines.append(
                f"| {vehicle} | {case} | {label} | {row[0]:.3f} | {row[1]:.3f} | {row[2]:.0f} | {row[3]:.1f} | "
                f"{dep}/{seeds} | {mean(vehicle, case, label, 'max_alpha_dev_deg'):.2f} | "
                f"{mean(vehicle, case, label, 'saturation_fraction'):.2f} |"
            )

    def better(vehicle: str, case: str, kind: str) -> str:
        rel, nom = mean(vehicle, case, f"reliable, {kind}", "score"), mean(vehicle, case, f"nominal, {kind}", "score")
        return f"**{'holds' if rel < nom else 'does not hold'}** ({kind}: score {rel:.3f} against {nom:.3f})"

    lines += [
        "",
        "| claim of the paper | on our model |",
        "|---|---|",
        f"| under the same actuator faults the reliable controller tracks better than the nominal one (Fig. 4) | "
        f"flexible: {better('flexible', 'actuator', 'bounded')}, {better('flexible', 'actuator', 'paper')}; rigid: "
        f"{better('rigid', 'actuator', 'bounded')}, {better('rigid', 'actuator', 'paper')} |",
        f"| under the same sensor faults the reliable controller tracks better (Fig. 7) | not testable as stated "
        f"(Theorem 2 has no certificate, below); the Theorem 1 controllers: {better('flexible', 'sensor', 'bounded')}, "
        f"{better('flexible', 'sensor', 'paper')} |",
        f"| alpha stays within about 0.8 deg of trim (Fig. 5) | bounded reliable: max "
        f"{mean('flexible', 'actuator', 'reliable, bounded', 'max_alpha_dev_deg'):.2f} deg, paper reliable: "
        f"{mean('flexible', 'actuator', 'reliable, paper', 'max_alpha_dev_deg'):.2f} deg, paper nominal "
        f"{mean('flexible', 'actuator', 'nominal, paper', 'max_alpha_dev_deg'):.2f} deg (mean over seeds of the "
        "episode maximum) |",
        "| the inputs are smooth and bounded (Fig. 6) | **not with the published LMIs**: their gains are unbounded and "
        "the PDC law saturates the inputs in "
        f"{mean('flexible', 'actuator', 'reliable, paper', 'saturation_fraction'):.0%} of the steps at 0.05 s, "
        f"still {fast['saturation_fraction']:.0%} at 0.01 s (score {fast['score']:.3f}, seed "
        f"0): the gains, not the sampling, make it chatter. **Yes with the bounded design**: "
        f"{mean('flexible', 'actuator', 'reliable, bounded', 'saturation_fraction'):.0%} of the steps saturated |",
        "",
        "Theorem 2 (sensor faults; corrected as in `baselines/fuzzy/reliable.py`, with the J_s block rescaled by a "
        "congruence) on the rigid vehicle's one-rule relaxation (the linearization at trim; any interval it cannot "
        "certify, the T-S design cannot either), eps on a grid of 9 values in [0.01, 1]:",
        "",
        *interval_lines,
        "",
        f"Seed 001's [0.4, 1] with rho = 2.5 has no certificate; {t2_rules}. The sensor-fault rows above are "
        "therefore flown by the Theorem 1 controllers.",
        "",
    ]
    return _write_report(out, lines, "Figures", figures)


def _plot_seed001(plt: Any, traces: dict[str, tuple[Any, dict[str, Any]]], path: Path, title: str) -> Path:
    """Figs. 4–6 / 7–9 layout: V, h, alpha and the two inputs of each controller."""
    fig, axes = plt.subplots(3, 2, figsize=(9, 7.5))
    for name, (log, trace) in traces.items():
        t = np.asarray(trace["t"])
        y, u = np.asarray(trace["y"]), np.asarray(trace["u"])
        axes[0, 0].plot(t, y[:, 1], label=name)
        axes[0, 1].plot(t, y[:, 0], label=name)
        axes[1, 0].plot(t, np.degrees(log.alpha_dev), label=name)
        axes[2, 0].plot(t, u[:, 0], label=name)
        axes[2, 1].plot(t, np.degrees(u[:, 1]), label=name)
    _, first_trace = next(iter(traces.values()))
    ref = np.asarray(first_trace["y_ref"])
    axes[0, 0].plot(np.asarray(first_trace["t"]), ref[:, 1], "k--", lw=1, label="reference")
    axes[0, 1].plot(np.asarray(first_trace["t"]), ref[:, 0], "k--", lw=1)
    axes[1, 1].axis("off")
    for ax, label in zip(
        axes.flat, ["dV (ft/s)", "dh (ft)", "alpha - trim (deg)", "", "Phi", "delta_e (deg)"], strict=True
    ):
        ax.set_ylabel(label)
        ax.set_xlabel("t (s)")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def robust_validation_scenarios() -> list[Any]:
    """Validation scenarios of the robust design (not on the leaderboard): actuator effectiveness at box corners."""
    from hv_envs.faults.scenarios import Scenario
    from hv_envs.faults.spec import FaultSpec

    out = []
    for f_phi, f_e in ((0.5, 0.5), (0.5, 1.0), (1.0, 0.5)):
        faults = (
            FaultSpec("actuator", "Phi", "gain", magnitude=f_phi),
            FaultSpec("actuator", "delta_e", "gain", magnitude=f_e),
        )
        out.append(
            Scenario(
                f"validation_actuator_{f_phi:g}_{f_e:g}",
                f"Phi, delta_e effectiveness {f_phi:g}, {f_e:g}",
                "design",
                faults,
            )
        )
    return out


def _robust_lines(seeds: int) -> list[str]:
    """Certificate and flights of ``robust_state_feedback`` on both vehicles, against ``lqr_integral``."""
    from baselines.fuzzy.policy import FuzzyPDCPolicy
    from baselines.fuzzy.reliable import BOUNDED_DECAY_RATE
    from baselines.linear import ScaledPlant
    from baselines.lqr import LQRIntegralPolicy
    from baselines.robust import ROBUST_FAULT_BOUNDS, robust_design, verify_robust_design
    from hv_envs.faults.scenarios import get_scenario

    lines = [
        "## Robust state feedback (`robust_state_feedback`)",
        "",
        "Seed 001's Theorem 1 on the one-rule model (the linearization at trim) with the bounded design's constraints, "
        "over actuator effectiveness [0.5, 1]^2 (`baselines/robust.py`). Verified without the LMI on a 6 x 6 grid of "
        "the box: largest real part of A + B F K, spectral radius of the loop sampled at 0.05 s, H-infinity norm "
        "(Hamiltonian iteration) from w to Omega^1/2 y against rho. The LQR reference's slowest closed-loop mode is "
        "shown for comparison.",
        "",
        "| vehicle | certified decay (1/s) | max real part over the box (1/s) | lqr_integral slowest mode, F = I / "
        "over the box (1/s) | "
        "sampled spectral radius | H-inf norm max / rho | abs(K) | u_max | solve (s) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    flights = []
    scenarios = [
        (get_scenario("seed001_actuator_gain"), seeds),
        *[(s, 1) for s in robust_validation_scenarios()],
        (get_scenario("nominal"), 1),
    ]
    for vehicle, env_id in (
        ("rigid", "HypersonicActuatorFault-v0"),
        ("flexible", "FlexibleHypersonicActuatorFault-v0"),
    ):
        env = gym.make(env_id, observation="full")
        design = robust_design(env)
        check = verify_robust_design(design)
        lqr = LQRIntegralPolicy(env)
        plant = ScaledPlant.from_env(env)
        n, p = plant.A.shape[0], plant.C.shape[0]
        a_aug = np.block([[plant.A, np.zeros((n, p))], [plant.C, np.zeros((p, p))]])
        b_aug = np.vstack([plant.B, np.zeros((p, plant.B.shape[1]))])
        k_lqr = np.hstack([lqr.kx, lqr.ki])
        corners = np.linspace(*ROBUST_FAULT_BOUNDS, 6)
        lqr_slowest = [
            float(np.max(np.linalg.eigvals(a_aug - b_aug @ np.diag(f) @ k_lqr).real))
            for f in ((1.0, 1.0), *((f1, f2) for f1 in corners for f2 in corners))
        ]
        lines.append(
            f"| {vehicle} | {BOUNDED_DECAY_RATE:g} | {check['max_real']:.4f} | {lqr_slowest[0]:.4f} / "
            f"{max(lqr_slowest):.4f} | "
            f"{check['sampled_spectral_radius']:.4f} | {check['hinf_norm_max']:.3f} / {check['rho']:g} | "
            f"{check['gain_norm']:.1f} | "
            f"{design.result.certificate['input_bound']:.1f} | {design.result.solve_time_s:.2f} |"
        )
        robust = FuzzyPDCPolicy(env, design, "robust_state_feedback")
        for scenario, n_seeds in scenarios:
            cells = []
            for policy in (lqr, robust):
                m = [
                    _episode_row(_fly(env_id, policy, s, scenario=scenario, observation="full")[0])
                    for s in range(n_seeds)
                ]
                dep = sum(x["departed"] for x in m)
                cells.append(
                    f"{np.mean([x['nmae_h'] for x in m]):.3f} / {np.mean([x['nmae_V'] for x in m]):.3f}"
                    f" ({dep}/{len(m)} departed, saturation {np.mean([x['saturation_fraction'] for x in m]):.2f})"
                )
            flights.append(f"| {vehicle} | {scenario.name} | {cells[0]} | {cells[1]} |")
    return [
        *lines,
        "",
        f"Flights (`seed001_actuator_gain` on {seeds} seeds; the validation corners of the box, defined in "
        "`robust_validation_scenarios` and not on the leaderboard, once):",
        "",
        "| vehicle | scenario | lqr_integral nMAE h / V | robust_state_feedback nMAE h / V |",
        "|---|---|---|---|",
        *flights,
        "",
    ]


def active_validation_scenarios() -> list[Any]:
    """Validation scenarios of the active FTC (not on the leaderboard): h, V sensor gains on seed 001's climb."""
    from hv_envs.faults.scenarios import Scenario
    from hv_envs.faults.spec import FaultSpec

    out = []
    for f_h, f_v in ((0.6, 0.6), (0.8, 0.8), (0.6, 0.9), (0.9, 0.6), (1.2, 1.0)):
        faults = (FaultSpec("sensor", "h", "gain", magnitude=f_h), FaultSpec("sensor", "V", "gain", magnitude=f_v))
        out.append(
            Scenario(f"validation_hV_gain_{f_h:g}_{f_v:g}", f"h, V sensor gains {f_h:g}, {f_v:g}", "design", faults)
        )
    return out


def references(out: Path, seeds: int) -> Path:
    """The full-observation references against ``lqr_integral``: the robust state feedback and the active FTC."""
    from baselines.active import SensorGainEstimatingLQR
    from baselines.lqr import LQRIntegralPolicy
    from hv_envs.faults.scenarios import get_scenario

    out.mkdir(parents=True, exist_ok=True)
    cases = [
        ("h, V sensor gain (targeted)", "design", get_scenario("seed000_sensor_gain_calm"), 1),
        ("h, V sensor gain (targeted)", "design", get_scenario("seed000_sensor_gain"), 1),
        *[("h, V sensor gain (targeted)", "validation", s, 1) for s in active_validation_scenarios()],
        (
            "every sensor's gain (alpha, theta faulty: outside the assumptions)",
            "design",
            get_scenario("seed001_sensor_gain"),
            seeds,
        ),
        ("actuator effectiveness (not targeted)", "design", get_scenario("seed001_actuator_gain"), seeds),
        ("no fault", "nominal", get_scenario("nominal"), 1),
    ]
    lines = [
        "# Full-observation references against `lqr_integral`",
        "",
        "Regenerated by `python -m train.papers.reproduce references`.",
        "",
        *_robust_lines(seeds),
        "## Active FTC (`active_sensor_gain_lqr`)",
        "",
        "Full-observation track only: the estimator needs the "
        "alpha and theta measurements (on the outputs-only track it does not apply). Scenarios without a random "
        f"element are flown once (their seeds agree); those with drawn factors on {seeds} seeds. The estimator's "
        "settings are its defaults, fixed before these flights; the validation scenarios are defined in "
        "`active_validation_scenarios` and are not on the leaderboard. Score = mean of the two nMAE (10 after a "
        "departure).",
        "",
        "| vehicle | fault family | set | scenario | lqr_integral nMAE h / V | active nMAE h / V | lqr_integral score "
        "| active score | final estimates f_h, f_V (last seed) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for vehicle, env_id in (("rigid", "HypersonicSensorFault-v0"), ("flexible", "FlexibleHypersonicSensorFault-v0")):
        design_env = gym.make(env_id, observation="full")
        for family, kind, scenario, n_seeds in cases:
            row = {}
            for name, policy in (
                ("lqr", LQRIntegralPolicy(design_env)),
                ("active", SensorGainEstimatingLQR(design_env)),
            ):
                metrics = [
                    _episode_row(_fly(env_id, policy, s, scenario=scenario, observation="full")[0])
                    for s in range(n_seeds)
                ]
                row[name] = metrics
                if name == "active":
                    estimates = policy.gain_estimates()  # at the end of the last seed's episode
            cells = []
            for name in ("lqr", "active"):
                m = row[name]
                dep = sum(x["departed"] for x in m)
                cells.append(
                    f"{np.mean([x['nmae_h'] for x in m]):.3f} / {np.mean([x['nmae_V'] for x in m]):.3f}"
                    + (f" ({dep}/{len(m)} departed)" if dep else "")
                )
            scores = [np.mean([x["score"] for x in row[name]]) for name in ("lqr", "active")]
            lines.append(
                f"| {vehicle} | {family} | {kind} | {scenario.name} | {cells[0]} | {cells[1]} | {scores[0]:.3f} | "
                f"{scores[1]:.3f} | {estimates[0]:.3f}, {estimates[1]:.3f} |"
            )
    lines.append("")
    return _write_report(out, lines, "", [])


def _write_report(out: Path, lines: list[str], label: str, figures: list[Path]) -> Path:
    """Close a report with its list of figures and write ``out/report.md``."""
    report = out / "report.md"
    closing = [f"{label}: " + ", ".join(f"`{p.name}`" for p in figures)] if figures else []
    report.write_text("\n".join([*lines, *closing, ""]))
    return report


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("paper", choices=["seed000", "seed001", "references", "all"])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "reproduce")
    args = parser.parse_args(argv)
    for paper in ("seed000", "seed001", "references") if args.paper == "all" else (args.paper,):
        report = {"seed000": seed000, "seed001": seed001, "references": references}[paper](args.out / paper, args.seeds)
        print(f"wrote {report}")


if __name__ == "__main__":
    main()
