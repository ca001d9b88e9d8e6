"""lqg_ftc on the validation scenarios its constants were chosen on (never on the leaderboard).

    python benchmarks/lqg_ftc_validation.py                 # the shipped policy: scores, fitted gains
    python benchmarks/lqg_ftc_validation.py --sweep fit     # low-pass sections x corner x fit share
    python benchmarks/lqg_ftc_validation.py --sweep decay   # the robust member's decay rate (re-searched)

Episodes: ``validation_nominal``, ``validation_sensor_gain`` and ``validation_sensor_gain_calm``,
seeds 1000-1002, on both sensor ids. A sweep prints, per setting and vehicle, the mean score,
the departures and the gains fitted on the three ``omega(t)`` episodes (true V gains 0.571,
0.426, 0.509); ``--sweep decay`` also flies the robust member alone.
"""

import argparse
import contextlib
from collections.abc import Iterator
from itertools import product
from typing import Any

import numpy as np

from baselines import lqg_ftc, lqg_robust
from baselines.lqg import LQGServoPolicy, design_lqg_servo
from train.eval.runner import Episode, fly, single_env

ENV_IDS = ("HypersonicSensorFault-v0", "FlexibleHypersonicSensorFault-v0")
KWARGS = {"observation": "outputs", "reference_rate": True}
SCENARIOS = ("validation_nominal", "validation_sensor_gain", "validation_sensor_gain_calm")
EPISODES = [Episode(name, seed) for name in SCENARIOS for seed in (1000, 1001, 1002)]


def _policy(env: Any, robust: Any) -> lqg_ftc.IdentifyingLQGPolicy:
    members = [design_lqg_servo(env, f_design=(f, f)) for f in lqg_ftc.MEMBER_GAINS]
    return lqg_ftc.IdentifyingLQGPolicy(env, robust, members)


def _summary(policy: Any, env_id: str) -> str:
    scores = [r["score"] for r in fly(policy, env_id, KWARGS, EPISODES)]
    departures = sum(s >= 10.0 for s in scores)
    fitted = getattr(policy, "state", None)
    gains = "" if fitted is None or "f_hat" not in fitted else f" | {np.round(fitted['f_hat'][3:6], 3).tolist()}"
    return f"{np.mean(scores):.4f} ({departures}){gains}"


@contextlib.contextmanager
def _constants(**values: Any) -> Iterator[None]:
    old = {name: getattr(lqg_ftc, name) for name in values}
    for name, value in values.items():
        setattr(lqg_ftc, name, value)
    try:
        yield
    finally:
        for name, value in old.items():
            setattr(lqg_ftc, name, value)


def shipped() -> None:
    for env_id in ENV_IDS:
        print(f"{env_id}: {_summary(lqg_ftc.build_lqg_ftc(single_env(env_id, KWARGS)), env_id)}")


def sweep_fit() -> None:
    print("| sections | corner rad/s | fit share | " + " | ".join(f"{e} (departures) / fitted" for e in ENV_IDS) + " |")
    print("|---|---|---|---|---|")
    for sections, corner, fit in product((1, 2, 3, 5), (0.05, 0.1, 0.2, 0.5), (0.9, 0.97, 0.99)):
        cells = []
        with _constants(MIN_FIT=fit):
            for env_id in ENV_IDS:
                env = single_env(env_id, KWARGS)
                policy = _policy(env, lqg_robust.cached_robust_lqg_design(env))
                policy.regression = lqg_ftc.GainRegression(policy.designs[0], 1, corner, sections)
                cells.append(_summary(policy, env_id))
        print(f"| {sections} | {corner} | {fit} | " + " | ".join(cells) + " |", flush=True)


def sweep_decay() -> None:
    print("| decay rate 1/s | vehicle | robust member alone (departures) | lqg_ftc (departures) / fitted |")
    print("|---|---|---|---|")
    for rate, env_id in product((0.01, 0.02, 0.03, 0.05, 0.1), ENV_IDS):
        env = single_env(env_id, KWARGS)
        robust = lqg_robust.robust_lqg_design(env, decay_rate=rate)
        alone = _summary(LQGServoPolicy(env, robust), env_id)
        print(f"| {rate} | {env_id} | {alone} | {_summary(_policy(env, robust), env_id)} |", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sweep", choices=("fit", "decay"), default=None)
    args = parser.parse_args()
    {None: shipped, "fit": sweep_fit, "decay": sweep_decay}[args.sweep]()


if __name__ == "__main__":
    main()
