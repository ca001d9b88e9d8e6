"""The training campaign behind the zoo's second generation: every run, resumable, N at a time.

    python -m train.agents.campaign [--workers 2] [--only PATTERN] [--list]
    python -m train.agents.campaign --workers 1 --only '*v2_*'   # the second-generation deep agents
    python -m train.agents.campaign --only '*v2_*' --first       # only the first of them not yet done

Each job is one ``python -m train.agents.sb3``, ``train.agents.ars`` or ``train.agents.distill`` run into
``runs/campaign/<name>`` (checkpoints, validation-set selection in ``best/``, logs). A job whose
``config.json`` already records its step count (or iterations) is skipped; an interrupted SB3 or
ARS run resumes from its latest checkpoint, a distillation starts over. Jobs run in the
order of :data:`JOBS`: the shipped agents' seeds first, then the ablations.
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import os
import shutil
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import hv_envs
from train import HYPERPARAMS_DIR

__all__ = ["ABLATION", "JOBS", "SHORT", "Job", "run"]

ROOT = Path("runs") / "campaign"
SHORT = {
    "HypersonicSensorFault-v0": "rigid_sensor",
    "HypersonicActuatorFault-v0": "rigid_actuator",
    "FlexibleHypersonicSensorFault-v0": "flexible_sensor",
    "FlexibleHypersonicActuatorFault-v0": "flexible_actuator",
}
SEEDS = (0, 1, 2)


@dataclass(frozen=True)
class Job:
    """One training run."""

    name: str
    algo: str
    env: str
    seed: int
    timesteps: int
    residual: bool = False
    dead_reckoning: bool = False
    """SB3 runs: observe the dead reckoning's integral and innovations (``--dead-reckoning``)."""
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    config: str | None = None
    extra: tuple[str, ...] = ()
    """Further command-line arguments (ARS's hyper-parameters)."""
    eval_freq: int = 100_000
    """Env steps between validation flights (SB3 runs)."""
    backend: str = "torch"
    """SB3 runs: "torch" (stable-baselines3) or "jax" (sbx; the actor ships as an SB3 zip)."""
    hyperparams: dict[str, Any] = field(default_factory=dict)
    """SB3 runs: hyper-parameters replacing the recipe file's (a recipe variant)."""
    start_from: str | None = None
    """SB3 runs: continue a copy of this finished run (its checkpoints, replay buffer, validation log) instead of
    starting afresh, e.g. to see a recipe trained longer without touching the run itself."""

    def command(self, root: Path) -> list[str]:
        if self.algo == "ars":  # timesteps counts ARS iterations
            cmd = [sys.executable, "-m", "train.agents.ars", "--env", self.env, "--seed", str(self.seed)]
            return cmd + ["--iterations", str(self.timesteps), "--out", str(root / self.name), "--resume", *self.extra]
        if self.algo == "distill":  # timesteps counts DAgger iterations
            cmd = [sys.executable, "-m", "train.agents.distill", "--env", self.env, "--seed", str(self.seed)]
            return cmd + ["--iterations", str(self.timesteps), "--out", str(root / self.name), *self.extra]
        cmd = [sys.executable, "-m", "train.agents.sb3", "--algo", self.algo, "--env", self.env]
        cmd += ["--seed", str(self.seed)]
        cmd += ["--timesteps", str(self.timesteps), "--out", str(root / self.name), "--resume"]
        cmd += ["--eval-freq", str(self.eval_freq), "--no-progress-bar"]
        if self.residual:
            cmd.append("--residual")
        if self.dead_reckoning:
            cmd.append("--dead-reckoning")
        if self.env_kwargs:
            cmd += ["--env-kwargs", json.dumps(self.env_kwargs)]
        if self.config:
            cmd += ["--config", self.config]
        if self.backend != "torch":
            cmd += ["--backend", self.backend]
        if self.hyperparams:
            cmd += ["--hyperparams", json.dumps(self.hyperparams)]
        return cmd

    def done(self, root: Path) -> bool:
        config = root / self.name / "config.json"
        if not config.is_file():
            return False
        data = json.loads(config.read_text())
        if self.algo == "distill":
            return bool(data.get("finished")) and data["args"]["iterations"] >= self.timesteps
        if self.algo == "ars":
            return data["args"]["iterations"] >= self.timesteps
        return data.get("num_timesteps", 0) >= self.timesteps


#: The first generation's observation beside env_kwargs.yml's: no reference acceleration.
FIRST_GENERATION = {"reference_acceleration": False}


def _main_jobs() -> list[Job]:
    jobs = []
    for seed in SEEDS:
        for env, short in SHORT.items():
            extra = RESIDUAL_RECIPE.get(env, ())
            jobs.append(
                Job(f"ars_residual_{short}_s{seed}", "ars", env, seed, ARS_ITERATIONS, residual=True, extra=extra)
            )
            jobs.append(Job(f"ppo_{short}_s{seed}", "ppo", env, seed, 1_000_000, env_kwargs=FIRST_GENERATION))
    return jobs


#: Pure ARS: a linear policy on the env's observation from M = 0 (trim hold), no base law. Larger
#: steps than the residual's 0.005: at 0.02 (noise and step) validation stalled at 5.0, at 0.05 it
#: reached 0.034 (rigid actuator id, seed 0; chosen on validation only).
ARS_LINEAR = ("--base", "none", "--noise", "0.05", "--step-size", "0.05", "--validate-every", "10")
ARS_LINEAR_ITERATIONS = 400
#: The same, observing the dead reckoning's integral and innovations (sensor ids).
ARS_LINEAR_OBSERVER = (*ARS_LINEAR, "--innovations")


#: Residual on lqr_dead_reckoning, observing the innovations (sensor ids: the actuator ids' faults
#: break its airspeed redundancy, which reads the applied input).
ARS_DEAD_RECKONING = ("--base", "lqr_dead_reckoning", "--innovations")


def _dead_reckoning_jobs() -> list[Job]:
    return [
        Job(
            f"ars_residual_dr_{short}_s{seed}",
            "ars",
            env,
            seed,
            ARS_ITERATIONS,
            residual=True,
            extra=ARS_DEAD_RECKONING,
        )  # fmt: skip
        for seed in SEEDS
        for env, short in SHORT.items()
        if "Sensor" in env
    ]


#: DAgger iterations of the recurrent residual (train.agents.distill; each flies one training episode per row).
DISTILL_ITERATIONS = 12


#: Residuals on the two-degree-of-freedom servos (``train.agents.residual.ServoLaw``): ``lqr_servo`` on the
#: actuator ids, ``dead_reckoning_servo`` (observing the innovations) on the sensor ids, 100 s episodes.
SERVO_BASE = {"actuator": ("--base", "lqr_servo"), "sensor": ("--base", "dead_reckoning_servo", "--innovations")}


def _servo_residual_jobs() -> list[Job]:
    jobs = []
    for seed in SEEDS:
        for env, short in SHORT.items():
            target = hv_envs.ENV_IDS[env].target
            name = f"ars_servo_{'dr_' if target == 'sensor' else ''}{short}_s{seed}"
            extra = (*SERVO_BASE[target], "--episode-s", "100")
            jobs.append(Job(name, "ars", env, seed, ARS_ITERATIONS, residual=True, extra=extra))
    return jobs


def _ftc_residual_jobs() -> list[Job]:
    """Residuals on ``active_ftc`` (:class:`train.agents.residual.FTCLaw`), the servo residual's recipe, every id.

    Actuator ids first: their held-out gain tiers are where the FTC leaves the most to add (their
    training draws gains about trim, the tiers gains about zero). Then an ablation on the rigid
    actuator id: a fifth of the perturbation and of the step.
    """
    ids = sorted(SHORT.items(), key=lambda item: hv_envs.ENV_IDS[item[0]].target != "actuator")
    extra = ("--base", "active_ftc", "--episode-s", "100")
    jobs = [
        Job(f"ars_ftc_{short}_s{seed}", "ars", env, seed, ARS_ITERATIONS, residual=True, extra=extra)
        for env, short in ids
        for seed in SEEDS
    ]
    # smaller perturbations and steps, for a base that every step of the recipe's size made worse on validation
    small = (*extra, "--noise", "0.002", "--step-size", "0.002")
    env = "HypersonicActuatorFault-v0"
    name = "ablation_ars_ftc_step002_rigid_actuator"
    return jobs + [
        Job(f"{name}_s{seed}", "ars", env, seed, ARS_ITERATIONS, residual=True, extra=small) for seed in SEEDS
    ]


def _distill_jobs() -> list[Job]:
    """The recurrent residual on lqr_integral that infers the sensor fault's innovation (sensor ids).

    Then two ablations (seed 0, rigid): the innovation's last step in the observation, and
    training episodes as long as the longest validation episode (200 s).
    """
    jobs = [
        Job(f"recurrent_residual_{short}_s{seed}", "distill", env, seed, DISTILL_ITERATIONS, residual=True)
        for seed in SEEDS
        for env, short in SHORT.items()
        if "Sensor" in env
    ]
    env = "HypersonicSensorFault-v0"
    name, extra = "ablation_recurrent_residual_innovation_steps_rigid_sensor_s0", ("--innovation-steps",)
    jobs.append(Job(name, "distill", env, 0, DISTILL_ITERATIONS, residual=True, extra=extra))
    name, extra = "ablation_recurrent_residual_200s_episodes_rigid_sensor_s0", ("--episode-s", "200")
    jobs.append(Job(name, "distill", env, 0, DISTILL_ITERATIONS, residual=True, extra=extra))
    return jobs


def _linear_jobs() -> list[Job]:
    """Pure ARS on every id; on the sensor ids also observing the dead reckoning's integral and innovations."""
    jobs = [
        Job(f"ars_linear_{short}_s{seed}", "ars", env, seed, ARS_LINEAR_ITERATIONS, extra=ARS_LINEAR)
        for seed in SEEDS
        for env, short in SHORT.items()
    ]
    return jobs + [
        Job(f"ars_linear_dr_{short}_s{seed}", "ars", env, seed, ARS_LINEAR_ITERATIONS, extra=ARS_LINEAR_OBSERVER)
        for seed in SEEDS
        for env, short in SHORT.items()
        if "Sensor" in env
    ]


#: Env steps of an off-policy agent (SAC, TD3): 8 batched envs, 2 gradient steps per 8 env steps run
#: at 385 (SAC) / 775 (TD3) env-steps/s here, so 200k steps take 9 / 4 min; validated every 25k.
OFF_POLICY_STEPS = 200_000


def _off_policy_jobs() -> list[Job]:
    """Seed 0 on every id, 200k steps (ablation rows; they depart on most test episodes).

    Then both at 1M steps (the budget of the SAC flight-control anchors) on the rigid actuator id.
    """
    jobs = [
        Job(f"{algo}_{short}_s0", algo, env, 0, OFF_POLICY_STEPS, eval_freq=25_000)
        for env, short in SHORT.items()
        for algo in ("td3", "sac")
    ]
    env = "HypersonicActuatorFault-v0"
    return jobs + [Job(f"ablation_{algo}_1m_rigid_actuator_s0", algo, env, 0, 1_000_000) for algo in ("td3", "sac")]


#: The training distribution's wrapper, as the recipe files name it (``env_wrapper``).
TRAINING_WRAPPER = "train.agents.training_env.TrainingDistribution"
#: The second generation of deep agents (observing the reference's acceleration, env_kwargs.yml):
#: SAC and TD3 for 1 M env steps (the budget of the published SAC flight controllers), trained by
#: sbx (the JAX edition of SB3, same recipe, faster updates; the actor ships as an SB3 zip); PPO for
#: 2 M (its first-generation curves still fell at 1 M).
DEEP_STEPS = {"sac": 1_000_000, "td3": 1_000_000, "ppo": 2_000_000}
DEEP_BACKEND = {"sac": "jax", "td3": "jax", "ppo": "torch"}
#: The speed ablation's id and length: the SAC recipe trained by SB3 (torch) and CrossQ (small
#: critics), beside the sbx SAC seed of the same id, seed and recipe; validated every 100 k steps.
SPEED_ENV = "HypersonicActuatorFault-v0"
SPEED_STEPS = 300_000


#: SAC recipe checks (hyper-parameters replacing sac.yml's), on SPEED_ENV, seed 0, SPEED_STEPS.
SAC_CHECKS = {
    "utd1": {"gradient_steps": 8},
    "layernorm": {"policy_kwargs": "dict(net_arch=[128, 128], layer_norm=True)"},
    # exploration as small as the first generation's gSDE (log_std_init -3), which flew at 1 M where this
    # recipe's curve (temperature from 1, entropy target -2) still departed at 700 k: the temperature from
    # 0.01 and an entropy target of -4 (a pre-squash std near 0.03 per input)
    "lowent": {"ent_coef": "auto_0.01", "target_entropy": -4.0},
}


#: SAC recipe checks at the full length (DEEP_STEPS), on SPEED_ENV, seed 0.
SAC_CHECKS_1M = {
    "lrdecay": {"learning_rate": "lin_3e-4"},
    "buffer1m": {"buffer_size": 1_000_000},
}


def deep_job(algo: str, env: str, seed: int) -> Job:
    """The second-generation recipe of ``algo`` on ``env`` (``<algo>_v2_<id>_s<seed>``)."""
    return Job(f"{algo}_v2_{SHORT[env]}_s{seed}", algo, env, seed, DEEP_STEPS[algo], backend=DEEP_BACKEND[algo])


def td3_noacc_job(name: str, env: str, seed: int, **variant: Any) -> Job:
    """The TD3 recipe by sbx without the reference acceleration (``variant``: further :class:`Job` fields)."""
    no_acc = {"reference_acceleration": False}
    return Job(name, "td3", env, seed, DEEP_STEPS["td3"], env_kwargs=no_acc, backend="jax", **variant)


def training_episodes(env: str, seconds: float) -> dict[str, Any]:
    """Hyper-parameters that set ``env``'s training episodes to ``seconds`` (the recipe's own distribution)."""
    target = hv_envs.ENV_IDS[env].target
    return {"env_wrapper": [{TRAINING_WRAPPER: {"target": target, "episode_s": seconds}}]}


def _deep_jobs() -> list[Job]:
    """SAC, TD3 and PPO, three seeds on every id; seed by seed, so that every id gets a first seed early.

    The speed ablation runs right after the first SAC seed (its sbx side), then the rest of seed 0.
    """
    envs = [SPEED_ENV, *(e for e in SHORT if e != SPEED_ENV)]
    jobs = []
    for seed in SEEDS:
        for algo in ("sac", "td3", "ppo"):
            jobs += [deep_job(algo, env, seed) for env in envs]
    crossq = Job(f"ablation_v2_crossq_{SHORT[SPEED_ENV]}_s0", "crossq", SPEED_ENV, 0, SPEED_STEPS, backend="jax")
    speed = [Job(f"ablation_v2_sac_torch_{SHORT[SPEED_ENV]}_s0", "sac", SPEED_ENV, 0, SPEED_STEPS), crossq]
    # CrossQ still departed everywhere at SPEED_STEPS: its copy trained on to the sbx SAC seed's 1 M
    speed.append(
        Job(
            f"ablation_v2_crossq_1m_{SHORT[SPEED_ENV]}_s0",
            "crossq",
            SPEED_ENV,
            0,
            DEEP_STEPS["sac"],
            backend="jax",
            start_from=crossq.name,
        )  # fmt: skip
    )
    # recipe checks of SAC that its first seed's curve called for (still departing at 600 k steps):
    # the published controllers' update ratio (one gradient step per env step, against 1/4), and
    # layer-normalized critics (sbx's layer_norm: the critics only, the actor converts as before)
    checks = [
        Job(
            f"ablation_v2_sac_{variant}_{SHORT[SPEED_ENV]}_s0",
            "sac",
            SPEED_ENV,
            0,
            SPEED_STEPS,
            backend="jax",
            hyperparams=hyperparams,
        )  # fmt: skip
        for variant, hyperparams in SAC_CHECKS.items()
    ]
    # the same recipe trained on past 1 M steps (its first seed's validation still fell at 1 M); stopped
    # at 1.6 M: no checkpoint after 1 M scored below the 1 M one
    longer = f"ablation_v2_sac_2m_{SHORT[SPEED_ENV]}_s0"
    first_seed = deep_job("sac", SPEED_ENV, 0)
    checks.append(Job(longer, "sac", SPEED_ENV, 0, 1_600_000, backend="jax", start_from=first_seed.name))
    # its validation jumped between checkpoints (and worsened past 1 M): a learning rate decaying to 0
    # over the run, and a replay buffer holding the whole run (1 M) instead of its last 300 k steps
    long_checks = [
        Job(
            f"ablation_v2_sac_{v}_{SHORT[SPEED_ENV]}_s0",
            "sac",
            SPEED_ENV,
            0,
            DEEP_STEPS["sac"],
            backend="jax",
            hyperparams=hp,
        )  # fmt: skip
        for v, hp in SAC_CHECKS_1M.items()
    ]
    speed = checks + long_checks[:1] + speed  # the learning-rate check first; the buffer's after seed 0's round
    first = jobs.index(deep_job("sac", SPEED_ENV, 0)) + 1
    # the first generation's exploration (gSDE, which sbx does not have), by SB3, after seed 0's round; as long
    # as that generation's 1 M run, the one SAC run that flew the test (the small-temperature check above did
    # not fly at 300 k); seeds 1 and 2 after seed 0 flew its validation at 1 M
    gsde = {"use_sde": True, "policy_kwargs": "dict(log_std_init=-3.0, net_arch=[128, 128])"}
    name = f"ablation_v2_sac_torch_gsde_{SHORT[SPEED_ENV]}"
    explore = [Job(f"{name}_s{seed}", "sac", SPEED_ENV, seed, DEEP_STEPS["sac"], hyperparams=gsde) for seed in SEEDS]
    # the same recipe on the other three ids (it flew the rigid actuator id's test where the sbx recipe did not),
    # seed by seed, so that every id gets a first seed early
    others = [e for e in envs if e != SPEED_ENV]
    explore += [
        Job(f"ablation_v2_sac_torch_gsde_{SHORT[env]}_s{seed}", "sac", env, seed, DEEP_STEPS["sac"], hyperparams=gsde)
        for seed in SEEDS
        for env in others
    ]
    # the SB3 side to the sbx seed's 1 M (the same run directory: it resumes, replay buffer and all),
    # for the validation score at equal steps where SAC begins to fly
    explore.append(Job(f"ablation_v2_sac_torch_{SHORT[SPEED_ENV]}_s0", "sac", SPEED_ENV, 0, DEEP_STEPS["sac"]))
    explore += long_checks[1:]
    # TD3 by sbx did not fly its 1 M validation where the first generation's TD3 by SB3 had: the observation
    # (the reference's acceleration, which the first generation lacked) against the backend, three seeds; on
    # the rigid actuator id first, then (chosen there on validation) on the other ids, seed by seed
    explore += [
        td3_noacc_job(f"ablation_v2_td3_noacc_{SHORT[env]}_s{seed}", env, seed)
        for env, seed in [*((SPEED_ENV, s) for s in SEEDS), *((e, s) for s in SEEDS for e in others)]
    ]
    # CrossQ's seed 0 reached a validation score sbx SAC's did not at 1 M (at 2.5-3x its time per step):
    # seeds 1 and 2, from scratch, to the same budget
    explore += [
        Job(
            f"ablation_v2_crossq_1m_{SHORT[SPEED_ENV]}_s{seed}",
            "crossq",
            SPEED_ENV,
            seed,
            DEEP_STEPS["sac"],
            backend="jax",
        )
        for seed in SEEDS[1:]
    ]
    # no deep agent flew the sensor ids' design scenario and nominal within lqr_integral, where the linear ARS
    # policies that observe the dead reckoning did: TD3 (the recipe without the reference acceleration, chosen
    # above) observing the same features, three seeds per sensor id
    explore += [
        td3_noacc_job(f"td3_dr_{SHORT[env]}_s{seed}", env, seed, dead_reckoning=True)
        for seed in SEEDS
        for env in SHORT
        if "Sensor" in env
    ]
    # TD3 on the rigid ids departs in the 500 s seed000_sensor_gain at 163-421 s, after training on 60 s episodes:
    # the rigid ids with the flexible recipe's length (which also fixed the rigid ARS residual's recipe)
    explore += [
        td3_noacc_job(
            f"ablation_v2_td3_noacc_episode100_{SHORT[env]}_s{seed}",
            env,
            seed,
            hyperparams=training_episodes(env, 100.0),
        )
        for env in ("HypersonicSensorFault-v0", SPEED_ENV)
        for seed in SEEDS
    ]
    # both the observer's features and the 100 s episodes lowered the rigid sensor id's validation: together
    sensor = "HypersonicSensorFault-v0"
    explore += [
        td3_noacc_job(
            f"td3_dr_episode100_{SHORT[sensor]}_s{seed}",
            sensor,
            seed,
            dead_reckoning=True,
            hyperparams=training_episodes(sensor, 100.0),
        )
        for seed in SEEDS
    ]
    round0 = jobs.index(deep_job("ppo", envs[-1], 0)) + 1
    return (
        jobs[:first]
        + speed
        + jobs[first:round0]
        + explore
        + jobs[round0:]
        + _ppo_longer_jobs()
        + _ppo_check_jobs()
        + _ppo_wide_jobs()
    )


#: Env steps of the PPO recipe trained on: at DEEP_STEPS its curves still fell on three ids.
PPO_LONGER_STEPS = 5_000_000
#: The rigid sensor id's PPO seeds on from there: two of the three still reached a lower validation score in their
#: last 0.8 M steps to 5 M (by 0.040 and 0.077).
PPO_LONGEST_STEPS = 8_000_000
#: The ids in the order the PPO follow-ups train them: the actuator ids first.
ACTUATOR_FIRST = sorted(SHORT, key=lambda env: "Sensor" in env)


#: PPO recipe checks (hyper-parameters replacing ppo.yml's) on SPEED_ENV, seed 0, DEEP_STEPS: every PPO seed of
#: both generations departs on all of ``validation_actuator_gain`` (each input at 0.6-0.64 of its effect), where
#: SAC, TD3 and CrossQ seeds fly it. Training episodes as long as the validation ones (which fixed the rigid ARS
#: residual and TD3's long-horizon departures), wider networks, more exploration, a smaller step.
PPO_CHECKS = {
    "episode100": training_episodes(SPEED_ENV, 100.0),
    "wide": {"policy_kwargs": "dict(log_std_init=-2.0, net_arch=dict(pi=[256, 256], vf=[256, 256]))"},
    "explore": {"policy_kwargs": "dict(log_std_init=-1.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"},
    "lr1e4": {"learning_rate": 1.0e-4},
}


def _ppo_check_job(variant: str) -> Job:
    """One PPO recipe check (``ablation_v2_ppo_<variant>_<id>_s0``)."""
    name = f"ablation_v2_ppo_{variant}_{SHORT[SPEED_ENV]}_s0"
    return Job(name, "ppo", SPEED_ENV, 0, DEEP_STEPS["ppo"], hyperparams=PPO_CHECKS[variant])


def _ppo_check_jobs() -> list[Job]:
    """Every PPO recipe check."""
    return [_ppo_check_job(variant) for variant in PPO_CHECKS]


def ppo_wide_job(env: str, seed: int) -> Job:
    """The PPO recipe with the ``wide`` check's networks on ``env``; seed 0 on SPEED_ENV is that check itself."""
    if (env, seed) == (SPEED_ENV, 0):
        return _ppo_check_job("wide")
    hyperparams = PPO_CHECKS["wide"]
    return Job(f"ppo_wide_{SHORT[env]}_s{seed}", "ppo", env, seed, DEEP_STEPS["ppo"], hyperparams=hyperparams)


def _ppo_wide_jobs() -> list[Job]:
    """The wide PPO recipe, three seeds on every id after its check; the actuator ids first (where the check flew)."""
    return [ppo_wide_job(env, seed) for env in ACTUATOR_FIRST for seed in SEEDS if (env, seed) != (SPEED_ENV, 0)]


def _ppo_longer_jobs() -> list[Job]:
    """The PPO seeds trained on: every id's to 5 M, then the rigid sensor id's to 8 M; each a copy of the run before.

    Names ``ppo_v2_5m_<id>_s<seed>`` (actuator ids first) and ``ppo_v2_8m_rigid_sensor_s<seed>``.
    """
    jobs = [
        Job(
            f"ppo_v2_5m_{SHORT[env]}_s{seed}",
            "ppo",
            env,
            seed,
            PPO_LONGER_STEPS,
            start_from=deep_job("ppo", env, seed).name,
        )
        for env in ACTUATOR_FIRST
        for seed in SEEDS
    ]
    env = "HypersonicSensorFault-v0"
    sensor = SHORT[env]
    return jobs + [
        Job(
            f"ppo_v2_8m_{sensor}_s{seed}",
            "ppo",
            env,
            seed,
            PPO_LONGEST_STEPS,
            start_from=f"ppo_v2_5m_{sensor}_s{seed}",
        )
        for seed in SEEDS
    ]


#: ARS iterations of a shipped residual (each 2 x 32 x 2 episodes: 154k env steps rigid, 256k flexible).
ARS_ITERATIONS = 150


#: Reward x observation ablation on HypersonicActuatorFault-v0 (PPO, seed 0, 1M steps); the
#: fourth cell (tracking reward, rate observations) is the main run ``ppo_rigid_actuator_s0``.
ABLATION = {
    "ablation_ppo_quadratic_rates": {"reward": "quadratic"},
    "ablation_ppo_tracking_norates": {"reference_rate": False, "output_rates": False},
    "ablation_ppo_quadratic_norates": {"reward": "quadratic", "reference_rate": False, "output_rates": False},
}


#: ARS recipe ablation (seed 0, 100 iterations) on HypersonicActuatorFault-v0: less noise in each step's
#: estimate, and the authority the shipped recipe took from it (ref_bound 1.0 against 0.3)
ARS_ABLATION = {
    "ablation_ars_64x4": ("--directions", "64", "--top", "16", "--episodes", "4", "--ref-bound", "0.3"),
    "ablation_ars_ref1": ("--ref-bound", "1.0"),
}


#: The rigid actuator residual's covered held-out goal, every seed (iterations, arguments): run as
#: long as the pure recipe, more input authority (input_bound 0.2 -> 0.5), four times the
#: episodes per step (64 directions x 4 episodes) at the recipe's authority, and the innovations
#: of a model fed the commanded input as features (an actuator fault shows in them), and training
#: episodes as long as the validation and test episodes (100 s; the flexible recipe's already).
RESIDUAL_VARIANTS = {
    "400it": (ARS_LINEAR_ITERATIONS, ()),
    "input05": (ARS_ITERATIONS, ("--input-bound", "0.5")),
    "64x4": (ARS_ITERATIONS, ARS_ABLATION["ablation_ars_64x4"][:6]),
    "innovations": (ARS_ITERATIONS, ("--innovations",)),
    "episode100": (ARS_ITERATIONS, ("--episode-s", "100")),
}
#: The shipped residual's arguments per id beyond the defaults: on the rigid actuator id the
#: 100 s training episodes: validation mean 0.0457 against the 60 s recipe's 0.0622, every seed
#: below that recipe's best (the other variants tied; the rigid sensor residual gained 3 %, not adopted).
RESIDUAL_RECIPE = {"HypersonicActuatorFault-v0": RESIDUAL_VARIANTS["episode100"][1]}


def _other_jobs() -> list[Job]:
    env = "HypersonicActuatorFault-v0"
    jobs = [Job(name, "ppo", env, 0, 1_000_000, env_kwargs={**FIRST_GENERATION, **kw}) for name, kw in ABLATION.items()]
    # the residual PPO recipes tried before ARS (each started at lqr_integral and drifted away)
    jobs.append(Job("ppo_residual_rigid_sensor_s0", "ppo", "HypersonicSensorFault-v0", 0, 500_000, residual=True))
    for variant in ("gentle", "linear"):
        config = str(HYPERPARAMS_DIR / f"residual_ppo_{variant}.yml")
        jobs += [
            Job(f"ablation_residual_{variant}_{SHORT[e]}_s0", "ppo", e, 0, 500_000, residual=True, config=config)
            for e in ("HypersonicSensorFault-v0", "HypersonicActuatorFault-v0")
        ]
    # the innovations as features of a residual on lqr_integral, from M = 0 (the residual's step, and 6x)
    for name, extra in (("", ()), ("_step003", ("--step-size", "0.03", "--noise", "0.01"))):
        job = f"ablation_ars_innovations{name}_rigid_sensor_s0"
        jobs.append(Job(job, "ars", "HypersonicSensorFault-v0", 0, ARS_ITERATIONS, residual=True,
                        extra=("--innovations", *extra)))  # fmt: skip
    # pure ARS with the residual's smaller steps (the shipped recipe takes 0.05)
    small = ("--base", "none", "--noise", "0.02", "--step-size", "0.02", "--validate-every", "20")
    jobs.append(Job("ablation_ars_linear_step002_rigid_actuator_s0", "ars", env, 0, ARS_LINEAR_ITERATIONS, extra=small))
    for name, extra in ARS_ABLATION.items():
        jobs.append(Job(name, "ars", env, 0, 100, residual=True, extra=extra))
    for variant, (iterations, extra) in RESIDUAL_VARIANTS.items():
        for seed in SEEDS:
            name = f"ablation_ars_residual_{variant}_rigid_actuator_s{seed}"
            jobs.append(Job(name, "ars", env, seed, iterations, residual=True, extra=extra))
    # the other rigid ARS recipes on 100 s training episodes too: the pure policies, the sensor residual
    sensor, long = "HypersonicSensorFault-v0", RESIDUAL_VARIANTS["episode100"][1]
    for seed in SEEDS:
        for name, e, residual, base in (
            (f"ablation_ars_linear_episode100_rigid_actuator_s{seed}", env, False, ARS_LINEAR),
            (f"ablation_ars_linear_episode100_rigid_sensor_s{seed}", sensor, False, ARS_LINEAR),
            (f"ablation_ars_linear_dr_episode100_rigid_sensor_s{seed}", sensor, False, ARS_LINEAR_OBSERVER),
            (f"ablation_ars_residual_dr_episode100_rigid_sensor_s{seed}", sensor, True, ARS_DEAD_RECKONING),
        ):
            iterations = ARS_ITERATIONS if residual else ARS_LINEAR_ITERATIONS
            jobs.append(Job(name, "ars", e, seed, iterations, residual=residual, extra=(*base, *long)))
    # the first ARS recipe (ref_bound 0.3) on every id
    for e, short in SHORT.items():
        jobs.append(
            Job(f"ablation_ars_ref03_{short}_s0", "ars", e, 0, 100, residual=True, extra=("--ref-bound", "0.3"))
        )
    jobs.append(Job("ablation_ppo_incremental", "ppo", env, 0, 500_000, env_kwargs={"action_mode": "incremental"}))
    jobs += [
        Job("recurrent_ppo_rigid_sensor_s0", "recurrent_ppo", "HypersonicSensorFault-v0", 0, 1_000_000),
    ]
    return jobs


def _ordered() -> list[Job]:
    """The residual ablations first (they decided the residual recipe), then the shipped seeds, then the rest."""
    main, others = _main_jobs(), _other_jobs()
    first = [j for j in others if j.name.startswith(("ablation_residual", "ppo_residual", "ablation_ars"))]
    later = _dead_reckoning_jobs() + _linear_jobs() + _off_policy_jobs() + _distill_jobs() + _servo_residual_jobs()
    later += _ftc_residual_jobs()
    return first + main + later + [j for j in others if j not in first] + _deep_jobs()


#: Every job, in run order.
JOBS: list[Job] = _ordered()


def _start_from(job: Job, root: Path) -> None:
    """Copy the finished run ``job.start_from`` into ``job``'s directory (once); its ``--resume`` continues it.

    Raises
    ------
    ValueError
        If the run to start from is not finished (it would be copied half way).
    """
    source, target = root / job.start_from, root / job.name
    if (target / "config.json").is_file():
        return
    config = json.loads((source / "config.json").read_text()) if (source / "config.json").is_file() else {}
    if config.get("num_timesteps", 0) < config.get("n_timesteps", float("inf")):
        raise ValueError(f"start_from={job.start_from!r}: {source} is not a finished run")
    shutil.copytree(source, target, dirs_exist_ok=True)


def _run_one(job: Job, root: Path) -> tuple[str, int, float]:
    if job.start_from:
        _start_from(job, root)
    (root / job.name).mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    # one thread per run: numba's OpenMP pool otherwise keeps a second thread spinning beside a
    # process that alternates one-thread env steps and torch (measured: half a core per run)
    env = {**os.environ}
    for name in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        env.setdefault(name, "1")
    env.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false")  # sbx (JAX) runs: one thread too
    with (root / f"{job.name}.log").open("a") as log:
        code = subprocess.call(job.command(root), stdout=log, stderr=subprocess.STDOUT, env=env)
    return job.name, code, time.perf_counter() - started


def run(jobs: list[Job], workers: int, root: Path = ROOT) -> None:
    """Run the jobs not yet done, ``workers`` at a time, printing each end."""
    todo = [j for j in jobs if not j.done(root)]
    print(f"{len(todo)} of {len(jobs)} jobs to run, {workers} at a time", flush=True)
    with ThreadPoolExecutor(workers) as pool:
        for name, code, wall in pool.map(lambda j: _run_one(j, root), todo):
            print(f"{name}: exit {code} after {wall:.0f} s", flush=True)


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog="python -m train.agents.campaign", description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2, help="runs at a time (default: %(default)s)")
    parser.add_argument("--only", default="*", help="run only jobs whose name matches this glob (default: all)")
    parser.add_argument("--list", action="store_true", help="list the jobs and whether each is done")
    parser.add_argument(
        "--first",
        action="store_true",
        help="run only the first selected job not yet done (a job listed twice, to a longer length later, runs "
        "one length at a time; a loop of --first calls picks up jobs added to this file between runs)",
    )
    parser.add_argument("--root", default=str(ROOT), help="directory of the runs (default: %(default)s)")
    a = parser.parse_args(argv)
    if a.workers < 1:
        parser.error(f"--workers must be >= 1, got {a.workers}")
    root = Path(a.root)
    jobs = [j for j in JOBS if fnmatch.fnmatch(j.name, a.only)]
    if a.list:
        for j in jobs:
            print(f"{'done' if j.done(root) else 'todo'}  {j.name}: {' '.join(j.command(root)[1:])}")
        return
    if a.first:
        jobs = [j for j in jobs if not j.done(root)][:1]
    run(jobs, a.workers, root)


if __name__ == "__main__":
    main()
