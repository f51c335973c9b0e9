"""The compiled core of the N-flap time domain: one coupled Cummins step and the batch loop.

The single flap's scheme (:mod:`oswec_ros.dynamics.kernels`), with matrices where it has
scalars: the inertia ``M = diag(I_h) + A_inf`` (N x N), the radiation kernels
``kp[m, j, i] = dt K_ij(m dt)`` (moment on flap i from the pitch rate of flap j) and their
surge-force twins ``ks``. Each flap keeps its own PTO command, torque limit and drag. The
step's equations are one linear system while no PTO saturates and no flap has drag (one
product with its inverse, :func:`step_inverse`, computed once per command set); otherwise they
are solved flap by flap, each with the single flap's closed form
(its saturation and drag included) given the others' end velocities, sweeping until no end
velocity changes by more than :data:`SWEEP_TOL` of the largest (non-linear Gauss-Seidel from
the linear solution; the step matrix is dominated by ``2 M / dt``, so a few sweeps do). One
flap takes one sweep and the single flap's operations in the same order: N = 1 is today's
flap bit for bit. The radiation memory of N > 1 flaps is summed by blocks (:func:`memory`).
The step API and the batch run share :func:`run_array` (the step API with one step), so they
give the same numbers.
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
# rows of the step's scratch (10, N): torque jump, predicted rate, half-step pitch, 2 M / dt times the
# predicted rate, end rate / pitch / PTO torque / acceleration, the memory (pitch, surge)
_DP, _VP, _THH, _IVP, _V1, _TH1, _P1, _A1, _HP, _HS = range(10)
SWEEP_TOL = 1e-14
MAX_SWEEPS = 100
# output columns the couplings change (layout: OUTPUT_FIELDS)
_ADDED_MASS, _TOTAL, _ADDED_MASS_S, _TOTAL_S = 7, 11, 14, 18


@njit(cache=True, inline="always")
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
def fft(x, rev, twiddle, inverse):
    """In-place radix-2 FFT of x (2^p,) complex, unnormalised: sum_n x_n exp(-+2 pi i f n / len(x))
    (the sign + if ``inverse``); rev = bit-reversed indices, twiddle = exp(-2 pi i k / len(x)), k < len(x) / 2."""
    n = x.shape[0]
    for i in range(n):
        j = rev[i]
        if j > i:
            x[i], x[j] = x[j], x[i]
    size = 2
    while size <= n:
        half, stride = size // 2, n // size
        for start in range(0, n, size):
            for k in range(half):
                w = twiddle[k * stride]
                if inverse:
                    w = w.conjugate()
                a, b = x[start + k], x[start + k + half] * w
                x[start + k], x[start + k + half] = a + b, a - b
        size *= 2


@njit(cache=True)
def _block_spectra(conv, fdl, hist, head, slot):
    """FFTs (length 2B, zero-padded) of every flap's last B rates into the spectra ring's ``slot``,
    two real flaps per complex transform."""
    gr, rev, twiddle = conv[1], conv[3], conv[4]
    xr, xi, buf = fdl[0], fdl[1], fdl[5]
    length, nf, nb = hist.shape[0] // 2, gr.shape[2], gr.shape[3]
    block, n2 = nb - 1, 2 * (nb - 1)
    first = head + length - block + 1  # the block's oldest rate in the double-buffered history
    for j in range(0, nf, 2):
        pair = j + 1 < nf
        for u in range(block):
            buf[u] = complex(hist[first + u, j], hist[first + u, j + 1] if pair else 0.0)
        buf[block:] = 0.0
        fft(buf, rev, twiddle, False)
        for f in range(nb):
            a, c = buf[f], buf[(n2 - f) % n2].conjugate()
            p, q = 0.5 * (a + c), -0.5j * (a - c)  # the spectra of the real and imaginary parts
            xr[slot, j, f], xi[slot, j, f] = p.real, p.imag
            if pair:
                xr[slot, j + 1, f], xi[slot, j + 1, f] = q.real, q.imag


@njit(cache=True)
def _block_products(conv, fdl, block_index):
    """z[o] = sum over the past blocks d = 1 .. D of G_d[o, j] X_(J - d)[j], bin by bin (J = block_index)."""
    gr, gi = conv[1], conv[2]
    xr, xi, zr, zi = fdl[0], fdl[1], fdl[3], fdl[4]
    segments, no, nf, nb = gr.shape
    zr[:, :] = 0.0
    zi[:, :] = 0.0
    for d in range(1, min(segments, block_index) + 1):  # blocks before t = 0 are zero
        s = (block_index - d) % segments
        for o in range(no):
            for j in range(nf):
                for f in range(nb):
                    ar, ai, br, bi = gr[d - 1, o, j, f], gi[d - 1, o, j, f], xr[s, j, f], xi[s, j, f]
                    zr[o, f] += ar * br - ai * bi
                    zi[o, f] += ar * bi + ai * br


@njit(cache=True)
def _block_outputs(conv, fdl):
    """The block's memory from its past blocks, yb[b, o] (b = 0 .. B-1): inverse FFTs of z, two
    real outputs per complex transform (the 1 / 2B is in the kernel spectra)."""
    rev, twiddle = conv[3], conv[4]
    yb, zr, zi, buf = fdl[2], fdl[3], fdl[4], fdl[5]
    no, nb = zr.shape
    block, n2 = nb - 1, 2 * (nb - 1)
    for o in range(0, no, 2):  # 2N outputs: an even count
        for f in range(nb):
            buf[f] = complex(zr[o, f] - zi[o + 1, f], zi[o, f] + zr[o + 1, f])
        for f in range(nb, n2):  # Hermitian halves: conj(Z_o) + i conj(Z_o+1)
            g = n2 - f
            buf[f] = complex(zr[o, g] + zi[o + 1, g], zr[o + 1, g] - zi[o, g])
        fft(buf, rev, twiddle, True)
        for b in range(block):
            yb[b, o], yb[b, o + 1] = buf[block - 1 + b].real, buf[block - 1 + b].imag


@njit(cache=True, fastmath={"reassoc"})
def _recent(kd, yb, hist, head, b, work):
    """work[_HP], work[_HS] = yb[b] + the direct sum over the current block's b rates (lags 1 .. b); reassociated
    dot products over the contiguous window (vector code; a call of its own, so that the step API
    and the batch run share these operations)."""
    nf = hist.shape[1]
    length = hist.shape[0] // 2
    window = hist[head + length + 1 - b:head + length + 1].reshape(-1)
    first = kd.shape[1] - b * nf
    for o in range(2 * nf):
        row = kd[o, first:]  # sliced: the loop below indexes from 0 (no wrap-around checks)
        s = 0.0
        for p in range(window.shape[0]):
            s += row[p] * window[p]
        if o < nf:
            work[_HP, o] = yb[b, o] + s
        else:
            work[_HS, o - nf] = yb[b, o] + s


@njit(cache=True, inline="always")
def memory(conv, fdl, hist, head, step, work):
    """Radiation memory at t_step of the past steps m = 1 .. L-1 per flap, into work[_HP] (pitch)
    and work[_HS] (surge).

    ``hist`` (2L, N) holds each flap's past rates (trapezoid weights folded in) twice, at rows
    r and r + L, so the last L - 1 of them are one contiguous block ending at row head + L;
    ``conv`` = (kd, gr, gi, rev, twiddle) from :func:`oswec_ros.array.simulator.convolution_plan`,
    kd (2N, (L-1) N) the kernels laid out as that block (:func:`oswec_ros.array.simulator.memory_matrix`).
    One flap sums them directly in the single flap's order (bit for bit). More flaps split the
    steps into blocks of B: the rates of the current block are summed directly (lags < B), the
    older blocks' once per block by FFT (uniformly partitioned overlap-save: the spectra of the
    last D blocks in a ring, ``fdl`` = (xr, xi, yb, zr, zi, buf)), ~8x fewer multiply-adds than the
    direct sum for 5 flaps and 600 lags."""
    kd = conv[0]
    nf = hist.shape[1]
    if nf == 1:
        length = kd.shape[1] + 1
        hp = 0.0
        hs = 0.0
        for m in range(1, length):
            h = hist[head + length - m + 1, 0]
            hp += kd[0, length - 1 - m] * h
            hs += kd[1, length - 1 - m] * h
        work[_HP, 0], work[_HS, 0] = hp, hs
        return
    yb = fdl[2]
    block = yb.shape[0]
    b = step % block
    if b == 0:
        index = step // block
        _block_spectra(conv, fdl, hist, head, (index - 1) % conv[1].shape[0])
        _block_products(conv, fdl, index)
        _block_outputs(conv, fdl)
    _recent(kd, yb, hist, head, b, work)


@njit(cache=True, inline="always")
def _sweep(fpar, inertia, r0, f, k, c, kk, u0, lim, w):
    """One Gauss-Seidel sweep of the step's equations (w: the step's scratch rows, :data:`_V1` ...);
    returns (status, largest change of v1)."""
    n = c.shape[0]
    dt = fpar[0, P_DT]
    change = 0.0
    for i in range(n):
        cst, drag = fpar[i, P_C], fpar[i, P_DRAG]
        cpl = 0.0
        for j in range(n):
            if j != i:
                cpl += (inertia[i, j] + r0[i, j]) * w[_V1, j]
        alpha = inertia[i, i] + r0[i, i] + c[i] + (cst + kk[i]) * 0.5 * dt
        beta = f[k, i] + u0[i] - w[_HP, i] + w[_IVP, i] - (cst + kk[i]) * w[_THH, i] - cpl
        if not alpha > 0.0:
            return SINGULAR, change
        vi = solve_speed(alpha, beta, drag)
        ti = w[_THH, i] + 0.5 * dt * vi
        pi = -(c[i] * vi + kk[i] * ti) + u0[i]
        if pi > lim[i] or pi < -lim[i]:
            # saturated: a constant torque, the flap's residual is monotone, so this is its root
            pi = lim[i] if pi > lim[i] else -lim[i]
            alpha = inertia[i, i] + r0[i, i] + cst * 0.5 * dt
            beta = f[k, i] + pi - w[_HP, i] + w[_IVP, i] - cst * w[_THH, i] - cpl
            if not alpha > 0.0:
                return SINGULAR, change
            vi = solve_speed(alpha, beta, drag)
            ti = w[_THH, i] + 0.5 * dt * vi
        change = max(change, abs(vi - w[_V1, i]))
        w[_V1, i], w[_TH1, i], w[_P1, i] = vi, ti, pi
    return OK, change


@njit(cache=True, inline="always")
def _sweeps(fpar, inertia, r0, f, k, c, kk, u0, lim, w):
    """Gauss-Seidel sweeps until no end velocity changes (one flap: a single sweep, the closed form)."""
    n = c.shape[0]
    for _ in range(MAX_SWEEPS):
        status, change = _sweep(fpar, inertia, r0, f, k, c, kk, u0, lim, w)
        if status != OK:
            return status
        if n == 1:
            return OK
        largest = 0.0
        for i in range(n):
            largest = max(largest, abs(w[_V1, i]))
        if change <= SWEEP_TOL * largest:
            return OK
    return NOT_CONVERGED


@njit(cache=True)
def step_inverse(fpar, inertia, r0, c, kk):
    """S^-1 (N, N) of the unsaturated step's linear system S v_(k+1) = rhs,
    S = 2 M / dt + r0 + diag(c + (C_h + k) dt / 2), for one command set (c, k) per flap:
    column by column, so that a run with fixed commands solves each step by one product."""
    n = c.shape[0]
    dt = fpar[0, P_DT]
    if n == 1:  # one flap takes the closed form (its own SINGULAR check), never this
        return np.full((1, 1), np.nan)
    s, m, sinv = np.empty((n, n)), np.empty((n, n)), np.empty((n, n))
    unit, x, y = np.zeros(n), np.empty(n), np.empty(n)
    for i in range(n):
        for j in range(n):
            s[i, j] = inertia[i, j] + r0[i, j]
        s[i, i] += c[i] + (fpar[i, P_C] + kk[i]) * 0.5 * dt
    for col in range(n):
        unit[col] = 1.0
        solve_small(s, unit, x, m, y)
        unit[col] = 0.0
        sinv[:, col] = x
    return sinv


@njit(cache=True, inline="always")
def _linear_solve(fpar, sinv, f, k, c, kk, u0, lim, w):
    """The step's equations as one linear system (every PTO unsaturated, no drag): v1 = S^-1 rhs, th1, p1.
    Returns whether that holds (else v1 is only a first guess for the sweeps)."""
    n = c.shape[0]
    dt = fpar[0, P_DT]
    for i in range(n):  # the right-hand side in th1's row, free until the end
        w[_TH1, i] = f[k, i] + u0[i] - w[_HP, i] + w[_IVP, i] - (fpar[i, P_C] + kk[i]) * w[_THH, i]
    for i in range(n):
        v = 0.0
        for j in range(n):
            v += sinv[i, j] * w[_TH1, j]
        w[_V1, i] = v
    linear = True
    for i in range(n):
        w[_TH1, i] = w[_THH, i] + 0.5 * dt * w[_V1, i]
        w[_P1, i] = -(c[i] * w[_V1, i] + kk[i] * w[_TH1, i]) + u0[i]
        linear &= fpar[i, P_DRAG] == 0.0 and -lim[i] <= w[_P1, i] <= lim[i]
    return linear


@njit(cache=True, inline="always")
def solve_array_step(fpar, coupled, st, ist, f, fs, k, c, kk, u0, lim, sinv, w, out):
    """The coupled step t_k -> t_{k+1} with the excitation f[k], fs[k] (one value per flap) and the
    memory in w[_HP], w[_HS]. st[0..3] = theta, theta', theta'', PTO torque (rows, one column per
    flap); ist = [k, ring head, failing flap]; coupled = (M, M^-1, surge A_inf, 2 M / dt, r0, r0s)
    (N, N) each; sinv = :func:`step_inverse` of this command set; w (10, N) scratch rows (indexed,
    not sliced: no array views per step); out (N, n_fields). Returns a status."""
    mass, mass_inv, mass_s, inertia, r0, r0s = coupled
    n = c.shape[0]
    dt = fpar[0, P_DT]
    for i in range(n):
        if not (math.isfinite(f[k, i]) and math.isfinite(fs[k, i])):
            ist[2] = i
            return BAD_EXCITATION
    for i in range(n):  # the new command acts from t_k on: theta'' jumps by M^-1 (its torque change)
        w[_DP, i] = min(max(-(c[i] * st[1, i] + kk[i] * st[0, i]) + u0[i], -lim[i]), lim[i]) - st[3, i]
    for i in range(n):
        if n == 1:
            da = w[_DP, 0] / mass[0, 0]  # the single flap's division
        else:
            da = 0.0
            for j in range(n):
                da += mass_inv[i, j] * w[_DP, j]
        w[_VP, i] = st[1, i] + 0.5 * dt * (st[2, i] + da)
        w[_THH, i] = st[0, i] + 0.5 * dt * st[1, i]
    for i in range(n):
        ivp = 0.0
        for j in range(n):
            ivp += inertia[i, j] * w[_VP, j]
        w[_IVP, i] = ivp
    if n == 1 or not _linear_solve(fpar, sinv, f, k, c, kk, u0, lim, w):
        if n == 1:
            w[_V1, 0] = w[_VP, 0]  # else the linear solution is the first guess
        status = _sweeps(fpar, inertia, r0, f, k, c, kk, u0, lim, w)
        if status != OK:
            return status
    for i in range(n):
        v1, th1 = w[_V1, i], w[_TH1, i]
        a1 = (v1 - w[_VP, i]) * 2.0 / dt
        ist[2] = i
        if not (math.isfinite(v1) and math.isfinite(th1) and math.isfinite(a1)):
            return NON_FINITE
        if abs(th1) > fpar[i, P_MAX_PITCH]:
            return BLOW_UP
        w[_A1, i] = a1
    ist[0] += 1
    for i in range(n):
        st[0, i], st[1, i], st[2, i], st[3, i] = w[_TH1, i], w[_V1, i], w[_A1, i], w[_P1, i]
    write_rows(fpar, mass, mass_s, r0, r0s, ist[0] * dt, st, f[k], fs[k], w[_HP], w[_HS], out)
    return OK


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
def advance_array(fpar, coupled, conv, fdl, hist, st, ist, f, fs, k, c, kk, u0, lim, sinv, work, out):
    """One step with the convolution memory (:func:`memory`, into work's memory rows) and the
    excitation f[k], fs[k]; the history takes the new rates on success. work: (10, N) scratch."""
    n = c.shape[0]
    head = ist[1]
    memory(conv, fdl, hist, head, ist[0] + 1, work)
    status = solve_array_step(fpar, coupled, st, ist, f, fs, k, c, kk, u0, lim, sinv, work, out)
    if status == OK:
        length = hist.shape[0] // 2
        head = head + 1 if head + 1 < length else 0
        for j in range(n):
            hist[head, j] = st[1, j]
            hist[head + length, j] = st[1, j]
        ist[1] = head
    return status


@njit(cache=True)
def run_array(fpar, coupled, conv, fdl, hist, st, ist, f, fs, offset, count, c, kk, u0, lim, work, out):
    """``count`` steps with fixed commands; excitation f[offset + i] (one value per flap) at the end of step i.
    The step API takes this with count 1: one set of operations for both. Returns (steps done,
    status of the failing step or 0)."""
    sinv = step_inverse(fpar, coupled[3], coupled[4], c, kk)
    for i in range(count):
        status = advance_array(fpar, coupled, conv, fdl, hist, st, ist, f, fs, offset + i, c, kk, u0, lim, sinv,
                               work, out[i])
        if status != OK:
            return i, status
    return count, OK
