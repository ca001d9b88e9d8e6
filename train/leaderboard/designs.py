"""Ship the syntheses the leaderboard needs as package data: ``python -m train.leaderboard.designs``.

Builds every built-in policy on each vehicle (synthesizing what is not cached: minutes) and writes
every fuzzy design they used into ``baselines/fuzzy/designs/`` (keyed by the synthesis code, the
model and the arguments: :func:`baselines.fuzzy.policy.cached_design` uses a shipped design only
while its key matches, and says so when it does not), and the robust servo's gains and the robust
LQG member into ``baselines/servo_designs/`` (:func:`baselines.servo.cached_robust_servo_gains`,
:func:`baselines.lqg_robust.cached_robust_lqg_design`, keyed alike: :mod:`baselines.design_store`). Run it
after changing a synthesis or the model, and commit the files.
"""

from __future__ import annotations

import argparse

import hv_envs
from baselines import lqg_robust, servo
from baselines.fuzzy.policy import ship_used
from train.eval.runner import single_env
from train.leaderboard.registry import BUILTIN, build_policy


def main(argv: list[str] | None = None) -> None:
    """Build every built-in on each vehicle, then ship the designs they used."""
    argparse.ArgumentParser(prog="python -m train.leaderboard.designs", description=__doc__.splitlines()[0]).parse_args(
        argv
    )
    for spec in BUILTIN.values():
        for vehicle in spec.vehicles:
            build_policy(spec.name, single_env(hv_envs.env_id_for(vehicle, "actuator"), spec.env_kwargs))
    for path in [*ship_used(), *servo.ship_used(), *lqg_robust.ship_used()]:
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
