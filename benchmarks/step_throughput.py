"""Single-env step throughput of every hv_envs id through ``gym.make``, as a ratio to Pendulum-v1.

Both are measured in the same run, interleaved, with the same zero-ish action pattern, so
the ratio is meaningful across machines; absolute steps/s are printed for context only.

    python benchmarks/step_throughput.py [--steps N] [--repeats R]
"""

import argparse
import time

import gymnasium as gym
import numpy as np

import hv_envs

STABILIZING_NOTE = "hv ids run open loop with zero action on the nominal scenario (trim holds exactly)"


def steps_per_second(env_id: str, steps: int, **kwargs) -> float:
    env = gym.make(env_id, **kwargs)
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    print(f"hv-ftc-bench {hv_envs.__version__}, gymnasium {gym.__version__}, numpy {np.__version__}")
    print(STABILIZING_NOTE)
    print(f"{'env id':42s} {'steps/s':>10s} {'Pendulum-v1':>12s} {'ratio':>7s}")
    for env_id in hv_envs.ENV_IDS:
        ours, ref = [], []
        for _ in range(args.repeats):
            ref.append(steps_per_second("Pendulum-v1", args.steps))
            ours.append(steps_per_second(env_id, args.steps, scenario="nominal"))
        best, best_ref = max(ours), max(ref)
        print(f"{env_id:42s} {best:10.0f} {best_ref:12.0f} {best / best_ref:7.3f}")


if __name__ == "__main__":
    main()
