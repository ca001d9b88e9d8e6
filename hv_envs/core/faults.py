"""Faults as a table of per-row parameters, applied by one compiled function.

A :class:`~hv_envs.faults.FaultSpec` is expanded (``channel="all"`` gives one slot per channel)
into a *slot*: a row of integers (:class:`FaultInt`) and a row of floats (:class:`FaultFloat`).
A batch holds ``(N, F)`` slots, so every vehicle carries its own fault set; empty slots have
``TARGET = 0``. The life-cycle of a slot is three compiled functions:

* :func:`draw_row` at reset: factors drawn in their ``bounds``, held values cleared;
* :func:`apply_row` inside each step: corrupts the applied input (actuator slots, at the start
  of the step) or the measured state (sensor slots, at its end), in slot order, and stores the
  severity it used (what ``info["faults"]`` reports, so the ground truth is the one applied);
* :func:`advance_row` after each step: bounded random walks.

Time profile (severity ``s(t)``): 0 before ``onset_s``, a linear rise to 1 over ``ramp_s``,
back to 0 from ``onset_s + duration_s``. Kinds, with ``v`` the channel's value, ``y*`` its
trim value and ``m`` the slot's current factor:

* ``gain``: ``y* + f (v - y*)`` (``about="trim"``) or ``f v`` (``about="zero"``),
  ``f = 1 + s (m - 1)`` — seed 000's ``F = diag(f_i)`` (eq. (8)), seed 001's ``F_a``;
* ``bias``: ``v + s m``; ``drift``: ``v + s m (t - onset)``;
* ``noise``: ``v + s m n_k``, ``n_k`` standard normal, one per measurement;
* ``frozen`` / ``stuck``: the value at the first step the fault is active, held;
  ``stuck_offset``: that value plus the offset ``m`` (a jam that moves the surface as it happens);
* ``limit``: ``v`` clipped to ``y* +/- (1 - s (1 - m)) * half range`` (actuators);
* ``rate_limit``: ``u_k = u_{k-1} + clip(v - u_{k-1}, -m (t_k - t_{k-1}), m (t_k - t_{k-1}))``
  while active, ``u_k = v`` otherwise, with ``(u_{k-1}, t_{k-1})`` the slot's previous output and
  time (trim and 0 at reset), updated on every step, active or not.

Draws at reset: the magnitude ``m ~ U[bounds]`` where the spec has ``bounds``, the onset
``t_on ~ U[onset_range_s]`` where it has a range (else ``onset_s``).

Random numbers are counter-based (:mod:`hv_envs.core.rng`): a draw depends only on the row's
episode key, the slot, the purpose and the step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from functools import cached_property

import numpy as np

from hv_envs.core.rng import Purpose, normal, uniform
from hv_envs.faults import FaultSpec
from hv_envs.models.kernels import njit

__all__ = ["KIND_CODES", "FaultFloat", "FaultInt", "FaultKind", "FaultTemplate", "Target", "build_template"]


class Target(IntEnum):
    """What a slot corrupts (0: empty slot)."""

    NONE = 0
    SENSOR = 1
    ACTUATOR = 2


class FaultKind(IntEnum):
    """Kernel codes of the fault kinds."""

    GAIN = 1
    BIAS = 2
    DRIFT = 3
    NOISE = 4
    HOLD = 5
    LIMIT = 6
    RATE_LIMIT = 7


#: ``(target, FaultSpec.kind)`` -> kernel code.
KIND_CODES: dict[tuple[str, str], FaultKind] = {
    ("sensor", "gain"): FaultKind.GAIN,
    ("sensor", "bias"): FaultKind.BIAS,
    ("sensor", "drift"): FaultKind.DRIFT,
    ("sensor", "noise"): FaultKind.NOISE,
    ("sensor", "frozen"): FaultKind.HOLD,
    ("actuator", "gain"): FaultKind.GAIN,
    ("actuator", "bias"): FaultKind.BIAS,
    ("actuator", "stuck"): FaultKind.HOLD,
    ("actuator", "stuck_offset"): FaultKind.HOLD,
    ("actuator", "limit"): FaultKind.LIMIT,
    ("actuator", "rate_limit"): FaultKind.RATE_LIMIT,
}


class FaultInt(IntEnum):
    """Integer columns of a slot."""

    TARGET = 0
    KIND = 1
    CHANNEL = 2  # index into the state (sensor) or input (actuator) vector
    ABOUT_ZERO = 3  # 1: a gain scales the total signal; 0: the deviation from trim
    BOUNDED = 4  # 1: the factor is drawn in [LOW, HIGH] at reset
    RANDOM_WALK = 5  # 1: the factor moves as a reflected random walk in [LOW, HIGH]
    ONSET_RANGED = 6  # 1: the onset is drawn in [ONSET_LOW, ONSET_HIGH] at reset


class FaultFloat(IntEnum):
    """Float columns of a slot (channel units, s)."""

    VALUE = 0  # the current factor / size / held value (NaN until a hold starts)
    LOW = 1
    HIGH = 2
    WALK_STD = 3  # random-walk standard deviation per sqrt(s), fraction of HIGH - LOW
    ONSET = 4  # the episode's onset (drawn where ONSET_RANGED)
    ONSET_LOW = 5
    ONSET_HIGH = 6
    RAMP = 7
    DURATION = 8  # inf: permanent
    NOMINAL = 9  # trim value of the channel
    HALF_RANGE = 10  # action half-range of the channel (actuators), inf for sensors
    SEVERITY = 11  # s(t) at the last application
    OFFSET = 12  # a hold's offset from the held value (stuck_offset's size), channel units
    PREV_VALUE = 13  # a rate limit's previous output and time
    PREV_TIME = 14


N_INT, N_FLOAT = len(FaultInt), len(FaultFloat)


@dataclass(frozen=True, eq=False)
class FaultTemplate:
    """The slots of one fault list on one vehicle, before any draw.

    Attributes
    ----------
    ints : ndarray, shape (F, len(FaultInt)), int64
    floats : ndarray, shape (F, len(FaultFloat))
    specs : tuple of FaultSpec
        One per slot, with ``channel`` expanded (for ``info["faults"]``).
    """

    ints: np.ndarray
    floats: np.ndarray
    specs: tuple[FaultSpec, ...]

    @property
    def n_slots(self) -> int:
        """Number of slots ``F``."""
        return len(self.specs)

    @cached_property
    def labels(self) -> tuple[tuple[str, str, str], ...]:
        """``(target, channel, kind)`` of each slot."""
        return tuple((s.target, s.channel, s.kind) for s in self.specs)

    @cached_property
    def label_array(self) -> np.ndarray:
        """:attr:`labels` as an object array of shape (3, F)."""
        out = np.empty((3, self.n_slots), dtype=object)
        for j, label in enumerate(self.labels):
            out[:, j] = label
        return out


def build_template(
    specs: tuple[FaultSpec, ...], state_names: tuple[str, ...], input_names: tuple[str, ...],
    x_trim: np.ndarray, u_trim: np.ndarray, half_range: np.ndarray, vehicle_name: str,
) -> FaultTemplate:  # fmt: skip
    """Expand ``specs`` into slots for a vehicle (channels checked against its layouts).

    Raises
    ------
    ValueError
        If a channel is not a state (sensor) or input (actuator) of the vehicle.
    """
    slots: list[tuple[list[int], list[float], FaultSpec]] = []
    for spec in specs:
        names = state_names if spec.target == "sensor" else input_names
        channels = names if spec.channel == "all" else (spec.channel,)
        for channel in channels:
            if channel not in names:
                raise ValueError(
                    f"fault channel={channel!r} is not a {spec.target} channel of vehicle {vehicle_name!r}; "
                    f"allowed: {('all', *names)}"
                )
            index = names.index(channel)
            sensor = spec.target == "sensor"
            ints = [0] * N_INT
            ints[FaultInt.TARGET] = Target.SENSOR if sensor else Target.ACTUATOR
            ints[FaultInt.KIND] = KIND_CODES[(spec.target, spec.kind)]
            ints[FaultInt.CHANNEL] = index
            ints[FaultInt.ABOUT_ZERO] = int(spec.about == "zero")
            ints[FaultInt.BOUNDED] = int(spec.bounds is not None)
            ints[FaultInt.RANDOM_WALK] = int(spec.variation == "random_walk")
            ints[FaultInt.ONSET_RANGED] = int(spec.onset_range_s is not None)
            floats = [0.0] * N_FLOAT
            lo, hi = spec.bounds if spec.bounds is not None else (math.nan, math.nan)
            floats[FaultFloat.VALUE] = math.nan if spec.magnitude is None else spec.magnitude
            floats[FaultFloat.LOW], floats[FaultFloat.HIGH] = lo, hi
            floats[FaultFloat.WALK_STD] = spec.walk_std
            floats[FaultFloat.ONSET] = spec.onset_s
            if spec.onset_range_s is not None:
                floats[FaultFloat.ONSET_LOW], floats[FaultFloat.ONSET_HIGH] = spec.onset_range_s
            floats[FaultFloat.RAMP] = spec.ramp_s
            floats[FaultFloat.DURATION] = math.inf if spec.duration_s is None else spec.duration_s
            floats[FaultFloat.NOMINAL] = float(x_trim[index] if sensor else u_trim[index])
            floats[FaultFloat.HALF_RANGE] = math.inf if sensor else float(half_range[index])
            slots.append((ints, floats, FaultSpec.from_dict({**spec.to_dict(), "channel": channel})))
    ints = np.array([s[0] for s in slots], dtype=np.int64).reshape(len(slots), N_INT)
    floats = np.array([s[1] for s in slots], dtype=float).reshape(len(slots), N_FLOAT)
    return FaultTemplate(ints, floats, tuple(s[2] for s in slots))


@njit(cache=True, inline="always")
def severity(f, t):
    """Severity ``s(t)`` in [0, 1] of a slot's float row ``f``."""
    onset = f[FaultFloat.ONSET]
    if t < onset or t >= onset + f[FaultFloat.DURATION]:
        return 0.0
    ramp = f[FaultFloat.RAMP]
    if ramp > 0.0:
        return min(1.0, (t - onset) / ramp)
    return 1.0


@njit(cache=True)
def draw_row(fi, ff, key):
    """Start an episode for one row's slots ``fi`` (F, N_INT), ``ff`` (F, N_FLOAT): draws and clears."""
    for j in range(fi.shape[0]):
        if fi[j, FaultInt.TARGET] == 0:
            continue
        f = ff[j]
        if fi[j, FaultInt.BOUNDED]:
            f[FaultFloat.VALUE] = f[FaultFloat.LOW] + (f[FaultFloat.HIGH] - f[FaultFloat.LOW]) * uniform(
                key, j, Purpose.MAGNITUDE, 0
            )
        if fi[j, FaultInt.ONSET_RANGED]:
            lo, hi = f[FaultFloat.ONSET_LOW], f[FaultFloat.ONSET_HIGH]
            f[FaultFloat.ONSET] = lo + (hi - lo) * uniform(key, j, Purpose.ONSET, 0)
        if fi[j, FaultInt.KIND] == FaultKind.HOLD:  # the size is the offset; the value is held later
            f[FaultFloat.OFFSET] = 0.0 if math.isnan(f[FaultFloat.VALUE]) else f[FaultFloat.VALUE]
            f[FaultFloat.VALUE] = math.nan
        f[FaultFloat.PREV_VALUE] = f[FaultFloat.NOMINAL]
        f[FaultFloat.PREV_TIME] = 0.0
        f[FaultFloat.SEVERITY] = 0.0


@njit(cache=True, inline="always")
def _corrupt(kind, about_zero, f, s, v, t, key, slot, step):
    """One slot's effect on the value ``v`` at severity ``s`` > 0 (updates a hold in ``f``)."""
    m = f[FaultFloat.VALUE]
    if kind == FaultKind.GAIN:
        g = 1.0 + s * (m - 1.0)
        return g * v if about_zero else f[FaultFloat.NOMINAL] + g * (v - f[FaultFloat.NOMINAL])
    if kind == FaultKind.BIAS:
        return v + s * m
    if kind == FaultKind.DRIFT:
        return v + s * m * (t - f[FaultFloat.ONSET])
    if kind == FaultKind.NOISE:
        return v + s * m * normal(key, slot, Purpose.NOISE, step)
    if kind == FaultKind.HOLD:
        if math.isnan(m):
            m = f[FaultFloat.VALUE] = v + f[FaultFloat.OFFSET]
        return m
    if kind == FaultKind.RATE_LIMIT:
        prev = f[FaultFloat.PREV_VALUE]
        most = m * (t - f[FaultFloat.PREV_TIME])
        return min(max(v, prev - most), prev + most)
    # LIMIT
    nominal = f[FaultFloat.NOMINAL]
    width = (1.0 - s * (1.0 - m)) * f[FaultFloat.HALF_RANGE]
    return min(max(v, nominal - width), nominal + width)


@njit(cache=True, inline="always")
def apply_row(target, t, values, fi, ff, key, step):
    """Corrupt ``values`` (the row's state or input vector) in place by every slot of ``target``.

    ``step`` is the row's step count at ``t`` (it numbers the noise draws).
    """
    for j in range(fi.shape[0]):
        if fi[j, FaultInt.TARGET] != target:
            continue
        f = ff[j]
        s = severity(f, t)
        f[FaultFloat.SEVERITY] = s
        c = fi[j, FaultInt.CHANNEL]
        kind = fi[j, FaultInt.KIND]
        if s > 0.0:
            values[c] = _corrupt(kind, fi[j, FaultInt.ABOUT_ZERO], f, s, values[c], t, key, j, step)
        if kind == FaultKind.RATE_LIMIT:  # remembers every step's output, active or not
            f[FaultFloat.PREV_VALUE], f[FaultFloat.PREV_TIME] = values[c], t


@njit(cache=True, inline="always")
def advance_row(fi, ff, key, step, dt):
    """Move every random-walk factor of a row by one control period, reflected into its bounds."""
    for j in range(fi.shape[0]):
        if fi[j, FaultInt.TARGET] == 0 or not fi[j, FaultInt.RANDOM_WALK]:
            continue
        lo, hi = ff[j, FaultFloat.LOW], ff[j, FaultFloat.HIGH]
        width = hi - lo
        if width == 0.0:
            continue
        move = ff[j, FaultFloat.WALK_STD] * width * math.sqrt(dt) * normal(key, j, Purpose.WALK, step)
        folded = (ff[j, FaultFloat.VALUE] + move - lo) % (2.0 * width)
        ff[j, FaultFloat.VALUE] = lo + (folded if folded <= width else 2.0 * width - folded)


@njit(cache=True, inline="always")
def sensed_gain(fi, ff, channel):
    """Product of the sensor gain factors ``1 + s (m - 1)`` on ``channel`` at their last application.

    Seed 001 models the integral of the TRUE error as a state read through the output's sensor
    (gain taken about zero): its observation is the integral times this product.
    """
    g = 1.0
    for j in range(fi.shape[0]):
        gain = fi[j, FaultInt.TARGET] == Target.SENSOR and fi[j, FaultInt.KIND] == FaultKind.GAIN
        if gain and fi[j, FaultInt.CHANNEL] == channel:
            g *= 1.0 + ff[j, FaultFloat.SEVERITY] * (ff[j, FaultFloat.VALUE] - 1.0)
    return g
