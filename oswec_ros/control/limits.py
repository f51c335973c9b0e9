"""Theoretical limits of the mean absorbed power in a sea state (linear model, no ROS).

- :func:`unconstrained_limit`: the optimum of any controller without limits, component by
  component ``|X(w_j) a_j|^2 / (8 B(w_j))`` (Falnes 2002, eq. 6.43), summed over the sea's
  components (i.e. ``int |X|^2 S / (4 B) dw``).
- :func:`constrained_bound`: the same with the torque and stroke limits, a small
  pseudo-spectral optimisation in the manner of WecOptTool (Coe et al., 2020): the
  decision variables are the complex pitch-rate amplitudes V_j on a harmonic grid
  w_j = j w_f (w_f = 2 pi / the collocation window, the sea's components moved to the
  nearest harmonic; up to 4 times the peak frequency, so that a saturated,
  non-sinusoidal torque is representable); the mean power ``sum_j (Re(F_j conj V_j) - B_j |V_j|^2) / 2`` is
  concave, the torque ``u(t) = Re sum (Z_i V_j - F_j) e^{i w_j t}`` and the pitch
  ``Re sum V_j / (i w_j) e^{i w_j t}`` are linear in V and bounded at collocation
  instants over the scoring window, so the bound is one convex QP (OSQP). Limits held
  only at the collocation instants make it a relaxation: an upper bound of what a
  controller that respects the limits can absorb in the linear, steady-state model.
"""

from __future__ import annotations

import math

import numpy as np
import osqp
from scipy import sparse

from ..frequency import intrinsic_impedance

MAX_COLLOCATION = 2400  # instants
HARMONIC_SPAN = 4.0     # highest harmonic / peak frequency


def _forcing(hydro, sea):
    """(F_j [N m] complex with the phases, B_j [N m s/rad], Z_j [N m s/rad]) of the sea's components."""
    omega = np.asarray(sea.omega, float)
    f = hydro.excitation_at(omega, sea.direction) * sea.amplitude * np.exp(1j * np.asarray(sea.phase, float))
    return f, hydro.damping_at(omega), intrinsic_impedance(hydro, omega)


def unconstrained_limit(hydro, sea) -> float:
    """Mean absorbed power [W] of the optimal unconstrained controller, sum |X a|^2 / (8 B)."""
    f, b, _ = _forcing(hydro, sea)
    return float(np.sum(np.abs(f) ** 2 / (8.0 * b)))


def constrained_bound(hydro, sea, *, torque_limit: float = math.inf, stroke_limit: float = math.inf,
                      window: tuple[float, float] = (0.0, 600.0)) -> float:
    """Upper bound [W] of the mean absorbed power under |torque| <= torque_limit [N m] and
    |pitch| <= stroke_limit [rad] (see the module docstring); ``window`` [s]: the collocation span
    (one period for a regular wave)."""
    if not (math.isfinite(torque_limit) or math.isfinite(stroke_limit)):
        return unconstrained_limit(hydro, sea)
    omega, f = _harmonic_grid(hydro, sea, window)
    b = hydro.damping_at(omega)
    z = intrinsic_impedance(hydro, omega)
    t = _collocation(omega, window)
    vs = float(np.max(np.abs(f) / (2.0 * b)))  # rate scale [rad/s]
    e = np.exp(1j * np.outer(t, omega))         # Re(c e^{iwt}) = Re(c) cos - Im(c) sin
    n = omega.size
    rows, lo, hi = [], [], []
    if math.isfinite(torque_limit):
        rows.append(_real_rows(e * z, vs))
        u0 = np.real(e @ f)
        lo.append(-torque_limit + u0)
        hi.append(torque_limit + u0)
    if math.isfinite(stroke_limit):
        rows.append(_real_rows(e / (1j * omega), vs))
        lo.append(np.full(t.size, -stroke_limit))
        hi.append(np.full(t.size, stroke_limit))
    # minimise -P: 1/2 y' P y + q' y with V = vs (y_re + i y_im)
    p_scale = float(np.sum(np.abs(f) ** 2 / (8.0 * b)))
    p = sparse.diags(np.concatenate([b, b]) * vs**2 / p_scale, format="csc")
    q = -0.5 * vs * np.concatenate([f.real, f.imag]) / p_scale
    solver = osqp.OSQP()
    solver.setup(P=p, q=q, A=sparse.csc_matrix(np.vstack(rows)), l=np.concatenate(lo), u=np.concatenate(hi),
                 verbose=False, eps_abs=1e-7, eps_rel=1e-7, max_iter=20000, polishing=True)
    res = solver.solve(raise_error=False)
    if res.x is None or not np.all(np.isfinite(res.x)):
        raise RuntimeError(f"constrained_bound: the QP failed ({res.info.status})")
    y = res.x[:n] + 1j * res.x[n:]
    v = vs * y
    return float(np.sum(np.real(f * np.conj(v)) - b * np.abs(v) ** 2) / 2.0)


def _real_rows(c, vs):
    """Rows of Re(sum_j c_j V_j) in y = [Re V, Im V] / vs."""
    return vs * np.hstack([c.real, -c.imag])


def _harmonic_grid(hydro, sea, window):
    """(w_j [rad/s], F_j [N m]) on harmonics of 2 pi / window (of the wave's period for a regular
    wave), up to 4 times the highest wave frequency; the components at their nearest harmonic."""
    f_sea, _, _ = _forcing(hydro, sea)
    omega_sea = np.asarray(sea.omega, float)
    base = omega_sea[0] if omega_sea.size == 1 else 2.0 * math.pi / (window[1] - window[0])
    n_top = int(math.ceil(HARMONIC_SPAN * 2.0 * math.pi / sea.tp / base))
    omega = base * np.arange(1, n_top + 1)
    f = np.zeros(n_top, complex)
    index = np.rint(omega_sea / base).astype(int) - 1
    keep = (index >= 0) & (index < n_top)
    np.add.at(f, index[keep], f_sea[keep])
    return omega, f


def _collocation(omega, window):
    """Instants [s] over one fundamental period: 4 per shortest period, at most MAX_COLLOCATION."""
    period = 2.0 * math.pi / omega[0]
    n = min(MAX_COLLOCATION, max(64, int(4 * omega.size)))
    return window[0] * (omega.size > 1) + np.linspace(0.0, period, n, endpoint=False)
