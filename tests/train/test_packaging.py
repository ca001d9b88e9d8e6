"""A wheel ships what the CLIs need: the rl-zoo hyper-parameters, the zoo agents and the console scripts."""

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    if not (ROOT / "pyproject.toml").is_file():
        pytest.skip("needs a source checkout")
    pytest.importorskip("setuptools")
    source = tmp_path_factory.mktemp("source")  # a copy, so the build leaves no build/ in the checkout
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info")
    for item in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / item, source / item)
    for package in ("hv_envs", "baselines", "train"):
        shutil.copytree(ROOT / package, source / package, ignore=ignore)
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(out), str(source)],
        check=True,
        capture_output=True,
    )
    (path,) = out.glob("hv_ftc_bench-*.whl")
    return path


def _tracked(pattern: str) -> set[str]:
    return {str(p.relative_to(ROOT)) for p in ROOT.glob(pattern) if "__pycache__" not in p.parts}


def test_the_wheel_ships_the_hyperparameters_and_every_zoo_file(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    hyperparams = _tracked("train/hyperparams/*.yml")
    zoo = {p for p in _tracked("train/zoo/**/*") if (ROOT / p).is_file()}
    assert hyperparams and {"train/hyperparams/ppo.yml", "train/hyperparams/env_kwargs.yml"} <= hyperparams
    assert {"train/zoo/ppo_rigid_sensor/model.zip", "train/zoo/ppo_rigid_sensor/card.json"} <= zoo
    assert hyperparams <= names, sorted(hyperparams - names)
    assert zoo <= names, sorted(zoo - names)


def test_the_wheel_declares_the_console_scripts(wheel):
    archive = zipfile.ZipFile(wheel)
    (entry_points,) = [n for n in archive.namelist() if n.endswith(".dist-info/entry_points.txt")]
    text = archive.read(entry_points).decode()
    for script, target in [
        ("hv-train", "train.agents.sb3:main"),
        ("hv-leaderboard", "train.leaderboard.main:main"),
        ("hv-zoo", "train.leaderboard.zoo:main"),
        ("hv-reproduce", "train.papers.reproduce:main"),
    ]:
        assert f"{script} = {target}" in text
    metadata = archive.read(entry_points.replace("entry_points.txt", "METADATA")).decode()
    torch = [line.split(";")[0] for line in metadata.splitlines() if line.startswith("Requires-Dist: torch")]
    assert torch and all(">=" in spec and "==" not in spec and "<" not in spec for spec in torch)  # a lower bound
