"""Vehicle-steps per second of the whole main job, as a ratio to Pendulum-v1 measured just before and after it.

    python benchmarks/leaderboard_time.py [--suite default|smoke|full] [--workers N]

Runs the suite from scratch (``--fresh`` into a temporary store and output directory: the
repository's records are not touched), designs, policy loading, metrics, tables and plots
included, and prints its wall time, its vehicle-steps per second, and that rate divided by
Gymnasium's ``Pendulum-v1`` single-env steps/s, measured (best of 3 rounds of 5,000 steps) just
before and just after the run; the ratio uses their mean, and both are printed, since this host
drifts.
"""

import argparse
import tempfile
import time
from pathlib import Path

from step_throughput import steps_per_second

from train.leaderboard.main import run


def _pendulum() -> float:
    return max(steps_per_second("Pendulum-v1", 5000) for _ in range(3))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", default="default")
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args()
    before = _pendulum()
    with tempfile.TemporaryDirectory() as tmp:
        tmp_path = Path(tmp)
        started = time.perf_counter()
        result = run(args.suite, workers=args.workers, fresh=True, out_dir=tmp_path / "out",
                     markdown=tmp_path / "LEADERBOARD.md", progress=False, state_dir=tmp_path / "state")  # fmt: skip
        wall = time.perf_counter() - started
    after = _pendulum()
    steps = sum(r["steps"] for r in result.records)
    rate = steps / wall
    pendulum = (before + after) / 2
    print(f"suite {args.suite}: {len(result.records)} episodes, {steps} vehicle-steps, wall time {wall:.1f} s")
    print(f"Pendulum-v1: {before:.0f} steps/s before, {after:.0f} after")
    print(f"{rate:.0f} vehicle-steps/s = {rate / pendulum:.2f}x Pendulum-v1")


if __name__ == "__main__":
    main()
