"""Evaluation, training and the leaderboard of hv-ftc-bench.

``train.eval`` flies policies over batched episodes and scores them; ``train.agents`` trains and
loads the RL agents; ``train.leaderboard`` is the main job (policy registry, suite, tables, the
zoo's cards); ``train.papers`` reproduces the two papers and calibrates the fault suite.
"""

from pathlib import Path

#: The package's data: rl-zoo hyper-parameters and the trained agents (shipped as package data).
HYPERPARAMS_DIR = Path(__file__).resolve().parent / "hyperparams"
ZOO_DIR = Path(__file__).resolve().parent / "zoo"
