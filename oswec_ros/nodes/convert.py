"""Core objects <-> twin messages. No physics here: fields are copied, units unchanged (SI)."""

from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time

from oswec_interfaces.msg import FlapState, SeaState, WaveSpectrum
from oswec_interfaces.msg import PtoCommand as PtoCommand_msg

from ..dynamics import StepOutput
from ..pto import PtoCommand
from ..waves import WaveField

TERMS = ("excitation", "radiation", "added_mass", "hydrostatic", "drag", "pto", "total")


def to_time(t: float) -> Time:
    """Simulation time [s] -> builtin_interfaces/Time (rounded to the nanosecond)."""
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def from_time(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def wave_to_msg(wave: WaveField, energy_flux: float) -> WaveSpectrum:
    return WaveSpectrum(
        stamp=to_time(0.0), kind=wave.kind, frequencies=wave.omega.tolist(),
        amplitudes=wave.amplitude.tolist(), phases=wave.phase.tolist(),
        direction=float(wave.direction), seed=int(wave.seed), hs=float(wave.hs), tp=float(wave.tp),
        water_depth=float(wave.water_depth), ramp_time=float(wave.ramp_time),
        energy_flux=float(energy_flux))


def wave_from_msg(msg: WaveSpectrum) -> WaveField:
    return WaveField(omega=np.array(msg.frequencies), amplitude=np.array(msg.amplitudes),
                     phase=np.array(msg.phases), direction=msg.direction, ramp_time=msg.ramp_time,
                     kind=msg.kind, hs=msg.hs, tp=msg.tp, seed=msg.seed,
                     water_depth=msg.water_depth)


def sea_state_msgs(wave: WaveField, steps: list[int], times: list[float]) -> list[SeaState]:
    """The sea at the flap at several steps (``times`` [s]), computed together."""
    elevation, ramp = wave.elevation(times).tolist(), np.atleast_1d(wave.ramp(times)).tolist()
    hs, tp = float(wave.hs), float(wave.tp)
    return [SeaState(stamp=to_time(t), step=k, elevation=e, ramp=r, hs=hs, tp=tp)
            for k, t, e, r in zip(steps, times, elevation, ramp)]


# StepOutput field -> FlapState field (the message drops the "surge_" of the force names).
FLAP_FIELDS = {
    "pitch": "pitch", "pitch_rate": "pitch_rate", "pitch_acc": "pitch_acceleration",
    "surge_top": "surge_top",
    **{f"torque_{n}": f"torque_{n}" for n in TERMS},
    **{f"force_surge_{n}": f"force_{n}" for n in TERMS},
}


def flap_state_msg(out: StepOutput) -> FlapState:
    msg = FlapState(stamp=to_time(out.t), step=out.step)
    for src, dst in FLAP_FIELDS.items():
        setattr(msg, dst, getattr(out, src))
    return msg


def pto_command_msg(cmd: PtoCommand, law, state: FlapState) -> PtoCommand_msg:
    gains = law.gains
    return PtoCommand_msg(
        stamp=state.stamp, step=state.step, torque=cmd.torque(state.pitch, state.pitch_rate),
        control_law=law.name, damping=cmd.damping, stiffness=cmd.stiffness,
        torque_offset=cmd.torque_offset, torque_limit=cmd.torque_limit,
        gain_names=list(gains), gain_values=[float(v) for v in gains.values()])


def command_from_msg(msg: PtoCommand_msg) -> PtoCommand:
    """The core command of a message; ValueError (NaN, infinite gains, limit <= 0) when invalid."""
    return PtoCommand(damping=msg.damping, stiffness=msg.stiffness,
                      torque_offset=msg.torque_offset, torque_limit=msg.torque_limit)


def invalid_flap_state(msg: FlapState) -> str | None:
    """Why a FlapState cannot be used (a non-finite field), or None."""
    for name in FLAP_FIELDS.values():
        if not math.isfinite(getattr(msg, name)):
            return f"FlapState.{name} = {getattr(msg, name)} at step {msg.step}"
    return None
