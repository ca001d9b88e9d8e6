"""LMI synthesis times of the classical baselines: cvxpy compilation and Clarabel solve, separately.

    python benchmarks/synthesis_time.py [--repeats R]

Times are of the designs the leaderboard uses, on the env's own linearization / T-S model.
"""

import argparse
import time

import gymnasium as gym

import hv_envs  # noqa: F401
from baselines.fuzzy.reliable import synthesize
from baselines.fuzzy.takagi_sugeno import TSModel
from baselines.observer_ftc import design_observer_ftc


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--skip-flexible", action="store_true", help="skip the ~30 s flexible fuzzy designs")
    args = parser.parse_args()
    rows = []
    env = gym.make("HypersonicSensorFault-v0")
    for _ in range(args.repeats):
        start = time.perf_counter()
        design = design_observer_ftc(env)
        total = time.perf_counter() - start
        r = design.result
        rows.append(("observer FTC (seed 000 route 2), rigid", r.compile_time_s, r.solve_time_s, total))
    for env_id in ("HypersonicActuatorFault-v0",) + (
        () if args.skip_flexible else ("FlexibleHypersonicActuatorFault-v0",)
    ):
        ts = TSModel.from_env(gym.make(env_id, observation="full"))
        for case in ("actuator", "nominal"):
            start = time.perf_counter()
            r = synthesize(ts, case).result
            rows.append(
                (f"fuzzy {case} (seed 001), {env_id}", r.compile_time_s, r.solve_time_s, time.perf_counter() - start)
            )
    print(f"{'design':64s} {'compile s':>10s} {'solve s':>9s} {'total s':>9s}")
    for name, c, s, t in rows:
        print(f"{name:64s} {c:10.3f} {s:9.3f} {t:9.3f}")


if __name__ == "__main__":
    main()
