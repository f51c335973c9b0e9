"""Node parameters: those several nodes share, and those made from the configuration models.

A model of :mod:`oswec_ros.config` (``WaveSpec``, ``PtoConfig``) is the one definition of its
parameters. :func:`model_params` turns its fields into node parameters under a prefix
(``wave.hs``, ``pto.damping``): the field's type and default, its description (unit
included) and its range in the ROS ParameterDescriptor (``floating_point_range`` /
``integer_range``; the choices of a ``Literal`` in ``additional_constraints``).
:func:`declare_model` declares them on a node and builds the model from their values, so a
bad value is reported, in one line naming the parameter, against the model's own constraint.

An optional field (``None`` = off, e.g. ``PtoConfig.torque_limit``) is a ROS double whose
``0`` means None: ``pto.torque_limit: 0`` is "no torque limit".
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, get_args, get_origin

from pydantic import BaseModel, ValidationError
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterValueException
from rclpy.parameter import Parameter

from ..config import CONFIG_DIR, REPO_ROOT, ConfigError, DeviceConfig, load_device
from .base import Param, ParameterError, positive

DEVICE_PARAM = Param("device", str(CONFIG_DIR / "devices" / "wecsim_oswec.yaml"),
                     "device YAML (geometry, mass, hydro settings, PTO)")
DT_PARAM = Param("dt", 0.1, "simulation time step [s]", positive, "> 0 [s]")
HYDRO_CACHE_PARAM = Param("hydro_cache", "", "hydro database cache folder; empty = the default")

INT64_MAX = 2**63 - 1  # the end of a ROS IntegerRange open upwards
NONE_VALUE = 0  # the ROS value of an optional field's None


def resolve_path(value: str) -> Path:
    """A path as given, else relative to the repository root (params files use repo paths)."""
    path = Path(value)
    if path.is_absolute() or path.exists():
        return path
    return REPO_ROOT / path


def load_device_param(value: str) -> DeviceConfig:
    try:
        return load_device(resolve_path(value))
    except ConfigError as e:
        raise ParameterError(f"parameter 'device': {e}") from None


def load_hydro_param(device: DeviceConfig, cache: str):
    """The device's :class:`~oswec_ros.hydro.HingeHydro` from the ``hydro_cache`` parameter's folder
    (empty = the default cache), built there if missing: ``oswec twin`` builds it before any node
    starts, so for its nodes this is a cache hit."""
    from ..hydro import get_hydro
    return get_hydro(device, cache_dir=cache or None, progress=False)


# ------------------------------------------------------------ parameters from a model
@dataclass(frozen=True)
class FieldParam(Param):
    """A node parameter made from one field of a configuration model."""

    field: str = ""
    optional: bool = False  # None in the model, NONE_VALUE here
    choices: tuple = ()
    bounds: tuple = ()  # ((operator, value), ...) of the field's constraints, e.g. ((">", 0),)

    def descriptor(self, ranged: bool = True) -> ParameterDescriptor:
        """The ROS descriptor: description with unit, choices, and the range unless ``ranged`` is off."""
        d = ParameterDescriptor(type=Parameter.Type.from_parameter_value(self.default).value,
                                description=self.help, dynamic_typing=True,
                                additional_constraints=self._constraints())
        low = max((v for op, v in self.bounds if op in (">", ">=")), default=None)
        high = min((v for op, v in self.bounds if op in ("<", "<=")), default=None)
        if self.optional:
            low = NONE_VALUE if low is None else min(low, NONE_VALUE)
        if ranged and (low, high) != (None, None):
            if isinstance(self.default, int):
                d.integer_range = [IntegerRange(from_value=int(-INT64_MAX if low is None else low),
                                                to_value=int(INT64_MAX if high is None else high), step=1)]
            else:
                d.floating_point_range = [FloatingPointRange(from_value=-math.inf if low is None else float(low),
                                                             to_value=math.inf if high is None else float(high))]
        return d

    def _constraints(self) -> str:
        text = f"one of: {', '.join(self.choices)}" if self.choices else ""
        return f"{text}; {NONE_VALUE} = none".lstrip("; ") if self.optional else text

    def to_model(self, value):
        """The model's value of the ROS ``value`` (an optional field's NONE_VALUE is None)."""
        return None if self.optional and value == NONE_VALUE else value


def _unit(description: str) -> str:
    found = re.search(r"\[([^\]]*)\]\s*$", description)
    return f" [{found.group(1)}]" if found else ""


def _expected(choices: tuple, bounds: tuple, optional: bool, unit: str) -> str:
    """What a value must be, as the parameter errors say it: "> 0 [m]", "'pm' or 'jonswap'"."""
    if choices:
        quoted = [repr(c) for c in choices]
        return " or ".join(quoted) if len(quoted) < 3 else f"{', '.join(quoted[:-1])} or {quoted[-1]}"
    text = " and ".join(f"{op} {v:g}" for op, v in bounds) + unit if bounds else ""
    return f"{text} or {NONE_VALUE} (none)" if optional and text else text


_BOUNDS = (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<="))


def _field_param(prefix: str, name: str, info, default) -> FieldParam:
    annotation = info.annotation
    optional = get_origin(annotation) is not Literal and type(None) in get_args(annotation)
    if optional:  # X | None
        annotation = next(a for a in get_args(annotation) if a is not type(None))
    choices = get_args(annotation) if get_origin(annotation) is Literal else ()
    kind = type(choices[0]) if choices else annotation
    bounds = tuple((op, getattr(m, attr)) for m in info.metadata for attr, op in _BOUNDS if hasattr(m, attr))
    description = info.description or name
    help_text = f"{description}; {NONE_VALUE} = none" if optional else description
    return FieldParam(f"{prefix}{name}", kind(NONE_VALUE if default is None else default), help_text,
                      expected=_expected(choices, bounds, optional, _unit(description)),
                      field=name, optional=optional, choices=choices, bounds=bounds)


def model_params(model: type[BaseModel], prefix: str, values: BaseModel | None = None) -> tuple[FieldParam, ...]:
    """One node parameter per field of ``model``, named ``prefix + field``; defaults from
    ``values`` (an instance, e.g. a device's ``pto``) else the model's own."""
    defaults = (values if values is not None else model()).model_dump()
    return tuple(_field_param(prefix, name, info, defaults[name]) for name, info in model.model_fields.items())


def _declare(node, spec: FieldParam):
    """Declare one parameter; its value, type-checked (the model checks the range)."""
    try:
        value = node.declare_parameter(spec.name, spec.default, spec.descriptor()).value
    except InvalidParameterValueException:
        # outside the descriptor's range: declared without it, the model names what was expected
        value = node.declare_parameter(spec.name, spec.default, spec.descriptor(ranged=False)).value
    return spec.validate(node.get_name(), value)


def build_model(model: type[BaseModel], prefix: str, specs: tuple[FieldParam, ...], values: dict,
                node_name: str):
    """``model`` from the parameter values (name -> ROS value); ParameterError names the parameter."""
    try:
        return model(**{spec.field: spec.to_model(values[spec.name]) for spec in specs})
    except ValidationError as e:
        by_field = {spec.field: spec for spec in specs}
        problems = [_problem(err, prefix, by_field, values) for err in e.errors()]
        raise ParameterError(f"{node_name}: {'; '.join(problems)}") from None


def _problem(err: dict, prefix: str, by_field: dict, values: dict) -> str:
    spec = by_field.get(err["loc"][0]) if err["loc"] else None
    if spec is None:  # a check across fields
        return f"parameters '{prefix}*': {err['msg']}"
    if spec.expected:
        return f"parameter '{spec.name}' must be {spec.expected} (got {values[spec.name]!r})"
    return f"parameter '{spec.name}': {err['msg']} (got {values[spec.name]!r})"


def declare_model(node, model: type[BaseModel], prefix: str, values: BaseModel | None = None):
    """Declare ``model``'s parameters on ``node`` (see :func:`model_params`) and return the model
    their values describe; ParameterError names the bad parameter and what it must be."""
    specs = model_params(model, prefix, values)
    declared = {spec.name: _declare(node, spec) for spec in specs}
    return build_model(model, prefix, specs, declared, node.get_name())
