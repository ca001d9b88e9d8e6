"""LMI synthesis times of the classical baselines: cvxpy compilation and Clarabel solve, separately.

    python benchmarks/synthesis_time.py [--repeats R] [--skip-flexible]

Times are of the designs the leaderboard uses, on the env's own linearization / T-S model,
computed afresh (no design cache). The bounded designs (``bounded_synthesis``) solve twice (the
smallest input bound, then the design at twice it): their compile and solve columns are the
design solve's, the total covers both.
"""

import argparse
import time

import gymnasium as gym

import hv_envs  # noqa: F401
from baselines.fuzzy.reliable import bounded_synthesis, synthesize
from baselines.fuzzy.takagi_sugeno import TSModel
from baselines.observer_ftc import WEIGHTED_LQR_Q_OUTPUT, design_observer_ftc
from baselines.robust import ROBUST_FAULT_BOUNDS


def _timed(label: str, build, *args, **kwargs) -> tuple[str, float, float, float]:
    start = time.perf_counter()
    result = build(*args, **kwargs).result
    return label, result.compile_time_s, result.solve_time_s, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="repetitions of the fast (observer) designs")
    parser.add_argument("--skip-flexible", action="store_true", help="skip the flexible fuzzy designs (minutes)")
    args = parser.parse_args()
    rows = []
    env = gym.make("HypersonicSensorFault-v0")
    for _ in range(args.repeats):
        rows.append(_timed("observer FTC (seed 000 route 2), rigid", design_observer_ftc, env))
        rows.append(
            _timed(
                "observer FTC weighted H-inf, rigid",
                design_observer_ftc,
                env,
                weighted=True,
                lqr_q_output=WEIGHTED_LQR_Q_OUTPUT,
            )
        )
    env_ids = ("HypersonicActuatorFault-v0",) + (() if args.skip_flexible else ("FlexibleHypersonicActuatorFault-v0",))
    for env_id in env_ids:
        full = gym.make(env_id, observation="full")
        linear = TSModel.linear(full)
        rows.append(
            _timed(
                f"robust state feedback, {env_id}", bounded_synthesis, linear, "actuator", bounds=ROBUST_FAULT_BOUNDS
            )
        )
        ts = TSModel.from_env(full)
        for case in ("actuator", "nominal"):
            rows.append(_timed(f"fuzzy {case} paper (seed 001), {env_id}", synthesize, ts, case))
            rows.append(_timed(f"fuzzy {case} bounded, {env_id}", bounded_synthesis, ts, case))
    print(f"{'design':72s} {'compile s':>10s} {'solve s':>9s} {'total s':>9s}")
    for name, c, s, t in rows:
        print(f"{name:72s} {c:10.3f} {s:9.3f} {t:9.3f}")


if __name__ == "__main__":
    main()
