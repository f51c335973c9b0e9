"""Node parameters: those several nodes share, and those made from the configuration models.

A model of :mod:`oswec_ros.config` (``WaveSpec``, ``PtoConfig``) is the one definition of its
parameters. :func:`model_params` turns its fields into node parameters under a prefix
(``wave.hs``, ``pto.damping``): the field's type and default, its description (unit
included) and its range in the ROS ParameterDescriptor (``floating_point_range`` /
``integer_range``; the choices of a ``Literal`` in ``additional_constraints``).
:func:`declare_model` declares them on a node and builds the model from their values, so a
bad value is reported, in one line naming the parameter, against the model's own constraint.

An optional field (``None`` = off, e.g. ``PtoConfig.torque_limit``) is a ROS double whose
``0`` (:data:`oswec_ros.config.OFF`) means None: ``pto.torque_limit: 0`` is "no torque limit".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from pydantic import BaseModel, ValidationError
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterValueException
from rclpy.parameter import Parameter

from ..config import (CONFIG_DIR, OFF, REPO_ROOT, ConfigError, DeviceConfig, FieldSchema, field_errors, field_schemas,
                      load_device)
from ..spec import DEFAULT_SETTINGS
from .base import Param, ParameterError, positive

DEVICE_PARAM = Param("device", str(CONFIG_DIR / "devices" / "wecsim_oswec.yaml"),
                     "device YAML (geometry, mass, hydro settings, PTO)")
DT_PARAM = Param("dt", DEFAULT_SETTINGS.dt, "simulation time step [s]", positive, "> 0 [s]")
HYDRO_CACHE_PARAM = Param("hydro_cache", "", "hydro database cache folder; empty = the default")
ARRAY_PARAM = Param("array", "", "array file (N flaps of one design, config/devices/arrays/); empty = "
                    "the single flap of 'device'. Each flap's topics are in its namespace /flap_N")
# Every node of a run shares it (params file /** section): messages of another run are ignored.
RUN_ID_PARAM = Param("run_id", "", "the run's id; empty = sea_state makes one, the others adopt it")
# The PTO machine's limits: the plant applies them (flap_dynamics), the controller is told them
# (pto_controller): one value for both. DEVICE_LIMIT: the device file's pto block (each flap's, in an array).
DEVICE_LIMIT = -1.0
TORQUE_LIMIT_PARAM = Param("torque_limit", DEVICE_LIMIT, "the PTO machine's torque limit, applied by the plant "
                           "whatever the controller [N m]; 0 = none, -1 = the device file's pto.torque_limit",
                           lambda v: v == DEVICE_LIMIT or v >= 0, ">= 0 [N m] or -1")
STROKE_LIMIT_PARAM = Param("stroke_limit", DEVICE_LIMIT, "the pitch beyond which the plant's end stop acts [rad]; "
                           "0 = none, -1 = the device file's pto.stroke_limit",
                           lambda v: v == DEVICE_LIMIT or 0 <= v < math.pi / 2, "in [0, pi/2) [rad] or -1")

INT64_MAX = 2**63 - 1  # the end of a ROS IntegerRange open upwards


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
    return get_hydro(device, cache_dir=cache or None)


def plant_limits(p: dict, pto):
    """The :class:`oswec_ros.pto.Limits` of the ``torque_limit`` and ``stroke_limit`` parameters in
    ``p`` over a device's (or an array flap's) PtoConfig ``pto``."""
    from ..pto import Limits

    def given(name: str):
        return None if p[name] == DEVICE_LIMIT else p[name]

    return Limits.of_pto(pto).overridden(given("torque_limit"), given("stroke_limit"))


def load_array_param(value: str):
    """The :class:`~oswec_ros.array.FlapArray` of the ``array`` parameter, None when it is empty."""
    if not value:
        return None
    from ..array.layout import load_array
    try:
        return load_array(resolve_path(value))
    except ConfigError as e:
        raise ParameterError(f"parameter 'array': {e}") from None


def load_array_hydro_param(array, cache: str):
    """The array's :class:`~oswec_ros.array.ArrayHydro` (as :func:`load_hydro_param`: ``oswec twin``
    builds it before any node starts)."""
    from ..hydro.database import get_array_hydro
    return get_array_hydro(array, cache_dir=cache or None)


# ------------------------------------------------------------ parameters from a model
@dataclass(frozen=True)
class FieldParam(Param):
    """A node parameter made from one field of a configuration model."""

    schema: FieldSchema | None = None

    def descriptor(self, ranged: bool = True) -> ParameterDescriptor:
        """The ROS descriptor: description with unit, choices, and the range unless ``ranged`` is off."""
        f = self.schema
        constraints = [f"one of: {', '.join(f.choices)}"] if f.choices else []
        constraints += [f"{OFF} = none"] if f.optional else []
        d = ParameterDescriptor(type=Parameter.Type.from_parameter_value(self.default).value,
                                description=self.help, dynamic_typing=True, read_only=not self.dynamic,
                                additional_constraints="; ".join(constraints))
        low = max((v for op, v in f.bounds if op in (">", ">=")), default=None)
        high = min((v for op, v in f.bounds if op in ("<", "<=")), default=None)
        if f.optional and low is not None:
            low = min(low, OFF)
        if ranged and (low, high) != (None, None):
            if f.kind is int:
                d.integer_range = [IntegerRange(from_value=int(-INT64_MAX if low is None else low),
                                                to_value=int(INT64_MAX if high is None else high), step=1)]
            else:
                d.floating_point_range = [FloatingPointRange(from_value=-math.inf if low is None else float(low),
                                                             to_value=math.inf if high is None else float(high))]
        return d

    def to_model(self, value):
        """The model's value of the ROS ``value`` (an optional field's OFF is None)."""
        return None if self.schema.optional and value == OFF else value


def model_params(model: type[BaseModel], prefix: str, values: BaseModel | None = None,
                 dynamic: tuple[str, ...] = ()) -> tuple[FieldParam, ...]:
    """One node parameter per field of ``model``, named ``prefix + field``; defaults from
    ``values`` (an instance, e.g. a device's ``pto``) else the model's own. The fields named in
    ``dynamic`` may change during a run; the others are read-only."""
    return tuple(FieldParam(prefix + f.name, f.kind(OFF if f.default is None else f.default),
                            f"{f.description}; {OFF} = none" if f.optional else f.description,
                            dynamic=f.name in dynamic, schema=f)
                 for f in field_schemas(model, values))


def _declare(node, spec: FieldParam):
    """Declare one parameter; its value, type-checked (the model checks the range)."""
    try:
        value = node.declare_parameter(spec.name, spec.default, spec.descriptor()).value
    except InvalidParameterValueException:
        # outside the descriptor's range: declared without it, so that the model says what is expected
        value = node.declare_parameter(spec.name, spec.default, spec.descriptor(ranged=False)).value
    return spec.validate(node.get_name(), value)


def build_model(model: type[BaseModel], params: tuple[FieldParam, ...], values: dict, node_name: str):
    """``model`` from the parameters' values (name -> ROS value); ParameterError names the parameter."""
    try:
        return model(**{p.schema.name: p.to_model(values[p.name]) for p in params})
    except ValidationError as e:
        names = {p.schema.name: f"parameter '{p.name}'" for p in params}
        raise ParameterError(f"{node_name}: {field_errors(model, e, names)}") from None


def declare_model(node, model: type[BaseModel], prefix: str, values: BaseModel | None = None,
                  dynamic: tuple[str, ...] = ()):
    """Declare ``model``'s parameters on ``node`` (see :func:`model_params`; read-only except the
    fields in ``dynamic``) and return the model their values describe; ParameterError names the
    bad parameter and what it must be."""
    params = model_params(model, prefix, values, dynamic)
    declared = {p.name: _declare(node, p) for p in params}
    return build_model(model, params, declared, node.get_name())
