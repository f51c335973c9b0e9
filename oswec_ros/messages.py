"""The twin's messages as the core reads them: field lists and message -> core conversions (no ROS).

A message here is anything with the message's fields as attributes: a generated rclpy message
in a node, or one decoded from a bag with the bag's own schemas (:mod:`oswec_ros.record`), so the
live twin and a recorded run read their messages with the same code. Building messages needs the
generated classes: that half lives in :mod:`oswec_ros.nodes.convert`, from the same field lists.
Units are unchanged (SI); no physics here but the absorbed power, recomputed as the core does.
"""

from __future__ import annotations

import math

import numpy as np

from .dynamics import StepOutput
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


def from_time(stamp) -> float:
    """builtin_interfaces/Time -> simulation time [s]."""
    return stamp.sec + stamp.nanosec * 1e-9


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


def command_from_msg(msg) -> ImpedanceCommand:
    """The core command of a ImpedanceCommand message; ValueError (NaN, infinite gains, limit <= 0) when invalid."""
    return ImpedanceCommand(damping=msg.damping, stiffness=msg.stiffness,
                      torque_offset=msg.torque_offset, torque_limit=msg.torque_limit)


def invalid_flap_state(msg) -> str | None:
    """Why a FlapState message cannot be used (a non-finite field), or None."""
    for name in FLAP_FIELDS.values():
        if not math.isfinite(getattr(msg, name)):
            return f"FlapState.{name} = {getattr(msg, name)} at step {msg.step}"
    return None
