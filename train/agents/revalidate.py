"""Apply the checkpoint rule again, on today's validation set, to a run that kept its checkpoints.

A scenario added to :data:`train.agents.validation.VALIDATION_SETS` changes which checkpoint the
rule picks, and a run trained before it scored itself on the old set. ``python -m
train.agents.revalidate RUN [RUN ...]`` flies the checkpoints of a ``python -m train.agents.sb3``
run that lie on its validation schedule (every ``eval_freq`` env steps, and the last one) on the
current set and applies the rule through :class:`~train.agents.validation.ValidationLog`, so
``validation.csv``, ``best/`` and its ``selection.json`` are what a training on the current set
writes. The run's earlier ``validation.csv`` and ``best/`` become ``validation_previous.csv`` and
``best_previous/``. A revalidated candidate is the periodic checkpoint at ``k * eval_freq`` steps;
the training's own validation flew the model one vector step later (100 000 against 100 008 steps
with 8 envs).
"""

from __future__ import annotations

import argparse
import csv
import json
import pickle
import shutil
from pathlib import Path
from typing import Any

import hv_envs
from train.agents.loading import read_agent_run
from train.agents.validation import VALIDATION_SETS, ValidationLog, validation_score

__all__ = ["on_current_set", "revalidate", "schedule"]


def _steps(path: Path) -> int:
    return int(path.stem.split("_")[-2])


def schedule(run: Path, eval_freq: int) -> list[Path]:
    """The run's checkpoint zips at multiples of ``eval_freq`` env steps and its last one, in step order.

    Raises
    ------
    ValueError
        If ``eval_freq`` is not positive or the run kept no checkpoint.
    """
    if eval_freq <= 0:
        raise ValueError(f"eval_freq={eval_freq} is not allowed; allowed: a positive number of env steps")
    kept = sorted(Path(run).glob("checkpoints/model_*_steps.zip"), key=_steps)
    if not kept:
        raise ValueError(f"run={str(run)!r} has no checkpoints/model_<steps>_steps.zip to revalidate")
    return [p for p in kept[:-1] if _steps(p) % eval_freq == 0] + [kept[-1]]


def on_current_set(run: Path, env_id: str) -> bool:
    """Whether the run's ``validation.csv`` scores exactly the current validation scenarios of ``env_id``."""
    path = Path(run) / "validation.csv"
    if not path.is_file():
        return False
    with path.open(newline="") as handle:
        header = next(csv.reader(handle), [])
    current = {f"score/{s}" for s in VALIDATION_SETS[hv_envs.ENV_IDS[env_id].target]}
    return {c for c in header if c.startswith("score/")} == current


def _load(checkpoint: Path, config: dict[str, Any]) -> tuple[Any, Any]:
    """A checkpoint's model and its observation normalization (a ``VecNormalize`` without a venv, or None)."""
    from train.agents.sb3 import _algorithm

    model = _algorithm(config["args"]["algo"], config["backend"]).load(str(checkpoint), device="cpu")
    statistics = checkpoint.with_name(f"model_vecnormalize_{_steps(checkpoint)}_steps.pkl")
    if not statistics.is_file():
        return model, None
    with statistics.open("rb") as handle:
        return model, pickle.load(handle)  # noqa: S301 - the run's own checkpoint, as SB3's VecNormalize.load


def _save_best(checkpoint: Path, model: Any, normalization: Any, config: dict[str, Any]) -> Any:
    """``save_best(directory)``: what the training's ``best/`` holds, from the checkpoint's files."""
    from train.agents.sb3 import write_obs_normalization
    from train.agents.sbx_export import is_sbx, save_as_sb3

    def save(directory: Path) -> None:
        directory.mkdir(parents=True, exist_ok=True)
        if is_sbx(model):
            save_as_sb3(model, directory / "model.zip")
            shutil.copyfile(checkpoint, directory / "sbx_model.zip")
        else:
            shutil.copyfile(checkpoint, directory / "model.zip")
        if normalization is not None:
            shutil.copyfile(
                checkpoint.with_name(f"model_vecnormalize_{_steps(checkpoint)}_steps.pkl"),
                directory / "vecnormalize.pkl",
            )
            write_obs_normalization(normalization, directory / "obs_normalization.json")
        (directory / "config.json").write_text(json.dumps(config, indent=2, sort_keys=True, default=str))

    return save


def revalidate(run: Path) -> dict[str, Any] | None:
    """Fly the run's scheduled checkpoints on the current validation set; the selected row, or None if already on it.

    Parameters
    ----------
    run : Path
        A ``python -m train.agents.sb3`` run directory (``config.json``, ``checkpoints/``).

    Raises
    ------
    ValueError
        If the run has no ``config.json``, validated nothing (``eval_freq`` 0), or already has a
        ``validation_previous.csv`` or ``best_previous/`` (a second revalidation would overwrite them).
    """
    from train.agents.sb3 import make_batched_act

    run = Path(run)
    if not (run / "config.json").is_file():
        raise ValueError(f"run={str(run)!r} has no config.json: not a python -m train.agents.sb3 run")
    config = json.loads((run / "config.json").read_text())
    env_id, env_kwargs = config["args"]["env"], config["env_kwargs"]
    if on_current_set(run, env_id):
        return None
    candidates = schedule(run, int(config["args"]["eval_freq"]))
    previous = [p for p in (run / "validation_previous.csv", run / "best_previous") if p.exists()]
    if previous:
        raise ValueError(f"run={str(run)!r} already has {previous[0].name}: it was revalidated once; move that away")
    law = read_agent_run(candidates[-1]).law
    for name, kept in (("validation.csv", "validation_previous.csv"), ("best", "best_previous")):
        if (run / name).exists():
            (run / name).rename(run / kept)
    log = ValidationLog(run)
    for checkpoint in candidates:
        model, normalization = _load(checkpoint, config)
        normalize = normalization.normalize_obs if normalization is not None else (lambda o: o)
        result = validation_score(env_id, env_kwargs, make_batched_act(model, env_id, env_kwargs, law, normalize))
        row = {"timesteps": _steps(checkpoint), **result}
        log.record(row, _save_best(checkpoint, model, normalization, config))
        print(f"{run.name}: {row['timesteps']} steps, validation {row['score']:.3f}", flush=True)
    return json.loads((run / "best" / "selection.json").read_text())


def main(argv: list[str] | None = None) -> None:
    """Command line: ``python -m train.agents.revalidate RUN [RUN ...]``."""
    parser = argparse.ArgumentParser(prog="python -m train.agents.revalidate", description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", type=Path, help="python -m train.agents.sb3 run directories")
    for run in parser.parse_args(argv).runs:
        selected = revalidate(run)
        if selected is None:
            print(f"{run}: already validated on the current set")
        else:
            print(f"{run}: selected {selected['timesteps']} steps, validation {selected['score']:.3f}")


if __name__ == "__main__":
    main()
