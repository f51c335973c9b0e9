"""The one description of a run: :class:`RunSpec` (no physics imports).

A run is a device (one flap, or an array of N), a sea (:class:`oswec_ros.config.WaveSpec`), a PTO
law or controller, the PTO machine's limits and the run settings (:class:`RunSettings`). Each is
defined here once with its default once, and every entrance builds a RunSpec from its options:
``oswec simulate`` runs it headless, ``oswec twin`` turns it into its nodes' parameters
(:meth:`RunSpec.twin_overrides`), so the same options (or none) give the same run, and the same
numbers, on both paths.

Defaults: the WEC-Sim flap (``config/devices/wecsim_oswec.yaml``) with its own PTO block, in the
default :class:`WaveSpec` (PM, Hs 2.5 m, Tp 8 s, seed 0, 500 components, 100 s ramp), for 400 s at
dt 0.1 s, the mean power taken after the ramp.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal, Optional

from pydantic import Field, model_validator

from .config import PtoLaw, StrictModel, WaveSpec, load_device, resolve_data_path

DEFAULT_DEVICE = Path("config/devices/wecsim_oswec.yaml")
#: the names of :data:`oswec_ros.dynamics.RADIATION_MODELS` (tests/test_spec.py keeps them equal)
RADIATION_KINDS = ("convolution", "state_space")


def whole_steps(duration: float, dt: float) -> int:
    """The number of steps of ``dt`` [s] in ``duration`` [s]; ValueError unless it is a whole number >= 1."""
    n = round(duration / dt)
    if n < 1 or abs(n * dt - duration) > 1e-6 * dt:
        raise ValueError(f"duration ({duration} s) must be a positive multiple of dt ({dt} s)")
    return int(n)


class RunSettings(StrictModel):
    """How long and how finely a run is stepped, and what it takes the mean over."""

    duration: float = Field(400.0, gt=0, allow_inf_nan=False, description="simulated time [s]")
    dt: float = Field(0.1, gt=0, allow_inf_nan=False, description="time step [s]")
    window_start: Optional[float] = Field(None, ge=0, allow_inf_nan=False,
                                          description="start of the mean-power window; None = the wave's ramp "
                                                      "time [s]")
    drag: float = Field(0.0, ge=0, allow_inf_nan=False, description="quadratic drag coefficient [N m s^2/rad^2]")
    radiation: Literal[RADIATION_KINDS] = Field("convolution", description="radiation memory model [-]")

    @model_validator(mode="after")
    def _whole_steps(self):
        whole_steps(self.duration, self.dt)
        return self

    @property
    def n_steps(self) -> int:
        return whole_steps(self.duration, self.dt)


class RunSpec(StrictModel):
    """One run: device, sea, PTO law or controller, the machine's limits, settings.

    ``pto``: fields of the device's ``pto`` block to override (a :class:`PtoLaw`'s: kind, damping,
    stiffness); ``controller``: a registry name or ``file.py:Class`` run instead of the PTO law,
    with ``controller_params``; ``torque_limit`` [N m] / ``stroke_limit`` [rad]: None = the device
    file's, ``0`` (:data:`oswec_ros.config.OFF`) = none.
    """

    device: Path = Field(DEFAULT_DEVICE, description="device YAML [-]")
    wave: WaveSpec = WaveSpec()
    pto: dict = Field(default_factory=dict, description="overrides of the device's PTO law [-]")
    controller: Optional[str] = Field(None, description="controller run instead of the PTO law [-]")
    controller_params: dict = Field(default_factory=dict, description="the controller's parameters [-]")
    torque_limit: Optional[float] = Field(None, ge=0, allow_inf_nan=False,
                                          description="PTO torque limit, 0 = none [N m]")
    stroke_limit: Optional[float] = Field(None, ge=0, lt=math.pi / 2, allow_inf_nan=False,
                                          description="pitch beyond which the end stop acts, 0 = none [rad]")
    settings: RunSettings = RunSettings()

    @model_validator(mode="after")
    def _known_pto_fields(self):
        unknown = sorted(set(self.pto) - set(PtoLaw.model_fields))
        if unknown:
            raise ValueError(f"pto: no field {', '.join(unknown)} (a PTO law has {', '.join(PtoLaw.model_fields)})")
        return self

    # -- what a run is made of
    def load_device(self):
        """The :class:`~oswec_ros.config.DeviceConfig` of :attr:`device`."""
        return load_device(resolve_data_path(self.device))

    def pto_law(self, device) -> PtoLaw:
        """The device's PTO law with :attr:`pto` over it (ValueError naming the field)."""
        base = {name: getattr(device.pto, name) for name in PtoLaw.model_fields}
        return PtoLaw(**{**base, **self.pto})

    def limits(self, device):
        """The machine's :class:`oswec_ros.pto.Limits`: the device file's, with this spec's over them."""
        from .pto import Limits
        return Limits.of_pto(device.pto).overridden(self.torque_limit, self.stroke_limit)

    def controller_call(self, device) -> tuple[str, dict]:
        """(registry name, parameters) of what drives the PTO: :attr:`controller`, else the PTO law."""
        from .control.registry import pto_controller
        if self.controller:
            return self.controller, dict(self.controller_params)
        return pto_controller(self.pto_law(device))

    # -- the twin's nodes
    def twin_overrides(self, only_given: bool = False) -> list[str]:
        """This spec as the twin's ``--set NODE.PARAM=VALUE`` overrides (what ``oswec twin`` passes
        over config/twin/default.yaml). ``only_given``: just the fields set explicitly (the
        options a user gave), else every field, so the twin runs exactly this spec whatever the
        params file says."""
        def given(model, name):
            return not only_given or name in model.model_fields_set

        out = [f"/**.device={self.device}"] if given(self, "device") else []
        out += [f"sea_state.wave.{k}={v}" for k, v in self.wave.model_dump().items() if given(self.wave, k)]
        out += [f"pto_controller.pto.{k}={v}" for k, v in self.pto.items()]
        for name in ("torque_limit", "stroke_limit"):
            if given(self, name):
                value = getattr(self, name)
                out.append(f"/**.{name}={-1.0 if value is None else float(value)}")
        s = self.settings
        out += [f"flap_dynamics.duration={s.duration}"] if given(s, "duration") else []
        out += [f"/**.dt={s.dt}"] if given(s, "dt") else []
        for name in ("window_start", "drag", "radiation"):
            if given(s, name) and getattr(s, name) != RunSettings.model_fields[name].default:
                raise ValueError(f"settings.{name}: the twin has no such option yet; run it headless "
                                 f"(oswec simulate)")
        return out


#: the defaults of every run, defined once (the twin's params file states the same: tests/test_spec.py)
DEFAULT_SETTINGS = RunSettings()
