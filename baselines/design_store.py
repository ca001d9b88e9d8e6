"""Array designs that take minutes to compute: shipped with the package, cached on disk, or computed, keyed.

A design (named arrays) is looked up by a key of what made it: the package version, the source
files of the code that computes it, the model (the scaled linearization, in float32: its last
bits differ between CPUs, the model does not) and the control period. The shipped file is used
while its key matches; otherwise ``<prefix>_<key>.npz`` in ``$HV_FTC_CACHE_DIR`` or
``~/.cache/hv-ftc-bench``; otherwise the design is computed and cached there. Every file holds
arrays only and loads without pickle. ``python -m train.leaderboard.designs`` builds every
built-in policy and writes the designs they used into the package (:meth:`DesignStore.ship_used`).
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

from baselines.linear import ScaledPlant

__all__ = ["SHIPPED_DIR", "DesignStore", "design_key"]

#: Where the designs the leaderboard flies ship (package data).
SHIPPED_DIR = Path(__file__).resolve().parent / "servo_designs"

Arrays = dict[str, np.ndarray]


def design_key(sources: Iterable[Path], plant: ScaledPlant, dt: float) -> str:
    """Hex key of a design: package version, the source of the code that computes it, the model, ``dt``."""
    import hv_envs

    digest = hashlib.sha256(hv_envs.__version__.encode())
    for path in sources:
        digest.update(Path(path).read_bytes())
    for array in (plant.A, plant.B, plant.C, plant.Tx, plant.Tu):
        digest.update(np.ascontiguousarray(array, dtype=np.float32).tobytes())
    digest.update(repr(float(dt)).encode())
    return digest.hexdigest()[:20]


class DesignStore:
    """One kind of design (``prefix``), with the names of its arrays.

    Parameters
    ----------
    prefix : str
        Names the cache files (``<prefix>_<key>.npz``).
    fields : tuple of str
        The arrays a design holds.
    shipped_dir : Path
        Where its shipped files live.
    """

    def __init__(self, prefix: str, fields: tuple[str, ...], shipped_dir: Path = SHIPPED_DIR) -> None:
        self.prefix = prefix
        self.fields = fields
        self.shipped_dir = shipped_dir
        self._used: dict[str, tuple[str, Arrays]] = {}

    def get(self, name: str, key: str, compute: Callable[[], Arrays]) -> Arrays:
        """The design shipped as ``name`` or cached under ``key``; else ``compute()``, cached."""
        cache = Path(os.environ.get("HV_FTC_CACHE_DIR", Path.home() / ".cache" / "hv-ftc-bench"))
        cache_path = cache / f"{self.prefix}_{key}.npz"
        arrays = self._read(self.shipped_dir / name, key) or self._read(cache_path, key)
        if arrays is None:
            arrays = compute()
            self._write(cache_path, key, arrays)
        self._used[name] = (key, arrays)
        return arrays

    def ship_used(self) -> list[Path]:
        """Write the designs this process has used into :attr:`shipped_dir`; return the paths."""
        paths = []
        for name, (key, arrays) in sorted(self._used.items()):
            path = self.shipped_dir / name
            if self._read(path, key) is None:  # an unchanged design keeps its file (a zip carries a date)
                self._write(path, key, arrays)
            paths.append(path)
        return paths

    def _read(self, path: Path, key: str) -> Arrays | None:
        """The arrays in ``path`` if it holds the design of ``key``; None if it is missing, foreign, torn or stale."""
        if not path.is_file():
            return None
        try:
            with np.load(path, allow_pickle=False) as data:
                if str(data["key"]) != key:
                    return None
                return {field: np.array(data[field]) for field in self.fields}
        except (OSError, ValueError, KeyError):
            return None

    def _write(self, path: Path, key: str, arrays: Arrays) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp")
        with tmp.open("wb") as handle:
            np.savez(handle, key=np.array(key), **{field: arrays[field] for field in self.fields})
        tmp.replace(path)
