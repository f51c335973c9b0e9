"""One schema per concept: the config models define the node parameters and the CLI options,
the registries define the choices, and the twin runs a device file's own PTO."""

import json
import math
import re
from pathlib import Path
from typing import Literal, get_args, get_origin, get_type_hints

import pytest
from pydantic import BaseModel
from typer.testing import CliRunner

from oswec_ros.config import (CONFIG_DIR, BaseGeometry, DeviceConfig, FlapGeometry, HydroSettings, MassProperties,
                              PtoConfig, PtoLaw, WaveSpec, field_schemas, load_device)
from oswec_ros.dynamics import RADIATION_MODELS
from oswec_ros.config import PTO_KINDS
from oswec_ros.site.readers import READERS
from oswec_ros.waves import DISCRETISATIONS, SPECTRA  # the registries config.py names

REPO = Path(__file__).resolve().parents[1]
COARSE_DEVICE = REPO / "tests" / "data" / "coarse_device.yaml"
DEVICES = sorted((CONFIG_DIR / "devices").glob("*.yaml"))


def _option_choices(command, parameter: str) -> tuple:
    """The choices of a command's option: the values of its (possibly optional) Literal type."""
    hint = get_type_hints(command)[parameter]
    return get_args(next(a for a in (hint, *get_args(hint)) if get_origin(a) is Literal))


# ------------------------------------------------------------------ registries
def test_choices_are_the_registries():
    from oswec_ros.commands import aep, simulate, site

    from oswec_ros.control import builtin_controllers, pto_controller

    kinds = {f.name: f.choices for f in field_schemas(PtoConfig)}
    assert kinds["kind"] == tuple(PTO_KINDS)
    for kind in PTO_KINDS:  # a device file's law is the registry's controller of that name
        name, params = pto_controller(PtoConfig(kind=kind))
        assert name == kind and isinstance(builtin_controllers()[name](**params), builtin_controllers()[name])
    wave = {f.name: f.choices for f in field_schemas(WaveSpec)}
    assert wave["spectrum"] == tuple(SPECTRA) and wave["discretisation"] == tuple(DISCRETISATIONS)
    assert _option_choices(simulate.command, "pto") == tuple(PTO_KINDS)
    assert _option_choices(simulate.command, "radiation") == tuple(RADIATION_MODELS)
    assert _option_choices(simulate.command, "spectrum") == tuple(SPECTRA)
    assert _option_choices(site.assess_command, "fmt") == tuple(READERS)
    assert _option_choices(aep.command, "fmt") == tuple(READERS)
    assert _option_choices(aep.command, "spectrum") == tuple(SPECTRA)


@pytest.mark.parametrize("model", [WaveSpec, PtoConfig, DeviceConfig, FlapGeometry, BaseGeometry, MassProperties,
                                   HydroSettings])
def test_every_field_states_its_unit(model):
    for name, info in model.model_fields.items():
        if isinstance(info.annotation, type) and issubclass(info.annotation, BaseModel):
            continue  # a section: its own fields say
        assert re.search(r"\[[^\]]*\]$", info.description or ""), f"{model.__name__}.{name}"


# ---------------------------------------------------------- generated parameters
@pytest.mark.parametrize("model, prefix", [(WaveSpec, "wave."), (PtoConfig, "pto.")])
def test_every_field_is_a_parameter_with_type_unit_and_range(model, prefix):
    from rcl_interfaces.msg import ParameterType

    from oswec_ros.nodes.params import model_params

    params = {p.name: p for p in model_params(model, prefix)}
    assert sorted(params) == sorted(prefix + name for name in model.model_fields)
    ros_type = {float: ParameterType.PARAMETER_DOUBLE, int: ParameterType.PARAMETER_INTEGER,
                str: ParameterType.PARAMETER_STRING}
    for p in params.values():
        d = p.descriptor()
        assert d.type == ros_type[p.schema.kind], p.name
        assert f"[{p.schema.unit}]" in d.description, p.name
        if p.schema.choices:
            assert d.additional_constraints == "one of: " + ", ".join(p.schema.choices)
        lows = [v for op, v in p.schema.bounds if op in (">", ">=")]
        if p.schema.kind is float and lows:
            assert d.floating_point_range[0].from_value == min(lows + [0] * p.schema.optional)
            highs = [v for op, v in p.schema.bounds if op in ("<", "<=")]
            assert d.floating_point_range[0].to_value == min(highs + [math.inf])
        if p.schema.kind is int and lows:
            assert d.integer_range[0].from_value == lows[0]
        if not p.schema.bounds:
            assert not d.floating_point_range and not d.integer_range


def test_optional_fields_are_zero_for_none():
    from oswec_ros.nodes.params import model_params

    params = {p.name: p for p in model_params(PtoConfig, "pto.", PtoConfig(torque_limit=5e4))}
    assert params["pto.torque_limit"].default == 5e4 and params["pto.stroke_limit"].default == 0.0
    assert params["pto.stroke_limit"].to_model(0.0) is None and "0 = none" in params["pto.stroke_limit"].help


@pytest.fixture
def ros_context():
    import rclpy
    contexts = []

    def init(*overrides):
        ctx = rclpy.Context()
        args = ["test", "--ros-args", *[a for o in overrides for a in ("-p", o)]]
        rclpy.init(args=args, context=ctx)
        contexts.append(ctx)
        return ctx

    yield init
    for ctx in contexts:
        rclpy.try_shutdown(context=ctx)


def _declare(ctx, model, prefix, values=None):
    import rclpy

    from oswec_ros.nodes.params import declare_model
    node = rclpy.create_node("schema_test", context=ctx)
    try:
        return declare_model(node, model, prefix, values), node.describe_parameter(f"{prefix}kind")  # a Literal
    finally:
        node.destroy_node()


@pytest.mark.parametrize("override, message", [
    ("wave.hs:=-1.0", "schema_test: parameter 'wave.hs' must be > 0 [m] (got -1.0)"),  # outside the ROS range
    ("wave.hs:=0.0", "schema_test: parameter 'wave.hs' must be > 0 [m] (got 0.0)"),  # on its edge: the model
    ("wave.n_components:=0", "parameter 'wave.n_components' must be >= 1 [-] (got 0)"),
    ("wave.spectrum:=bretschneider", "parameter 'wave.spectrum' must be 'pm' or 'jonswap' (got 'bretschneider')"),
    ("wave.tp:=fast", "parameter 'wave.tp' must be float, got 'fast'"),
])
def test_a_bad_value_is_one_line_naming_the_parameter(ros_context, override, message):
    from oswec_ros.nodes.base import ParameterError

    with pytest.raises(ParameterError) as err:
        _declare(ros_context(override), WaveSpec, "wave.")
    assert message in str(err.value) and "\n" not in str(err.value)


def test_declared_values_build_the_model(ros_context):
    ctx = ros_context("wave.hs:=1.5", "wave.seed:=7", "wave.kind:=regular", "wave.height:=3")
    spec, kind = _declare(ctx, WaveSpec, "wave.")
    assert spec == WaveSpec(kind="regular", hs=1.5, seed=7, height=3.0)  # an int is fine for a float
    assert kind.additional_constraints == "one of: regular, irregular"


def test_pto_defaults_are_the_device_values_and_parameters_override_them(ros_context):
    device_pto = PtoConfig(kind="spring_damper", damping=5e5, stiffness=-2e4, torque_limit=3e5)
    cfg, _ = _declare(ros_context(), PtoConfig, "pto.", device_pto)
    assert cfg == device_pto
    cfg, _ = _declare(ros_context("pto.damping:=1000.0", "pto.torque_limit:=0.0"), PtoConfig, "pto.", device_pto)
    assert cfg == device_pto.model_copy(update={"damping": 1000.0, "torque_limit": None})


@pytest.mark.ros
def test_pto_controller_runs_the_device_files_pto(tmp_path):
    """The node itself: no pto.* parameter given, the law is the device file's pto block."""
    import rclpy

    from oswec_ros.nodes.pto_controller import PtoControllerNode

    device = tmp_path / "device.yaml"
    device.write_text(COARSE_DEVICE.read_text().replace(
        "pto: {kind: damper, damping: 12000.0}",
        "pto: {kind: spring_damper, damping: 4.0e5, stiffness: -1.0e4, torque_limit: 2.0e5}"))
    rclpy.init(args=["test", "--ros-args", "-p", f"device:={device}"])
    try:
        node = PtoControllerNode()
        pto = load_device(device).pto
        assert node.cfg == PtoLaw(**{name: getattr(pto, name) for name in PtoLaw.model_fields})
        assert node.law.gains == {"damping": 4.0e5, "stiffness": -1.0e4}  # the torque limit is the plant's
        assert node.get_parameter("pto.kind").value == "spring_damper"
        node.destroy_node()
    finally:
        rclpy.try_shutdown()


# ------------------------------------------------------ simulate == twin, per device
DURATION, RAMP = 60.0, 20.0  # [s]: a short run, to keep the suite fast


@pytest.mark.ros
@pytest.mark.parametrize("device", DEVICES, ids=lambda p: p.stem)
def test_simulate_and_the_twin_give_the_same_power_for_every_device(device, tmp_path):
    """One RunSpec, headless and as the twin's parameters: no PTO option, so both run the device
    file's own PTO (and its hydro)."""
    from oswec_ros.cli import app
    from oswec_ros.commands import simulate

    from oswec_ros.spec import RunSpec

    spec = RunSpec(device=device, wave={"ramp_time": RAMP}, settings={"duration": DURATION})
    sim_json = tmp_path / "simulate.json"
    assert simulate.run(spec, json_path=sim_json, progress=False) == 0
    twin_json = tmp_path / "twin.json"
    res = CliRunner().invoke(app, ["twin", "--no-record", "--json", str(twin_json),
                                   *[arg for o in spec.twin_overrides() for arg in ("--set", o)]])
    assert res.exit_code == 0, res.output
    twin = json.loads(twin_json.read_text())
    headless = json.loads(sim_json.read_text())
    assert twin["faults"] == {"fallback": 0, "late": 0, "stale": 0, "rejected": 0, "refused": 0}
    assert headless["pto"] == load_device(device).pto.kind
    assert twin["run"]["mean_power"] == pytest.approx(headless["mean_power"], rel=1e-9)
