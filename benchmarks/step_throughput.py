"""Single-env step throughput and reset cost of every hv_envs id through ``gym.make``, against Pendulum-v1.

    python benchmarks/step_throughput.py [--steps N] [--repeats R] [--no-training]

Measured in this run, interleaved with Gymnasium's ``Pendulum-v1`` so that the ratios mean
something across machines (absolute figures are for context only):

* **default**: each id's default scenario (its faults, seed 000's omega(t) where it has it) with a
  small random action (N(0, 0.05) per entry), resets included — what users run;
* **nominal**: ``scenario="nominal"`` with a zero action (trim holds exactly);
* **reset**: the cost of ``reset(seed=s)`` in units of that id's own default step, on an idle
  machine and with every core busy with BLAS work (the situation of parallel training);
* **training**: PPO on the batched env against DummyVecEnv (``training_throughput.py``).
"""

import argparse
import multiprocessing
import os
import time

import gymnasium as gym
import numpy as np

import hv_envs


def steps_per_second(env_id: str, steps: int, random_action: bool = False, **kwargs) -> float:
    """Steps/s of ``gym.make(env_id, **kwargs)``, resetting whenever an episode ends."""
    env = gym.make(env_id, **kwargs)
    env.reset(seed=0)
    shape = env.action_space.shape
    rng = np.random.default_rng(0)
    actions = (0.05 * rng.standard_normal((steps, *shape)) if random_action else np.zeros((steps, *shape))).astype(
        np.float32
    )
    start = time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def reset_cost_in_steps(env_id: str, n: int = 500) -> float:
    """``reset(seed=s)`` time over the default step time, both measured here."""
    env = gym.make(env_id)
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    start = time.perf_counter()
    for _ in range(n):
        env.step(action)
    step = (time.perf_counter() - start) / n
    start = time.perf_counter()
    for seed in range(n):
        env.reset(seed=seed)
    return (time.perf_counter() - start) / n / step


def _busy(stop) -> None:  # pragma: no cover - runs in a child process
    a = np.random.default_rng(0).standard_normal((300, 300))
    while not stop.is_set():
        a = np.tanh(a @ a)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000, help="steps per measurement (default: %(default)s)")
    parser.add_argument("--repeats", type=int, default=3, help="best of this many (default: %(default)s)")
    parser.add_argument("--no-training", action="store_true", help="skip the PPO training measurement")
    args = parser.parse_args()
    print(f"hv-ftc-bench {hv_envs.__version__}, gymnasium {gym.__version__}, numpy {np.__version__}")
    print(f"{'env id':38s} {'default':>8s} {'nominal':>8s} {'reset':>7s} {'reset, busy':>12s}   (x Pendulum-v1; steps)")
    for env_id in hv_envs.ENV_IDS:
        pendulum, default, nominal = [], [], []
        for _ in range(args.repeats):
            pendulum.append(steps_per_second("Pendulum-v1", args.steps))
            default.append(steps_per_second(env_id, args.steps, random_action=True))
            nominal.append(steps_per_second(env_id, args.steps, scenario="nominal"))
        idle = min(reset_cost_in_steps(env_id) for _ in range(args.repeats))
        stop = multiprocessing.Event()
        hogs = [multiprocessing.Process(target=_busy, args=(stop,)) for _ in range(os.cpu_count() or 1)]
        for hog in hogs:
            hog.start()
        try:
            busy = min(reset_cost_in_steps(env_id) for _ in range(args.repeats))
        finally:
            stop.set()
            for hog in hogs:
                hog.join()
        ref = max(pendulum)
        print(f"{env_id:38s} {max(default) / ref:8.3f} {max(nominal) / ref:8.3f} {idle:7.1f} {busy:12.1f}")
    print(f"Pendulum-v1: {max(pendulum):.0f} steps/s")
    if not args.no_training:
        from training_throughput import main as training

        training([])


if __name__ == "__main__":
    main()
