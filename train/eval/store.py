"""The resumable record store: one JSON record per line, each sealed by a checksum of its content.

A run appends each finished record at once (one ``write`` per line, flushed), so an interrupted
run started again flies only what is missing. Reading is strict, because a store must never
publish a number no code produced: a line that is not JSON, not a record, lacks a field, fails
its checksum (edited by hand) or repeats a key with other content is a :class:`Problem`; its
record is not used (its episode flies again) and the line moves, as it was, to
``<store>.rejected.jsonl`` beside the store, so nothing is lost. A store that disappears while a
run writes to it is re-created with everything that run flew. One run at a time holds a store:
a second run on the same store waits for the first to finish and then reuses its records.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

__all__ = ["CHECKSUM", "Problem", "RecordStore", "seal"]

#: The field that carries a record's checksum.
CHECKSUM = "checksum"


def _canonical(record: dict[str, Any]) -> str:
    return json.dumps({k: v for k, v in record.items() if k != CHECKSUM}, sort_keys=True, default=str)


def seal(record: dict[str, Any]) -> dict[str, Any]:
    """``record`` with its checksum: the SHA-256 of its canonical JSON without the checksum field."""
    return {**record, CHECKSUM: hashlib.sha256(_canonical(record).encode()).hexdigest()[:32]}


def _sealed(record: dict[str, Any]) -> bool:
    return record.get(CHECKSUM) == seal(record)[CHECKSUM]


@dataclass(frozen=True)
class Problem:
    """A line of a store that is not used: where it is and why."""

    path: Path
    line: int
    reason: str

    def __str__(self) -> str:
        return f"{self.path}:{self.line}: {self.reason}"


class RecordStore:
    """A JSONL store of sealed records at ``path`` (see the module docstring).

    Parameters
    ----------
    path : Path
        The store; its directory holds the lock and the rejected lines too.
    required : tuple of str
        Fields every record must have (besides ``key`` and the checksum).
    """

    def __init__(self, path: Path, required: tuple[str, ...] = ()) -> None:
        self.path = Path(path)
        self.required = ("key", *required)
        self.rejected_path = self.path.with_name(self.path.stem + ".rejected.jsonl")
        self._handle: IO[str] | None = None
        self._written: list[dict[str, Any]] = []

    # ------------------------------------------------------------------------ reading

    def load(self) -> tuple[dict[str, dict[str, Any]], list[Problem]]:
        """The valid records by key, and the problems of every other line (nothing is changed on disk)."""
        records: dict[str, dict[str, Any]] = {}
        lines: dict[str, int] = {}
        problems: list[Problem] = []
        conflicted: set[str] = set()
        for number, raw in self._lines():
            record, reason = self._parse(raw)
            if record is None:
                problems.append(Problem(self.path, number, reason))
                continue
            key = record["key"]
            if key in records and _canonical(records[key]) != _canonical(record):
                problems.append(Problem(self.path, number, f"key {key} repeats line {lines[key]} with other content"))
                conflicted.add(key)
            records.setdefault(key, record)
            lines.setdefault(key, number)
        for key in conflicted:
            problems.append(Problem(self.path, lines[key], f"key {key} is repeated with other content"))
            del records[key]
        return records, sorted(problems, key=lambda p: p.line)

    def _lines(self) -> Iterator[tuple[int, bytes]]:
        if not self.path.is_file():
            return
        for number, raw in enumerate(self.path.read_bytes().split(b"\n"), 1):
            if raw.strip():
                yield number, raw

    def _parse(self, raw: bytes) -> tuple[dict[str, Any] | None, str]:
        try:
            record = json.loads(raw.decode("utf-8"))
        except UnicodeDecodeError:
            return None, "not UTF-8 text"
        except json.JSONDecodeError:
            return None, "not JSON (a line cut by a crash, or text that is no record)"
        if not isinstance(record, dict):
            return None, f"not a record (a JSON {type(record).__name__})"
        missing = [f for f in (*self.required, CHECKSUM) if f not in record]
        if missing:
            return None, f"a record without the fields {missing}"
        if not _sealed(record):
            return None, "its checksum does not match its content (edited by hand?)"
        return record, ""

    # ------------------------------------------------------------------------ repair

    def set_aside(self, problems: list[Problem], keep: dict[str, dict[str, Any]]) -> None:
        """Move the problem lines to :attr:`rejected_path` and rewrite the store with ``keep`` only (atomically)."""
        bad = {p.line for p in problems}
        with self.rejected_path.open("ab") as rejected:
            for number, raw in self._lines():
                if number in bad:
                    rejected.write(raw + b"\n")
        self.rewrite(keep.values())

    def rewrite(self, records: Any) -> None:
        """Replace the store by ``records`` (already sealed), atomically."""
        tmp = self.path.with_name(self.path.name + ".tmp")
        with tmp.open("w") as handle:
            for record in records:
                handle.write(json.dumps(record, sort_keys=True, default=str) + "\n")
        tmp.replace(self.path)

    # ------------------------------------------------------------------------ writing

    def append(self, record: dict[str, Any]) -> dict[str, Any]:
        """Seal and append ``record`` (one flushed line), re-creating a vanished store; return the sealed record."""
        sealed = seal(record)
        self._written.append(sealed)
        if self._handle is None or self._vanished():
            self._reopen()
        self._handle.write(json.dumps(sealed, sort_keys=True, default=str) + "\n")
        self._handle.flush()
        return sealed

    def _vanished(self) -> bool:
        try:
            on_disk = os.stat(self.path)
        except FileNotFoundError:
            return True
        return os.fstat(self._handle.fileno()).st_ino != on_disk.st_ino

    def _reopen(self) -> None:
        recreate = self._handle is not None  # the store we were writing to is gone
        if recreate:
            self._handle.close()
            print(f"warning: the store {self.path} vanished during the run; re-created with the "
                  f"{len(self._written) - 1} records this run had flown")  # fmt: skip
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._repair_torn_tail()
        self._handle = self.path.open("a")
        if recreate:
            for sealed in self._written[:-1]:
                self._handle.write(json.dumps(sealed, sort_keys=True, default=str) + "\n")

    def _repair_torn_tail(self) -> None:
        """Drop a last line cut by a crash mid-write, so the next line is not written onto it."""
        if not self.path.is_file():
            return
        data = self.path.read_bytes()
        if data and not data.endswith(b"\n"):
            with self.path.open("r+b") as handle:
                handle.truncate(data.rfind(b"\n") + 1)

    def close(self) -> None:
        """Close the file this run appends to."""
        if self._handle is not None:
            self._handle.close()
            self._handle = None

    @contextlib.contextmanager
    def locked(self) -> Iterator[None]:
        """Hold the store for one run: a second run waits here until the first has finished.

        The lock is ``flock`` on ``<store>.lock`` (released by the OS if a run dies); without
        ``fcntl`` (Windows) runs are not serialized.
        """
        try:
            import fcntl
        except ImportError:  # pragma: no cover - Windows
            yield
            return
        lock_path = self.path.with_name(self.path.name + ".lock")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            lock = lock_path.open("a+")
        except OSError:  # a read-only state directory: nothing can be written, so no run can fly into it
            yield
            return
        with lock:
            try:
                fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                lock.seek(0)
                holder = lock.read().strip() or "another process"
                print(f"{self.path} is in use by {holder}: waiting for that run to finish")
                fcntl.flock(lock, fcntl.LOCK_EX)
            lock.seek(0)
            lock.truncate()
            lock.write(f"pid {os.getpid()}")
            lock.flush()
            try:
                yield
            finally:
                self.close()
                fcntl.flock(lock, fcntl.LOCK_UN)
