"""Core objects -> twin messages (the generated classes), and the readers of :mod:`oswec_ros.messages`.

Building a message needs its generated class, so it happens here, in nodes/; reading one does
not, so :mod:`oswec_ros.messages` does it (for live and recorded messages alike) from the same
field lists, and the nodes import both halves from this module. No physics: fields are copied,
units unchanged (SI).
"""

from __future__ import annotations

from builtin_interfaces.msg import Time
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header

from oswec_interfaces.msg import FlapState, PowerReport, SeaState, WaveSpectrum
from oswec_interfaces.msg import PtoCommand as PtoCommand_msg

from ..dynamics import StepOutput
from ..messages import (FLAP_FIELDS, FRAME_FLAP, FRAME_SEA, TERMS, RunGate, command_from_msg, flap_motion, from_time,
                        invalid_flap_state, invalid_wave_spectrum, stamp_of, wave_from_msg)
from ..power import PowerReading
from ..pto import ImpedanceCommand
from ..waves import WaveField

__all__ = ["FLAP_FIELDS", "TERMS", "RunGate", "command_from_msg", "flap_motion", "from_time", "header",
           "admit_spectrum", "invalid_flap_state", "invalid_wave_spectrum", "StepMessages", "CommandMessage", "stamp_of",
           "to_time", "wave_from_msg", "wave_to_msg"]


def to_time(t: float) -> Time:
    """Simulation time [s] -> builtin_interfaces/Time (rounded to the nanosecond)."""
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def header(t: float, frame_id: str) -> Header:
    """A twin message's header: simulation time ``t`` [s] and its frame."""
    return Header(stamp=to_time(t), frame_id=frame_id)


def wave_to_msg(wave: WaveField, energy_flux: float, run_id: str) -> WaveSpectrum:
    return WaveSpectrum(
        header=header(0.0, FRAME_SEA), run_id=run_id, kind=wave.kind, frequencies=wave.omega.tolist(),
        amplitudes=wave.amplitude.tolist(), phases=wave.phase.tolist(),
        direction=float(wave.direction), seed=int(wave.seed), hs=float(wave.hs), tp=float(wave.tp),
        water_depth=float(wave.water_depth), ramp_time=float(wave.ramp_time),
        energy_flux=float(energy_flux))


def set_time(stamp: Time, t: float) -> None:
    """Write simulation time ``t`` [s] into ``stamp`` (rounded to the nanosecond)."""
    ns = int(round(t * 1e9))
    stamp.sec, stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000


class StepMessages:
    """The plant's messages of one step (/flap_state, /clock, /power, /sea_state), one object
    each, refilled every step: publishing serialises at once, and filling is ~3x cheaper than
    building (measured 6 vs 22 us for a FlapState), which the lockstep loop pays on its critical path."""

    _FIELDS = tuple(FLAP_FIELDS.items())

    def __init__(self, run_id: str, wave: WaveField):
        self.state = FlapState(header=Header(frame_id=FRAME_FLAP), run_id=run_id)
        self.clock = Clock()
        self.power = PowerReport(header=Header(frame_id=FRAME_FLAP), run_id=run_id)
        self.sea = SeaState(header=Header(frame_id=FRAME_SEA), run_id=run_id, hs=float(wave.hs), tp=float(wave.tp))

    def sea_state(self, out: StepOutput, elevation: float, ramp: float) -> SeaState:
        """The sea at the flap at the state ``out``: ``elevation`` [m], ``ramp`` [-]."""
        msg = self.sea
        set_time(msg.header.stamp, out.t)
        msg.step, msg.elevation, msg.ramp = out.step, elevation, ramp
        return msg

    def flap_state(self, out: StepOutput) -> FlapState:
        msg = self.state
        set_time(msg.header.stamp, out.t)
        msg.step = out.step
        for src, dst in self._FIELDS:
            setattr(msg, dst, getattr(out, src))
        return msg

    def clock_at(self, t: float) -> Clock:
        set_time(self.clock.clock, t)
        return self.clock

    def power_report(self, reading: PowerReading, out: StepOutput) -> PowerReport:
        """The power meter's reading at the state ``out``."""
        msg = self.power
        set_time(msg.header.stamp, out.t)
        msg.step, msg.power, msg.power_mean, msg.energy = out.step, reading.power, reading.power_mean, reading.energy
        msg.wave_power_per_metre, msg.capture_width = reading.energy_flux, reading.capture_width
        msg.capture_factor = reading.capture_factor
        return msg


class CommandMessage:
    """The controller's /pto_command, one object refilled for every state (as :class:`StepMessages`)."""

    def __init__(self):
        self.msg = PtoCommand_msg(header=Header(frame_id=FRAME_FLAP))

    def answer(self, cmd: ImpedanceCommand, law, state: FlapState, torque: float) -> PtoCommand_msg:
        """``cmd`` of ``law`` answering ``state`` (its stamp, run and step); ``torque`` [N m]: the
        command's torque at that state."""
        msg, gains = self.msg, law.gains
        msg.header.stamp = state.header.stamp
        msg.run_id, msg.step, msg.torque = state.run_id, state.step, torque
        msg.control_law, msg.damping, msg.stiffness = law.name, cmd.damping, cmd.stiffness
        msg.torque_offset, msg.torque_limit = cmd.torque_offset, cmd.torque_limit
        msg.gain_names, msg.gain_values = list(gains), [float(v) for v in gains.values()]
        return msg


def admit_spectrum(gate: RunGate, msg: WaveSpectrum, logger) -> bool:
    """Whether a node takes ``msg``: this run's (else counted foreign) and usable (else counted
    rejected and logged)."""
    if not gate.admit("/wave_spectrum", msg.run_id):
        return False
    problem = invalid_wave_spectrum(msg)
    if problem:
        gate.reject("/wave_spectrum")
        logger.error(f"rejected {problem}")
        return False
    return True
