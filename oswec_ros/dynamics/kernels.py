"""The compiled core of the time domain: one Cummins step, batch loops, excitation synthesis.

numba functions on flat arrays (``cache=True``: compiled once per machine), shared by
the step API and the batch run of :class:`oswec_ros.dynamics.simulator.FlapSimulator`
so that both give the same numbers; the array's kernels (:mod:`.array_kernels`) take one flap's
step from here. The scheme is described in :mod:`oswec_ros.dynamics` and docs/dynamics.md. Output
rows are written by name (:data:`oswec_ros.dynamics.outputs.COLUMN`).

The kernels take small records: the flap's constants (:class:`FlapParameters`, as a float array),
the radiation memory (:class:`ConvolutionMemory` or :class:`StateSpaceMemory`), the state
(``st``, ``ist``) and the PTO command ``(c, k, u0, limit)``. The records cross into numba as plain
tuples, unpacked in their fields' order: numba types a NamedTuple argument in Python, ~1 us more
per call, a fifth of the step API's whole step. The step API's entries (:func:`step_convolution`,
:func:`step_state_space`), called once per step, take the command as its four numbers: numba
types four floats ~0.15 us faster than a tuple of them made for the call.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .outputs import COLUMN


class FlapParameters(NamedTuple):
    """One flap's constants of the compiled step (SI), passed as a float array (one row per flap)."""

    dt: float                    # [s] time step
    mass: float                  # [kg m^2] I_h + A_inf
    inertia: float               # [kg m^2] I_h
    stiffness: float             # [N m/rad] C_h
    added_mass_surge_inf: float  # [kg m/rad] surge A_inf
    drag: float                  # [N m s^2/rad^2] quadratic drag d
    inv_lever: float             # [1/m] 1 / lever arm of the wave loads (0: none)
    top: float                   # [m] hinge to flap top
    max_pitch: float             # [rad] blow-up threshold


P = FlapParameters(*range(len(FlapParameters._fields)))
"""The index of each parameter in the array (``par[P.dt]``)."""


class ConvolutionMemory(NamedTuple):
    """The convolution memory's arrays (:class:`oswec_ros.dynamics.radiation.ConvolutionRadiation`)."""

    kr: np.ndarray     # dt K(m dt) of the pitch, m = N-1 .. 1 (reversed: meets the history in time order)
    ksr: np.ndarray    # the same of the surge
    k0: np.ndarray     # dt K(0) / 2 of (pitch, surge): the implicit end-of-step terms
    hist: np.ndarray   # past pitch rates in time order (trapezoid weights folded in)
    block: np.ndarray  # (2, MEMORY_BLOCK) the (pitch, surge) block_memory of the current block


class StateSpaceMemory(NamedTuple):
    """The state-space memory's matrices and state (:class:`oswec_ros.dynamics.radiation.StateSpaceRadiation`)."""

    m1: np.ndarray  # x_{k+1} = m1 x_k + m2 (theta'_k + theta'_{k+1})
    m2: np.ndarray
    cp: np.ndarray  # C of the pitch moment
    cs: np.ndarray  # C of the surge force
    x: np.ndarray   # the state


# status codes of the compiled step
OK, BAD_EXCITATION, SINGULAR, NON_FINITE, BLOW_UP = range(5)


@njit(cache=True, inline="always")
def solve_speed(alpha, beta, drag):
    """Root of ``alpha v + drag v |v| = beta`` (alpha > 0, drag >= 0), cancellation-free."""
    return 2.0 * beta / (alpha + math.sqrt(alpha * alpha + 4.0 * drag * abs(beta)))


#: steps whose radiation memories are summed in one pass over the history: block_memory's 8 sums,
#: as many accumulators as the vector loop keeps in registers (the array's FFT memory of N > 1 flaps
#: has its own, longer block, :data:`oswec_ros.dynamics.array_kernels.FFT_BLOCK`)
MEMORY_BLOCK = 8


@njit(cache=True, inline="always")
def end_speed(alpha, beta, drag):
    """:func:`solve_speed`; without drag beta / alpha, as a product with 1 / alpha: alpha does not
    depend on the state, so the division leaves the chain of the steps' dependent operations
    (a batch loop's steps are ~25 % faster; the result differs from the quotient by an ulp at most)."""
    if drag == 0.0:
        return beta * (1.0 / alpha)
    return solve_speed(alpha, beta, drag)


@njit(cache=True, fastmath={"reassoc", "contract"})
def block_memory(kr, window, out):
    """out[d] = sum_{i <= n-1-d} kr[i] window[d + i], d = 0 .. 7 (n = kr.size = window.size): the
    memory of the block's 8 steps from the velocities up to window[-1], the newest at its start.

    One pass over the history for the 8 sums (each kernel value loaded once: register blocking,
    about twice the speed of 8 dot products, which wait on their loads). Reassociated and
    contracted (FMA) so that it compiles to vector code: the sums differ from sequential ones by
    round-off only, in an order fixed by n.
    """
    n = kr.shape[0]
    a0 = a1 = a2 = a3 = a4 = a5 = a6 = a7 = 0.0
    common = max(0, n - 7)  # the lags every one of the 8 sums has
    for i in range(common):
        k = kr[i]
        a0 += k * window[i]
        a1 += k * window[i + 1]
        a2 += k * window[i + 2]
        a3 += k * window[i + 3]
        a4 += k * window[i + 4]
        a5 += k * window[i + 5]
        a6 += k * window[i + 6]
        a7 += k * window[i + 7]
    out[0], out[1], out[2], out[3], out[4], out[5], out[6], out[7] = a0, a1, a2, a3, a4, a5, a6, a7
    for d in range(8):
        for i in range(common, n - d):
            out[d] += kr[i] * window[d + i]


@njit(cache=True, inline="always")
def step_memory(kr, block, hist, pos, d):
    """The memory of the step from the velocity hist[pos], d steps into its block: the block's sum
    ``block[d]`` (:func:`block_memory`) plus the terms of the block's own velocities, in order."""
    n = kr.shape[0]
    h = block[d]
    for e in range(max(1, d - n + 1), d + 1):
        h += kr[n - 1 - d + e] * hist[pos - d + e]
    return h


@njit(cache=True)
def step_convolution(par, memory, st, ist, f_exc, f_exc_s, c, kk, u0, lim, out):
    """One step of the step API (excitation f_exc, f_exc_s at t_{k+1}; the command (c, k, u0, limit);
    out: one row): the batch loop :func:`run_convolution` for one step. Returns the status."""
    rows = out.reshape((1, out.shape[0]))
    return run_convolution(par, memory, st, ist, np.full(1, f_exc), np.full(1, f_exc_s), 0, 1, (c, kk, u0, lim), rows,
                           True)[1]


@njit(cache=True)
def step_state_space(par, memory, st, ist, f_exc, f_exc_s, c, kk, u0, lim, out):
    """One step of the step API with the state-space memory (:func:`advance_ss`). Returns the status."""
    return advance_ss(par, memory, st, ist, f_exc, f_exc_s, (c, kk, u0, lim), out)


@njit(cache=True, inline="always")
def advance_ss(par, memory, st, ist, f_exc, f_exc_s, command, out):
    """Advance one step with a state-space radiation model x' = A x + B theta', memory C x
    (``memory``: a :class:`StateSpaceMemory`).

    Trapezoidal (Tustin) in x like the rest of the step:
    x_{k+1} = m1 x_k + m2 (theta'_k + theta'_{k+1}); cp, cs are C for pitch and surge.
    Updates st, ist[0], x and out on success.
    """
    m1, m2, cp, cs, x = memory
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
    if not (math.isfinite(f_exc) and math.isfinite(f_exc_s)):
        return BAD_EXCITATION
    status, th1, v1, a1, p1 = solve_step(par, st[0], st[1], st[2], st[3], f_exc, command, hp, r0)
    if status == OK:
        ist[0] += 1
        st[0], st[1], st[2], st[3] = th1, v1, a1, p1
        write_row(par, ist[0] * par[P.dt], th1, v1, a1, f_exc, r0 * v1 + hp, f_exc_s, r0s * v1 + hs, p1, out)
        for i in range(n):
            x[i] = y[i] + m2[i] * v1
    return status


@njit(cache=True, inline="always")
def solve_step(par, th, v, acc, pto, f_exc, command, hp, r0):
    """The step's scalar equation from the state (theta, theta', theta'', PTO torque) = (th, v, acc,
    pto) at t_k, with the pitch radiation memory at t_{k+1} = hp + r0 theta'_{k+1} and the PTO
    command (c, k, u0, limit) = ``command``.

    Returns (status, theta, theta', theta'', PTO torque at t_{k+1}); on failure the state given.
    Plain scalars in and out, so that a batch loop keeps the state in registers.
    """
    c, kk, u0, lim = command
    dt, m, cst, drag = par[P.dt], par[P.mass], par[P.stiffness], par[P.drag]
    # the new command acts from t_k on: theta and theta' are continuous, theta'' jumps
    p0 = min(max(-(c * v + kk * th) + u0, -lim), lim)
    a = acc + (p0 - pto) * (1.0 / m)  # (products with the constant reciprocals: off the steps' chain)
    v_pred = v + 0.5 * dt * a       # theta'_{k+1} = v_pred + dt/2 theta''_{k+1}
    th_half = th + 0.5 * dt * v     # theta_{k+1} = th_half + dt/2 theta'_{k+1}
    inertia = 2.0 * m / dt
    # unsaturated PTO: (c, kk) join the step's linear equation
    alpha = inertia + r0 + c + (cst + kk) * 0.5 * dt
    beta = f_exc + u0 - hp + inertia * v_pred - (cst + kk) * th_half
    if not alpha > 0.0:
        return SINGULAR, th, v, acc, pto
    v1 = end_speed(alpha, beta, drag)
    th1 = th_half + 0.5 * dt * v1
    p1 = -(c * v1 + kk * th1) + u0
    if p1 > lim or p1 < -lim:
        # saturated: the torque is a constant; the residual is monotone, so this is the root
        p1 = lim if p1 > lim else -lim
        alpha = inertia + r0 + cst * 0.5 * dt
        beta = f_exc + p1 - hp + inertia * v_pred - cst * th_half
        if not alpha > 0.0:
            return SINGULAR, th, v, acc, pto
        v1 = end_speed(alpha, beta, drag)
        th1 = th_half + 0.5 * dt * v1
    a1 = (v1 - v_pred) * (2.0 / dt)
    if not (math.isfinite(v1) and math.isfinite(th1) and math.isfinite(a1)):
        return NON_FINITE, th, v, acc, pto
    if abs(th1) > par[P.max_pitch]:
        return BLOW_UP, th, v, acc, pto
    return OK, th1, v1, a1, p1


@njit(cache=True, inline="always")
def write_row(par, t, th, v, a, f_exc, memory, f_exc_s, memory_s, p, out):
    """The output row at time t [s] (layout: :data:`~oswec_ros.dynamics.outputs.COLUMN`)."""
    drag_torque = -par[P.drag] * v * abs(v)
    inv_lever = par[P.inv_lever]
    out[COLUMN.t] = t
    out[COLUMN.pitch] = th
    out[COLUMN.pitch_rate] = v
    out[COLUMN.pitch_acc] = a
    out[COLUMN.surge_top] = par[P.top] * math.sin(th)
    out[COLUMN.torque_excitation] = f_exc
    out[COLUMN.torque_radiation] = -memory
    out[COLUMN.torque_added_mass] = -(par[P.mass] - par[P.inertia]) * a
    out[COLUMN.torque_hydrostatic] = -par[P.stiffness] * th
    out[COLUMN.torque_drag] = drag_torque
    out[COLUMN.torque_pto] = p
    out[COLUMN.force_surge_excitation] = f_exc_s
    out[COLUMN.force_surge_radiation] = -memory_s
    out[COLUMN.force_surge_added_mass] = -par[P.added_mass_surge_inf] * a
    out[COLUMN.force_surge_hydrostatic] = 0.0
    out[COLUMN.force_surge_drag] = drag_torque * inv_lever
    out[COLUMN.force_surge_pto] = p * inv_lever
    write_totals(out)
    out[COLUMN.power] = -p * v


@njit(cache=True, inline="always")
def write_totals(out):
    """The row's torque and surge-force totals, each the sum of its terms in the row's order."""
    out[COLUMN.torque_total] = (out[COLUMN.torque_excitation] + out[COLUMN.torque_radiation]
                                + out[COLUMN.torque_added_mass] + out[COLUMN.torque_hydrostatic]
                                + out[COLUMN.torque_drag] + out[COLUMN.torque_pto])
    out[COLUMN.force_surge_total] = (out[COLUMN.force_surge_excitation] + out[COLUMN.force_surge_radiation]
                                     + out[COLUMN.force_surge_added_mass] + out[COLUMN.force_surge_hydrostatic]
                                     + out[COLUMN.force_surge_drag] + out[COLUMN.force_surge_pto])


@njit(cache=True)
def run_convolution(par, memory, st, ist, f_exc, f_exc_s, offset, count, command, out, surge):
    """``count`` steps t_k -> t_{k+1} (convolution radiation) with a fixed command; excitation
    f_exc[offset + i], f_exc_s[offset + i] at the end of step i; row i of ``out`` at its end.

    st = [theta, theta', theta'', torque_pto] at t_k (the acceleration includes
    that torque); ist = [k, index of theta'_k in hist]; ``memory`` a :class:`ConvolutionMemory`:
    hist = past theta' in time order, contiguous (trapezoid weights folded in), at least the last
    N - 2 + MEMORY_BLOCK; kr, ksr = dt * K(m dt) for pitch and surge, m = N-1 .. 1 (reversed, to
    meet the history in time order); k0 = dt * K(0) / 2 for (pitch, surge), the implicit terms;
    block (2, MEMORY_BLOCK) = the (pitch, surge) :func:`block_memory` of the steps
    k - k % MEMORY_BLOCK on, summed at the block's first step. ``command`` = (c, k, u0, limit),
    the PTO command. ``surge`` False: the surge memory is not summed (block[1] is left as it was,
    f_exc_s is not read): the surge radiation force in ``out`` is then meaningless, for the
    caller to fill (:class:`oswec_ros.dynamics.simulator.DeferredSurge`); the pitch is the same.
    Returns (steps done, status of the failing step or 0); a failing step leaves the state
    untouched.
    """
    kr, ksr, k0, hist, block = memory
    n = kr.shape[0]
    th, v, acc, pto = st[0], st[1], st[2], st[3]  # the state in registers during the loop
    k, pos = ist[0], ist[1]
    dt = par[P.dt]
    done, status = count, OK
    for i in range(count):
        fe, fs = f_exc[offset + i], f_exc_s[offset + i] if surge else 0.0
        if not (math.isfinite(fe) and math.isfinite(fs)):
            status, done = BAD_EXCITATION, i
            break
        d = k % MEMORY_BLOCK
        if d == 0:  # (pitch alone the same call whether or not the surge is summed: the same bits)
            block_memory(kr, hist[pos + 1 - n:pos + 1], block[0])
            if surge:
                block_memory(ksr, hist[pos + 1 - n:pos + 1], block[1])
        hp = step_memory(kr, block[0], hist, pos, d)
        hs = step_memory(ksr, block[1], hist, pos, d) if surge else 0.0
        status, th1, v1, a1, p1 = solve_step(par, th, v, acc, pto, fe, command, hp, k0[0])
        if status != OK:
            done = i
            break
        th, v, acc, pto, k = th1, v1, a1, p1, k + 1
        write_row(par, k * dt, th, v, acc, fe, k0[0] * v + hp, fs, k0[1] * v + hs, pto, out[i])
        if pos + 1 == hist.shape[0]:  # full: the last velocities the memory reads move to the front
            keep = n + MEMORY_BLOCK - 2
            hist[:keep] = hist[pos + 1 - keep:pos + 1]
            pos = keep - 1
        hist[pos + 1] = v
        pos += 1
    st[0], st[1], st[2], st[3] = th, v, acc, pto
    ist[0], ist[1] = k, pos
    return done, status


@njit(cache=True)
def run_state_space(par, memory, st, ist, f_exc, f_exc_s, offset, count, command, out):
    """:func:`run_convolution` with the state-space radiation model (``memory``: a :class:`StateSpaceMemory`)."""
    for i in range(count):
        status = advance_ss(par, memory, st, ist, f_exc[offset + i], f_exc_s[offset + i], command, out[i])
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
