"""One evaluator for every policy: classical controllers and SB3 agents alike.

A *job* is plain data — policy name, env id, scenario, seed, env kwargs — so that a suite is a
list of jobs that any executor can run: local processes (default) or a Ray cluster
(``executor="ray"``, the optional ``ray`` extra). Each job returns one per-episode record
(metrics on the TRUE tracking error plus provenance); records are keyed, so a run can be
interrupted and resumed.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import multiprocessing
import os
import queue
import signal
import subprocess
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import asdict, dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import hv_envs
from hv_envs.faults import get_scenario
from hv_envs.metrics import EpisodeLog, episode_metrics
from hv_envs.models.atmosphere import dynamic_pressure
from hv_envs.models.crm import RigidState

__all__ = ["Job", "evaluate", "git_revision", "run_episode", "run_job"]

EXECUTORS = ("local", "ray", "serial")


@cache
def _policy_content(policy: str) -> str:
    from train.leaderboard.registry import policy_content_hash

    return policy_content_hash(policy)


@dataclass(frozen=True)
class Job:
    """One episode to run: which policy, where, under which scenario, with which seed."""

    policy: str
    env_id: str
    scenario: str
    seed: int
    env_kwargs: dict[str, Any] = field(default_factory=dict)

    @property
    def identity(self) -> dict[str, Any]:
        """What the episode depends on: the policy's CONTENT, the env configuration, the seed, the package version.

        The policy enters by :func:`train.leaderboard.registry.policy_content_hash` (weights file, or factory
        source, design parameters and the project code it imports), never by its name alone; the
        scenario by its full definition, so a redefined scenario of the same name is a new episode.
        """
        return {
            "policy_content": _policy_content(self.policy),
            "env_id": self.env_id,
            "env_kwargs": self.env_kwargs,
            "scenario": get_scenario(self.scenario).to_dict(),
            "seed": self.seed,
            "package_version": hv_envs.__version__,
        }

    @property
    def key(self) -> str:
        """Identity of the job in a results file: a digest of :attr:`identity` (the same content, the same key)."""
        text = json.dumps(self.identity, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:24]


def _git(*args: str) -> str:
    return subprocess.run(
        ["git", *args], capture_output=True, text=True, check=True, cwd=Path(__file__).resolve().parent
    ).stdout.strip()


@cache
def git_revision() -> str:
    """The git revision of the working tree (``"unknown"`` outside a repository)."""
    try:
        dirty = _git("status", "--porcelain", "--untracked-files=no")
        return _git("rev-parse", "--short=12", "HEAD") + ("-dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def run_episode(
    env: gym.Env, policy: Any, seed: int, options: dict[str, Any] | None = None, trace_every: int = 0
) -> tuple[EpisodeLog, dict[str, Any]]:
    """Fly one episode; return its log and (if ``trace_every``) a downsampled trace.

    The policy sees only observations; the log takes the ground truth from ``info``.
    """
    base = env.unwrapped
    obs, info = env.reset(seed=seed, options=options)
    trim = base.trim_point.x
    params = base.vehicle.params
    outputs = list(base.vehicle.output_states)
    rows: dict[str, list[Any]] = {k: [] for k in ("t", "y", "y_meas", "ref", "cmd", "a", "alpha", "qbar", "u")}
    # info["measurement"] holds h, V ("outputs") or every state ("full"), in state order
    measured_outputs = list(range(len(outputs))) if base.observation_mode == "outputs" else outputs
    start = True
    while True:
        action, _ = policy.predict(obs, episode_start=np.array([start]), deterministic=True)
        start = False
        action = np.clip(np.asarray(action, dtype=np.float32).reshape(-1), -1.0, 1.0)
        obs, _, terminated, truncated, info = env.step(action)
        x = info["state"]
        rows["t"].append(info["time_s"])
        rows["y"].append(x[outputs] - trim[outputs])
        rows["y_meas"].append(info["measurement"][measured_outputs] - trim[outputs])
        rows["ref"].append(info["reference"])
        rows["cmd"].append(info["command"])
        rows["a"].append(action)
        rows["alpha"].append(x[RigidState.ALPHA] - trim[RigidState.ALPHA])
        rows["qbar"].append(
            float(dynamic_pressure(x[RigidState.H], x[RigidState.V], params)) if np.all(np.isfinite(x)) else np.nan
        )
        rows["u"].append(info["u_applied"])
        if terminated or truncated:
            break
    log = EpisodeLog(
        t=np.asarray(rows["t"]),
        y=np.nan_to_num(np.asarray(rows["y"]), nan=1e9, posinf=1e9, neginf=-1e9),
        y_ref=np.asarray(rows["ref"]),
        command=np.asarray(rows["cmd"]),
        action=np.asarray(rows["a"]),
        alpha_dev=np.nan_to_num(np.asarray(rows["alpha"]), nan=1.0),
        q_bar=np.nan_to_num(np.asarray(rows["qbar"]), nan=0.0),
        dt=base.control_dt,
        terminated=bool(terminated),
        termination=info["termination"],
        # the runtime onset (drawn per episode where the spec has onset_range_s), one per expanded fault
        fault_onsets=[f["onset_s"] for f in info["faults"]],
    )
    trace: dict[str, Any] = {}
    if trace_every:
        sl = slice(None, None, trace_every)
        trace = {
            "t": log.t[sl].tolist(),
            "y": log.y[sl].tolist(),
            "y_measured": np.nan_to_num(np.asarray(rows["y_meas"]), nan=1e9, posinf=1e9, neginf=-1e9)[sl].tolist(),
            "y_ref": log.y_ref[sl].tolist(),
            "u": np.asarray(rows["u"])[sl].tolist(),
            "fault_onsets": log.fault_onsets,
        }
    return log, trace


#: Policies built in this process, per (policy, env id, env kwargs): designs are solved once per worker.
_POLICY_CACHE: dict[str, Any] = {}


def _policy_for(job: Job, env: gym.Env) -> Any:
    from train.leaderboard.registry import build_policy

    key = json.dumps([job.policy, job.env_id, job.env_kwargs], sort_keys=True)
    if key not in _POLICY_CACHE:
        _POLICY_CACHE[key] = build_policy(job.policy, env)
    return _POLICY_CACHE[key]


def run_job(job: Job | dict[str, Any], trace_every: int = 0) -> dict[str, Any]:
    """Run one job and return its per-episode record (plain data)."""
    job = job if isinstance(job, Job) else Job(**job)
    started = time.perf_counter()
    env = gym.make(job.env_id, scenario=job.scenario, **job.env_kwargs)
    policy = _policy_for(job, env)
    log, trace = run_episode(env, policy, job.seed, trace_every=trace_every)
    scenario = get_scenario(job.scenario)
    record = {
        "key": job.key,
        "policy": job.policy,
        "env_id": job.env_id,
        "vehicle": env.unwrapped.vehicle.name,
        "scenario": job.scenario,
        "family": scenario.family,
        "severity": scenario.severity,
        "seed": job.seed,
        "env_kwargs": job.env_kwargs,
        "integral": env.unwrapped.integral_mode,
        "steps": len(log.t),
        "termination": log.termination,
        **episode_metrics(log),
        "package_version": hv_envs.__version__,
        "git_revision": git_revision(),
        "wall_s": time.perf_counter() - started,
    }
    if trace:
        record["trace"] = trace
    env.close()
    return record


def _one_torch_thread() -> int | None:
    """Run torch on one thread; return the previous count (None without torch).

    An agent's forward pass per env step is a small MLP: a second torch thread only adds
    synchronisation, and on a busy 2-core machine it made an SAC episode 7x slower (measured).
    """
    try:
        import torch
    except ImportError:  # pragma: no cover - torch comes with the train extra
        return None
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    return previous


def _worker_init() -> None:
    """Pool worker set-up: one torch thread, and Ctrl-C left to the parent.

    A terminal's Ctrl-C reaches the whole process group; the parent alone decides what to keep
    and then terminates the workers, so a worker must not die on its own mid-episode.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _one_torch_thread()


def _run_local(jobs: list[Job], workers: int, trace_every: int) -> Iterator[dict[str, Any]]:
    """Records in completion order; on Ctrl-C, the finished ones, then ``KeyboardInterrupt``.

    At most ``workers`` jobs are in flight, so no worker starts an episode after Ctrl-C; the
    pool is terminated on the way out (``Pool.__exit__``), so the running episodes are
    discarded at once instead of being flown and thrown away.
    """
    if workers <= 1:
        previous = _one_torch_thread()
        try:
            for job in jobs:
                yield run_job(job, trace_every)
        finally:
            if previous is not None:
                import torch

                torch.set_num_threads(previous)
        return
    finished: queue.SimpleQueue = queue.SimpleQueue()  # records, or a job's exception
    queued = iter(jobs)
    with (
        _ctrl_c_deferred() as interrupted,
        multiprocessing.get_context().Pool(workers, initializer=_worker_init) as pool,
    ):

        def submit() -> int:
            job = next(queued, None)
            if job is None:
                return 0
            pool.apply_async(run_job, (asdict(job), trace_every), callback=finished.put, error_callback=finished.put)
            return 1

        in_flight = sum(submit() for _ in range(workers))
        while in_flight and not interrupted.is_set():
            try:
                result = finished.get(timeout=_POLL_S)
            except queue.Empty:
                continue
            in_flight -= 1
            if isinstance(result, BaseException):
                raise result
            if not interrupted.is_set():
                in_flight += submit()
            yield result
        if interrupted.is_set():
            yield from _in_transit(finished, in_flight)
            raise KeyboardInterrupt


@contextlib.contextmanager
def _ctrl_c_deferred() -> Iterator[threading.Event]:
    """Turn the first Ctrl-C into an event the executor checks between records (a second one raises at once).

    A ``KeyboardInterrupt`` raised at an arbitrary bytecode could drop a record taken from the
    queue but not yet delivered, or cut a line being written to a store; the event is checked
    only between records. Outside the main thread (where Python delivers signals) nothing changes.
    """
    interrupted = threading.Event()

    def on_sigint(signum: int, frame: Any) -> None:
        if interrupted.is_set():
            raise KeyboardInterrupt
        interrupted.set()

    try:
        previous = signal.signal(signal.SIGINT, on_sigint)
    except ValueError:  # not the main thread
        yield interrupted
        return
    try:
        yield interrupted
    finally:
        signal.signal(signal.SIGINT, previous)


#: How often the executor looks at the Ctrl-C event while waiting for a record (s).
_POLL_S = 0.05
#: After Ctrl-C, how long to wait for a result already on its way from a worker (s).
_IN_TRANSIT_S = 0.2


def _in_transit(finished: queue.SimpleQueue, in_flight: int) -> Iterator[dict[str, Any]]:
    """The records that arrive within :data:`_IN_TRANSIT_S` of each other, without waiting for running episodes."""
    for _ in range(in_flight):
        try:
            result = finished.get(timeout=_IN_TRANSIT_S)
        except queue.Empty:
            return
        if not isinstance(result, BaseException):
            yield result


def _run_ray(jobs: list[Job], trace_every: int) -> Iterator[dict[str, Any]]:
    try:
        import ray
    except ImportError as err:
        raise ValueError('executor="ray" needs Ray: pip install "hv-ftc-bench[ray]"') from err
    if not ray.is_initialized():
        ray.init(ignore_reinit_error=True, include_dashboard=False, log_to_driver=False)
    remote = ray.remote(run_job)
    pending = [remote.remote(asdict(job), trace_every) for job in jobs]
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        yield ray.get(done[0])


def evaluate(
    jobs: Iterable[Job],
    executor: str = "local",
    workers: int | None = None,
    trace_every: int = 0,
    on_record: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run ``jobs`` and return their records, sorted by key (so runs compare equal).

    Parameters
    ----------
    jobs : iterable of Job
    executor : {"local", "ray", "serial"}
        Local processes, a Ray cluster, or this process.
    workers : int or None
        Local processes, >= 1 (default: the number of CPUs).
    trace_every : int
        Keep every n-th step of each episode in ``record["trace"]`` (0: no trace).
    on_record : callable or None
        Called with each record as it completes (incremental writing, progress bars).

    Raises
    ------
    KeyboardInterrupt
        On Ctrl-C (SIGINT), within about a second: every episode finished by then has been
        passed to ``on_record``; the running and queued ones are discarded (local executor).
    ValueError
        On an unknown executor or ``workers`` < 1.
    """
    if executor not in EXECUTORS:
        raise ValueError(f"executor={executor!r} is not allowed; allowed: {EXECUTORS}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ValueError(f"workers={workers!r} is not allowed; allowed: an integer >= 1, or None for the CPU count")
    jobs = list(jobs)
    if executor == "ray":
        stream = _run_ray(jobs, trace_every)
    else:
        n = 1 if executor == "serial" else (workers or os.cpu_count() or 1)
        stream = _run_local(jobs, n, trace_every)
    records = []
    for record in stream:
        records.append(record)
        if on_record is not None:
            on_record(record)
    return sorted(records, key=lambda r: r["key"])
