"""The compiled core of the N-flap time domain: one coupled Cummins step and the batch loop.

The single flap's scheme (:mod:`oswec_ros.dynamics.kernels`), with matrices where it has
scalars: the inertia ``M = diag(I_h) + A_inf`` (N x N), the radiation kernels
``kp[m, j, i] = dt K_ij(m dt)`` (moment on flap i from the pitch rate of flap j) and their
surge-force twins ``ks``. Each flap keeps its own PTO command, torque limit and drag. The
step's equations are one linear system while no PTO saturates and no flap has drag (solved
directly); otherwise they are solved flap by flap, each with the single flap's closed form
(its saturation and drag included) given the others' end velocities, sweeping until no end
velocity changes by more than :data:`SWEEP_TOL` of the largest (non-linear Gauss-Seidel from
the linear solution; the step matrix is dominated by ``2 M / dt``, so a few sweeps do). One
flap takes one sweep and the single flap's operations in the same order: N = 1 is today's
flap bit for bit.
Output rows per flap follow :data:`oswec_ros.dynamics.simulator.OUTPUT_FIELDS`; the other
flaps' infinite-frequency added mass enters the added-mass torque and surge force.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..dynamics.kernels import (BAD_EXCITATION, BLOW_UP, NON_FINITE, OK, P_C, P_DRAG, P_DT, P_MAX_PITCH, SINGULAR,
                                solve_speed, write_row)

NOT_CONVERGED = 5
SWEEP_TOL = 1e-14
MAX_SWEEPS = 100
# output columns the couplings change (layout: OUTPUT_FIELDS)
_ADDED_MASS, _TOTAL, _ADDED_MASS_S, _TOTAL_S = 7, 11, 14, 18


@njit(cache=True)
def solve_small(a, b, x, m, y):
    """x = a^-1 b, Gaussian elimination with partial pivoting on the scratch copies m (n, n), y (n,)
    (a, b kept); one unknown: x = b / a."""
    n = b.shape[0]
    m[:, :] = a
    y[:] = b
    for k in range(n):
        p = k
        for r in range(k + 1, n):
            if abs(m[r, k]) > abs(m[p, k]):
                p = r
        if p != k:
            for c in range(n):
                m[k, c], m[p, c] = m[p, c], m[k, c]
            y[k], y[p] = y[p], y[k]
        for r in range(k + 1, n):
            f = m[r, k] / m[k, k]
            for c in range(k, n):
                m[r, c] -= f * m[k, c]
            y[r] -= f * y[k]
    for k in range(n - 1, -1, -1):
        s = y[k]
        for c in range(k + 1, n):
            s -= m[k, c] * x[c]
        x[k] = s / m[k, k]


@njit(cache=True)
def memory(kp, ks, kf, hist, head, hp, hs):
    """Radiation memory of the past steps m = 1 .. L-1 per flap (pitch hp, surge hs).

    ``hist`` (2L, N) holds each flap's past rates (trapezoid weights folded in) twice, at rows
    r and r + L, so the last L - 1 of them are one contiguous block ending at row head + L.
    One flap sums them in the single flap's order (bit for bit); more flaps take one matrix-vector
    product with ``kf`` (2N, (L-1) N), the kernels laid out as that block (BLAS: ~10x faster)."""
    n, nf = kp.shape[0], hist.shape[1]
    if nf == 1:
        hp[0] = 0.0
        hs[0] = 0.0
        for m in range(1, n):
            h = hist[head + n - m + 1, 0]
            hp[0] += kp[m, 0, 0] * h
            hs[0] += ks[m, 0, 0] * h
        return
    out = np.dot(kf, hist[head + 2:head + n + 1].reshape(-1))
    hp[:] = out[:nf]
    hs[:] = out[nf:]


@njit(cache=True)
def _sweep(fpar, inertia, r0, vp, thh, ivp, f, hp, c, kk, u0, lim, v1, th1, p1):
    """One Gauss-Seidel sweep of the step's equations; returns (status, largest change of v1)."""
    n = v1.shape[0]
    dt = fpar[0, P_DT]
    change = 0.0
    for i in range(n):
        cst, drag = fpar[i, P_C], fpar[i, P_DRAG]
        cpl = 0.0
        for j in range(n):
            if j != i:
                cpl += (inertia[i, j] + r0[i, j]) * v1[j]
        alpha = inertia[i, i] + r0[i, i] + c[i] + (cst + kk[i]) * 0.5 * dt
        beta = f[i] + u0[i] - hp[i] + ivp[i] - (cst + kk[i]) * thh[i] - cpl
        if not alpha > 0.0:
            return SINGULAR, change
        vi = solve_speed(alpha, beta, drag)
        ti = thh[i] + 0.5 * dt * vi
        pi = -(c[i] * vi + kk[i] * ti) + u0[i]
        if pi > lim[i] or pi < -lim[i]:
            # saturated: a constant torque, the flap's residual is monotone, so this is its root
            pi = lim[i] if pi > lim[i] else -lim[i]
            alpha = inertia[i, i] + r0[i, i] + cst * 0.5 * dt
            beta = f[i] + pi - hp[i] + ivp[i] - cst * thh[i] - cpl
            if not alpha > 0.0:
                return SINGULAR, change
            vi = solve_speed(alpha, beta, drag)
            ti = thh[i] + 0.5 * dt * vi
        change = max(change, abs(vi - v1[i]))
        v1[i], th1[i], p1[i] = vi, ti, pi
    return OK, change


@njit(cache=True)
def _sweeps(fpar, inertia, r0, vp, thh, ivp, f, hp, c, kk, u0, lim, v1, th1, p1):
    """Gauss-Seidel sweeps until no end velocity changes (one flap: a single sweep, the closed form)."""
    n = v1.shape[0]
    for _ in range(MAX_SWEEPS):
        status, change = _sweep(fpar, inertia, r0, vp, thh, ivp, f, hp, c, kk, u0, lim, v1, th1, p1)
        if status != OK:
            return status
        if n == 1 or change <= SWEEP_TOL * np.max(np.abs(v1)):
            return OK
    return NOT_CONVERGED


@njit(cache=True)
def _linear_solve(fpar, inertia, r0, thh, ivp, f, hp, c, kk, u0, lim, v1, th1, p1, m, y):
    """The step's equations as one linear system (every PTO unsaturated, no drag): v1, th1, p1.
    Returns whether that holds (else v1 is only a first guess for the sweeps)."""
    n = v1.shape[0]
    dt = fpar[0, P_DT]
    s, rhs = m, th1  # th1 is free until the end: the right-hand side
    for i in range(n):
        cst = fpar[i, P_C]
        for j in range(n):
            s[i, j] = inertia[i, j] + r0[i, j]
        s[i, i] += c[i] + (cst + kk[i]) * 0.5 * dt
        rhs[i] = f[i] + u0[i] - hp[i] + ivp[i] - (cst + kk[i]) * thh[i]
    solve_small(s, rhs, v1, m, y)  # a and m alike: solve_small works on m in place
    linear = True
    for i in range(n):
        th1[i] = thh[i] + 0.5 * dt * v1[i]
        p1[i] = -(c[i] * v1[i] + kk[i] * th1[i]) + u0[i]
        linear &= fpar[i, P_DRAG] == 0.0 and -lim[i] <= p1[i] <= lim[i]
    return linear


@njit(cache=True)
def solve_array_step(fpar, mass, mass_s, inertia, r0, r0s, st, ist, f, fs, c, kk, u0, lim, hp, hs, work, out):
    """The coupled step t_k -> t_{k+1}. st[0..3] = theta, theta', theta'', PTO torque (rows, one
    column per flap); ist = [k, ring head, failing flap]; inertia = 2 M / dt; work (9 + N, N)
    scratch; out (N, n_fields). Returns a status."""
    n = f.shape[0]
    dt = fpar[0, P_DT]
    for i in range(n):
        if not (math.isfinite(f[i]) and math.isfinite(fs[i])):
            ist[2] = i
            return BAD_EXCITATION
    th, v = st[0], st[1]
    dp, da, vp, thh, ivp, v1, th1, p1, a1 = work[0], work[1], work[2], work[3], work[4], work[5], work[6], work[7], work[8]
    for i in range(n):  # the new command acts from t_k on: theta'' jumps by M^-1 (its torque change)
        dp[i] = min(max(-(c[i] * v[i] + kk[i] * th[i]) + u0[i], -lim[i]), lim[i]) - st[3, i]
    solve_small(mass, dp, da, work[9:9 + n], a1)
    for i in range(n):
        vp[i] = v[i] + 0.5 * dt * (st[2, i] + da[i])
        thh[i] = th[i] + 0.5 * dt * v[i]
    for i in range(n):
        ivp[i] = 0.0
        for j in range(n):
            ivp[i] += inertia[i, j] * vp[j]
    if n == 1 or not _linear_solve(fpar, inertia, r0, thh, ivp, f, hp, c, kk, u0, lim, v1, th1, p1,
                                   work[9:9 + n], a1):
        if n == 1:
            v1[:] = vp  # else the linear solution is the first guess
        status = _sweeps(fpar, inertia, r0, vp, thh, ivp, f, hp, c, kk, u0, lim, v1, th1, p1)
        if status != OK:
            return status
    for i in range(n):
        a1[i] = (v1[i] - vp[i]) * 2.0 / dt
        ist[2] = i
        if not (math.isfinite(v1[i]) and math.isfinite(th1[i]) and math.isfinite(a1[i])):
            return NON_FINITE
        if abs(th1[i]) > fpar[i, P_MAX_PITCH]:
            return BLOW_UP
    ist[0] += 1
    for i in range(n):
        st[0, i], st[1, i], st[2, i], st[3, i] = th1[i], v1[i], a1[i], p1[i]
    write_rows(fpar, mass, mass_s, r0, r0s, ist[0] * dt, st, f, fs, hp, hs, out)
    return OK


@njit(cache=True)
def write_rows(fpar, mass, mass_s, r0, r0s, t, st, f, fs, hp, hs, out):
    """Every flap's output row at time t [s]: the single flap's row plus the couplings."""
    n = f.shape[0]
    for i in range(n):
        mem = 0.0
        mem_s = 0.0
        for j in range(n):
            mem += r0[i, j] * st[1, j]
            mem_s += r0s[i, j] * st[1, j]
        write_row(fpar[i], t, st[0, i], st[1, i], st[2, i], f[i], mem + hp[i], fs[i], mem_s + hs[i], st[3, i], out[i])
        if n > 1:
            row = out[i]
            for j in range(n):
                if j != i:
                    row[_ADDED_MASS] -= mass[i, j] * st[2, j]
                    row[_ADDED_MASS_S] -= mass_s[i, j] * st[2, j]
            row[_TOTAL] = row[5] + row[6] + row[7] + row[8] + row[9] + row[10]
            row[_TOTAL_S] = row[12] + row[13] + row[14] + row[15] + row[16] + row[17]


@njit(cache=True)
def advance_array(fpar, mass, mass_s, inertia, kp, ks, kf, r0, r0s, hist, st, ist, f, fs, c, kk, u0, lim, work,
                  out):
    """One step with the convolution memory; the history takes the new rates on success.
    work: (11 + N, N) scratch (the step's, then the memory's two rows)."""
    n = f.shape[0]
    hp, hs = work[9 + n], work[10 + n]
    head = ist[1]
    memory(kp, ks, kf, hist, head, hp, hs)
    status = solve_array_step(fpar, mass, mass_s, inertia, r0, r0s, st, ist, f, fs, c, kk, u0, lim, hp, hs,
                              work, out)
    if status == OK:
        length = kp.shape[0]
        head = head + 1 if head + 1 < length else 0
        for j in range(n):
            hist[head, j] = st[1, j]
            hist[head + length, j] = st[1, j]
        ist[1] = head
    return status


@njit(cache=True)
def run_array(fpar, mass, mass_s, inertia, kp, ks, kf, r0, r0s, hist, st, ist, f, fs, offset, count, c, kk, u0, lim,
              work, out):
    """``count`` steps with fixed commands; excitation f[offset + i] (one value per flap) at the end of step i.
    Returns (steps done, status of the failing step or 0)."""
    for i in range(count):
        status = advance_array(fpar, mass, mass_s, inertia, kp, ks, kf, r0, r0s, hist, st, ist, f[offset + i],
                               fs[offset + i], c, kk, u0, lim, work, out[i])
        if status != OK:
            return i, status
    return count, OK
