"""Model predictive control: receding-horizon maximisation of the absorbed energy (no ROS).

Model (continuous, then discretised exactly with the torque held over each step):
x = [theta, theta', z] with z the radiation states of the plant's state-space fit
(``K(t) ~ C e^{At} B``, :func:`oswec_ros.hydro.irf.fit_state_space`):

    theta'' = (-C_h theta - C z + f + u) / (I_h + A_inf),   z' = A z + B theta'

Every step the controller

1. estimates the state and the excitation torque f with a steady-state Kalman filter
   on the pitch and pitch rate, f modelled as a lightly damped oscillator at the
   sea's peak frequency driven by white noise (Fusco & Ringwood, "A simple and effective
   real-time controller for wave energy converters", IEEE TSE 4, 2013);
2. predicts f over the horizon with an autoregressive model fitted by least squares
   to the estimates (Fusco & Ringwood, "Short-term wave forecasting for real-time
   control of wave energy converters", IEEE TSE 1, 2010); until enough history is
   there, the filter's own oscillator predicts;
3. solves the QP over the horizon's torques U (held per step):

       min  sum_j u_j (theta_{j+1} - theta_j) + r dt sum_j u_j^2 + rho sum_j s_j
       s.t. |u_j| <= torque_limit,  |theta_{j+1}| <= stroke_limit + s_j,  s_j >= 0,
            (passive=True)  u_j sign(v_j^) <= 0

   where ``-u_j (theta_{j+1} - theta_j)`` is exactly the energy absorbed in step j,
   the small penalty r makes the problem strictly convex (Cretel et al., IFAC 2011),
   the stroke is a soft constraint with an exact penalty rho (so the QP is always
   feasible) and the optional passivity constraint is linearised on the rates v^ of
   the previous solution; then applies u_0.

Solver: OSQP (Stellato et al., Math. Prog. Comp. 12, 2020): a sparse, warm-started,
division-free ADMM QP solver, set up once (only the linear term and the bounds change
between steps), millisecond solves for this size, no licence, a plain PyPI wheel.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import osqp
from scipy import sparse
from scipy.linalg import expm, solve_discrete_are

from .base import Controller


def _discretise(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of x' = a x + b u."""
    n, m = a.shape[0], b.shape[1]
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = a, b
    e = expm(block * dt)
    return e[:n, :n], e[:n, n:]


def plant_matrices(plant, omega_f: float, zeta_f: float, sigma_f: float):
    """Continuous (a, b) of [theta, theta', z, f/sigma_f, f'/(sigma_f omega_f)] with input u."""
    ss = plant.radiation
    nr = ss.order
    n = 2 + nr + 2
    a = np.zeros((n, n))
    m = plant.inertia
    a[0, 1] = 1.0
    a[1, 0] = -plant.stiffness / m
    a[1, 2:2 + nr] = -np.asarray(ss.C).ravel() / m
    a[1, 2 + nr] = sigma_f / m
    a[2:2 + nr, 2:2 + nr] = ss.A
    a[2:2 + nr, 1] = np.asarray(ss.B).ravel()
    i = 2 + nr  # f~' = w g~, g~' = -w f~ - 2 zeta w g~ (+ noise)
    a[i, i + 1] = omega_f
    a[i + 1, i] = -omega_f
    a[i + 1, i + 1] = -2.0 * zeta_f * omega_f
    b = np.zeros((n, 1))
    b[1, 0] = 1.0 / m
    return a, b


class ExcitationPredictor:
    """Autoregressive prediction of a sampled signal: order ``order``, fitted by (ridge) least
    squares on the last ``window`` samples every ``refit`` samples."""

    def __init__(self, order: int, window: int, refit: int):
        self.order, self.window, self.refit = order, window, refit
        self.history: deque[float] = deque(maxlen=window)
        self.coefficients: np.ndarray | None = None
        self._since_fit = 0

    def append(self, value: float) -> None:
        self.history.append(value)
        self._since_fit += 1
        if len(self.history) == self.window and (self.coefficients is None or self._since_fit >= self.refit):
            self._fit()

    def _fit(self) -> None:
        h = np.asarray(self.history)
        p = self.order
        lags = np.column_stack([h[p - i - 1:h.size - i - 1] for i in range(p)])
        target = h[p:]
        ridge = 1e-8 * np.trace(lags.T @ lags) / p
        self.coefficients = np.linalg.solve(lags.T @ lags + ridge * np.eye(p), lags.T @ target)
        self._since_fit = 0

    def predict(self, n: int) -> np.ndarray | None:
        """The next ``n`` values, or None before the first fit."""
        if self.coefficients is None:
            return None
        buf = list(self.history)[-self.order:][::-1]  # newest first
        out = np.empty(n)
        for k in range(n):
            out[k] = float(np.dot(self.coefficients, buf))
            buf = [out[k]] + buf[:-1]
        return out


class MPC(Controller):
    """Receding-horizon energy-maximising MPC (see the module docstring).

    horizon [s] (rounded to steps); torque_penalty [-]: r as a fraction of 1/(2 max B);
    passive: add the linearised passivity constraint; ar_order [-], ar_window [s]: the
    AR predictor; filter_damping [-]: damping ratio of the filter's excitation oscillator.
    Limits are the plant's (``plant.limits``).
    """

    name = "mpc"

    def __init__(self, horizon: float = 5.0, torque_penalty: float = 0.05, passive: bool = False,
                 ar_order: int = 16, ar_window: float = 60.0, filter_damping: float = 0.2, **params):
        super().__init__(**params)
        if not horizon > 0:
            raise ValueError(f"mpc: horizon must be > 0 [s], got {horizon!r}")
        if not torque_penalty > 0:
            raise ValueError(f"mpc: torque_penalty must be > 0 [-], got {torque_penalty!r}")
        self.horizon, self.torque_penalty, self.passive = float(horizon), float(torque_penalty), bool(passive)
        self.ar_order, self.ar_window, self.filter_damping = int(ar_order), float(ar_window), float(filter_damping)

    # ---------------------------------------------------------------- set-up
    def reset(self, plant) -> None:
        super().reset(plant)
        sea = plant.require_sea_state()
        dt = plant.dt
        self.n = max(2, int(round(self.horizon / dt)))
        self.omega_f = 2.0 * math.pi / sea.tp
        x_amp = np.abs(plant.hydro.excitation_at(sea.omega, sea.direction) * sea.amplitude)
        self.sigma_f = float(math.sqrt(np.sum(x_amp**2) / 2.0))
        a, b = plant_matrices(plant, self.omega_f, self.filter_damping, self.sigma_f)
        self.ad, self.bd = _discretise(a, b, dt)
        self.nx = 2 + plant.radiation.order  # flap + radiation states
        self._setup_filter()
        self._setup_prediction()
        self._setup_qp()
        self.predictor = ExcitationPredictor(self.ar_order, max(2 * self.ar_order, int(round(self.ar_window / dt))),
                                             refit=max(1, int(round(1.0 / dt))))
        self.xhat = np.zeros(self.ad.shape[0])
        self._rates = np.zeros(self.n)

    def _setup_filter(self) -> None:
        n = self.ad.shape[0]
        h = np.zeros((2, n))
        h[0, 0] = h[1, 1] = 1.0
        q = np.zeros((n, n))
        q[:self.nx, :self.nx] = np.eye(self.nx) * 1e-10  # small model error on the flap states
        zeta, w, dt = self.filter_damping, self.omega_f, self.plant.dt
        q[-1, -1] = 4.0 * zeta * w * dt  # stationary unit variance of the normalised oscillator
        r = np.diag([1e-6**2, 1e-5**2])
        p = solve_discrete_are(self.ad.T, h.T, q, r)
        self.h = h
        self.gain = p @ h.T @ np.linalg.inv(h @ p @ h.T + r)

    def _setup_prediction(self) -> None:
        """theta_{1..N} = free(x0, f) + G U, for the flap model with f and u held per step."""
        nx, n = self.nx, self.n
        phi, gam = self.ad[:nx, :nx], self.bd[:nx, :]
        powers = [np.eye(nx)]
        for _ in range(n):
            powers.append(phi @ powers[-1])
        self.powers = np.array(powers[1:])                     # Phi^k, k = 1..N
        impulse = np.array([(p @ gam)[:, 0] for p in powers[:n]])  # Phi^k Gamma, k = 0..N-1
        self.impulse = impulse
        g = np.zeros((n, n))
        for k in range(n):
            g[k, :k + 1] = impulse[k::-1, 0]                   # theta_{k+1} from u_0..u_k
        self.g_theta = g
        diff = np.eye(n) - np.eye(n, k=-1)                     # theta_{j+1} - theta_j
        self.diff = diff

    def _setup_qp(self) -> None:
        n, lim = self.n, self.plant.limits
        b_max = float(np.max(self.plant.hydro.radiation_damping))
        self.r = self.torque_penalty / (2.0 * b_max)
        self.u_scale = self.sigma_f                             # torques solved for in units of sigma_f
        self.cost_scale = self.u_scale * 0.1                    # [J]: sigma_f over 0.1 rad
        dg = self.diff @ self.g_theta
        p_uu = (dg + dg.T) + 2.0 * self.r * self.plant.dt * np.eye(n)
        w, v = np.linalg.eigh(p_uu)
        p_uu = (v * np.maximum(w, 1e-9 * w.max())) @ v.T      # symmetric positive definite
        self.stroke = lim.stroke_limit if math.isfinite(lim.stroke_limit) else None
        tl = lim.torque_limit / self.u_scale
        self.u_bounds = (np.full(n, -tl), np.full(n, tl))
        scale = self.u_scale**2 / self.cost_scale
        if self.stroke is None:
            p = sparse.csc_matrix(np.triu(p_uu * scale))
            a = sparse.eye(n, format="csc")
        else:
            p = sparse.block_diag([np.triu(p_uu * scale), sparse.csc_matrix((n, n))], format="csc")
            gt = self.g_theta * self.u_scale
            a = sparse.vstack([sparse.hstack([sparse.eye(n), sparse.csc_matrix((n, n))]),
                               sparse.hstack([gt, -sparse.eye(n)]),
                               sparse.hstack([gt, sparse.eye(n)]),
                               sparse.hstack([sparse.csc_matrix((n, n)), sparse.eye(n)])], format="csc")
            # exact penalty: a slack [rad] costs more than any torque can gain over it
            rho = 10.0 * max(self.plant.stiffness, self.plant.inertia * self.omega_f**2, 1.0)
            self.slack_cost = np.full(n, rho / self.cost_scale)
        self.solver = osqp.OSQP()
        q, l, u = self._linear_terms(np.zeros(self.nx), 0.0, np.zeros(n), self.u_bounds)
        # 1e-4 and 500 iterations: the absorbed power is that of 1e-5 / 4000 to 0.1 %, at a third of
        # the time, and the worst step is bounded (benchmarks/bench_control.py, docs/control.md)
        self.solver.setup(P=p, q=q, A=a, l=l, u=u, verbose=False, warm_starting=True, polishing=False,
                          eps_abs=1e-4, eps_rel=1e-4, max_iter=500)

    # --------------------------------------------------------------- stepping
    def _linear_terms(self, x0: np.ndarray, theta0: float, f: np.ndarray, u_bounds):
        """(q, l, u) of the QP for the flap state x0 and the excitation f_j held per step."""
        n = self.n
        free = self.powers[:, 0, :] @ x0 + self.g_theta @ f    # theta_{k+1} with U = 0
        q = self.diff @ free
        q[0] -= theta0
        q = q * self.u_scale / self.cost_scale
        lo, hi = u_bounds
        if self.stroke is None:
            return q, lo, hi
        s, inf = self.stroke, np.full(n, np.inf)
        q = np.concatenate([q, self.slack_cost])
        l = np.concatenate([lo, -inf, -s - free, np.zeros(n)])
        u = np.concatenate([hi, s - free, inf, inf])
        return q, l, u

    def _estimate(self, obs) -> None:
        y = np.array([obs.pitch, obs.pitch_rate])
        self.xhat = self.xhat + self.gain @ (y - self.h @ self.xhat)
        self.predictor.append(self.xhat[self.nx] * self.sigma_f)

    def _excitation_forecast(self) -> np.ndarray:
        """f [N m] held over each step of the horizon (mean of the step's two ends)."""
        ar = self.predictor.predict(self.n)
        now = self.xhat[self.nx] * self.sigma_f
        if ar is None:  # the filter's oscillator, free-running
            osc = self.ad[self.nx:, self.nx:]
            states, e = [], self.xhat[self.nx:]
            for _ in range(self.n):
                e = osc @ e
                states.append(e[0])
            ar = np.asarray(states) * self.sigma_f
        ends = np.concatenate([[now], ar])
        return 0.5 * (ends[:-1] + ends[1:])

    def _bounds(self):
        lo, hi = (b.copy() for b in self.u_bounds)
        if self.passive:  # u_j v_j <= 0 on the previous solution's rates
            lo[self._rates < 0] = 0.0
            hi[self._rates > 0] = 0.0
        return lo, hi

    def command(self, obs) -> float:
        self._estimate(obs)
        x0 = self.xhat[:self.nx].copy()
        x0[0], x0[1] = obs.pitch, obs.pitch_rate
        f = self._excitation_forecast()
        q, l, u = self._linear_terms(x0, obs.pitch, f, self._bounds())
        self.solver.update(q=q, l=l, u=u)
        res = self.solver.solve(raise_error=False)
        ok = res.x is not None and np.all(np.isfinite(res.x))
        u_opt = res.x[:self.n] * self.u_scale if ok else np.zeros(self.n)
        theta = self.powers[:, 0, :] @ x0 + self.g_theta @ (u_opt + f)
        steps = np.diff(np.concatenate([[obs.pitch], theta]))  # theta_{j+1} - theta_j
        self._rates = np.concatenate([steps[1:], steps[-1:]])  # as seen from the next step
        limit = self.plant.limits.torque_limit
        torque = float(np.clip(u_opt[0], -limit, limit))
        self.xhat = self.ad @ self.xhat + self.bd[:, 0] * torque
        return torque
