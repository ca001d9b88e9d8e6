"""Atmosphere laws used by the vehicle models."""

from __future__ import annotations

import numpy as np

__all__ = ["exponential_density"]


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
