"""Matplotlib strip chart for ``render_mode="rgb_array"`` (matplotlib is the ``plot`` extra)."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.error import DependencyNotInstalled

__all__ = ["strip_chart"]


def strip_chart(env: Any) -> np.ndarray:
    """Draw h and V against the reference, the applied inputs and the fault onsets.

    Parameters
    ----------
    env : HypersonicEnv
        An env created with ``render_mode="rgb_array"``.

    Returns
    -------
    ndarray, shape (H, W, 3), uint8
    """
    try:
        import matplotlib

        matplotlib.use("Agg", force=False)
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as err:  # pragma: no cover - depends on the installation
        raise DependencyNotInstalled('matplotlib is needed to render: pip install "hv-ftc-bench[plot]"') from err

    hist = env._history
    t = np.asarray(hist["t"])
    x = np.asarray(hist["x"]) - env.trim_point.x
    ref = np.asarray(hist["ref"])
    u = np.asarray(hist["u"])
    fig = Figure(figsize=(6.4, 4.8), dpi=80)
    canvas = FigureCanvasAgg(fig)
    axes = fig.subplots(4, 1, sharex=True)
    labels = [("dh (ft)", 0), ("dV (ft/s)", 1)]
    for ax, (label, j) in zip(axes[:2], labels, strict=True):
        ax.plot(t, x[:, env.vehicle.output_states[j]], label="true")
        ax.plot(t, ref[:, j], "--", label="reference")
        ax.set_ylabel(label)
    axes[0].legend(loc="best", fontsize=7)
    axes[2].plot(t, u[:, 0])
    axes[2].set_ylabel("Phi")
    axes[3].plot(t, np.rad2deg(u[:, 1]))
    axes[3].set_ylabel("delta_e (deg)")
    axes[3].set_xlabel("t (s)")
    for spec in env.scenario.faults:
        for ax in axes:
            ax.axvline(spec.onset_s, color="r", lw=0.8, alpha=0.6)
    fig.tight_layout()
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()
