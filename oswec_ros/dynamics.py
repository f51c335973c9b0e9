"""Time domain: the Cummins equation of the flap about its hinge (no ROS).

    (I_h + A_inf) theta'' + int_0^t K(t - tau) theta'(tau) dtau + C_h theta
        = M_exc(t) + M_pto(t) - d theta' |theta'|

theta [rad] is the pitch (positive when the flap top moves towards +x), I_h
[kg m^2] the inertia about the hinge, A_inf [kg m^2] the infinite-frequency
added mass, K [N m/rad/s] the radiation memory kernel
``K(t) = (2/pi) int B(w) cos(w t) dw``, C_h [N m/rad] the net restoring
stiffness, d [N m s^2/rad^2] an optional quadratic drag (off by default, as in
the study). Coefficients come from a :class:`HingeHydro` (``e^{+i w t}``).

Scheme (one step t_k -> t_{k+1}, fixed dt): the trapezoidal rule (Newmark
average acceleration) for theta and theta', and the trapezoidal rule on the
step grid for the convolution, with the unknown end velocity's own term
``dt K(0) theta'_{k+1} / 2`` kept implicit. With the impedance PTO command
(:class:`oswec_ros.pto.PtoCommand`) applied at both ends of the step, the step
is one scalar equation in ``theta'_{k+1}`` solved in closed form (also with
the torque limit and the quadratic drag), so linear laws act without a sample
delay. The scheme is second order, unconditionally stable for a passive
system, and conserves the discrete energy exactly (see docs/dynamics.md).
Past velocities sit in a ring buffer as long as the precomputed kernel; the
step is compiled with numba and shared by the step API
(:meth:`FlapSimulator.step`) and the batch run (:meth:`FlapSimulator.run`),
so both give the same numbers.

Excitation: ``M_exc(t) = ramp(t) Re sum_j a_j X(w_j) exp(i (w_j t + phi_j))``
from the wave components (:class:`oswec_ros.waves.WaveField`), or from a
measured elevation series through the excitation impulse response
(:func:`excitation_from_elevation`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Callable

import numpy as np
from numba import njit

from .hydro.coefficients import HingeHydro
from .hydro.irf import excitation_irf, fine_damping, fit_state_space, radiation_irf
from .pto import PtoCommand, PtoModel, fixed_command
from .waves import WaveField, ramp

CHUNK = 2048  # excitation is synthesised on the step grid in chunks of this many steps


class DivergenceError(RuntimeError):
    """The state became non-finite or blew up; says at which step and why."""

    def __init__(self, step: int, t: float, cause: str):
        super().__init__(f"simulation diverged at step {step} (t = {t:.6g} s): {cause}")
        self.step, self.t, self.cause = step, t, cause


class HydroError(ValueError):
    """The hydro database cannot be used for this simulation."""


# ---------------------------------------------------------------- outputs
@dataclass(frozen=True, slots=True)
class FlapState:
    """The flap at step ``step``: t [s], pitch [rad], pitch_rate [rad/s], pitch_acc [rad/s^2]."""

    t: float
    step: int
    pitch: float
    pitch_rate: float
    pitch_acc: float


@dataclass(frozen=True, slots=True)
class StepOutput:
    """Everything at the end of one step (time t = step * dt). Loads act ON the flap.

    Torques about the hinge [N m]; surge forces along x [N]; ``*_total`` is the
    sum of the other terms (= I_h theta'' for the torque). Radiation is the
    memory (convolution) term, added mass the ``-A_inf theta''`` term. The PTO
    and drag surge forces are their torques over the lever arm of the wave
    loads (the excitation's centre of pressure above the hinge). Absorbed power
    ``power = -torque_pto * pitch_rate`` [W].
    """

    t: float                        # [s]
    step: int                       # [-]
    pitch: float                    # [rad]
    pitch_rate: float               # [rad/s]
    pitch_acc: float                # [rad/s^2]
    surge_top: float                # surge displacement of the flap top [m]
    torque_excitation: float        # [N m]
    torque_radiation: float         # [N m]
    torque_added_mass: float        # [N m]
    torque_hydrostatic: float       # [N m]
    torque_drag: float              # [N m]
    torque_pto: float               # [N m]
    torque_total: float             # [N m]
    force_surge_excitation: float   # [N]
    force_surge_radiation: float    # [N]
    force_surge_added_mass: float   # [N]
    force_surge_hydrostatic: float  # [N] (zero in linear theory)
    force_surge_drag: float         # [N]
    force_surge_pto: float          # [N]
    force_surge_total: float        # [N]
    power: float                    # [W]


OUTPUT_FIELDS = tuple(f.name for f in fields(StepOutput) if f.name != "step")
"""Columns of a batch run's output rows (StepOutput without ``step``)."""

OUTPUT_UNITS = {
    "t": "s", "pitch": "rad", "pitch_rate": "rad/s", "pitch_acc": "rad/s^2", "surge_top": "m",
    **{n: "N m" for n in OUTPUT_FIELDS if n.startswith("torque_")},
    **{n: "N" for n in OUTPUT_FIELDS if n.startswith("force_")},
    "power": "W",
}
_COL = {n: i for i, n in enumerate(OUTPUT_FIELDS)}

# parameter vector of the compiled step
_P_DT, _P_M, _P_I, _P_C, _P_AINF_S, _P_DRAG, _P_INV_LEVER, _P_TOP, _P_MAX_PITCH = range(9)
# status codes of the compiled step
_OK, _BAD_EXCITATION, _SINGULAR, _NON_FINITE, _BLOW_UP = range(5)


# ------------------------------------------------------- the compiled step
@njit(cache=True)
def _solve_speed(alpha, beta, drag):
    """Root of ``alpha v + drag v |v| = beta`` (alpha > 0, drag >= 0), cancellation-free."""
    return 2.0 * beta / (alpha + math.sqrt(alpha * alpha + 4.0 * drag * abs(beta)))


@njit(cache=True)
def _advance(par, kp, ks, hist, st, ist, f_exc, f_exc_s, c, kk, u0, lim, out):
    """Advance one step t_k -> t_{k+1} (convolution radiation); write the end-of-step row.

    st = [theta, theta', theta'', torque_pto] at t_k (the acceleration includes
    that torque); ist = [k, ring-buffer head]; hist = past theta' (trapezoid
    weights folded in); kp, ks = dt * K(m dt) for pitch and surge; f_exc,
    f_exc_s = excitation at t_{k+1}; (c, kk, u0, lim) = the PTO command.
    Returns a status code (0 = ok); the state is left untouched on failure.
    """
    # radiation memory of the past steps, m = 1 .. N-1 (the m = 0 term is implicit)
    n, head = kp.shape[0], ist[1]
    hp = 0.0
    hs = 0.0
    j = head
    for i in range(1, n):
        hp += kp[i] * hist[j]
        hs += ks[i] * hist[j]
        j = j - 1 if j > 0 else n - 1
    status = _solve_step(par, st, ist, f_exc, f_exc_s, c, kk, u0, lim, hp, hs, 0.5 * kp[0], 0.5 * ks[0], out)
    if status == _OK:
        head = head + 1 if head + 1 < n else 0
        hist[head] = st[1]
        ist[1] = head
    return status


@njit(cache=True)
def _advance_ss(par, m1, m2, cp, cs, x, st, ist, f_exc, f_exc_s, c, kk, u0, lim, out):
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
    status = _solve_step(par, st, ist, f_exc, f_exc_s, c, kk, u0, lim, hp, hs, r0, r0s, out)
    if status == _OK:
        for i in range(n):
            x[i] = y[i] + m2[i] * st[1]
    return status


@njit(cache=True)
def _solve_step(par, st, ist, f_exc, f_exc_s, c, kk, u0, lim, hp, hs, r0, r0s, out):
    """The step's scalar equation, with the radiation memory at t_{k+1} = hp + r0 theta'_{k+1}
    (pitch) and hs + r0s theta'_{k+1} (surge); updates st, ist[0] and out on success."""
    dt, m, cst, drag = par[_P_DT], par[_P_M], par[_P_C], par[_P_DRAG]
    if not (math.isfinite(f_exc) and math.isfinite(f_exc_s)):
        return _BAD_EXCITATION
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
        return _SINGULAR
    v1 = _solve_speed(alpha, beta, drag)
    th1 = th_half + 0.5 * dt * v1
    p1 = -(c * v1 + kk * th1) + u0
    if p1 > lim or p1 < -lim:
        # saturated: the torque is a constant; the residual is monotone, so this is the root
        p1 = lim if p1 > lim else -lim
        alpha = inertia + r0 + cst * 0.5 * dt
        beta = f_exc + p1 - hp + inertia * v_pred - cst * th_half
        if not alpha > 0.0:
            return _SINGULAR
        v1 = _solve_speed(alpha, beta, drag)
        th1 = th_half + 0.5 * dt * v1
    a1 = (v1 - v_pred) * 2.0 / dt
    if not (math.isfinite(v1) and math.isfinite(th1) and math.isfinite(a1)):
        return _NON_FINITE
    if abs(th1) > par[_P_MAX_PITCH]:
        return _BLOW_UP
    ist[0] += 1
    st[0], st[1], st[2], st[3] = th1, v1, a1, p1
    _write_row(par, ist[0] * dt, th1, v1, a1, f_exc, r0 * v1 + hp, f_exc_s, r0s * v1 + hs, p1, out)
    return _OK


@njit(cache=True)
def _write_row(par, t, th, v, a, f_exc, memory, f_exc_s, memory_s, p, out):
    """The output row at one time (layout: OUTPUT_FIELDS)."""
    drag_torque = -par[_P_DRAG] * v * abs(v)
    inv_lever = par[_P_INV_LEVER]
    out[0] = t
    out[1] = th
    out[2] = v
    out[3] = a
    out[4] = par[_P_TOP] * math.sin(th)
    out[5] = f_exc
    out[6] = -memory
    out[7] = -(par[_P_M] - par[_P_I]) * a
    out[8] = -par[_P_C] * th
    out[9] = drag_torque
    out[10] = p
    out[11] = out[5] + out[6] + out[7] + out[8] + out[9] + out[10]
    out[12] = f_exc_s
    out[13] = -memory_s
    out[14] = -par[_P_AINF_S] * a
    out[15] = 0.0
    out[16] = drag_torque * inv_lever
    out[17] = p * inv_lever
    out[18] = out[12] + out[13] + out[14] + out[15] + out[16] + out[17]
    out[19] = -p * v


@njit(cache=True)
def _run(par, kp, ks, hist, st, ist, f_exc, f_exc_s, offset, count, c, kk, u0, lim, out):
    """``count`` steps with a fixed command; excitation f_exc[offset + i] at the end of step i.

    Returns (steps done, status of the failing step or 0)."""
    for i in range(count):
        status = _advance(par, kp, ks, hist, st, ist, f_exc[offset + i], f_exc_s[offset + i],
                          c, kk, u0, lim, out[i])
        if status != _OK:
            return i, status
    return count, _OK


@njit(cache=True)
def _run_ss(par, m1, m2, cp, cs, x, st, ist, f_exc, f_exc_s, offset, count, c, kk, u0, lim, out):
    """:func:`_run` with the state-space radiation model."""
    for i in range(count):
        status = _advance_ss(par, m1, m2, cp, cs, x, st, ist, f_exc[offset + i], f_exc_s[offset + i],
                             c, kk, u0, lim, out[i])
        if status != _OK:
            return i, status
    return count, _OK


@njit(cache=True)
def _synthesise(omega, phasor, phasor_s, t0, dt, n, out, out_s):
    """out[i] = Re sum_j phasor_j exp(i w_j (t0 + i dt)) (and the same for surge), by rotation."""
    for j in range(omega.shape[0]):
        z = np.exp(1j * omega[j] * t0)
        rot = np.exp(1j * omega[j] * dt)
        zp = phasor[j] * z
        zs = phasor_s[j] * z
        for i in range(n):
            out[i] += zp.real
            out_s[i] += zs.real
            zp *= rot
            zs *= rot


# -------------------------------------------------------- hydro checks
def check_hydro(hydro: HingeHydro, water_depth: float | None = None) -> None:
    """Raise :class:`HydroError` if ``hydro`` cannot drive the pitch simulation.

    Checks: a HingeHydro of the pitch DOF (``meta['dof']``, if given, must be
    'pitch'; B and X must not be all zero), consistent finite arrays, positive
    inertia, and the water depth (when ``water_depth`` [m] is given).
    """
    if not isinstance(hydro, HingeHydro):
        raise HydroError(f"expected a HingeHydro, got {type(hydro).__name__}")
    dof = str(hydro.meta.get("dof", "pitch"))
    if "pitch" not in dof.lower():
        raise HydroError(f"hydro database is for DOF {dof!r}; the flap simulation needs 'pitch' about the hinge")
    nw = np.shape(hydro.omega)[0] if np.ndim(hydro.omega) == 1 else 0
    if nw < 4 or np.any(np.diff(hydro.omega) <= 0) or hydro.omega[0] <= 0:
        raise HydroError("hydro.omega must hold >= 4 positive, increasing frequencies [rad/s]")
    for name in ("added_mass", "radiation_damping", "added_mass_surge", "radiation_damping_surge"):
        arr = np.asarray(getattr(hydro, name))
        if arr.shape != (nw,) or not np.all(np.isfinite(arr)):
            raise HydroError(f"hydro.{name} must be {nw} finite values (one per frequency), got shape {arr.shape}")
    for name in ("excitation", "excitation_surge"):
        arr = np.asarray(getattr(hydro, name))
        if arr.ndim != 2 or arr.shape[0] != nw or not np.all(np.isfinite(arr)):
            raise HydroError(f"hydro.{name} must be finite, shape ({nw}, n_directions), got {arr.shape}")
    for name in ("added_mass_inf", "hydrostatic_stiffness", "inertia_hinge", "rho", "g",
                 "flap_width", "hinge_z", "flap_top_z", "water_depth"):
        if not math.isfinite(getattr(hydro, name)):
            raise HydroError(f"hydro.{name} must be finite, got {getattr(hydro, name)!r}")
    if not np.any(hydro.radiation_damping) and not np.any(hydro.excitation):
        raise HydroError("hydro database has no pitch coefficients (B and X all zero): pitch DOF missing?")
    if hydro.inertia_hinge <= 0 or hydro.inertia_hinge + hydro.added_mass_inf <= 0:
        raise HydroError(f"inertia about the hinge must be > 0 [kg m^2], got I_h = {hydro.inertia_hinge}, "
                         f"A_inf = {hydro.added_mass_inf}")
    if water_depth is not None and math.isfinite(water_depth) and \
            abs(water_depth - hydro.water_depth) > 1e-6 * max(1.0, water_depth):
        raise HydroError(f"hydro database is for water depth {hydro.water_depth} m, "
                         f"but the simulation is at {water_depth} m: recompute the hydro data")


# ---------------------------------------------------- frequency domain
def _interp(hydro: HingeHydro, name: str, omega):
    return np.interp(omega, hydro.omega, getattr(hydro, name))


def intrinsic_impedance(hydro: HingeHydro, omega):
    """Intrinsic impedance ``Z_i = B + i (w (I_h + A(w)) - C_h / w)`` [N m s/rad] at ``omega`` [rad/s].

    A and B are interpolated linearly in the hydro data.
    """
    omega = np.asarray(omega, float)
    inertia = hydro.inertia_hinge + _interp(hydro, "added_mass", omega)
    return _interp(hydro, "radiation_damping", omega) + 1j * (omega * inertia - hydro.hydrostatic_stiffness / omega)


def frequency_response(hydro: HingeHydro, omega, *, damping: float = 0.0, stiffness: float = 0.0,
                       direction: float = 0.0):
    """Pitch per unit wave amplitude, ``Theta / a = X / (i w (Z_i + c) + k)`` [rad/m] (complex, e^{+iwt}).

    ``damping`` c [N m s/rad] and ``stiffness`` k [N m/rad] of a linear PTO.
    """
    omega = np.asarray(omega, float)
    z = intrinsic_impedance(hydro, omega) + damping
    return hydro.excitation_at(omega, direction) / (1j * omega * z + stiffness)


# ---------------------------------------------------- radiation kernel
@dataclass(frozen=True)
class RadiationKernel:
    """Radiation memory kernels sampled on the step grid, t_m = m dt (m = 0 .. N-1).

    pitch [N m/rad/s... i.e. N m s^-1 rad^-1 per s]: K(t) of the pitch moment;
    surge [N/rad/s per s]: the matching surge-force kernel. Beyond N dt they are 0.
    """

    dt: float
    pitch: np.ndarray
    surge: np.ndarray

    @property
    def duration(self) -> float:
        """Length of the kernel [s]."""
        return self.dt * (self.pitch.size - 1)



def radiation_kernel(hydro: HingeHydro, dt: float, duration: float = 60.0, rel_tol: float = 1e-4) -> RadiationKernel:
    """K(t) for pitch and surge from B(w) (:func:`oswec_ros.hydro.irf.radiation_irf`) on t = 0, dt, ..

    ``duration`` [s] caps the kernel (WEC-Sim's default convolution time, 60 s);
    it is cut earlier where both kernels stay below ``rel_tol`` of their peak.
    """
    if not (dt > 0 and math.isfinite(dt)):
        raise ValueError(f"time step dt must be > 0 [s], got {dt!r}")
    t = dt * np.arange(int(math.ceil(duration / dt)) + 1)
    kp = radiation_irf(hydro.omega, hydro.radiation_damping, t)
    ks = radiation_irf(hydro.omega, hydro.radiation_damping_surge, t)
    n = max(_significant_length(kp, rel_tol), _significant_length(ks, rel_tol), 2)
    return RadiationKernel(dt=dt, pitch=kp[:n], surge=ks[:n])


def _significant_length(k, rel_tol):
    peak = np.max(np.abs(k))
    if peak == 0:
        return 0
    return int(np.flatnonzero(np.abs(k) >= rel_tol * peak)[-1]) + 2


def kernel_aliasing_error(hydro: HingeHydro, dt: float) -> float:
    """Radiation damping folded back by sampling the kernel at ``dt``, max over the band / max B [-].

    The trapezoid-sampled kernel applies ``B(w) + sum_{n != 0} B(|w + 2 pi n / dt|)``
    (Poisson summation), B being the damping the kernel is built from
    (:func:`oswec_ros.hydro.irf.fine_damping`, tail included).
    """
    w_fine, b_fine = fine_damping(hydro.omega, hydro.radiation_damping)
    w, w_s = hydro.omega, 2.0 * math.pi / dt
    folded = np.zeros_like(w)
    for n in range(1, int(math.ceil((w_fine[-1] + w[-1]) / w_s)) + 1):
        for image in (n * w_s - w, n * w_s + w):
            folded += np.interp(image, w_fine, b_fine, right=0.0)
    return float(np.max(folded) / np.max(np.abs(hydro.radiation_damping)))


def check_time_step(hydro: HingeHydro, dt: float, wave: WaveField | None, tolerance: float = 0.02) -> None:
    """Raise ValueError if ``dt`` [s] is too coarse for the radiation kernel or for the waves.

    Kernel: :func:`kernel_aliasing_error` must stay below ``tolerance``.
    Waves: the components carrying 99 % of the variance need >= 10 steps per period.
    """
    err = kernel_aliasing_error(hydro, dt)
    if err > tolerance:
        finer = dt
        while kernel_aliasing_error(hydro, finer) > tolerance and finer > 1e-3:
            finer /= 2
        raise ValueError(f"dt = {dt} s is too coarse for the radiation kernel: sampled at this step it folds "
                         f"back {100 * err:.1f} % of the peak radiation damping into the band "
                         f"(tolerance {100 * tolerance:g} %); dt = {finer:.4g} s passes")
    if wave is None or not np.any(wave.amplitude):
        return
    order = np.argsort(wave.omega)
    var = np.cumsum(wave.amplitude[order] ** 2)
    w99 = wave.omega[order][np.searchsorted(var, 0.99 * var[-1])]
    if w99 * dt > 2 * math.pi / 10:
        raise ValueError(f"dt = {dt} s is too coarse for the waves: components up to {w99:.3g} rad/s "
                         f"carry 99 % of the variance; use dt <= {2 * math.pi / (10 * w99):.3g} s")


def _check_wave_band(hydro: HingeHydro, wave: WaveField) -> None:
    """Wave energy outside the hydro band would be dropped silently (X = 0 there)."""
    out = (wave.omega < hydro.omega[0]) | (wave.omega > hydro.omega[-1])
    var = wave.amplitude**2
    if var.sum() > 0 and var[out].sum() > 0.01 * var.sum():
        raise HydroError(f"{100 * var[out].sum() / var.sum():.1f} % of the wave variance lies outside the "
                         f"hydro band [{hydro.omega[0]:g}, {hydro.omega[-1]:g}] rad/s")


# ----------------------------------------------------------- excitation
@dataclass(frozen=True)
class ExcitationSeries:
    """Excitation already on the step grid (t_k = k dt): pitch [N m], surge [N], elevation [m]."""

    dt: float
    pitch: np.ndarray
    surge: np.ndarray
    elevation: np.ndarray

    def __post_init__(self):
        if not (self.pitch.shape == self.surge.shape == self.elevation.shape) or self.pitch.ndim != 1:
            raise ValueError("ExcitationSeries arrays must be 1-D and of equal length")


def excitation_from_elevation(hydro: HingeHydro, eta, dt: float, *, direction: float = 0.0,
                              ramp_time: float = 0.0, irf_duration: float = 40.0) -> ExcitationSeries:
    """Excitation from a measured elevation series at the flap, ``eta`` [m] at t_k = k dt [s].

    ``M(t_k) = ramp(t_k) dt sum_m f(m dt) eta(t_k - m dt)`` over |m dt| <= irf_duration
    [s], with the non-causal excitation kernel ``f(t) = (1/pi) int Re{X(w) e^{i w t}} dw``
    (:func:`oswec_ros.hydro.irf.excitation_irf`). The elevation is taken as 0
    outside the record, so the first and last ``irf_duration`` seconds feel its ends.
    """
    eta = np.asarray(eta, float)
    if eta.ndim != 1 or eta.size < 2 or not np.all(np.isfinite(eta)):
        raise ValueError("the elevation series must be a 1-D array of finite values [m]")
    m = int(round(irf_duration / dt))
    tau = dt * np.arange(-m, m + 1)
    r = ramp(dt * np.arange(eta.size), ramp_time)
    out = []
    for surge in (False, True):
        x = hydro.excitation_at(hydro.omega, direction, surge=surge)  # the database's own column
        ke = excitation_irf(hydro.omega, x, tau) * dt
        out.append(r * np.convolve(eta, ke, mode="full")[m:m + eta.size])
    return ExcitationSeries(dt=dt, pitch=out[0], surge=out[1], elevation=r * eta)


class _ComponentExcitation:
    """Excitation from wave components, synthesised chunk by chunk on the step grid."""

    def __init__(self, hydro: HingeHydro, wave: WaveField, dt: float):
        self.wave, self.dt = wave, dt
        carrier = wave.amplitude * np.exp(1j * wave.phase)
        self.phasor = carrier * hydro.excitation_at(wave.omega, wave.direction)
        self.phasor_s = carrier * hydro.excitation_at(wave.omega, wave.direction, surge=True)

    def chunk(self, c: int):
        t0 = c * CHUNK * self.dt
        pitch, surge = np.zeros(CHUNK), np.zeros(CHUNK)
        _synthesise(self.wave.omega, self.phasor, self.phasor_s, t0, self.dt, CHUNK, pitch, surge)
        r = ramp(t0 + self.dt * np.arange(CHUNK), self.wave.ramp_time)
        return r * pitch, r * surge


class _SeriesExcitation:
    def __init__(self, series: ExcitationSeries):
        self.series = series

    def chunk(self, c: int):
        s = slice(c * CHUNK, (c + 1) * CHUNK)
        pitch, surge = self.series.pitch[s], self.series.surge[s]
        if pitch.size < CHUNK:  # past the end: NaN makes the step report it
            pad = np.full(CHUNK - pitch.size, np.nan)
            pitch, surge = np.concatenate([pitch, pad]), np.concatenate([surge, pad])
        return pitch, surge


class _StillWater:
    def chunk(self, c: int):
        return np.zeros(CHUNK), np.zeros(CHUNK)


def _excitation_source(hydro, wave, dt):
    if wave is None:
        return _StillWater()
    if isinstance(wave, ExcitationSeries):
        if abs(wave.dt - dt) > 1e-12 * dt:
            raise ValueError(f"excitation series step {wave.dt} s differs from the simulation dt {dt} s")
        return _SeriesExcitation(wave)
    if isinstance(wave, WaveField):
        return _ComponentExcitation(hydro, wave, dt)
    raise TypeError(f"wave must be a WaveField, an ExcitationSeries or None, got {type(wave).__name__}")


def pto_lever_arm(hydro: HingeHydro) -> float:
    """Lever arm of the wave loads above the hinge [m], ``|sum X_pitch conj(X_surge)| / sum |X_surge|^2``.

    The excitation's centre of pressure (least squares over the hydro band), used to
    express the PTO and drag torques as surge forces; NaN without surge data.
    """
    xs = hydro.excitation_surge
    den = np.sum(np.abs(xs) ** 2)
    return float(abs(np.sum(hydro.excitation * np.conj(xs))) / den) if den > 0 else math.nan


# ------------------------------------------------------ radiation models
class _ConvolutionRadiation:
    """The memory integral on the step grid, past velocities in a ring buffer."""

    def __init__(self, kernel: RadiationKernel, pitch_rate0: float):
        self.kp = np.ascontiguousarray(kernel.pitch * kernel.dt)
        self.ks = np.ascontiguousarray(kernel.surge * kernel.dt)
        self.hist = np.zeros(self.kp.size)
        self.hist[0] = 0.5 * pitch_rate0  # trapezoid end weight of the first sample

    def advance(self, par, st, ist, f, fs, c, kk, u0, lim, out):
        return _advance(par, self.kp, self.ks, self.hist, st, ist, f, fs, c, kk, u0, lim, out)

    def run(self, par, st, ist, f, fs, offset, count, c, kk, u0, lim, out):
        return _run(par, self.kp, self.ks, self.hist, st, ist, f, fs, offset, count, c, kk, u0, lim, out)


class _StateSpaceRadiation:
    """K(t) ~ C exp(A t) B fitted to the kernels (:func:`oswec_ros.hydro.irf.fit_state_space`),
    pitch and surge block-diagonal, discretised with the trapezoidal (Tustin) rule."""

    def __init__(self, kernel: RadiationKernel, pitch_rate0: float):
        from scipy.linalg import block_diag

        t = kernel.dt * np.arange(kernel.pitch.size)
        self.fits = (fit_state_space(t, kernel.pitch), fit_state_space(t, kernel.surge))
        a = block_diag(*(f.A for f in self.fits))
        b = np.concatenate([f.B.ravel() for f in self.fits])
        n_p = self.fits[0].order
        self.cp = np.concatenate([self.fits[0].C.ravel(), np.zeros(b.size - n_p)])
        self.cs = np.concatenate([np.zeros(n_p), self.fits[1].C.ravel()])
        half = 0.5 * kernel.dt * a
        lhs = np.eye(b.size) - half
        self.m1 = np.ascontiguousarray(np.linalg.solve(lhs, np.eye(b.size) + half))
        self.m2 = np.linalg.solve(lhs, 0.5 * kernel.dt * b)
        self.x = np.zeros(b.size)

    def advance(self, par, st, ist, f, fs, c, kk, u0, lim, out):
        return _advance_ss(par, self.m1, self.m2, self.cp, self.cs, self.x, st, ist, f, fs, c, kk, u0, lim, out)

    def run(self, par, st, ist, f, fs, offset, count, c, kk, u0, lim, out):
        return _run_ss(par, self.m1, self.m2, self.cp, self.cs, self.x, st, ist, f, fs, offset, count,
                       c, kk, u0, lim, out)


RADIATION_MODELS = {"convolution": _ConvolutionRadiation, "state_space": _StateSpaceRadiation}


# ------------------------------------------------------------ simulator
_CAUSES = {
    _BAD_EXCITATION: "the excitation is not finite (NaN/inf in the wave data, or past the end of an "
                     "excitation series)",
    _SINGULAR: "the step equation is singular: the PTO command's stiffness/damping cancel the "
               "flap's inertia (command {cmd})",
    _NON_FINITE: "the state became NaN or infinite (command {cmd})",
    _BLOW_UP: "|pitch| exceeded max_pitch = {max_pitch:.3g} rad (unstable PTO command {cmd}, or a "
              "wave far outside linear theory)",
}


class FlapSimulator:
    """The flap's Cummins equation, one step at a time or a whole record.

    Parameters
    ----------
    hydro : HingeHydro            coefficients about the hinge (checked with :func:`check_hydro`)
    wave : WaveField | ExcitationSeries | None
        the sea at the flap (None: still water, e.g. a free decay)
    dt : float [s]                fixed time step
    pitch0, pitch_rate0 : initial pitch [rad] and pitch rate [rad/s]
    drag : float [N m s^2/rad^2]  quadratic viscous drag coefficient d (0 = off, as in the study)
    kernel : RadiationKernel      precomputed kernel to reuse across runs (must match dt)
    kernel_duration : float [s]   cap of the kernel length when it is computed here
    radiation : str               'convolution' (default: the kernel on the step grid) or
                                  'state_space' (a Hankel-SVD fit of the kernel, trapezoidal in time)
    max_pitch : float [rad]       blow-up threshold (pi/2: the flap lies flat)
    water_depth : float [m]       checked against the hydro's depth (default: the wave's)

    ``step(cmd)`` advances t_k -> t_{k+1} with the PTO command for step k and
    returns the :class:`StepOutput` at t_{k+1}; ``state`` is the current
    :class:`FlapState`; ``output`` the last StepOutput (at t = 0: the initial
    state before any PTO command). ``run(pto_model, n_steps)`` is the batch form.
    """

    def __init__(self, hydro: HingeHydro, wave: WaveField | ExcitationSeries | None = None, dt: float = 0.1,
                 *, pitch0: float = 0.0, pitch_rate0: float = 0.0, drag: float = 0.0,
                 kernel: RadiationKernel | None = None, kernel_duration: float = 60.0,
                 max_pitch: float = math.pi / 2, water_depth: float | None = None,
                 radiation: str = "convolution"):
        if radiation not in RADIATION_MODELS:
            raise ValueError(f"unknown radiation model {radiation!r}; known: {', '.join(RADIATION_MODELS)}")
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"time step dt must be > 0 [s], got {dt!r}")
        if not (drag >= 0 and math.isfinite(drag)):
            raise ValueError(f"drag coefficient must be >= 0 [N m s^2/rad^2], got {drag!r}")
        if not (math.isfinite(pitch0) and math.isfinite(pitch_rate0)) or abs(pitch0) > max_pitch:
            raise ValueError(f"initial state must be finite with |pitch0| <= {max_pitch} rad, "
                             f"got pitch0 = {pitch0!r}, pitch_rate0 = {pitch_rate0!r}")
        depth = water_depth if water_depth is not None else getattr(wave, "water_depth", None)
        check_hydro(hydro, depth)
        if kernel is None:
            kernel = radiation_kernel(hydro, dt, kernel_duration)
        elif abs(kernel.dt - dt) > 1e-12 * dt:
            raise ValueError(f"radiation kernel was sampled at dt = {kernel.dt} s, the simulation uses {dt} s")
        if isinstance(wave, WaveField):
            _check_wave_band(hydro, wave)
        check_time_step(hydro, dt, wave if isinstance(wave, WaveField) else None)
        self.hydro, self.wave, self.dt, self.kernel = hydro, wave, float(dt), kernel
        lever = pto_lever_arm(hydro)
        self._par = np.array([dt, hydro.inertia_hinge + hydro.added_mass_inf, hydro.inertia_hinge,
                              hydro.hydrostatic_stiffness, hydro.added_mass_surge_inf, drag,
                              1.0 / lever if lever > 0 else 0.0, hydro.flap_top_z - hydro.hinge_z,
                              max_pitch])
        self._radiation_model = RADIATION_MODELS[radiation]
        self._excitation = _excitation_source(hydro, wave, dt)
        self._chunk_index, self._chunk = -1, None
        self._reset(pitch0, pitch_rate0)

    # -- state
    def _reset(self, pitch0, pitch_rate0):
        self.radiation = self._radiation_model(self.kernel, pitch_rate0)
        self._ist = np.zeros(2, dtype=np.int64)
        f0, f0s = self._forcing(0)
        m = self._par[_P_M]
        a0 = (f0 - self._par[_P_C] * pitch0 - self._par[_P_DRAG] * pitch_rate0 * abs(pitch_rate0)) / m
        self._st = np.array([pitch0, pitch_rate0, a0, 0.0])
        self._row = np.empty(len(OUTPUT_FIELDS))
        _write_row(self._par, 0.0, pitch0, pitch_rate0, a0, f0, 0.0, f0s, 0.0, 0.0, self._row)
        self.initial_row = self._row.copy()
        self._output = self._as_output(self._row, 0)

    def _forcing(self, k: int):
        c, i = divmod(k, CHUNK)
        if c != self._chunk_index:
            self._chunk_index, self._chunk = c, self._excitation.chunk(c)
        return float(self._chunk[0][i]), float(self._chunk[1][i])

    @staticmethod
    def _as_output(row, step) -> StepOutput:
        vals = row.tolist()
        return StepOutput(vals[0], step, *vals[1:])

    @property
    def step_index(self) -> int:
        """Index k of the current state (t = k dt)."""
        return int(self._ist[0])

    @property
    def state(self) -> FlapState:
        st = self._st
        k = int(self._ist[0])
        return FlapState(k * self.dt, k, float(st[0]), float(st[1]), float(st[2]))

    @property
    def output(self) -> StepOutput:
        return self._output

    # -- stepping
    def step(self, cmd: PtoCommand) -> StepOutput:
        """Advance one step with ``cmd`` (the PTO command for the current step) -> StepOutput at t_{k+1}."""
        if not isinstance(cmd, PtoCommand):
            raise TypeError(f"step() needs a PtoCommand, got {type(cmd).__name__}")
        k = int(self._ist[0])
        f, fs = self._forcing(k + 1)
        status = self.radiation.advance(self._par, self._st, self._ist, f, fs, cmd.damping, cmd.stiffness,
                                        cmd.torque_offset, cmd.torque_limit, self._row)
        if status != _OK:
            self._fail(k + 1, status, cmd)
        self._output = self._as_output(self._row, k + 1)
        return self._output

    def run(self, pto_model: PtoModel, n_steps: int, sea_state: WaveField | None = None,
            progress: Callable[[int], None] | None = None) -> np.ndarray:
        """Advance ``n_steps`` steps under ``pto_model``; rows (n_steps, len(OUTPUT_FIELDS)).

        A law with a fixed command runs in compiled code chunk by chunk; any other
        law is asked for a command every step, exactly as the step API would be.
        ``sea_state`` (default: the simulated wave) is passed to the law;
        ``progress(n_done)`` is called after each chunk.
        """
        if n_steps < 0:
            raise ValueError(f"n_steps must be >= 0, got {n_steps}")
        sea_state = self.wave if sea_state is None and isinstance(self.wave, WaveField) else sea_state
        cmd = fixed_command(pto_model, sea_state)
        rows = np.empty((n_steps, len(OUTPUT_FIELDS)))
        done = 0
        while done < n_steps:
            k = int(self._ist[0]) + 1  # index of the first end-of-step excitation needed
            c, offset = divmod(k, CHUNK)
            count = min(n_steps - done, CHUNK - offset)
            if cmd is None:
                self._run_stateful(pto_model, sea_state, count, rows[done:done + count])
            else:
                self._forcing(k)  # load chunk c
                f, fs = self._chunk
                n_ok, status = self.radiation.run(self._par, self._st, self._ist, f, fs, offset, count,
                                                  cmd.damping, cmd.stiffness, cmd.torque_offset,
                                                  cmd.torque_limit, rows[done:done + count])
                if status != _OK:
                    self._fail(k + n_ok, status, cmd)
            done += count
            if progress is not None:
                progress(done)
        if n_steps:
            self._row[:] = rows[-1]
            self._output = self._as_output(self._row, int(self._ist[0]))
        return rows

    def _run_stateful(self, pto_model, sea_state, count, rows):
        for i in range(count):
            self.step(pto_model.command(self.state, sea_state))
            rows[i] = self._row

    def _fail(self, step, status, cmd):
        cause = _CAUSES[status].format(cmd=cmd, max_pitch=self._par[_P_MAX_PITCH])
        raise DivergenceError(step, step * self.dt, cause)


# ------------------------------------------------------ analytic hydro
def analytic_hydro(*, inertia: float = 5.0e6, added_mass_inf: float = 17.0e6,
                   stiffness: float = 6.44e6, radiation_gain: float = 40.0e6,
                   radiation_frequency: float = 1.0, radiation_decay: float = 0.8,
                   lever: float = 5.0, water_depth: float = 10.9, rho: float = 1000.0,
                   g: float = 9.81, flap_width: float = 18.0, hinge_z: float = -8.9,
                   flap_top_z: float = 2.1, omega=None) -> HingeHydro:
    """A HingeHydro with exact closed forms, for tests, demos and benchmarks (not a real flap).

    Radiation: the second-order model ``K^(s) = alpha s / (s^2 + 2 beta s + w0^2)``
    (alpha = ``radiation_gain`` [N m s/rad ... per s], w0 = ``radiation_frequency``
    [rad/s], beta = ``radiation_decay`` [1/s]), so that
    ``B(w) + i w (A(w) - A_inf) = K^(i w)`` holds exactly (Kramers-Kronig/Ogilvie),
    ``K(t) = alpha (p1 e^{p1 t} - p2 e^{p2 t}) / (p1 - p2)`` with p1,2 the poles.
    Excitation from the 2-D Haskind relation of a flap radiating to both sides,
    ``|X| = sqrt(2 rho g c_g W B)``, real and positive (in phase with the
    elevation at the flap). Surge coefficients: pitch ones over ``lever`` [m].
    Default numbers are of the order of the WEC-Sim flap's.
    """
    from .waves import group_velocity

    w = np.linspace(0.02, 30.0, 1500) if omega is None else np.asarray(omega, float)
    kr = radiation_gain * 1j * w / ((1j * w) ** 2 + 2 * radiation_decay * 1j * w + radiation_frequency**2)
    b = kr.real
    a = added_mass_inf + kr.imag / w
    x = np.sqrt(2.0 * rho * g * group_velocity(w, water_depth, g) * flap_width * b)[:, None] + 0j
    return HingeHydro(
        omega=w, added_mass=a, radiation_damping=b, added_mass_inf=added_mass_inf,
        excitation=x, wave_direction=np.array([0.0]), added_mass_surge=a / lever,
        radiation_damping_surge=b / lever, added_mass_surge_inf=added_mass_inf / lever,
        excitation_surge=x / lever, hydrostatic_stiffness=stiffness, inertia_hinge=inertia,
        water_depth=water_depth, rho=rho, g=g, flap_width=flap_width, hinge_z=hinge_z,
        flap_top_z=flap_top_z,
        meta={"source": "analytic second-order radiation model", "dof": "pitch",
              "radiation_poles": np.roots([1.0, 2 * radiation_decay, radiation_frequency**2]).tolist(),
              "radiation_gain": radiation_gain},
    )


def analytic_kernel(hydro: HingeHydro, t):
    """K(t) of an :func:`analytic_hydro` database [N m/rad/s per s], from its poles."""
    p1, p2 = hydro.meta["radiation_poles"]
    t = np.asarray(t, float)
    return (hydro.meta["radiation_gain"] * (p1 * np.exp(p1 * t) - p2 * np.exp(p2 * t)) / (p1 - p2)).real
