"""Atmosphere laws used by the vehicle models."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["dynamic_pressure", "exponential_density"]


def exponential_density(h: np.ndarray, rho_0: float, h_0: float, h_s: float) -> np.ndarray:
    """Exponential density law ``rho = rho_0 exp(-(h - h_0) / h_s)`` of the CRM.

    Parameters
    ----------
    h : array_like, ft
        Altitude, any shape.
    rho_0 : float, slug/ft^3
        Density at ``h_0``.
    h_0 : float, ft
        Reference altitude.
    h_s : float, ft
        Scale height (not its inverse; models.md §5.13).

    Returns
    -------
    ndarray, slug/ft^3
        Density, same shape as ``h``.
    """
    return rho_0 * np.exp(-(np.asarray(h) - h_0) / h_s)


def dynamic_pressure(h: np.ndarray, v: np.ndarray, params) -> np.ndarray:
    """Dynamic pressure ``q_bar = rho(h) V^2 / 2`` (lbf/ft^2) of a CRM parameter set.

    Episode logs use it; compiled code (the dynamics and the task core's envelope check) uses
    its twin ``kernels.dynamic_pressure_row`` (equal to 1e-14, tested).

    Parameters
    ----------
    h : array_like, ft
    v : array_like, ft/s
    params : CRMParams or FlexibleCRMParams
    """
    rigid = getattr(params, "rigid", params)
    if isinstance(h, float) and isinstance(v, float):  # the env's per-step check: math beats numpy on scalars
        return 0.5 * rigid.rho_0 * math.exp(-(h - rigid.h_0) / rigid.h_s) * v * v
    return 0.5 * exponential_density(h, rigid.rho_0, rigid.h_0, rigid.h_s) * np.asarray(v) ** 2
