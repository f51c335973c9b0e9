"""Impulse response functions from frequency-domain coefficients (numpy).

- :func:`radiation_irf`: the radiation memory kernel
  ``K(t) = (2/pi) int_0^inf B(w) cos(w t) dw``. ``B`` is the one damping curve of
  :mod:`oswec_ros.hydro.interpolate` on a fine grid: from ``B(0) = 0`` and, by default,
  past the last BEM frequency with its power-law tail (a BEM band cut at 5 rad/s still holds
  ~10 % of the peak damping of the flap; ignoring it spoils the Ogilvie round trip by ~5 %
  at high frequency).
- :func:`ogilvie_added_mass` / :func:`ogilvie_damping`: the round trip back
  to the frequency domain, ``A(w) = A_inf - (1/w) int_0^T K sin(w t) dt`` and
  ``B(w) = int_0^T K cos(w t) dt``; :func:`ogilvie_round_trip` compares them
  with the BEM values.
- :func:`excitation_irf`: the non-causal excitation kernel
  ``f(t) = (1/pi) int_0^inf Re{X(w) e^{i w t}} dw`` (``e^{+i w t}``
  convention, as WEC-Sim's BEMIO).
- :func:`fit_state_space`: a Hankel-SVD (ERA / Kung) realisation
  ``K(t) ~ C exp(A t) B`` of a kernel, as BEMIO's ``radiationIRFSS``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy import trapezoid

from .interpolate import Curve

#: default frequency the damping tail is extended to [rad/s]
OMEGA_TAIL = 20.0


def fine_damping(omega, damping, *, n_fine: int = 4000, tail: bool = True,
                 omega_tail: float = OMEGA_TAIL):
    """``(w, B)`` on a fine grid from 0 to the band's top or ``omega_tail`` [rad/s], B from the one
    damping curve of :mod:`oswec_ros.hydro.interpolate` (B(0) = 0, a cubic spline in the band, the
    power-law tail above it with ``tail``)."""
    omega = np.asarray(omega, float)
    w_end = max(omega_tail, omega[-1]) if tail else omega[-1]
    w = np.linspace(0.0, w_end, n_fine)
    return w, Curve(omega, np.asarray(damping, float), "damping", tail=tail)(w)


def _trapezoid_weights(x):
    """Weights q such that ``q @ f(x)`` is the trapezoid rule on the grid x."""
    dx = np.diff(x)
    q = np.zeros_like(x)
    q[:-1] += dx / 2
    q[1:] += dx / 2
    return q


def radiation_irf(omega, damping, t, *, n_fine: int = 4000, tail: bool = True,
                  omega_tail: float = OMEGA_TAIL):
    """Radiation memory kernel ``K(t) = (2/pi) int_0^inf B(w) cos(w t) dw``.

    omega [rad/s], damping B [N m s/rad] (or [N s/rad] for a coupling term),
    t [s] -> K [N m/rad/s] (the units of B per second). ``B`` is interpolated on
    a fine grid from 0 (B(0) = 0) and, with ``tail=True``, extended with a
    fitted power law from the last frequency to ``omega_tail`` [rad/s].
    ``damping`` may be (nw, m) for m kernels at once -> K (nt, m).
    """
    damping = np.asarray(damping, float)
    cols = damping.reshape(len(damping), -1)
    fine = [fine_damping(omega, cols[:, j], n_fine=n_fine, tail=tail, omega_tail=omega_tail) for j in range(cols.shape[1])]
    w = fine[0][0]
    bq = np.stack([b for _, b in fine], axis=1) * _trapezoid_weights(w)[:, None] * (2.0 / np.pi)
    t = np.asarray(t, float)
    flat = t.ravel()
    out = np.empty((flat.size, cols.shape[1]))
    for i in range(0, flat.size, 512):  # chunks bound the (nt, nw) temporary
        out[i:i + 512] = np.cos(np.outer(flat[i:i + 512], w)) @ bq
    if damping.ndim == 1:
        return out[:, 0].reshape(t.shape)
    return out.reshape(t.shape + (cols.shape[1],))


def _sin_cos_transform(t, k, omega, kind):
    t = np.asarray(t, float)
    k = np.asarray(k, float)
    out = np.empty(len(omega))
    trig = np.sin if kind == "sin" else np.cos
    for i, om in enumerate(np.asarray(omega, float)):
        out[i] = trapezoid(k * trig(om * t), t)
    return out


def ogilvie_added_mass(t, k, omega, added_mass_inf):
    """``A(w) = A_inf - (1/w) int_0^T K(t) sin(w t) dt`` (Ogilvie 1964)."""
    omega = np.asarray(omega, float)
    return added_mass_inf - _sin_cos_transform(t, k, omega, "sin") / omega


def ogilvie_damping(t, k, omega):
    """``B(w) = int_0^T K(t) cos(w t) dt``."""
    return _sin_cos_transform(t, k, omega, "cos")


def ogilvie_added_mass_inf(t, k, omega, added_mass):
    """``A_inf`` estimated at each frequency, ``A(w) + (1/w) int K sin`` (as BEMIO does
    for codes without an infinite-frequency solution); its spread tells the kernel's quality."""
    omega = np.asarray(omega, float)
    return np.asarray(added_mass, float) + _sin_cos_transform(t, k, omega, "sin") / omega


@dataclass(frozen=True)
class RoundTrip:
    """Ogilvie round trip of a kernel against the BEM values it came from.

    ``error_added_mass`` = max |A_rt - A| / max |A|, ``error_damping`` =
    max |B_rt - B| / max |B| over the BEM band (fractions, not percent);
    ``added_mass_inf_estimates`` are the per-frequency A_inf estimates.
    """

    omega: np.ndarray
    added_mass: np.ndarray
    damping: np.ndarray
    error_added_mass: float
    error_damping: float
    added_mass_inf_estimates: np.ndarray


def ogilvie_round_trip(t, k, omega, added_mass, damping, added_mass_inf) -> RoundTrip:
    a_rt = ogilvie_added_mass(t, k, omega, added_mass_inf)
    b_rt = ogilvie_damping(t, k, omega)
    a = np.asarray(added_mass, float)
    b = np.asarray(damping, float)
    ea = float(np.max(np.abs(a_rt - a)) / max(np.max(np.abs(a)), 1e-300))
    eb = float(np.max(np.abs(b_rt - b)) / max(np.max(np.abs(b)), 1e-300))
    return RoundTrip(np.asarray(omega, float), a_rt, b_rt, ea, eb,
                     ogilvie_added_mass_inf(t, k, omega, a))


def excitation_irf(omega, excitation, t, *, n_fine: int = 2000):
    """Excitation kernel ``f(t) = (1/pi) int Re{X(w) e^{i w t}} dw`` over the BEM band.

    ``excitation`` (nw,) or (nw, nb) complex in the ``e^{+i w t}`` convention
    [N m/m or N/m]; t [s] (negative values allowed: the kernel is non-causal)
    -> f (nt,) or (nt, nb) [N m/(m s)]. X is the excitation curve of
    :mod:`oswec_ros.hydro.interpolate` on ``n_fine`` points over [w_min, w_max].
    """
    omega = np.asarray(omega, float)
    x = np.asarray(excitation)
    squeeze = x.ndim == 1
    x = x.reshape(len(omega), -1)
    w = np.linspace(omega[0], omega[-1], n_fine)
    xw = Curve(omega, x, "excitation")(w) * (_trapezoid_weights(w)[:, None] / np.pi)
    t = np.asarray(t, float)
    wt = np.outer(t, w)
    out = np.cos(wt) @ xw.real - np.sin(wt) @ xw.imag
    return out[:, 0] if squeeze else out


# ------------------------------------------------------------ state space
@dataclass(frozen=True)
class StateSpace:
    """``K(t) ~ C exp(A t) B`` (+ D delta, D = 0 here), continuous time.

    A (n, n) [1/s], B (n, 1), C (1, n) [units of K], order n, ``r2`` the
    coefficient of determination of the fit on the sampled kernel, ``stable``
    whether every eigenvalue of A has a negative real part.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: float
    order: int
    r2: float
    stable: bool

    def impulse_response(self, t):
        """``C exp(A t) B`` at times t [s] (by the eigen-decomposition of A)."""
        t = np.asarray(t, float)
        if self.order == 0:
            return np.zeros_like(t)
        lam, v = np.linalg.eig(self.A)
        left = (self.C @ v).ravel()
        right = np.linalg.solve(v, self.B).ravel()
        return np.real(np.exp(np.outer(t, lam)) @ (left * right))


def fit_state_space(t, k, *, max_order: int = 12, r2_target: float = 0.999,
                    dt: float | None = None) -> StateSpace:
    """Realise a sampled kernel as a continuous state-space model (ERA / Kung).

    The kernel is resampled at ``dt`` (default: 120 samples over the record),
    a Hankel matrix of the samples is factored by SVD, and the order is raised
    from 2 until the fit's R^2 reaches ``r2_target`` or ``max_order``.
    Unstable or complex realisations are skipped. A zero kernel gives order 0.
    """
    t = np.asarray(t, float)
    k = np.asarray(k, float)
    scale = np.max(np.abs(k))
    if scale == 0 or not np.isfinite(scale):
        z = np.zeros((0, 0))
        return StateSpace(z, np.zeros((0, 1)), np.zeros((1, 0)), 0.0, 0, 1.0, True)
    if dt is None:
        dt = (t[-1] - t[0]) / 120
    ts = np.arange(t[0], t[-1] + 1e-12, dt)
    ks = np.interp(ts, t, k) / scale
    m = (len(ks) - 1) // 2
    h0 = np.array([ks[i:i + m] for i in range(m)])
    h1 = np.array([ks[i + 1:i + 1 + m] for i in range(m)])
    u, s, vt = np.linalg.svd(h0, full_matrices=False)
    denom = np.sum((ks - ks.mean()) ** 2)
    best = None
    for n in range(2, max_order + 1):
        if s[n - 1] <= s[0] * 1e-12:
            break
        s_half = np.sqrt(s[:n])
        ad = (u[:, :n] / s_half).T @ h1 @ (vt[:n].T / s_half)
        bd = (s_half[:, None] * vt[:n])[:, :1]
        cd = (u[:, :n] * s_half)[:1, :]
        ev = np.linalg.eigvals(ad)
        if np.any(np.abs(ev) >= 1.0) or np.any((np.abs(ev.imag) < 1e-12) & (ev.real <= 0)):
            continue
        vec = np.linalg.eig(ad)[1]
        a = (vec * (np.log(ev.astype(complex)) / dt)) @ np.linalg.inv(vec)  # principal matrix log / dt
        if np.max(np.abs(np.imag(a))) > 1e-8 * max(1.0, np.max(np.abs(a))):
            continue
        a = np.real(a)
        fit = np.empty(len(ks))
        x = bd[:, 0]
        for i in range(len(ks)):  # Markov parameters cd ad^i bd
            fit[i] = cd[0] @ x
            x = ad @ x
        r2 = 1.0 - np.sum((ks - fit) ** 2) / denom
        cand = StateSpace(a, bd, cd * scale, 0.0, n, float(r2), bool(np.all(np.linalg.eigvals(a).real < 0)))
        if best is None or cand.r2 > best.r2:
            best = cand
        if r2 >= r2_target:
            break
    if best is None:
        raise ValueError("fit_state_space: no stable realisation found up to order "
                         f"{max_order}; check the kernel")
    return best
