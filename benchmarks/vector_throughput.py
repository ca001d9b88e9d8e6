"""Batched vector env against N single envs and Pendulum-v1, and SB3 PPO rollout collection.

    python benchmarks/vector_throughput.py [--num-envs 1024] [--steps 200]

Prints vehicle-steps/s of the vector env (``vector_entry_point``, on one thread and on all of
numba's threads) as a ratio to Pendulum-v1's single-env steps/s measured just before it (the
median over alternating rounds, one per pass over all rows), in two cases: ``nominal`` with a
zero action (trim holds, no vehicle departs) and each id's default scenario with a small random
action (N(0, 0.05): frequent departures, so many rows autoreset every step), with the episode
ends per step; then the wall time of SB3 PPO rollout collection with the adapter against
``DummyVecEnv`` at N = 16.
"""

import argparse
import time

import gymnasium as gym
import numba
import numpy as np
from step_throughput import steps_per_second  # the same Pendulum-v1 measurement

import hv_envs

#: Rounds of (reference, measurement) per row: this host's speed drifts by up to 2x within minutes,
#: so each measurement is divided by the reference taken just before it, and a row's rounds are
#: spread over the run (one per pass over all rows) rather than taken in one stretch.
ROUNDS = 5


def vehicle_steps_per_second(
    env_id: str, n: int, steps: int, threads: int, default: bool, warmup: int = 100
) -> tuple[float, float]:
    """Vehicle-steps/s and episode ends per step of the vector env on one of the two cases."""
    kwargs = {} if default else {"scenario": "nominal"}
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", num_threads=threads, **kwargs)
    venv.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = [
        (0.05 * rng.standard_normal((n, 2)) if default else np.zeros((n, 2))).astype(np.float32)
        for _ in range(steps + warmup)
    ]
    for a in actions[:warmup]:  # until departures (default case) reach their steady rate
        venv.step(a)
    ended = []
    start = time.perf_counter()
    for a in actions[warmup:]:
        _, _, terminated, truncated, _ = venv.step(a)
        ended.append((terminated, truncated))  # counted after the clock stops: the sums cost 1 % of a step
    elapsed = time.perf_counter() - start
    ends = sum(int(terminated.sum() + truncated.sum()) for terminated, truncated in ended)
    return n * steps / elapsed, ends / steps


def ppo_rollout_seconds(vec_env, n_steps: int) -> float:
    from stable_baselines3 import PPO

    model = PPO("MlpPolicy", vec_env, n_steps=n_steps, batch_size=n_steps, n_epochs=1, device="cpu", seed=0)
    model._setup_learn(total_timesteps=10 * n_steps * vec_env.num_envs)
    from stable_baselines3.common.callbacks import BaseCallback

    class Nothing(BaseCallback):
        def _on_step(self) -> bool:
            return True

    callback = Nothing()
    callback.init_callback(model)
    start = time.perf_counter()
    model.collect_rollouts(vec_env, callback, model.rollout_buffer, n_steps)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--num-envs", type=int, default=1024)
    parser.add_argument("--steps", type=int, default=200)
    args = parser.parse_args()
    print(
        f"hv-ftc-bench {hv_envs.__version__}; each row: {ROUNDS} rounds of (Pendulum-v1 5000 steps, then the vector "
        "env), one per pass over all rows; 'x Pendulum' is the median of the rounds' ratios [their range]"
    )
    rows = [
        (env_id, default, threads)
        for env_id in hv_envs.ENV_IDS
        for default in (False, True)
        for threads in sorted({1, numba.config.NUMBA_NUM_THREADS})
    ]
    pendulum: dict[tuple, list[float]] = {row: [] for row in rows}
    vector: dict[tuple, list[float]] = {row: [] for row in rows}
    ends: dict[tuple, float] = {}
    for _ in range(ROUNDS):  # a pass over every row per round: a row's rounds span the run, not one phase of it
        for row in rows:
            env_id, default, threads = row
            pendulum[row].append(steps_per_second("Pendulum-v1", 5000))
            speed, ends[row] = vehicle_steps_per_second(env_id, args.num_envs, args.steps, threads, default)
            vector[row].append(speed)
    header = ("env id", "case", "N", "threads", "veh-steps/s", "Pendulum", "x Pendulum", "", "ends/step")
    print("{:38s} {:>8s} {:>5s} {:>7s} {:>12s} {:>9s} {:>10s} {:13s} {:>9s}".format(*header))
    for row in rows:
        env_id, default, threads = row
        ratios = np.array(vector[row]) / np.array(pendulum[row])
        case = "default" if default else "nominal"
        print(
            f"{env_id:38s} {case:>8s} {args.num_envs:5d} {threads:7d} {np.median(vector[row]):12.0f} "
            f"{np.median(pendulum[row]):9.0f} {np.median(ratios):10.1f} [{ratios.min():4.1f}, {ratios.max():5.1f}] "
            f"{ends[row]:9.1f}"
        )

    from stable_baselines3.common.env_util import make_vec_env

    from train.agents.vec_env import make_sb3_vec_env

    n, n_steps = 16, 256
    env_id = "HypersonicSensorFault-v0"
    kwargs = {"scenario": "nominal", "observation": "full"}
    ours = make_sb3_vec_env(env_id, n, **kwargs)
    dummy = make_vec_env(env_id, n_envs=n, env_kwargs=kwargs)
    t_ours = min(ppo_rollout_seconds(ours, n_steps) for _ in range(2))
    t_dummy = min(ppo_rollout_seconds(dummy, n_steps) for _ in range(2))
    print(
        f"SB3 PPO rollout, N = {n}, {n_steps} steps each: adapter {t_ours:.3f} s, DummyVecEnv {t_dummy:.3f} s, "
        f"speed-up {t_dummy / t_ours:.2f}x"
    )


if __name__ == "__main__":
    main()
