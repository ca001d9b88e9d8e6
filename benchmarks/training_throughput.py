"""End-to-end PPO training throughput: ``python -m train.agents.sb3 --algo ppo`` on the batched env vs DummyVecEnv.

    python benchmarks/training_throughput.py [--env HypersonicSensorFault-v0] [--timesteps 40960]

Both runs train on the fault-randomized training distribution (``train/hyperparams/ppo.yml``,
its ``TrainingDistribution``), collection and updates included, in this run, on the same
machine. Prints env-steps/s as SB3 logs them (``time/fps`` over the whole ``learn``) and their
ratio. Runs go to a temporary directory.
"""

import argparse
import csv
import tempfile
from pathlib import Path

from train.agents.sb3 import TrainArgs, train


def training_steps_per_second(env_id: str, timesteps: int, vec_env: str, directory: Path, config: str | None) -> float:
    """SB3's last logged ``time/fps`` of a fresh PPO run of ``timesteps`` steps."""
    out = directory / vec_env
    train(
        TrainArgs(
            algo="ppo", env=env_id, timesteps=timesteps, out=str(out), eval_freq=0, checkpoint_freq=10**9,
            progress_bar=False, vec_env=vec_env, config=config,
        )
    )  # fmt: skip
    rows = list(csv.DictReader((out / "logs" / "progress.csv").open()))
    return float(rows[-1]["time/fps"])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="HypersonicSensorFault-v0", help="env id (default: %(default)s)")
    parser.add_argument("--timesteps", type=int, default=40_960, help="steps per run (default: %(default)s)")
    parser.add_argument("--config", default=None, help="hyper-parameter file (default: train/hyperparams/ppo.yml)")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        batched = training_steps_per_second(args.env, args.timesteps, "batched", Path(tmp), args.config)
        dummy = training_steps_per_second(args.env, args.timesteps, "dummy", Path(tmp), args.config)
    print(
        f"PPO training on {args.env} (fault-randomized distribution), {args.timesteps} steps: "
        f"batched {batched:.0f} env-steps/s, DummyVecEnv {dummy:.0f} env-steps/s, ratio {batched / dummy:.2f}x"
    )


if __name__ == "__main__":
    main()
