r"""The robust member of ``lqg_ftc``: an LQG servo whose sampled loop decays over a whole box of h, V sensor gains.

:func:`robust_lqg_design` re-tunes the LQG servo's filter gain, state gain and integral gain
(:mod:`baselines.lqg`) from the ``F_d = ROBUST_START I`` design so that the sampled loop
(:func:`baselines.lqg.sampled_lqg_loop`) decays at least at :data:`ROBUST_DECAY_RATE` at every
``(f_h, f_V)`` of :data:`ROBUST_GRID` squared, with the least relative change of the
parameters ``theta``:

.. math::

    \min_\theta \sum_{v, i} \max(0, \sigma_{v,i} + \rho)^2 + \mu \lVert (\theta - \theta_0) / |\theta_0| \rVert^2,
    \qquad \sigma_{v,i} = \ln|\lambda_i(M_v(\theta))| / dt,

by BFGS. Each parameter enters the loop ``M_v`` affinely (the filter and state gains meet only in
products of different entries), so a unit step of it gives its derivative matrix exactly, and
``d ln|lambda| = Re(w^H dM v / (lambda w^H v))``. Its integral reads ``y / ROBUST_START``. A
faster decay is not a better flight: at 0.05 and 0.1 1/s the robust member departs sooner under
seed 000's ``omega(t)`` (``benchmarks/lqg_ftc_validation.py --sweep decay`` has the rates it
was chosen among). Kept in its own module so that the policy's code can change without a new
search: the shipped design is keyed by this module's source (:mod:`baselines.design_store`).
"""

from __future__ import annotations

import dataclasses
from itertools import product
from pathlib import Path
from typing import Any

import numpy as np
from scipy import linalg, optimize

from baselines.design_store import DesignStore, design_key
from baselines.lqg import LQGServoDesign, design_lqg_servo, sampled_lqg_loop

__all__ = [
    "ROBUST_DECAY_RATE",
    "ROBUST_GRID",
    "ROBUST_START",
    "cached_robust_lqg_design",
    "robust_lqg_design",
    "ship_used",
]

#: Sensor gains per output (h, V) whose every pair the robust member's loop is kept decaying at.
ROBUST_GRID = (0.4, 0.5, 0.62, 0.78, 0.9, 1.05)
#: Decay rate the robust member's sampled loop keeps at every grid pair, 1/s.
ROBUST_DECAY_RATE = 0.03
#: Sensor gain of the LQG design the robust member starts from (and its integral's reading of y).
ROBUST_START = 0.65
#: Weight of the relative change of the parameters in :func:`robust_lqg_design`.
PROXIMITY_WEIGHT = 1e-4


def _parameters(design: LQGServoDesign) -> np.ndarray:
    return np.concatenate([design.gain.ravel(), design.kx.ravel(), design.ki.ravel()])


def _with_parameters(design: LQGServoDesign, theta: np.ndarray) -> LQGServoDesign:
    sizes = np.cumsum([design.gain.size, design.kx.size])
    gain, kx, ki = np.split(theta, sizes)
    return dataclasses.replace(
        design, gain=gain.reshape(design.gain.shape), kx=kx.reshape(design.kx.shape), ki=ki.reshape(design.ki.shape)
    )


def robust_lqg_design(
    env: Any, decay_rate: float = ROBUST_DECAY_RATE, grid: tuple[float, ...] = ROBUST_GRID
) -> LQGServoDesign:
    """The robust member for ``env``'s vehicle (module docstring, part 1): a minute or two of BFGS.

    Parameters
    ----------
    env : gymnasium.Env
        Outputs observation with the reference rate.
    decay_rate : float, 1/s
        Decay rate kept at every grid pair, > 0.
    grid : tuple of float
        Sensor gains per output, each in (0, 2].

    Returns
    -------
    LQGServoDesign
        With ``f_design = (ROBUST_START, ROBUST_START)`` (what its integral divides y by).

    Raises
    ------
    ValueError
        For a rate or grid outside its range.
    RuntimeError
        If the search ends with a grid pair decaying slower than ``decay_rate / 2``.
    """
    if not (np.isfinite(decay_rate) and decay_rate > 0):
        raise ValueError(f"decay_rate={decay_rate!r} is not allowed; allowed: a finite rate > 0 (1/s)")
    if not grid or not all(0 < g <= 2.0 for g in grid):
        raise ValueError(f"grid={grid!r} is not allowed; allowed: sensor gains in (0, 2]")
    start = design_lqg_servo(env, f_design=(ROBUST_START, ROBUST_START))
    theta0 = _parameters(start)
    scale = np.abs(theta0) + 1e-3 * np.abs(theta0).max()
    pairs = [np.array(pair) for pair in product(grid, repeat=2)]

    unit = np.eye(theta0.size)

    def cost(theta: np.ndarray) -> tuple[float, np.ndarray]:
        design = _with_parameters(start, theta)
        loops = [sampled_lqg_loop(design, f) for f in pairs]
        steps = []
        for k in range(theta.size):
            moved = _with_parameters(start, theta + unit[k])
            steps.append([sampled_lqg_loop(moved, f) - m for f, m in zip(pairs, loops, strict=True)])
        excess, grad = [], []
        for v, m in enumerate(loops):
            lam, left, right = linalg.eig(m, left=True, right=True)
            denominator = np.einsum("ij,ij->j", left.conj(), right) * lam
            rate = np.log(np.abs(lam)) / start.dt
            dm = np.array([step[v] for step in steps])  # (K, k, k)
            d_rate = np.real(np.einsum("ij,qik,kj->qj", left.conj(), dm, right) / denominator) / start.dt
            excess.append(np.maximum(rate + decay_rate, 0.0))
            grad.append(d_rate)
        e, g = np.concatenate(excess), np.hstack(grad)
        rel = (theta - theta0) / scale
        return float(e @ e + PROXIMITY_WEIGHT * rel @ rel), g @ (2 * e) + 2 * PROXIMITY_WEIGHT * rel / scale

    theta = optimize.minimize(cost, theta0, jac=True, method="BFGS", options={"maxiter": 400}).x
    design = _with_parameters(start, theta)
    slowest = max(np.log(np.max(np.abs(np.linalg.eigvals(sampled_lqg_loop(design, f))))) / design.dt for f in pairs)
    if slowest > -decay_rate / 2:
        raise RuntimeError(f"the robust LQG search kept a grid pair at {slowest:+.4f} 1/s (wanted <= {-decay_rate})")
    return design


#: The robust members: shipped in ``baselines/servo_designs/``, cached, or searched (:mod:`baselines.design_store`).
_STORE = DesignStore("lqg_robust", ("gain", "kx", "ki"))


def cached_robust_lqg_design(env: Any) -> LQGServoDesign:
    """:func:`robust_lqg_design` for ``env``'s vehicle: shipped, cached on disk, or searched.

    Keyed by the code (``linear``, ``lqr``, ``lqg``, this module), the model and the control
    period; the file the leaderboard flies ships as ``<vehicle>_robust_lqg.npz``.
    """
    from baselines import linear, lqg, lqr

    start = design_lqg_servo(env, f_design=(ROBUST_START, ROBUST_START))
    sources = (Path(linear.__file__), Path(lqr.__file__), Path(lqg.__file__), Path(__file__))
    key = design_key(sources, start.plant, start.dt)

    def search() -> dict[str, np.ndarray]:
        design = robust_lqg_design(env)
        return {"gain": design.gain, "kx": design.kx, "ki": design.ki}

    arrays = _STORE.get(f"{env.unwrapped.vehicle.name}_robust_lqg.npz", key, search)
    return dataclasses.replace(start, **arrays)


def ship_used() -> list[Path]:
    """Write the robust members this process has used into the package; return the paths."""
    return _STORE.ship_used()
