"""Wall time of the leaderboard, against the episodes it flies and Pendulum-v1 measured in the same run.

    python benchmarks/leaderboard_time.py [--suite smoke|default] [--workers N]

Runs the suite from scratch into a temporary directory (the repository's records are not
touched) and prints the wall time, the seconds per episode, and the environment steps per
second of the whole run (policies, designs and metrics included) as a ratio to Pendulum-v1's
single-env steps/s.
"""

import argparse
import tempfile
import time
from pathlib import Path

from step_throughput import steps_per_second

from train.leaderboard.main import run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", default="smoke")
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args()
    pendulum = max(steps_per_second("Pendulum-v1", 5000) for _ in range(3))
    with tempfile.TemporaryDirectory() as tmp:
        tmp_path = Path(tmp)
        started = time.perf_counter()
        records = run(
            args.suite,
            workers=args.workers,
            fresh=True,
            out_dir=tmp_path / "out",
            markdown=tmp_path / "LEADERBOARD.md",
            progress=False,
            state_dir=tmp_path / "state",
        )
        wall = time.perf_counter() - started
    steps = sum(r["steps"] for r in records)
    print(f"suite {args.suite}: {len(records)} episodes, {steps} env steps, wall time {wall:.1f} s")
    rate = steps / wall
    print(f"{wall / len(records):.2f} s per episode; {rate:.0f} env steps/s = {rate / pendulum:.3f}x Pendulum-v1")


if __name__ == "__main__":
    main()
