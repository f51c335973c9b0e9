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
the linear solution; the step matrix is dominated by ``2 M / dt``, so a few sweeps do). The
radiation memory of N > 1 flaps is summed by blocks of :data:`FFT_BLOCK` steps (:func:`memory`).
One flap takes the single flap's step itself (:func:`advance_one`: its memory by blocks of
:data:`~oswec_ros.dynamics.kernels.MEMORY_BLOCK`, its closed form, its row), so that N = 1 is the
single flap bit for bit. The step API and the batch run share :func:`run_array` (the step API
with one step), so they give the same numbers.

Records (plain tuples into numba, as in :mod:`.kernels`): ``fpar`` (N, len(FlapParameters)),
:class:`CoupledMatrices`, :class:`ArrayMemory`, the state ``st`` (4, N) and ``ist`` = [k, ring
head, failing flap], the commands ``(c, k, u0, limit)`` (N each). Rows are written by name
(:data:`~oswec_ros.dynamics.outputs.COLUMN`); the other flaps' A_inf enter the added-mass terms.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .kernels import (BAD_EXCITATION, BLOW_UP, MEMORY_BLOCK, NON_FINITE, OK, SINGULAR, P, block_memory, solve_speed,
                      solve_step, step_memory, write_row, write_totals)
from .outputs import COLUMN

NOT_CONVERGED = 5
#: steps per block of the N-flap memory's FFT (uniformly partitioned overlap-save): the least work
#: near 600 lags. Not the single flap's MEMORY_BLOCK (8): that is a register blocking of the direct
#: sum, this the partition of a convolution by FFT; each is the best for its own sum.
FFT_BLOCK = 64
# rows of the step's scratch (10, N): torque jump, predicted rate, half-step pitch, 2 M / dt times the
# predicted rate, end rate / pitch / PTO torque / acceleration, the memory (pitch, surge)
_DP, _VP, _THH, _IVP, _V1, _TH1, _P1, _A1, _HP, _HS = range(10)
SWEEP_TOL = 1e-14
MAX_SWEEPS = 100


class CoupledMatrices(NamedTuple):
    """The couplings of the step, (N, N) each, SI."""

    mass: np.ndarray      # [kg m^2] M = diag(I_h) + A_inf
    mass_inv: np.ndarray  # M^-1 (each step's theta'' jump is a product)
    mass_surge: np.ndarray  # [kg m/rad] surge A_inf
    inertia: np.ndarray   # 2 M / dt
    r0: np.ndarray        # dt K(0) / 2 [i, j] of the pitch moment: the implicit end-of-step terms
    r0s: np.ndarray       # the same of the surge force


class ArrayMemory(NamedTuple):
    """The radiation memory: its constant tables (:func:`oswec_ros.dynamics.radiation.convolution_plan`)
    and its state (the rates' ring, the FFT blocks' ring and scratch, one flap's block sums)."""

    kd: np.ndarray       # (2N, (L-1) N) the kernels laid out as the ring's last L - 1 rates
    gr: np.ndarray       # (D, 2N, N, B + 1) the kernel segments' spectra, real part
    gi: np.ndarray       # the same, imaginary part
    rev: np.ndarray      # (2B,) bit-reversed indices of the FFT
    twiddle: np.ndarray  # (B,) exp(-2 pi i k / 2B)
    hist: np.ndarray     # (2L, N) each flap's past rates (trapezoid weights folded in), twice: rows r, r + L
    block: np.ndarray    # (2, MEMORY_BLOCK) one flap's (pitch, surge) block_memory sums
    xr: np.ndarray       # (D, N, B + 1) the spectra of the last D blocks of rates, a ring (real part)
    xi: np.ndarray       # imaginary part
    yb: np.ndarray       # (B, 2N) the current block's memory from the past blocks
    zr: np.ndarray       # (2N, B + 1) scratch: the products' sum (real part)
    zi: np.ndarray       # imaginary part
    buf: np.ndarray      # (2B,) complex FFT scratch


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
def _block_spectra(m, head, slot):
    """FFTs (length 2B, zero-padded) of every flap's last B rates into the spectra ring's ``slot``,
    two real flaps per complex transform (m: the :class:`ArrayMemory`)."""
    hist, buf, xr, xi = m.hist, m.buf, m.xr, m.xi  # (locals: a field read in a loop costs a reference count)
    length, nf, nb = hist.shape[0] // 2, m.gr.shape[2], m.gr.shape[3]
    size, n2 = nb - 1, 2 * (nb - 1)
    first = head + length - size + 1  # the block's oldest rate in the double-buffered history
    for j in range(0, nf, 2):
        pair = j + 1 < nf
        for u in range(size):
            buf[u] = complex(hist[first + u, j], hist[first + u, j + 1] if pair else 0.0)
        buf[size:] = 0.0
        fft(buf, m.rev, m.twiddle, False)
        for f in range(nb):
            a, c = buf[f], buf[(n2 - f) % n2].conjugate()
            p, q = 0.5 * (a + c), -0.5j * (a - c)  # the spectra of the real and imaginary parts
            xr[slot, j, f], xi[slot, j, f] = p.real, p.imag
            if pair:
                xr[slot, j + 1, f], xi[slot, j + 1, f] = q.real, q.imag


@njit(cache=True)
def _block_products(m, block_index):
    """z[o] = sum over the past blocks d = 1 .. D of G_d[o, j] X_(J - d)[j], bin by bin (J = block_index)."""
    gr, gi, xr, xi, zr, zi = m.gr, m.gi, m.xr, m.xi, m.zr, m.zi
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
def _block_outputs(m):
    """The block's memory from its past blocks, yb[b, o] (b = 0 .. B-1): inverse FFTs of z, two
    real outputs per complex transform (the 1 / 2B is in the kernel spectra)."""
    zr, zi, buf, yb = m.zr, m.zi, m.buf, m.yb
    no, nb = zr.shape
    size, n2 = nb - 1, 2 * (nb - 1)
    for o in range(0, no, 2):  # 2N outputs: an even count
        for f in range(nb):
            buf[f] = complex(zr[o, f] - zi[o + 1, f], zi[o, f] + zr[o + 1, f])
        for f in range(nb, n2):  # Hermitian halves: conj(Z_o) + i conj(Z_o+1)
            g = n2 - f
            buf[f] = complex(zr[o, g] + zi[o + 1, g], zr[o + 1, g] - zi[o, g])
        fft(buf, m.rev, m.twiddle, True)
        for b in range(size):
            yb[b, o], yb[b, o + 1] = buf[size - 1 + b].real, buf[size - 1 + b].imag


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
def memory(m, head, step, work):
    """Radiation memory of N > 1 flaps at t_step of the past steps m = 1 .. L-1 per flap, into
    work[_HP] (pitch) and work[_HS] (surge).

    ``hist`` (2L, N) holds each flap's past rates (trapezoid weights folded in) twice, at rows
    r and r + L, so the last L - 1 of them are one contiguous block ending at row head + L; kd
    (2N, (L-1) N) the kernels laid out as that block. The steps go in blocks of B
    (:data:`FFT_BLOCK`): the rates of the current block are summed directly (lags < B), the older
    blocks' once per block by FFT (uniformly partitioned overlap-save: the spectra of the last D
    blocks in a ring), ~8x fewer multiply-adds than the direct sum for 5 flaps and 600 lags."""
    b = step % m.yb.shape[0]
    if b == 0:
        index = step // m.yb.shape[0]
        _block_spectra(m, head, (index - 1) % m.gr.shape[0])
        _block_products(m, index)
        _block_outputs(m)
    _recent(m.kd, m.yb, m.hist, head, b, work)


@njit(cache=True, inline="always")
def _sweep(fpar, inertia, r0, f, k, command, w):
    """One Gauss-Seidel sweep of the step's equations (w: the step's scratch rows, :data:`_V1` ...);
    returns (status, largest change of v1)."""
    c, kk, u0, lim = command
    n = c.shape[0]
    dt = fpar[0, P.dt]
    change = 0.0
    for i in range(n):
        cst, drag = fpar[i, P.stiffness], fpar[i, P.drag]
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
def _sweeps(fpar, inertia, r0, f, k, command, w):
    """Gauss-Seidel sweeps until no end velocity changes."""
    n = fpar.shape[0]
    for _ in range(MAX_SWEEPS):
        status, change = _sweep(fpar, inertia, r0, f, k, command, w)
        if status != OK:
            return status
        largest = 0.0
        for i in range(n):
            largest = max(largest, abs(w[_V1, i]))
        if change <= SWEEP_TOL * largest:
            return OK
    return NOT_CONVERGED


@njit(cache=True)
def step_inverse(fpar, inertia, r0, command):
    """S^-1 (N, N) of the unsaturated step's linear system S v_(k+1) = rhs,
    S = 2 M / dt + r0 + diag(c + (C_h + k) dt / 2), for one command set (c, k) per flap:
    column by column, so that a run with fixed commands solves each step by one product."""
    c, kk = command[0], command[1]
    n = c.shape[0]
    dt = fpar[0, P.dt]
    s, m, sinv = np.empty((n, n)), np.empty((n, n)), np.empty((n, n))
    unit, x, y = np.zeros(n), np.empty(n), np.empty(n)
    for i in range(n):
        for j in range(n):
            s[i, j] = inertia[i, j] + r0[i, j]
        s[i, i] += c[i] + (fpar[i, P.stiffness] + kk[i]) * 0.5 * dt
    for col in range(n):
        unit[col] = 1.0
        solve_small(s, unit, x, m, y)
        unit[col] = 0.0
        sinv[:, col] = x
    return sinv


@njit(cache=True, inline="always")
def _linear_solve(fpar, sinv, f, k, command, w):
    """The step's equations as one linear system (every PTO unsaturated, no drag): v1 = S^-1 rhs, th1, p1.
    Returns whether that holds (else v1 is only a first guess for the sweeps)."""
    c, kk, u0, lim = command
    n = c.shape[0]
    dt = fpar[0, P.dt]
    for i in range(n):  # the right-hand side in th1's row, free until the end
        w[_TH1, i] = f[k, i] + u0[i] - w[_HP, i] + w[_IVP, i] - (fpar[i, P.stiffness] + kk[i]) * w[_THH, i]
    for i in range(n):
        v = 0.0
        for j in range(n):
            v += sinv[i, j] * w[_TH1, j]
        w[_V1, i] = v
    linear = True
    for i in range(n):
        w[_TH1, i] = w[_THH, i] + 0.5 * dt * w[_V1, i]
        w[_P1, i] = -(c[i] * w[_V1, i] + kk[i] * w[_TH1, i]) + u0[i]
        linear &= fpar[i, P.drag] == 0.0 and -lim[i] <= w[_P1, i] <= lim[i]
    return linear


@njit(cache=True, inline="always")
def solve_array_step(fpar, cm, st, ist, f, fs, k, command, sinv, w, out):
    """The coupled step of N > 1 flaps t_k -> t_{k+1} with the excitation f[k], fs[k] (one value per
    flap) and the memory in w[_HP], w[_HS]. st[0..3] = theta, theta', theta'', PTO torque (rows, one
    column per flap); sinv = :func:`step_inverse` of this command set; w (10, N) scratch rows
    (indexed, not sliced: no array views per step); cm: the :class:`CoupledMatrices`; out (N,
    n_fields). Returns a status."""
    mass, mass_inv, mass_s, inertia, r0, r0s = cm
    c, kk, u0, lim = command
    n = c.shape[0]
    dt = fpar[0, P.dt]
    for i in range(n):
        if not (math.isfinite(f[k, i]) and math.isfinite(fs[k, i])):
            ist[2] = i
            return BAD_EXCITATION
    for i in range(n):  # the new command acts from t_k on: theta'' jumps by M^-1 (its torque change)
        w[_DP, i] = min(max(-(c[i] * st[1, i] + kk[i] * st[0, i]) + u0[i], -lim[i]), lim[i]) - st[3, i]
    for i in range(n):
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
    if not _linear_solve(fpar, sinv, f, k, command, w):  # the linear solution is the sweeps' first guess
        status = _sweeps(fpar, inertia, r0, f, k, command, w)
        if status != OK:
            return status
    for i in range(n):
        v1, th1 = w[_V1, i], w[_TH1, i]
        a1 = (v1 - w[_VP, i]) * 2.0 / dt
        ist[2] = i
        if not (math.isfinite(v1) and math.isfinite(th1) and math.isfinite(a1)):
            return NON_FINITE
        if abs(th1) > fpar[i, P.max_pitch]:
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
        row = out[i]
        for j in range(n):
            if j != i:
                row[COLUMN.torque_added_mass] -= mass[i, j] * st[2, j]
                row[COLUMN.force_surge_added_mass] -= mass_s[i, j] * st[2, j]
        write_totals(row)


@njit(cache=True, inline="always")
def push_rates(hist, ist, st):
    """The new rates st[1] into the ring (both copies), its head one on."""
    length = hist.shape[0] // 2
    head = ist[1] + 1 if ist[1] + 1 < length else 0
    for j in range(hist.shape[1]):
        hist[head, j] = st[1, j]
        hist[head + length, j] = st[1, j]
    ist[1] = head


@njit(cache=True, inline="always")
def advance_one(par, cm, m, st, ist, f, fs, command, out):
    """One flap's step with its excitation f, fs at t_{k+1}: the single flap's
    (:func:`oswec_ros.dynamics.kernels.run_convolution`'s operations in its order) on the ring's
    last L - 1 rates, its memory summed by blocks of MEMORY_BLOCK from t = 0. ``command``: (c, k,
    u0, limit) of the flap (scalars); cm, m: the :class:`CoupledMatrices`, :class:`ArrayMemory`; out:
    its row. Returns a status."""
    k = ist[0]
    rates = m.hist.reshape(-1)  # (2L, 1): one column, contiguous
    newest = ist[1] + m.hist.shape[0] // 2  # its second copy: the last L - 1 rates end there
    kr, ksr, block = m.kd[0], m.kd[1], m.block
    d = k % MEMORY_BLOCK
    if d == 0:
        window = rates[newest + 1 - kr.shape[0]:newest + 1]
        block_memory(kr, window, block[0])
        block_memory(ksr, window, block[1])
    hp = step_memory(kr, block[0], rates, newest, d)
    hs = step_memory(ksr, block[1], rates, newest, d)
    ist[2] = 0
    if not (math.isfinite(f) and math.isfinite(fs)):
        return BAD_EXCITATION
    r0, r0s = cm.r0[0, 0], cm.r0s[0, 0]
    status, th1, v1, a1, p1 = solve_step(par, st[0, 0], st[1, 0], st[2, 0], st[3, 0], f, command, hp, r0)
    if status == OK:
        ist[0] = k + 1
        st[0, 0], st[1, 0], st[2, 0], st[3, 0] = th1, v1, a1, p1
        write_row(par, ist[0] * par[P.dt], th1, v1, a1, f, r0 * v1 + hp, fs, r0s * v1 + hs, p1, out)
    return status


@njit(cache=True)
def run_array(fpar, coupled, mem, st, ist, f, fs, offset, count, command, work, out):
    """``count`` steps with fixed commands; excitation f[offset + i] (one value per flap) at the end
    of step i, rows into out[i] (N, n_fields); work: (10, N) scratch. The step API takes this with
    count 1: one set of operations for both. Returns (steps done, status of the failing step or 0)."""
    cm, m = CoupledMatrices(*coupled), ArrayMemory(*mem)  # once per call: each costs reference counts
    one = fpar.shape[0] == 1
    sinv = np.empty((0, 0)) if one else step_inverse(fpar, cm.inertia, cm.r0, command)
    flap = (command[0][0], command[1][0], command[2][0], command[3][0])  # one flap's command, as scalars
    for i in range(count):
        k = offset + i
        if one:
            status = advance_one(fpar[0], cm, m, st, ist, f[k, 0], fs[k, 0], flap, out[i, 0])
        else:
            memory(m, ist[1], ist[0] + 1, work)
            status = solve_array_step(fpar, cm, st, ist, f, fs, k, command, sinv, work, out[i])
        if status != OK:
            return i, status
        push_rates(m.hist, ist, st)
    return count, OK
