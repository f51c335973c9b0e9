"""The options that describe a run, shared by ``oswec simulate``, ``oswec twin`` and ``oswec array
simulate``: one option per field of :class:`oswec_ros.spec.RunSpec` (its sea, PTO law, limits and
settings), built into a RunSpec by :func:`run_spec`. An option not given (None) is not set, so
the spec keeps its one default (headless) or the twin's params file keeps its value (the twin
passes only the fields given: :meth:`RunSpec.twin_overrides`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import typer
from pydantic import ValidationError

from ..config import PtoLaw, WaveSpec, field_errors, field_schemas
from ..spec import DEFAULT_DEVICE, RADIATION_KINDS, RunSettings, RunSpec

WaveKind = WaveSpec.model_fields["kind"].annotation
RadiationKind = Literal[RADIATION_KINDS]

# What the errors name: the option of each field.
WAVE_FLAGS = {"kind": "--wave", "height": "--height", "period": "--period", "hs": "--hs", "tp": "--tp",
              "spectrum": "--spectrum", "gamma": "--gamma", "seed": "--seed", "n_components": "--n-components",
              "discretisation": "--discretisation", "ramp_time": "--ramp", "direction": "--direction"}
PTO_FLAGS = {"kind": "--pto", "damping": "--damping", "stiffness": "--stiffness"}
SETTINGS_FLAGS = {"duration": "--duration", "dt": "--dt", "window_start": "--window-start", "drag": "--drag",
                  "radiation": "--radiation"}
SPEC_FLAGS = {"torque_limit": "--torque-limit", "stroke_limit": "--stroke-limit", "device": "--device",
              "controller": "--controller", "controller_params": "--controller-param"}


def field_help(model, field: str, default: str = "") -> str:
    """An option's help: the field's description (with its unit) and its default."""
    f = next(f for f in field_schemas(model) if f.name == field)
    return f"{f.description} ({default or f'default: {f.default!r}'})"


def _option(flag: str, model, field: str, default: str = ""):
    return typer.Option(None, flag, help=field_help(model, field, default))


# One typer option per field: the signatures of the commands use these.
WAVE_OPTIONS = {name: _option(flag, WaveSpec, name) for name, flag in WAVE_FLAGS.items()}
PTO_OPTIONS = {name: _option(flag, PtoLaw, name, "default: the device file's") for name, flag in PTO_FLAGS.items()}
LIMIT_OPTIONS = {name: _option(SPEC_FLAGS[name], RunSpec, name, "default: the device file's")
                 for name in ("torque_limit", "stroke_limit")}
SETTINGS_OPTIONS = {name: _option(flag, RunSettings, name) for name, flag in SETTINGS_FLAGS.items()}
DEVICE_OPTION = typer.Option(DEFAULT_DEVICE, "--device", "-d", help="device YAML")


def _given(values: dict) -> dict:
    return {k: v for k, v in values.items() if v is not None}


def _build(model, flags: dict, values: dict):
    try:
        return model(**values)
    except ValidationError as e:
        raise ValueError(field_errors(model, e, flags)) from None


def run_spec(device: Path | None = None, *, wave: dict, pto: dict | None = None, limits: dict | None = None,
             settings: dict | None = None, controller: str | None = None,
             controller_params: dict | None = None) -> RunSpec:
    """The RunSpec of the options given (None: not given); ValueError naming the option."""
    from ..control.registry import parse_params
    if controller_params and not controller:
        raise ValueError("--controller-param needs --controller")
    spec = {"wave": _build(WaveSpec, WAVE_FLAGS, _given(wave)),
            "settings": _build(RunSettings, SETTINGS_FLAGS, _given(settings or {})),
            **_given({"device": device, "controller": controller}), **_given(limits or {})}
    pto = _given(pto or {})
    if pto:
        _build(PtoLaw, PTO_FLAGS, pto)  # each value checked, the option named
        spec["pto"] = pto
    if controller_params:
        spec["controller_params"] = parse_params(controller_params)
    return _build(RunSpec, SPEC_FLAGS, spec)
