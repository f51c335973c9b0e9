"""The compiled core of the time domain: one Cummins step, batch loops, excitation synthesis.

numba functions on flat arrays (``cache=True``: compiled once per machine), shared by
the step API and the batch run of :class:`oswec_ros.dynamics.simulator.FlapSimulator`
so that both give the same numbers. The scheme is described in
:mod:`oswec_ros.dynamics` and docs/dynamics.md. Output rows follow
:data:`oswec_ros.dynamics.simulator.OUTPUT_FIELDS`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# parameter vector of the compiled step
P_DT, P_M, P_I, P_C, P_AINF_S, P_DRAG, P_INV_LEVER, P_TOP, P_MAX_PITCH = range(9)
# status codes of the compiled step
OK, BAD_EXCITATION, SINGULAR, NON_FINITE, BLOW_UP = range(5)


@njit(cache=True, inline="always")
def solve_speed(alpha, beta, drag):
    """Root of ``alpha v + drag v |v| = beta`` (alpha > 0, drag >= 0), cancellation-free."""
    return 2.0 * beta / (alpha + math.sqrt(alpha * alpha + 4.0 * drag * abs(beta)))


@njit(cache=True, fastmath={"reassoc"})
def memory(kr, ksr, window):
    """Radiation memory of the past steps: (sum kr * window, sum ksr * window), contiguous.

    Reassociation lets the two dot products compile to vector code; the sums differ
    from the sequential ones by round-off only (the order is fixed by the kernel length).
    """
    hp = 0.0
    hs = 0.0
    for i in range(window.shape[0]):
        v = window[i]
        hp += kr[i] * v
        hs += ksr[i] * v
    return hp, hs


@njit(cache=True, fastmath={"reassoc"})
def pitch_memory(kr, window):
    """Radiation memory of the past steps in pitch alone: sum kr * window (as :func:`memory`)."""
    hp = 0.0
    for i in range(window.shape[0]):
        hp += kr[i] * window[i]
    return hp


@njit(cache=True, inline="always")
def older_memory(kr, ksr, hist, newest):
    """The (pitch, surge) memory of the step from the velocity hist[newest], without that velocity's terms."""
    n = kr.shape[0]
    return memory(kr[:n - 1], ksr[:n - 1], hist[newest + 1 - n:newest])


@njit(cache=True, inline="always")
def older_pitch_memory(kr, hist, newest):
    """:func:`older_memory` in pitch alone."""
    n = kr.shape[0]
    return pitch_memory(kr[:n - 1], hist[newest + 1 - n:newest])


@njit(cache=True)
def step_convolution(par, kr, ksr, k0, hist, older, st, ist, f_exc, f_exc_s, c, kk, u0, lim, out):
    """One step of the step API (excitation f_exc, f_exc_s at t_{k+1}; out: one row): the batch
    loop :func:`run_convolution` for one step. Returns the status."""
    rows = out.reshape((1, out.shape[0]))
    return run_convolution(par, kr, ksr, k0, hist, older, st, ist, np.full(1, f_exc), np.full(1, f_exc_s),
                           0, 1, c, kk, u0, lim, rows, True)[1]


@njit(cache=True, inline="always")
def advance_ss(par, m1, m2, cp, cs, x, st, ist, f_exc, f_exc_s, c, kk, u0, lim, out):
    """Advance one step with a state-space radiation model x' = A x + B theta', memory C x.

    Trapezoidal (Tustin) in x like the rest of the step:
    x_{k+1} = m1 x_k + m2 (theta'_k + theta'_{k+1}); cp, cs are C for pitch and surge.
    """
    v = st[1]
    n = x.shape[0]
    y = np.empty(n)  # x_{k+1} without the theta'_{k+1} term
    hp = 0.0
    hs = 0.0
    r0 = 0.0
    r0s = 0.0
    for i in range(n):
        y[i] = m2[i] * v
        for j in range(n):
            y[i] += m1[i, j] * x[j]
        hp += cp[i] * y[i]
        hs += cs[i] * y[i]
        r0 += cp[i] * m2[i]
        r0s += cs[i] * m2[i]
    status = solve_step(par, st, ist, f_exc, f_exc_s, c, kk, u0, lim, hp, hs, r0, r0s, out)
    if status == OK:
        for i in range(n):
            x[i] = y[i] + m2[i] * st[1]
    return status


@njit(cache=True, inline="always")
def solve_step(par, st, ist, f_exc, f_exc_s, c, kk, u0, lim, hp, hs, r0, r0s, out):
    """The step's scalar equation, with the radiation memory at t_{k+1} = hp + r0 theta'_{k+1}
    (pitch) and hs + r0s theta'_{k+1} (surge); updates st, ist[0] and out on success."""
    dt, m, cst, drag = par[P_DT], par[P_M], par[P_C], par[P_DRAG]
    if not (math.isfinite(f_exc) and math.isfinite(f_exc_s)):
        return BAD_EXCITATION
    th, v = st[0], st[1]
    # the new command acts from t_k on: theta and theta' are continuous, theta'' jumps
    p0 = min(max(-(c * v + kk * th) + u0, -lim), lim)
    a = st[2] + (p0 - st[3]) / m
    v_pred = v + 0.5 * dt * a       # theta'_{k+1} = v_pred + dt/2 theta''_{k+1}
    th_half = th + 0.5 * dt * v     # theta_{k+1} = th_half + dt/2 theta'_{k+1}
    inertia = 2.0 * m / dt
    # unsaturated PTO: (c, kk) join the step's linear equation
    alpha = inertia + r0 + c + (cst + kk) * 0.5 * dt
    beta = f_exc + u0 - hp + inertia * v_pred - (cst + kk) * th_half
    if not alpha > 0.0:
        return SINGULAR
    v1 = solve_speed(alpha, beta, drag)
    th1 = th_half + 0.5 * dt * v1
    p1 = -(c * v1 + kk * th1) + u0
    if p1 > lim or p1 < -lim:
        # saturated: the torque is a constant; the residual is monotone, so this is the root
        p1 = lim if p1 > lim else -lim
        alpha = inertia + r0 + cst * 0.5 * dt
        beta = f_exc + p1 - hp + inertia * v_pred - cst * th_half
        if not alpha > 0.0:
            return SINGULAR
        v1 = solve_speed(alpha, beta, drag)
        th1 = th_half + 0.5 * dt * v1
    a1 = (v1 - v_pred) * 2.0 / dt
    if not (math.isfinite(v1) and math.isfinite(th1) and math.isfinite(a1)):
        return NON_FINITE
    if abs(th1) > par[P_MAX_PITCH]:
        return BLOW_UP
    ist[0] += 1
    st[0], st[1], st[2], st[3] = th1, v1, a1, p1
    write_row(par, ist[0] * dt, th1, v1, a1, f_exc, r0 * v1 + hp, f_exc_s, r0s * v1 + hs, p1, out)
    return OK


@njit(cache=True, inline="always")
def write_row(par, t, th, v, a, f_exc, memory, f_exc_s, memory_s, p, out):
    """The output row at one time (layout: OUTPUT_FIELDS)."""
    drag_torque = -par[P_DRAG] * v * abs(v)
    inv_lever = par[P_INV_LEVER]
    out[0] = t
    out[1] = th
    out[2] = v
    out[3] = a
    out[4] = par[P_TOP] * math.sin(th)
    out[5] = f_exc
    out[6] = -memory
    out[7] = -(par[P_M] - par[P_I]) * a
    out[8] = -par[P_C] * th
    out[9] = drag_torque
    out[10] = p
    out[11] = out[5] + out[6] + out[7] + out[8] + out[9] + out[10]
    out[12] = f_exc_s
    out[13] = -memory_s
    out[14] = -par[P_AINF_S] * a
    out[15] = 0.0
    out[16] = drag_torque * inv_lever
    out[17] = p * inv_lever
    out[18] = out[12] + out[13] + out[14] + out[15] + out[16] + out[17]
    out[19] = -p * v


@njit(cache=True)
def run_convolution(par, kr, ksr, k0, hist, older, st, ist, f_exc, f_exc_s, offset, count, c, kk, u0, lim, out,
                    surge):
    """``count`` steps t_k -> t_{k+1} (convolution radiation) with a fixed command; excitation
    f_exc[offset + i], f_exc_s[offset + i] at the end of step i; row i of ``out`` at its end.

    st = [theta, theta', theta'', torque_pto] at t_k (the acceleration includes
    that torque); ist = [k, index of theta'_k in hist]; hist = past theta' in time
    order, contiguous (trapezoid weights folded in); kr, ksr = dt * K(m dt) for pitch
    and surge, m = N-1 .. 1 (reversed, to meet the history in time order);
    k0 = dt * K(0) / 2 for (pitch, surge), the implicit terms; older = the (pitch, surge)
    memory of step k without theta'_k (:func:`older_memory`), updated; (c, kk, u0, lim) =
    the PTO command. ``surge`` False: the surge memory is not summed (older[1] is left as it
    was, f_exc_s is not read): the surge radiation force in ``out`` is then meaningless, for the
    caller to fill (:class:`oswec_ros.dynamics.simulator.DeferredSurge`); the pitch is the same.
    Returns (steps done, status of the failing step or 0); a failing step leaves the state
    untouched.
    """
    n = kr.shape[0]
    older_p, older_s = older[0], older[1]
    done, status = count, OK
    for i in range(count):
        pos = ist[1]
        v = hist[pos]
        status = solve_step(par, st, ist, f_exc[offset + i], f_exc_s[offset + i] if surge else 0.0, c, kk, u0, lim,
                            older_p + kr[n - 1] * v, older_s + ksr[n - 1] * v, k0[0], k0[1], out[i])
        if status != OK:
            done = i
            break
        if pos + 1 == hist.shape[0]:  # full: the last n - 1 samples move to the front
            hist[:n - 1] = hist[pos + 2 - n:pos + 1]
            pos = n - 2
        # the next step's memory but for the velocity just solved: it needs none of this step's
        # results, so the processor sums it while the step's solve waits on its divisions
        if surge:
            older_p, older_s = older_memory(kr, ksr, hist, pos + 1)
        else:
            older_p = older_pitch_memory(kr, hist, pos + 1)
        hist[pos + 1] = st[1]
        ist[1] = pos + 1
    older[0], older[1] = older_p, older_s
    return done, status


@njit(cache=True)
def run_state_space(par, m1, m2, cp, cs, x, st, ist, f_exc, f_exc_s, offset, count, c, kk, u0, lim, out):
    """:func:`run_convolution` with the state-space radiation model."""
    for i in range(count):
        status = advance_ss(par, m1, m2, cp, cs, x, st, ist, f_exc[offset + i], f_exc_s[offset + i],
                            c, kk, u0, lim, out[i])
        if status != OK:
            return i, status
    return count, OK


@njit(cache=True)
def synthesise(omega, phasors, t0, dt, out):
    """out[s, i] += Re sum_j phasors[s, j] exp(i w_j (t0 + i dt)), by rotation (any frequencies)."""
    for j in range(omega.shape[0]):
        z = np.exp(1j * omega[j] * t0)
        rot = np.exp(1j * omega[j] * dt)
        for s in range(phasors.shape[0]):
            zp = phasors[s, j] * z
            row = out[s]
            for i in range(row.shape[0]):
                row[i] += zp.real
                zp *= rot
