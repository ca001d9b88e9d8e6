"""Matplotlib strip chart for ``render_mode="rgb_array"`` (matplotlib is the ``plot`` extra).

The figure is laid out and drawn once per episode; each frame only moves the data of a few
line artists and redraws them over the cached background (blitting), so a frame costs a few
milliseconds instead of a whole figure. The x-axis spans the episode from the start, so it
never moves; a y-axis grows (one full redraw) when a signal leaves it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.error import DependencyNotInstalled

__all__ = ["FAULT_ONSET_COLOR", "MEASURED_STYLE", "StripChart"]

#: Colour of fault-onset markers in every plot of the project: not one of matplotlib's default cycle (tab10),
#: so no policy's or signal's line ever has it.
FAULT_ONSET_COLOR = "#e6007e"
#: How a measured (possibly faulty) signal is drawn beside the true one.
MEASURED_STYLE = {"color": "0.45", "lw": 0.9, "ls": "-", "alpha": 0.9}
_TRUE_COLOR, _REFERENCE_COLOR = "tab:blue", "k"
_MAX_POINTS = 800


def _matplotlib() -> tuple[Any, Any]:
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as err:  # pragma: no cover - depends on the installation
        raise DependencyNotInstalled('matplotlib is needed to render: pip install "hv-ftc-bench[plot]"') from err
    return Figure, FigureCanvasAgg


class StripChart:
    """h and V (true, measured, reference), the applied inputs and the fault onsets of one episode.

    Parameters
    ----------
    vehicle : Vehicle
        The env's vehicle (``output_states`` names the rows of h and V in the state).
    trim_point : TrimPoint
        Deviations are drawn from ``trim_point.x`` (state) and ``trim_point.u`` (input).
    scenario : Scenario
        The episode's scenario: its ``duration_s`` fixes the x-axis.
    onsets : sequence of float or None, s
        Fault onsets to mark (the episode's drawn ones); ``None``: the scenario's ``onset_s``.
    size_px : tuple of int
        Frame width and height in pixels.

    The figure is built on the first :meth:`frame`, so an env made with ``render_mode="rgb_array"``
    (as SB3's ``make_vec_env`` does) pays for matplotlib only when it is asked for a picture.

    Examples
    --------
    >>> import gymnasium as gym, hv_envs
    >>> env = gym.make("HypersonicSensorFault-v0", render_mode="rgb_array")
    >>> _ = env.reset(seed=0)
    >>> env.render().shape
    (384, 512, 3)
    """

    def __init__(
        self,
        vehicle: Any,
        trim_point: Any,
        scenario: Any,
        onsets: Any = None,
        size_px: tuple[int, int] = (512, 384),
    ) -> None:
        self._outputs = list(vehicle.output_states)
        self._trim_x = np.asarray(trim_point.x, dtype=float)
        self._trim_u = np.asarray(trim_point.u, dtype=float)
        self._n = 0
        self._data = np.zeros((256, 9))  # t, h, h measured, h ref, V, V measured, V ref, Phi, delta_e (deg)
        self._duration_s = float(scenario.duration_s)
        if onsets is None:
            onsets = [f.onset_s for f in scenario.faults]
        self._onsets = sorted({float(t) for t in onsets})
        self._size_px = size_px
        self._figure: Any = None

    def _build(self) -> None:
        figure_cls, canvas_cls = _matplotlib()
        dpi = 80
        size_px = self._size_px
        self._figure = figure_cls(figsize=(size_px[0] / dpi, size_px[1] / dpi), dpi=dpi)
        self._canvas = canvas_cls(self._figure)
        axes = self._figure.subplots(4, 1, sharex=True)
        self._axes = axes
        self._lines: list[tuple[Any, Any, int]] = []  # (line, axes, column of self._data)
        for ax, label, (true_col, meas_col, ref_col) in zip(
            axes[:2], ("Δh (ft)", "ΔV (ft/s)"), ((1, 2, 3), (4, 5, 6)), strict=True
        ):
            self._add_line(ax, ref_col, color=_REFERENCE_COLOR, ls="--", lw=1.0, label="reference")
            self._add_line(ax, meas_col, label="measured (sensors)", **MEASURED_STYLE)
            self._add_line(ax, true_col, color=_TRUE_COLOR, lw=1.2, label="true")
            ax.set_ylabel(label, fontsize=8)
        self._add_line(axes[2], 7, color="tab:green", lw=1.0, label="Φ applied")
        axes[2].set_ylabel("ΔΦ (-)", fontsize=8)
        self._add_line(axes[3], 8, color="tab:purple", lw=1.0, label="δe applied")
        axes[3].set_ylabel("Δδe (deg)", fontsize=8)
        axes[3].set_xlabel("time (s)", fontsize=8)
        axes[3].set_xlim(0.0, self._duration_s)
        onsets = self._onsets
        for onset in onsets:
            for ax in axes:
                ax.axvline(onset, color=FAULT_ONSET_COLOR, lw=1.0, ls=":")
        for ax in axes:
            ax.tick_params(labelsize=7)
            ax.set_ylim(-1.0, 1.0)
        handles, labels = axes[0].get_legend_handles_labels()
        if onsets:
            from matplotlib.lines import Line2D

            handles.append(Line2D([], [], color=FAULT_ONSET_COLOR, lw=1.0, ls=":"))
            labels.append("fault onset")
        # above the axes, never on the data
        self._figure.legend(handles, labels, loc="upper center", ncol=len(labels), fontsize=7, frameon=False)
        self._figure.subplots_adjust(left=0.13, right=0.98, top=0.93, bottom=0.09, hspace=0.15)
        self._backgrounds: list[Any] = []

    @property
    def figure(self) -> Any:
        """The matplotlib ``Figure`` (for saving a still, or inspecting the legend)."""
        if self._figure is None:
            self._build()
        return self._figure

    def _add_line(self, ax: Any, column: int, **style: Any) -> None:
        (line,) = ax.plot([], [], animated=True, **style)
        self._lines.append((line, ax, column))

    def append(
        self,
        time_s: float,
        state: np.ndarray,
        measurement: np.ndarray,
        reference: np.ndarray,
        u_applied: np.ndarray,
    ) -> None:
        """Add one sample, all in physical units.

        Parameters
        ----------
        time_s : float
            Time (s).
        state : ndarray, shape (n_x,)
            True state (ft, ft/s, rad, ...).
        measurement : ndarray, shape (n_x,)
            The full state as the (possibly faulty) sensors read it.
        reference : ndarray, shape (2,)
            Reference of h and V as deviations from trim (ft, ft/s).
        u_applied : ndarray, shape (2,)
            Applied input [Phi (-), delta_e (rad)] after actuator faults.
        """
        if self._n == len(self._data):
            self._data = np.concatenate([self._data, np.zeros_like(self._data)])
        h, v = self._outputs
        dx = np.asarray(state, dtype=float) - self._trim_x
        dm = np.asarray(measurement, dtype=float) - self._trim_x
        du = np.asarray(u_applied, dtype=float) - self._trim_u
        self._data[self._n] = (time_s, dx[h], dm[h], reference[0], dx[v], dm[v], reference[1], du[0], np.rad2deg(du[1]))
        self._n += 1

    def _fit_y_limits(self) -> bool:
        """Grow any y-axis its data has left (with a margin); True if one changed."""
        data = self._data[: self._n]
        changed = False
        for ax in self._axes:
            columns = [c for _, a, c in self._lines if a is ax]
            values = data[:, columns]
            values = values[np.isfinite(values)]
            if not values.size:
                continue
            low, high = ax.get_ylim()
            lo, hi = float(values.min()), float(values.max())
            if lo < low or hi > high:
                # room for the signal to double before the next full redraw (log-many redraws per episode)
                span = max(hi - lo, high - low)
                ax.set_ylim(min(low, lo - 0.5 * span), max(high, hi + 0.5 * span))
                changed = True
        return changed

    def frame(self) -> np.ndarray:
        """The chart as an image.

        Returns
        -------
        ndarray, shape (H, W, 3), uint8
        """
        if self._figure is None:
            self._build()
        # at most about two points per horizontal pixel (a 100 s episode has 2000 steps), the latest always drawn
        data = self._data[: self._n]
        stride = self._n // _MAX_POINTS
        if stride > 1:
            data = np.concatenate([data[::stride], data[-1:]])
        for line, _, column in self._lines:
            line.set_data(data[:, 0], data[:, column])
        canvas = self._canvas
        if self._fit_y_limits() or not self._backgrounds:
            canvas.draw()  # axes, ticks, labels and fault markers: only when they change
            self._backgrounds = [canvas.copy_from_bbox(ax.bbox) for ax in self._axes]
        for background in self._backgrounds:
            canvas.restore_region(background)
        for line, ax, _ in self._lines:
            ax.draw_artist(line)
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()
