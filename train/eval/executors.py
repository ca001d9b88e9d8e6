"""Where work units run: this process, local worker processes, or a Ray cluster.

A unit is plain data (picklable) and ``fn(unit)`` returns its result; :func:`run_units` yields
``(index, result)`` in completion order. The leaderboard's unit is one group of episodes (one
policy on one env configuration), flown batched by :func:`train.eval.runner.fly`.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import queue
import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from typing import Any

__all__ = ["EXECUTORS", "one_torch_thread", "run_units"]

EXECUTORS = ("local", "ray", "serial")

#: How often the executor looks at the Ctrl-C event while waiting for a result (s).
_POLL_S = 0.05
#: After Ctrl-C, how long to wait for a result already on its way from a worker (s).
_IN_TRANSIT_S = 0.2


def one_torch_thread() -> int | None:
    """Run torch on one thread; return the previous count (None without torch).

    An agent's forward pass per control period is a small MLP: a second torch thread only adds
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
    and then terminates the workers, so a worker must not die on its own mid-unit.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    one_torch_thread()


def _indexed(fn: Callable[[Any], Any], index: int, unit: Any) -> tuple[int, Any]:
    return index, fn(unit)


@contextlib.contextmanager
def _ctrl_c_deferred() -> Iterator[threading.Event]:
    """Turn the first Ctrl-C into an event the executor checks between results (a second one raises at once).

    A ``KeyboardInterrupt`` raised at an arbitrary bytecode could drop a result taken from the
    queue but not yet delivered, or cut a line being written to a store; the event is checked
    only between results. Outside the main thread (where Python delivers signals) nothing changes.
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


def _run_serial(fn: Callable[[Any], Any], units: Sequence[Any]) -> Iterator[tuple[int, Any]]:
    previous = one_torch_thread()
    try:
        with _ctrl_c_deferred() as interrupted:
            for index, unit in enumerate(units):
                yield index, fn(unit)
                if interrupted.is_set():
                    raise KeyboardInterrupt
    finally:
        if previous is not None:
            import torch

            torch.set_num_threads(previous)


def _run_local(fn: Callable[[Any], Any], units: Sequence[Any], workers: int) -> Iterator[tuple[int, Any]]:
    """Results in completion order; on Ctrl-C, the finished ones, then ``KeyboardInterrupt``.

    At most ``workers`` units are in flight, so no worker starts a unit after Ctrl-C; the pool is
    terminated on the way out (``Pool.__exit__``), so the running units are discarded at once.
    """
    finished: queue.SimpleQueue = queue.SimpleQueue()  # (index, result), or a unit's exception
    queued = iter(enumerate(units))
    with (
        _ctrl_c_deferred() as interrupted,
        multiprocessing.get_context().Pool(workers, initializer=_worker_init) as pool,
    ):

        def submit() -> int:
            item = next(queued, None)
            if item is None:
                return 0
            pool.apply_async(_indexed, (fn, *item), callback=finished.put, error_callback=finished.put)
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


def _in_transit(finished: queue.SimpleQueue, in_flight: int) -> Iterator[tuple[int, Any]]:
    """The results that arrive within :data:`_IN_TRANSIT_S` of each other, without waiting for running units."""
    for _ in range(in_flight):
        try:
            result = finished.get(timeout=_IN_TRANSIT_S)
        except queue.Empty:
            return
        if not isinstance(result, BaseException):
            yield result


def _run_ray(fn: Callable[[Any], Any], units: Sequence[Any]) -> Iterator[tuple[int, Any]]:
    try:
        import ray
    except ImportError as err:
        raise ValueError('executor="ray" needs Ray: pip install "hv-ftc-bench[ray]"') from err
    if not ray.is_initialized():
        ray.init(ignore_reinit_error=True, include_dashboard=False, log_to_driver=False)
    remote = ray.remote(_indexed)
    pending = [remote.remote(fn, index, unit) for index, unit in enumerate(units)]
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        yield ray.get(done[0])


def run_units(
    fn: Callable[[Any], Any], units: Sequence[Any], executor: str = "local", workers: int | None = None
) -> Iterator[tuple[int, Any]]:
    """Run ``fn`` on every unit; yield ``(index, result)`` as each finishes.

    Parameters
    ----------
    fn : callable
        A module-level function (picklable), ``fn(unit) -> result``.
    units : sequence
        Plain-data work units.
    executor : {"local", "ray", "serial"}
        Local worker processes, a Ray cluster, or this process.
    workers : int or None
        Local processes, >= 1 (default: the number of CPUs, at most the number of units).

    Raises
    ------
    KeyboardInterrupt
        On Ctrl-C (SIGINT), within about a second: every result finished by then has been
        yielded; the running and queued units are discarded (local executor).
    ValueError
        On an unknown executor or ``workers`` < 1.
    """
    if executor not in EXECUTORS:
        raise ValueError(f"executor={executor!r} is not allowed; allowed: {EXECUTORS}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ValueError(f"workers={workers!r} is not allowed; allowed: an integer >= 1, or None for the CPU count")
    if executor == "ray":
        return _run_ray(fn, units)
    n = min(workers or os.cpu_count() or 1, max(len(units), 1))
    if executor == "serial" or n <= 1:
        return _run_serial(fn, units)
    return _run_local(fn, units, n)
