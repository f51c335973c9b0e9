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
from .wire import Frame, Layout

__all__ = ["FLAP_FIELDS", "TERMS", "RunGate", "command_from_msg", "flap_motion", "from_time", "header",
           "admit_spectrum", "invalid_flap_state", "invalid_wave_spectrum", "StepMessages", "CommandMessage", "stamp_of",
           "to_time", "wave_from_msg", "wave_to_msg"]


def to_time(t: float) -> Time:
    """Simulation time [s] -> builtin_interfaces/Time (rounded to the nanosecond)."""
    sec, nanosec = stamp_numbers(t)
    return Time(sec=sec, nanosec=nanosec)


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


FLAP_STATE, PTO_COMMAND = Layout(FlapState), Layout(PtoCommand_msg)
POWER_REPORT, SEA_STATE, CLOCK = Layout(PowerReport), Layout(SeaState), Layout(Clock)
_STEP_OUTPUT_OF = {dst: src for src, dst in FLAP_FIELDS.items()}  # FlapState field -> StepOutput field


def stamp_numbers(t: float) -> tuple[int, int]:
    """Simulation time ``t`` [s] as a stamp's (sec, nanosec), rounded to the nanosecond (as :func:`to_time`)."""
    ns = int(round(t * 1e9))
    return ns // 1_000_000_000, ns % 1_000_000_000


class StepMessages:
    """The plant's messages of one step (/flap_state, /clock, /power, /sea_state) as bytes for
    ``publish``: one :class:`~oswec_ros.nodes.wire.Frame` per topic for the run (its run id and
    frames fixed), only the numbers written each step. Building rclpy messages and serialising
    them costs 10-20 us per message (measured), which the lockstep loop pays on its critical path;
    a frame writes one in ~1 us, the same bytes (tests/test_wire.py)."""

    def __init__(self, run_id: str, wave: WaveField):
        def frame(layout, msg):
            return Frame(layout, layout.values_of(msg))

        self.state = frame(FLAP_STATE, FlapState(header=Header(frame_id=FRAME_FLAP), run_id=run_id))
        self.clock = frame(CLOCK, Clock())
        self.power = frame(POWER_REPORT, PowerReport(header=Header(frame_id=FRAME_FLAP), run_id=run_id))
        self.sea = frame(SEA_STATE, SeaState(header=Header(frame_id=FRAME_SEA), run_id=run_id))
        self.hs, self.tp = float(wave.hs), float(wave.tp)
        # the StepOutput fields of the FlapState numbers after its stamp and step, in wire order
        self._state_sources = [_STEP_OUTPUT_OF[path[-1]] for path in self.state.number_paths[3:]]

    def sea_state(self, out: StepOutput, elevation: float, ramp: float) -> bytes:
        """The sea at the flap at the state ``out``: ``elevation`` [m], ``ramp`` [-]."""
        return self.sea.pack([*stamp_numbers(out.t), out.step, elevation, ramp, self.hs, self.tp])

    def flap_state(self, out: StepOutput) -> bytes:
        return self.state.pack([*stamp_numbers(out.t), out.step, *[getattr(out, f) for f in self._state_sources]])

    def clock_at(self, t: float) -> bytes:
        return self.clock.pack(stamp_numbers(t))

    def power_report(self, reading: PowerReading, out: StepOutput) -> bytes:
        """The power meter's reading at the state ``out``."""
        return self.power.pack([*stamp_numbers(out.t), out.step, reading.power, reading.power_mean, reading.energy,
                                reading.energy_flux, reading.capture_width, reading.capture_factor])


class CommandMessage:
    """The controller's /pto_command as bytes (a :class:`~oswec_ros.nodes.wire.Frame` per run and
    law, as :class:`StepMessages`)."""

    def __init__(self):
        self.frames = {}  # (run id, law name, gain names) -> Frame

    def answer(self, cmd: ImpedanceCommand, law, state, torque: float) -> bytes:
        """``cmd`` of ``law`` answering ``state`` (a FlapState: its stamp, run and step); ``torque``
        [N m]: the command's torque at that state."""
        gains = law.gains
        key = (state.run_id, law.name, tuple(gains))
        frame = self.frames.get(key)
        if frame is None:
            sample = PtoCommand_msg(header=Header(frame_id=FRAME_FLAP), run_id=state.run_id, control_law=law.name,
                                    gain_names=list(gains), gain_values=[0.0] * len(gains))
            frame = self.frames[key] = Frame(PTO_COMMAND, PTO_COMMAND.values_of(sample))
        stamp = state.header.stamp
        return frame.pack([stamp.sec, stamp.nanosec, state.step, torque, cmd.damping, cmd.stiffness,
                           cmd.torque_offset, cmd.torque_limit, *[float(v) for v in gains.values()]])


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
