"""The twin's messages as the core reads them: field lists and message -> core conversions (no ROS).

A message here is anything with the message's fields as attributes: a generated rclpy message,
one the nodes read from its bytes (:mod:`oswec_ros.nodes.wire`), or one decoded from a bag with the
bag's own schemas (:mod:`oswec_ros.record`), so the live twin and a recorded run read their
messages with the same code. Building messages needs the
generated classes: that half lives in :mod:`oswec_ros.nodes.convert`, from the same field lists.
Units are unchanged (SI); no physics here but the absorbed power, recomputed as the core does.

Every twin message has a ``std_msgs/Header header`` (``header.stamp``: simulation time;
``frame_id``: :data:`FRAME_SEA` or :data:`FRAME_FLAP`) and a ``run_id``: a node takes only the
messages of its own run (:class:`RunGate`) and counts the others, so two twins on one ROS
domain (or a stray ``ros2 run oswec_ros sea_state``) cannot feed each other.
"""

from __future__ import annotations

import math
import uuid

import numpy as np

from .dynamics import FlapMotion, StepOutput
from .power import absorbed_power
from .pto import ImpedanceCommand
from .waves import WaveField

TERMS = ("excitation", "radiation", "added_mass", "hydrostatic", "drag", "pto", "total")

# StepOutput field -> FlapState field (the message drops the "surge_" of the force names).
FLAP_FIELDS = {
    "pitch": "pitch", "pitch_rate": "pitch_rate", "pitch_acc": "pitch_acceleration",
    "surge_top": "surge_top",
    **{f"torque_{n}": f"torque_{n}" for n in TERMS},
    **{f"force_surge_{n}": f"force_{n}" for n in TERMS},
}


TORQUE_AGREEMENT = 1e-9  # relative: an impedance command's torque field vs its gains at the state

FRAME_SEA = "world"   # frame_id of WaveSpectrum and SeaState
FRAME_FLAP = "hinge"  # frame_id of FlapState, PtoCommand and PowerReport


def from_time(stamp) -> float:
    """builtin_interfaces/Time -> simulation time [s]."""
    return stamp.sec + stamp.nanosec * 1e-9


def stamp_of(msg) -> float:
    """The simulation time [s] of a twin message (its ``header.stamp``)."""
    return from_time(msg.header.stamp)


def new_run_id() -> str:
    """A fresh run id (32 hex digits: every generated id has the same length)."""
    return uuid.uuid4().hex


class RunGate:
    """Which messages belong to this node's run, and how many did not (per topic).

    ``run_id`` "" (a node started by hand without one): the first message admitted gives it
    (the first /wave_spectrum, in practice: it is latched and starts every run). Messages of
    another run are *foreign*; messages that cannot be used (NaN, inf, a bad payload) are
    *invalid*; both are counted and never acted on.
    """

    def __init__(self, run_id: str = ""):
        self.run_id = run_id
        self.foreign: dict[str, int] = {}
        self.invalid: dict[str, int] = {}

    def admit(self, topic: str, run_id: str) -> bool:
        """True if a message of ``run_id`` on ``topic`` is this run's (adopting it when unset)."""
        if not self.run_id:
            self.run_id = run_id
        if run_id == self.run_id:
            return True
        self.foreign[topic] = self.foreign.get(topic, 0) + 1
        return False

    def reject(self, topic: str) -> None:
        """Count an invalid message on ``topic``."""
        self.invalid[topic] = self.invalid.get(topic, 0) + 1

    @property
    def foreign_count(self) -> int:
        return sum(self.foreign.values())

    def text(self) -> str:
        """One line for a node's log: what was ignored, or ""."""
        parts = [f"{n} foreign {t}" for t, n in self.foreign.items()]
        parts += [f"{n} invalid {t}" for t, n in self.invalid.items()]
        return f"run {self.run_id}: ignored " + ", ".join(parts) if parts else ""


def wave_from_msg(msg) -> WaveField:
    """The sea of a WaveSpectrum message."""
    return WaveField(omega=np.array(msg.frequencies), amplitude=np.array(msg.amplitudes),
                     phase=np.array(msg.phases), direction=msg.direction, ramp_time=msg.ramp_time,
                     kind=msg.kind, hs=msg.hs, tp=msg.tp, seed=msg.seed,
                     water_depth=msg.water_depth)


def step_output(msg, t: float) -> StepOutput:
    """A FlapState message at time ``t`` [s] as the core's StepOutput (power recomputed exactly as
    the core does)."""
    values = {src: getattr(msg, dst) for src, dst in FLAP_FIELDS.items()}
    return StepOutput(t=t, step=msg.step, **values,
                      power=float(absorbed_power(msg.torque_pto, msg.pitch_rate)))


def command_from_msg(msg, state=None) -> ImpedanceCommand:
    """The core command of a PtoCommand message (the lockstep protocol, docs/control.md).

    A message whose gains (``damping``, ``stiffness``, ``torque_offset``) are all 0 is a *torque
    command*: its ``torque`` [N m] is applied, held over the step. Otherwise it is an *impedance
    command* and ``torque`` must be the law's torque at the answered state: given ``state`` (a
    flap state of that step: ``pitch``, ``pitch_rate``), a disagreement is refused rather than one
    of the two silently dropped. ``torque_limit`` 0 means none (as a message's default).
    ValueError, naming the field: NaN or infinite values, a negative limit, a disagreement.
    """
    if not math.isfinite(msg.torque):
        raise ValueError(f"PtoCommand.torque = {msg.torque}")
    if msg.torque_limit < 0 or math.isnan(msg.torque_limit):
        raise ValueError(f"PtoCommand.torque_limit = {msg.torque_limit} (must be >= 0 [N m]; 0 or inf = none)")
    limit = msg.torque_limit or math.inf
    if msg.damping == 0 and msg.stiffness == 0 and msg.torque_offset == 0:
        return ImpedanceCommand(torque_offset=msg.torque, torque_limit=limit)
    cmd = ImpedanceCommand(damping=msg.damping, stiffness=msg.stiffness, torque_offset=msg.torque_offset,
                           torque_limit=limit)
    if state is not None:
        law = cmd.torque(state.pitch, state.pitch_rate)
        if abs(law - msg.torque) > TORQUE_AGREEMENT * max(1.0, abs(law)):
            raise ValueError(f"PtoCommand.torque {msg.torque:.6g} N m disagrees with its gains' "
                             f"{law:.6g} N m at the state of step {msg.step} (send damping = stiffness "
                             "= torque_offset = 0 for a torque command)")
    return cmd


def flap_motion(msg) -> FlapMotion:
    """A FlapState message as the core's :class:`oswec_ros.dynamics.FlapMotion` (what a PTO law
    and a controller see)."""
    return FlapMotion(t=stamp_of(msg), step=msg.step, pitch=msg.pitch, pitch_rate=msg.pitch_rate,
                      pitch_acc=msg.pitch_acceleration)


def invalid_wave_spectrum(msg) -> str | None:
    """Why a WaveSpectrum message cannot be used (non-finite or negative amplitudes, non-finite
    frequencies or phases, arrays of unequal length, a bad depth or ramp), or None."""
    arrays = {n: np.asarray(getattr(msg, n), dtype=float) for n in ("frequencies", "amplitudes", "phases")}
    if len({a.size for a in arrays.values()}) != 1:
        return "WaveSpectrum: frequencies, amplitudes and phases differ in length"
    for name, a in arrays.items():
        if not np.all(np.isfinite(a)):
            return f"WaveSpectrum.{name} holds a non-finite value"
    if np.any(arrays["amplitudes"] < 0) or np.any(arrays["frequencies"] <= 0):
        return "WaveSpectrum: a negative amplitude or a frequency <= 0"
    for name in ("direction", "hs", "tp", "energy_flux"):
        if not math.isfinite(getattr(msg, name)):
            return f"WaveSpectrum.{name} = {getattr(msg, name)}"
    if not (math.isfinite(msg.water_depth) and msg.water_depth > 0):
        return f"WaveSpectrum.water_depth = {msg.water_depth} (must be > 0)"
    if not (math.isfinite(msg.ramp_time) and msg.ramp_time >= 0):
        return f"WaveSpectrum.ramp_time = {msg.ramp_time} (must be >= 0)"
    return None


def invalid_flap_state(msg) -> str | None:
    """Why a FlapState message cannot be used (a non-finite field), or None."""
    for name in FLAP_FIELDS.values():
        if not math.isfinite(getattr(msg, name)):
            return f"FlapState.{name} = {getattr(msg, name)} at step {msg.step}"
    return None
