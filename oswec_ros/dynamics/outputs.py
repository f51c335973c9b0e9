"""What a step gives: each flap's motion and loads at the end of the step, and the rows' layout.

:class:`StepOutput` is one flap at one time; a batch run gives rows whose columns are
:data:`OUTPUT_FIELDS` (StepOutput without ``step``). Both compiled kernels, the single flap's
(:mod:`.kernels`) and the array's (:mod:`.array_kernels`), write the columns by name through
:data:`COLUMN`, this one definition of the layout. (numba's cache is keyed on each kernel's own
file: after a change of the fields here, touch the kernels or clear their ``__pycache__``.)
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass, fields


@dataclass(frozen=True, slots=True)
class FlapMotion:
    """The flap at step ``step``: t [s], pitch [rad], pitch_rate [rad/s], pitch_acc [rad/s^2]."""

    t: float
    step: int
    pitch: float
    pitch_rate: float
    pitch_acc: float


@dataclass(frozen=True, slots=True)
class StepOutput:
    """Everything at the end of one step (time t = step * dt). Loads act ON the flap.

    Torques about the hinge [N m]; surge forces along x [N]; ``*_total`` is the
    sum of the other terms (= I_h theta'' for the torque). Radiation is the
    memory (convolution) term, added mass the ``-A_inf theta''`` term. The PTO
    and drag surge forces are their torques over the lever arm of the wave
    loads (the excitation's centre of pressure above the hinge). Absorbed power
    ``power = -torque_pto * pitch_rate`` [W].
    """

    t: float                        # [s]
    step: int                       # [-]
    pitch: float                    # [rad]
    pitch_rate: float               # [rad/s]
    pitch_acc: float                # [rad/s^2]
    surge_top: float                # surge displacement of the flap top [m]
    torque_excitation: float        # [N m]
    torque_radiation: float         # [N m]
    torque_added_mass: float        # [N m]
    torque_hydrostatic: float       # [N m]
    torque_drag: float              # [N m]
    torque_pto: float               # [N m]
    torque_total: float             # [N m]
    force_surge_excitation: float   # [N]
    force_surge_radiation: float    # [N]
    force_surge_added_mass: float   # [N]
    force_surge_hydrostatic: float  # [N] (zero in linear theory)
    force_surge_drag: float         # [N]
    force_surge_pto: float          # [N]
    force_surge_total: float        # [N]
    power: float                    # [W]


OUTPUT_FIELDS = tuple(f.name for f in fields(StepOutput) if f.name != "step")
"""Columns of a batch run's output rows (StepOutput without ``step``)."""

OUTPUT_UNITS = {
    "t": "s", "pitch": "rad", "pitch_rate": "rad/s", "pitch_acc": "rad/s^2", "surge_top": "m",
    **{n: "N m" for n in OUTPUT_FIELDS if n.startswith("torque_")},
    **{n: "N" for n in OUTPUT_FIELDS if n.startswith("force_")},
    "power": "W",
}


COLUMN = namedtuple("Columns", OUTPUT_FIELDS)(*range(len(OUTPUT_FIELDS)))
"""The column of each output field by name (``COLUMN.pitch`` = 1): constants of the compiled kernels."""
