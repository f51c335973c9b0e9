"""Power take-off (PTO) control laws at the hinge: pure classes, no ROS.

A control law turns the flap state (and, when it needs it, the sea state) into
an *impedance command* for the coming time step, :class:`ImpedanceCommand`. Inside
the step the simulator applies the torque on the flap

    M_pto(t) = clip(-(c theta'(t) + k theta(t)) + u0, -limit, +limit)   [N m]

at every integrator stage, so linear laws act without a sample delay; a
nonlinear law sends ``c = k = 0`` and its torque as ``u0`` (held over the step).

Sign convention: torques act ON the flap, pitch theta is positive when the flap
top moves towards +x; absorbed power is ``P = -M_pto theta'`` (see
:mod:`oswec_ros.power`), so a damper ``c > 0`` absorbs ``c theta'^2 > 0``.

Every law has ``name`` (the ROS message's ``control_law``), ``gains`` (name ->
SI value) and ``command(flap_state, sea_state=None)``. ``flap_state`` is any
object with ``pitch`` [rad] and ``pitch_rate`` [rad/s] attributes (a
:class:`oswec_ros.dynamics.FlapMotion`, a ``StepOutput`` or a message);
``sea_state`` is a :class:`oswec_ros.waves.WaveField`. ``fixed_command(sea_state)``
returns the command when it does not depend on the flap state (linear laws),
else None; with a fixed command the batch run stays in compiled code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np
from scipy.optimize import minimize_scalar

from .frequency import intrinsic_impedance

if TYPE_CHECKING:
    from .hydro.coefficients import HingeHydro
    from .waves import WaveField


@dataclass(frozen=True, slots=True)
class ImpedanceCommand:
    """Impedance command for one step.

    damping : c [N m s/rad]; stiffness : k [N m/rad]; torque_offset : u0 [N m];
    torque_limit : saturation of the total PTO torque [N m], ``inf`` for none.
    """

    damping: float = 0.0
    stiffness: float = 0.0
    torque_offset: float = 0.0
    torque_limit: float = math.inf

    def __post_init__(self):
        for name in ("damping", "stiffness", "torque_offset"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"ImpedanceCommand.{name} must be a finite number, got {getattr(self, name)!r}")
        if not self.torque_limit > 0:  # also rejects NaN
            raise ValueError(f"ImpedanceCommand.torque_limit must be > 0 [N m] (inf for none), got {self.torque_limit!r}")

    def torque(self, pitch: float, pitch_rate: float) -> float:
        """PTO torque on the flap [N m] at ``pitch`` [rad], ``pitch_rate`` [rad/s]."""
        m = -(self.damping * pitch_rate + self.stiffness * pitch) + self.torque_offset
        return min(max(m, -self.torque_limit), self.torque_limit)


@runtime_checkable
class PtoModel(Protocol):
    """What the simulator and the pto_controller node need from a control law."""

    name: str

    @property
    def gains(self) -> dict[str, float]: ...

    def command(self, flap_state: Any, sea_state: WaveField | None = None) -> ImpedanceCommand: ...

    def fixed_command(self, sea_state: WaveField | None = None) -> ImpedanceCommand | None: ...


# ------------------------------------------------------------------ linear laws
@dataclass(frozen=True)
class LinearDamper:
    """Passive damper ``M = -c theta'``; the study used c = 12000 N m s/rad."""

    damping: float = 12000.0
    name: str = "damper"

    def __post_init__(self):
        if not (math.isfinite(self.damping) and self.damping >= 0):
            raise ValueError(f"damper damping must be >= 0 [N m s/rad], got {self.damping!r}")

    @property
    def gains(self) -> dict[str, float]:
        return {"damping": self.damping}

    def fixed_command(self, sea_state=None) -> ImpedanceCommand:
        return ImpedanceCommand(damping=self.damping)

    def command(self, flap_state, sea_state=None) -> ImpedanceCommand:
        return self.fixed_command(sea_state)


@dataclass(frozen=True)
class SpringDamper:
    """Reactive law ``M = -(c theta' + k theta)``; k < 0 cancels part of the restoring torque."""

    damping: float
    stiffness: float
    name: str = "spring_damper"

    def __post_init__(self):
        if not (math.isfinite(self.damping) and self.damping >= 0):
            raise ValueError(f"spring-damper damping must be >= 0 [N m s/rad], got {self.damping!r}")
        if not math.isfinite(self.stiffness):
            raise ValueError(f"spring-damper stiffness must be finite [N m/rad], got {self.stiffness!r}")

    @property
    def gains(self) -> dict[str, float]:
        return {"damping": self.damping, "stiffness": self.stiffness}

    def fixed_command(self, sea_state=None) -> ImpedanceCommand:
        return ImpedanceCommand(damping=self.damping, stiffness=self.stiffness)

    def command(self, flap_state, sea_state=None) -> ImpedanceCommand:
        return self.fixed_command(sea_state)


def passive_mean_power(hydro: HingeHydro, sea_state: WaveField, damping: float) -> float:
    """Frequency-domain mean absorbed power [W] of a passive damper ``damping`` [N m s/rad] in ``sea_state``:
    ``P(c) = sum_j c |X_j a_j|^2 / (2 |Z_i(w_j) + c|^2)`` (linear theory, no PTO stiffness)."""
    omega, amp = np.asarray(sea_state.omega, float), np.asarray(sea_state.amplitude, float)
    f2 = np.abs(hydro.excitation_at(omega, sea_state.direction) * amp) ** 2
    return float(np.sum(damping * f2 / (2.0 * np.abs(intrinsic_impedance(hydro, omega) + damping) ** 2)))


def optimal_passive_damping(hydro: HingeHydro, sea_state: WaveField, method: str = "spectral") -> float:
    """Passive damping [N m s/rad] that maximises the mean absorbed power in ``sea_state``.

    ``method``:
    - 'spectral' (default): maximises the frequency-domain mean power summed over
      the wave components, ``P(c) = sum_j c |X_j a_j|^2 / (2 |Z_i(w_j) + c|^2)``;
      for one component this is exactly ``|Z_i(w)|``. This is the true optimum of
      a constant damping in the linear model, for any spectrum.
    - 'peak': ``|Z_i(w_p)|`` at the peak frequency 2 pi / tp (a common shortcut);
    - 'energy': ``|Z_i(w_e)|`` at the energy frequency w_e = m0 / m_{-1}.
    ``Z_i = B + i (w (I_h + A) - C_h / w)`` is the flap's intrinsic impedance.
    """
    omega, amp = np.asarray(sea_state.omega, float), np.asarray(sea_state.amplitude, float)
    if omega.size == 0 or not np.any(amp > 0):
        raise ValueError("optimal passive damping needs a sea state with wave energy")
    if method == "peak":
        return float(abs(intrinsic_impedance(hydro, 2.0 * np.pi / sea_state.tp)))
    if method == "energy":
        w_e = np.sum(amp**2) / np.sum(amp**2 / omega)
        return float(abs(intrinsic_impedance(hydro, w_e)))
    if method != "spectral":
        raise ValueError(f"unknown optimal-damping method {method!r}; known: spectral, peak, energy")
    z = intrinsic_impedance(hydro, omega)
    if omega.size == 1:
        return float(abs(z[0]))

    def minus_power(log_c):
        return -passive_mean_power(hydro, sea_state, np.exp(log_c))

    # P(c) is smooth and unimodal in log c; bracket it by the component impedances
    lo, hi = np.log(np.min(np.abs(z))) - 2.0, np.log(np.max(np.abs(z))) + 2.0
    res = minimize_scalar(minus_power, bounds=(lo, hi), method="bounded", options={"xatol": 1e-6})
    return float(np.exp(res.x))


class OptimalPassiveDamper:
    """Passive damper tuned to the sea state from the hydro data (see :func:`optimal_passive_damping`)."""

    name = "optimal_passive"

    def __init__(self, hydro: HingeHydro, method: str = "spectral"):
        if method not in ("spectral", "peak", "energy"):
            raise ValueError(f"unknown optimal-damping method {method!r}; known: spectral, peak, energy")
        self.hydro = hydro
        self.method = method
        self._tuned: tuple[Any, float] | None = None  # (sea state, damping): tuning costs ~ms

    def damping_for(self, sea_state: WaveField | None) -> float:
        """Optimal damping [N m s/rad] for ``sea_state`` (memoised for the last sea state)."""
        if sea_state is None:
            raise ValueError("the optimal passive damper needs the sea state (sea_state=WaveField)")
        if self._tuned is None or self._tuned[0] is not sea_state:
            self._tuned = (sea_state, optimal_passive_damping(self.hydro, sea_state, self.method))
        return self._tuned[1]

    @property
    def gains(self) -> dict[str, float]:
        return {"damping": self._tuned[1]} if self._tuned else {}

    def fixed_command(self, sea_state=None) -> ImpedanceCommand:
        return ImpedanceCommand(damping=self.damping_for(sea_state))

    def command(self, flap_state, sea_state=None) -> ImpedanceCommand:
        return self.fixed_command(sea_state)


# ------------------------------------------------------------------- limits
class TorqueLimit:
    """Saturates the torque of another law at ``limit`` [N m] (applied inside the step)."""

    def __init__(self, inner: PtoModel, limit: float):
        if not (limit > 0):
            raise ValueError(f"torque limit must be > 0 [N m], got {limit!r}")
        self.inner, self.limit = inner, float(limit)
        self.name = inner.name

    @property
    def gains(self) -> dict[str, float]:
        return {**self.inner.gains, "torque_limit": self.limit}

    def _limited(self, cmd: ImpedanceCommand | None) -> ImpedanceCommand | None:
        return None if cmd is None else replace(cmd, torque_limit=min(cmd.torque_limit, self.limit))

    def fixed_command(self, sea_state=None) -> ImpedanceCommand | None:
        return self._limited(fixed_command(self.inner, sea_state))

    def command(self, flap_state, sea_state=None) -> ImpedanceCommand:
        return self._limited(self.inner.command(flap_state, sea_state))


class StrokeLimit:
    """An end stop at ``|theta| = stroke`` [rad] acting through the PTO.

    While ``|theta| > stroke`` at the start of a step, the command adds a stop
    spring ``stop_stiffness`` [N m/rad] about the limit and ``stop_damping``
    [N m s/rad]. The decision is taken once per step, so the flap can overshoot
    the stroke by about ``theta' dt``; a torque limit of the inner law also
    limits the stop. Not a fixed command: the batch run calls it every step.
    """

    def __init__(self, inner: PtoModel, stroke: float, stop_stiffness: float, stop_damping: float = 0.0):
        if not (0 < stroke < math.pi / 2):
            raise ValueError(f"stroke limit must be in (0, pi/2) [rad], got {stroke!r}")
        if not (stop_stiffness > 0 and math.isfinite(stop_stiffness)):
            raise ValueError(f"end-stop stiffness must be > 0 [N m/rad], got {stop_stiffness!r}")
        if not (stop_damping >= 0 and math.isfinite(stop_damping)):
            raise ValueError(f"end-stop damping must be >= 0 [N m s/rad], got {stop_damping!r}")
        self.inner, self.stroke = inner, float(stroke)
        self.stop_stiffness, self.stop_damping = float(stop_stiffness), float(stop_damping)
        self.name = inner.name

    @property
    def gains(self) -> dict[str, float]:
        return {**self.inner.gains, "stroke_limit": self.stroke,
                "stop_stiffness": self.stop_stiffness, "stop_damping": self.stop_damping}

    def fixed_command(self, sea_state=None) -> None:
        return None

    def command(self, flap_state, sea_state=None) -> ImpedanceCommand:
        cmd = self.inner.command(flap_state, sea_state)
        pitch = flap_state.pitch
        if abs(pitch) <= self.stroke:
            return cmd
        ks = self.stop_stiffness
        return replace(cmd, damping=cmd.damping + self.stop_damping, stiffness=cmd.stiffness + ks,
                       torque_offset=cmd.torque_offset + ks * math.copysign(self.stroke, pitch))


def fixed_command(model: PtoModel, sea_state=None) -> ImpedanceCommand | None:
    """The model's state-independent command, or None (also for laws without ``fixed_command``)."""
    method = getattr(model, "fixed_command", None)
    return None if method is None else method(sea_state)


# ------------------------------------------------------------------- factory
def _damper(cfg, hydro):
    return LinearDamper(cfg.damping)


def _spring_damper(cfg, hydro):
    return SpringDamper(cfg.damping, cfg.stiffness)


def _optimal(cfg, hydro):
    if hydro is None:
        raise ValueError("pto.kind 'optimal_passive' needs the hydro data")
    return OptimalPassiveDamper(hydro)


STOP_PERIOD = 1.0  # [s] natural period of the default end stop

PTO_KINDS = {"damper": _damper, "spring_damper": _spring_damper, "optimal_passive": _optimal}


def pto_from_config(cfg, hydro: HingeHydro | None = None) -> PtoModel:
    """The law described by a :class:`oswec_ros.config.PtoConfig`, limits included.

    A stroke limit gets a default end stop (needs ``hydro``): a spring with a natural
    period of 1 s against the flap's inertia about the hinge plus A_inf, critically
    damped, i.e. stiff enough to stop the flap within a few hundredths of a radian.
    """
    if cfg.kind not in PTO_KINDS:
        raise ValueError(f"unknown pto.kind {cfg.kind!r}; known: {', '.join(PTO_KINDS)}")
    model = PTO_KINDS[cfg.kind](cfg, hydro)
    if cfg.stroke_limit is not None:
        if hydro is None:
            raise ValueError("pto.stroke_limit needs the hydro data to size the end stop")
        inertia = hydro.inertia_hinge + hydro.added_mass_inf
        ks = (2.0 * math.pi / STOP_PERIOD) ** 2 * inertia
        cs = 2.0 * math.sqrt(ks * inertia)
        model = StrokeLimit(model, cfg.stroke_limit, ks, cs)
    if cfg.torque_limit is not None:
        model = TorqueLimit(model, cfg.torque_limit)
    return model
