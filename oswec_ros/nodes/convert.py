"""Core objects <-> twin messages. No physics here: fields are copied, units unchanged (SI)."""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time

from oswec_interfaces.msg import SeaState, WaveSpectrum

from ..waves import WaveField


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


def sea_state_msg(wave: WaveField, step: int, t: float) -> SeaState:
    return SeaState(stamp=to_time(t), step=step, elevation=float(wave.elevation(t)[0]),
                    ramp=float(wave.ramp(t)), hs=float(wave.hs), tp=float(wave.tp))
