"""Compiled kernels: the CRM equations and their integrators, written once, for 1 or N vehicles.

This module is the single implementation of the vehicle equations: ``crm.dynamics`` and
``crm_flexible.dynamics`` call :func:`crm_derivatives` on 2-D arrays, and the envs integrate
through the task core's compiled step (:mod:`hv_envs.core.kernel`), which calls the row
integrators here: classical RK4 (:func:`_integrate_row`) and, for the elastic modes, ETDRK4
(:func:`_integrate_etd_row`). Numba compiles them on first use and caches the machine code
(``cache=True``), so ``import hv_envs`` stays fast; without numba the same functions run as
plain Python (slow, but right).

Parameters are packed into one float64 vector (:func:`pack`):
``[m, Iyy, S, cbar, zT, g, rho0, h0, hs, CL_a, CL_de, CL_0, CD_a2, CD_a, CD_de2, CD_de, CD_0,
CM_a2, CM_a, CM_0, c_e, beta_1..beta_8]`` (29 entries), then for the flexible model
``[n_modes, n_scales_with_q_bar, q_bar_ref]`` and per mode ``omega, zeta, CL_eta, CD_eta,
CM_eta, CT_eta, N_alpha2, N_alpha, N_de, N_0`` and the ``N_eta`` matrix row by row.
"""

from __future__ import annotations

import math

import numpy as np

try:  # numba is a dependency; the fallback keeps the package importable without it
    from numba import get_num_threads, njit, prange, set_num_threads
except ImportError:  # pragma: no cover - exercised only without numba

    def njit(*args, **kwargs):
        if args and callable(args[0]):
            return args[0]
        return lambda f: f

    prange = range

    def get_num_threads() -> int:
        return 1

    def set_num_threads(count: int) -> None:
        pass


__all__ = [
    "DISTURBANCE_CODES",
    "N_RIGID_PARAMS",
    "crm_derivatives",
    "crm_forces",
    "evaluate",
    "integrate_one",
    "pack",
]

N_RIGID_PARAMS = 29
#: Disturbance kinds as integers for the kernel: none, seed 000's omega(t), 1-cosine gust.
DISTURBANCE_CODES = {"none": 0, "seed000": 1, "gust": 2}


@njit(cache=True, inline="always")
def dynamic_pressure_row(h, v, p):
    """``q_bar = rho_0 exp(-(h - h_0) / h_s) V^2 / 2`` (lbf/ft^2) from packed parameters ``p``."""
    return 0.5 * p[6] * math.exp(-(h - p[7]) / p[8]) * v * v


@njit(cache=True, inline="always")
def _forces_row(x, u, p):
    """Dynamic pressure, lift, drag, thrust and pitching moment of one vehicle (lbf/ft, ft*lbf/ft)."""
    h, v, alpha = x[0], x[1], x[2]
    phi, de = u[0], u[1]
    q_bar = dynamic_pressure_row(h, v, p)
    c_l = p[9] * alpha + p[10] * de + p[11]
    c_d = (p[12] * alpha + p[13]) * alpha + (p[14] * de + p[15]) * de + p[16]
    c_m = (p[17] * alpha + p[18]) * alpha + p[19] + p[20] * de
    c3 = p[21] * phi + p[22]
    c2 = p[23] * phi + p[24]
    c1 = p[25] * phi + p[26]
    c0 = p[27] * phi + p[28]
    thrust = ((c3 * alpha + c2) * alpha + c1) * alpha + c0
    if p.shape[0] > N_RIGID_PARAMS:
        base = N_RIGID_PARAMS + 3
        for i in range(int(p[N_RIGID_PARAMS])):
            eta = x[5 + 2 * i]
            k = base + 10 * i
            c_l += p[k + 2] * eta
            c_d += p[k + 3] * eta
            c_m += p[k + 4] * eta
            thrust += p[k + 5] * eta
    qs = q_bar * p[2]
    return q_bar, qs * c_l, qs * c_d, thrust, p[4] * thrust + qs * p[3] * c_m


@njit(cache=True, inline="always")
def _derivative_row(x, u, p, out):
    """Derivative of one vehicle; ``x`` (5 + 2 n_modes,), ``u`` (2,), ``p`` packed parameters."""
    mass, iyy, g = p[0], p[1], p[5]
    v, alpha, theta, q = x[1], x[2], x[3], x[4]
    q_bar, lift, drag, thrust, moment = _forces_row(x, u, p)
    gamma = theta - alpha
    sg, cg = math.sin(gamma), math.cos(gamma)
    out[0] = v * sg
    out[1] = (thrust * math.cos(alpha) - drag) / mass - g * sg
    # seed 000's eq. (3) prints cos(theta - alpha)/V; the factor g is restored (models.md §5.1)
    out[2] = (-thrust * math.sin(alpha) - lift) / (mass * v) + q + g / v * cg
    out[3] = q
    out[4] = moment / iyy
    if p.shape[0] > N_RIGID_PARAMS:
        n_modes = int(p[N_RIGID_PARAMS])
        scale_n = p[N_RIGID_PARAMS + 1] > 0.5
        q_ref = p[N_RIGID_PARAMS + 2]
        base = N_RIGID_PARAMS + 3
        eta_base = base + 10 * n_modes
        de = u[1]
        for i in range(n_modes):
            k = base + 10 * i
            omega, zeta = p[k], p[k + 1]
            force = (p[k + 6] * alpha + p[k + 7]) * alpha + p[k + 8] * de + p[k + 9]
            for j in range(n_modes):
                force += p[eta_base + i * n_modes + j] * x[5 + 2 * j]
            if scale_n:
                force *= q_bar / q_ref
            eta, eta_dot = x[5 + 2 * i], x[6 + 2 * i]
            out[5 + 2 * i] = eta_dot
            out[6 + 2 * i] = -2.0 * zeta * omega * eta_dot - omega * omega * eta + force


@njit(cache=True)
def crm_forces(x, u, p, out):
    """``out[k] = [q_bar, lift, drag, thrust, moment]`` for every row of ``x`` (N, n)."""
    for k in range(x.shape[0]):
        out[k, 0], out[k, 1], out[k, 2], out[k, 3], out[k, 4] = _forces_row(x[k], u[k], p)


@njit(cache=True)
def crm_derivatives(x, u, p, out):
    """``out[k] = f(x[k], u[k])`` for every row; ``x`` (N, n), ``u`` (N, 2), ``out`` (N, n)."""
    for k in range(x.shape[0]):
        _derivative_row(x[k], u[k], p, out[k])


@njit(cache=True, inline="always")
def _disturbance_row(code, scale, in_deg, start, length, t, v_trim, out):
    if code == 1:
        st, ct = math.sin(t), math.cos(t)
        ang = math.pi / 180.0 if in_deg else 1.0
        out[0] += scale * 2.0 * st
        out[1] += scale * 3.0 * ct
        out[2] += scale * 0.3 * st * ang
        out[3] += scale * 0.3 * st * ang
        out[4] += scale * 0.5 * st * ang
    elif code == 2 and start <= t <= start + length:
        # 1-cosine gust of amplitude scale * 30 ft/s: alpha_dot += w_dot / V_trim
        out[2] += scale * 30.0 * math.pi / length * math.sin(2.0 * math.pi * (t - start) / length) / v_trim


@njit(cache=True)
def disturbance_into(code, scale, in_deg, start, length, t, v_trim, out):
    """Add the disturbance of kind ``code`` at time ``t`` to the derivative ``out`` (n,)."""
    _disturbance_row(code, scale, in_deg, start, length, t, v_trim, out)


@njit(cache=True, inline="always")
def _integrate_row(xr, ur, p, t0, dt, n_sub, dist, k1, k2, k3, k4, tmp):
    """RK4 sub-steps of one vehicle, in place on ``xr``.

    The four stages are one loop, so that numba inlines the derivative once rather than four
    times (the inlined copies made the first compile of the step minutes long); the arithmetic
    is that of the written-out stages, bit for bit.
    """
    n = xr.shape[0]
    code = int(dist[0])
    half = 0.5 * dt
    in_deg = dist[2] > 0.5
    for s in range(n_sub):
        t = t0 + s * dt
        for stage in range(4):
            src = xr if stage == 0 else tmp
            k = k1 if stage == 0 else (k2 if stage == 1 else (k3 if stage == 2 else k4))
            ts = t if stage == 0 else (t + dt if stage == 3 else t + half)
            _derivative_row(src, ur, p, k)
            if code:
                _disturbance_row(code, dist[1], in_deg, dist[3], dist[4], ts, dist[5], k)
            if stage < 3:
                c = dt if stage == 2 else half
                for i in range(n):
                    tmp[i] = xr[i] + c * k[i]
        for i in range(n):
            xr[i] += dt / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])


@njit(cache=True, inline="always")
def _residual_row(x, u, p, t, dist, out):
    """``N(x) = f(x, u) + d(t) - L x``: the derivative without the elastic modes' own linear part.

    ``L`` holds each mode's ``eta_dot`` and ``-omega^2 eta - 2 zeta omega eta_dot``; what stays is
    the rigid-body dynamics, the disturbance and the modes' generalized forces.
    """
    _derivative_row(x, u, p, out)
    code = int(dist[0])
    if code:
        _disturbance_row(code, dist[1], dist[2] > 0.5, dist[3], dist[4], t, dist[5], out)
    base = N_RIGID_PARAMS + 3
    for i in range(int(p[N_RIGID_PARAMS]) if p.shape[0] > N_RIGID_PARAMS else 0):
        omega, zeta = p[base + 10 * i], p[base + 10 * i + 1]
        e = 5 + 2 * i
        out[e] -= x[e + 1]
        out[e + 1] += omega * omega * x[e] + 2.0 * zeta * omega * x[e + 1]


@njit(cache=True, inline="always")
def _modal_stage(c, base, f1, a1, f2, a2, out):
    """Elastic states of an ETDRK4 stage: ``out = E2 base + Q (a1 f1 + a2 f2)`` on indices 5.."""
    m = out.shape[0] - 5
    for i in range(m):
        acc = 0.0
        for j in range(m):
            acc += c[1, i, j] * base[5 + j] + c[2, i, j] * (a1 * f1[5 + j] + a2 * f2[5 + j])
        out[5 + i] = acc


@njit(cache=True, inline="always")
def _integrate_etd_row(xr, ur, p, t0, h, n_sub, dist, c, nu, na, nb, nc, ya, yb, yc):
    """ETDRK4 sub-steps (Cox and Matthews 2002) of one vehicle, in place on ``xr``.

    The elastic modes' linear part is propagated exactly by the matrices ``c`` (6, m, m) of
    :func:`hv_envs.models.integrators.etdrk4_coefficients` (``E, E2, Q, F1, F2, F3`` over the
    ``m`` elastic states); on the rigid states (no linear part) the scheme is classical RK4.
    The four stages are one loop for the compile's sake, as in :func:`_integrate_row`.
    """
    m = xr.shape[0] - 5
    half = 0.5 * h
    w = h / 6.0
    for s in range(n_sub):
        t = t0 + s * h
        for stage in range(4):
            src = xr if stage == 0 else (ya if stage == 1 else (yb if stage == 2 else yc))
            out = nu if stage == 0 else (na if stage == 1 else (nb if stage == 2 else nc))
            _residual_row(src, ur, p, t if stage == 0 else (t + h if stage == 3 else t + half), dist, out)
            if stage < 3:
                nxt = ya if stage == 0 else (yb if stage == 1 else yc)
                step = h if stage == 2 else half
                for i in range(5):
                    nxt[i] = xr[i] + step * out[i]
                last = stage == 2  # the third stage's elastic part: E2 ya + Q (2 N_b - N_u)
                base, a1, f2, a2 = (ya, 2.0, nu, -1.0) if last else (xr, 1.0, out, 0.0)
                _modal_stage(c, base, out, a1, f2, a2, nxt)
        for i in range(m):  # the elastic update reads the old state: into ya, then copy
            acc = 0.0
            for j in range(m):
                acc += (
                    c[0, i, j] * xr[5 + j]
                    + c[3, i, j] * nu[5 + j]
                    + 2.0 * c[4, i, j] * (na[5 + j] + nb[5 + j])
                    + c[5, i, j] * nc[5 + j]
                )
            ya[5 + i] = acc
        for i in range(5):
            xr[i] += w * (nu[i] + 2.0 * (na[i] + nb[i]) + nc[i])
        for i in range(m):
            xr[5 + i] = ya[5 + i]


@njit(cache=True)
def integrate_one(x, u, p, t0, dt, n_sub, dist, etd):
    """One vehicle over ``n_sub`` sub-steps of ``dt`` with ``u`` held: RK4, or ETDRK4 with coefficients ``etd``.

    ``etd`` is :func:`hv_envs.models.integrators.etdrk4_coefficients` for this ``dt``, or an
    empty (0, 0, 0) array for RK4. The same row functions as the env's step; returns the new state.
    """
    n = x.shape[0]
    out = x.copy()
    w = np.empty((7, n))
    if etd.shape[0]:
        _integrate_etd_row(out, u, p, t0, dt, n_sub, dist, etd, w[0], w[1], w[2], w[3], w[4], w[5], w[6])
    else:
        _integrate_row(out, u, p, t0, dt, n_sub, dist, w[0], w[1], w[2], w[3], w[4])
    return out


def pack(params) -> np.ndarray:
    """Pack a ``CRMParams`` or ``FlexibleCRMParams`` into the kernel's parameter vector."""
    rigid = getattr(params, "rigid", params)
    names = (
        "mass", "I_yy", "S", "c_bar", "z_T", "g", "rho_0", "h_0", "h_s", "CL_alpha", "CL_de", "CL_0",
        "CD_alpha2", "CD_alpha", "CD_de2", "CD_de", "CD_0", "CM_alpha2", "CM_alpha", "CM_0", "c_e",
        "beta_1", "beta_2", "beta_3", "beta_4", "beta_5", "beta_6", "beta_7", "beta_8",
    )  # fmt: skip
    values = [float(getattr(rigid, n)) for n in names]
    if rigid is not params:
        n = params.n_modes
        values += [float(n), 1.0 if params.n_scales_with_q_bar else 0.0, float(params.q_bar_ref)]
        for i in range(n):
            values += [
                params.omega[i], params.zeta[i], params.CL_eta[i], params.CD_eta[i], params.CM_eta[i],
                params.CT_eta[i], params.N_alpha2[i], params.N_alpha[i], params.N_de[i], params.N_0[i],
            ]  # fmt: skip
        values += [float(v) for row in params.N_eta for v in row]
    return np.asarray(values, dtype=np.float64)


def evaluate(kernel, x: np.ndarray, u: np.ndarray, p: np.ndarray, width: int) -> np.ndarray:
    """Call a row kernel on ``x`` of shape (n,) or (N, n); return (width,) or (N, width)."""
    x = np.asarray(x, dtype=np.float64)
    x2 = np.ascontiguousarray(x.reshape(-1, x.shape[-1]))
    u2 = np.ascontiguousarray(np.broadcast_to(np.asarray(u, dtype=np.float64), (x2.shape[0], 2)))
    out = np.empty((x2.shape[0], width))
    kernel(x2, u2, p, out)
    return out.reshape(*x.shape[:-1], width)
