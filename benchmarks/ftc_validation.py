"""An active FTC on the validation scenarios its constants were chosen on (never on the leaderboard).

    python benchmarks/ftc_validation.py [--policy active_actuator_ftc | active_ftc] [--seeds 1000 ... 1009]

Per vehicle and validation scenario (every scenario of family ``validation``; the sensor ones on
the sensor ids, the others on the actuator ids):
the mean score, departures, detections after the onset, false alarms (an alarm before the onset
or without a fault), the median and largest detection delay and the episodes whose reported
input or channel is the faulty one.
"""

import argparse

import numpy as np

from hv_envs.faults import SCENARIOS
from train.eval.runner import Episode, fly, single_env
from train.leaderboard.registry import BUILTIN

VEHICLES = ("", "Flexible")


def _row(env_id: str, name: str, results: list[dict]) -> str:
    delays = [r["diag_delay_s"] for r in results if r["diag_detected"]]
    isolated = [r["diag_channel_correct"] for r in results if r["diag_channel_correct"] is not None]
    median, largest = (f"{np.median(delays):.2f}", f"{max(delays):.2f}") if delays else ("–", "–")
    return (
        f"| {env_id} | {name} | {np.mean([r['score'] for r in results]):.3f} | "
        f"{sum(r['departed'] for r in results)}/{len(results)} | {sum(r['diag_detected'] for r in results)} | "
        f"{sum(r['diag_false_alarm'] for r in results)} | {median} | {largest} | {sum(isolated)}/{len(isolated)} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", choices=("active_actuator_ftc", "active_ftc"), default="active_actuator_ftc")
    parser.add_argument("--seeds", type=int, nargs="+", default=list(range(1000, 1010)))
    args = parser.parse_args()
    spec = BUILTIN[args.policy]
    names = [n for n, s in SCENARIOS.items() if s.family == "validation"]
    print("| env id | scenario | score | departures | detected | false alarms | median delay s | max delay s "
          "| channel right |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    scores = []
    for vehicle in VEHICLES:
        for name in names:
            env_id = f"{vehicle}Hypersonic{'Sensor' if 'sensor' in name else 'Actuator'}Fault-v0"
            policy = spec.factory(single_env(env_id, spec.env_kwargs))
            results = fly(policy, env_id, spec.env_kwargs, [Episode(name, s) for s in args.seeds])
            scores.append(np.mean([r["score"] for r in results]))
            print(_row(env_id, name, results))
    print(f"\nmean of the scenario means: {np.mean(scores):.4f}")


if __name__ == "__main__":
    main()
