"""Typed configuration: YAML files in ``config/`` validated into pydantic models.

Every length is in metres, mass in kg, inertia in kg m^2, angles in radians
unless a field says otherwise. Vertical coordinates ``z`` are measured upwards
from the still-water level (z = 0 at the surface, z = -depth at the seabed),
as in Capytaine and WEC-Sim.

Each model is the one definition of its concept: the node parameters
(:func:`oswec_ros.nodes.params.declare_model`) and the command-line options are
made from it. Every field's description ends with its unit in brackets (``[-]``
when it has none) and its range is a pydantic constraint; a field that names
something from a registry (PTO laws, spectra) is a ``Literal`` of that registry's
names, so a law or spectrum added there is accepted here.

Errors from :func:`load_yaml` name the file, the key path and what was
expected, e.g. ``config/devices/x.yaml: flap.width: Input should be greater
than 0 (got -3)``.
"""

from __future__ import annotations

import re
import sysconfig
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, Mapping, TypeVar, get_args, get_origin

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

PACKAGE_ROOT = Path(__file__).resolve().parent
#: where an installed wheel puts the repository's data tree (config/, data/demo/), beside package.xml
INSTALLED_DATA_ROOT = Path(sysconfig.get_path("data")) / "share" / "oswec_ros"


def data_root() -> Path:
    """The folder holding ``config/`` and ``data/demo/``: the repository in a clone (editable
    install), else the installed ``share/oswec_ros`` (``pip install .``, see CMakeLists.txt)."""
    repo = PACKAGE_ROOT.parent
    return repo if (repo / "config" / "sites.yaml").is_file() else INSTALLED_DATA_ROOT


REPO_ROOT = data_root()
CONFIG_DIR = REPO_ROOT / "config"


def resolve_data_path(path: str | Path) -> Path:
    """``path`` as given if it exists (relative to the working folder) or is absolute, else the
    packaged one: relative to the data root (``config/devices/x.yaml``) or to ``config/``
    (``devices/x.yaml``); unchanged when none exists, so the error names it as given."""
    path = Path(path)
    if path.is_absolute() or path.exists():
        return path
    for root in (REPO_ROOT, CONFIG_DIR):
        if (root / path).exists():
            return root / path
    return path

#: the passive laws of the controller registry a device file's ``pto.kind`` names
#: (:func:`oswec_ros.control.registry.pto_controller`; tests/test_schema.py checks the two agree)
PTO_KINDS = ("damper", "spring_damper", "optimal_passive")
#: the names of :data:`oswec_ros.waves.SPECTRA` and :data:`oswec_ros.waves.DISCRETISATIONS`, here so
#: that the configuration imports no physics (tests/test_schema.py checks they are the registries')
SPECTRUM_KINDS = ("pm", "jonswap")
DISCRETISATION_KINDS = ("fixed", "equal_energy")
#: the names of the registries, as the types of the fields that choose from them
PtoKind = Literal[PTO_KINDS]
SpectrumKind = Literal[SPECTRUM_KINDS]
DiscretisationKind = Literal[DISCRETISATION_KINDS]


class ConfigError(ValueError):
    """A configuration file is missing, malformed or fails validation."""


class StrictModel(BaseModel):
    """Base model: unknown keys are errors, values are immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True)


# --------------------------------------------------------------------- sites
class Box(StrictModel):
    """Selection box in geographic coordinates [degrees]."""

    lon_min: float = Field(ge=-180, le=180)
    lon_max: float = Field(ge=-180, le=180)
    lat_min: float = Field(ge=-90, le=90)
    lat_max: float = Field(ge=-90, le=90)

    @model_validator(mode="after")
    def _ordered(self) -> "Box":
        if self.lon_min >= self.lon_max:
            raise ValueError(f"lon_min ({self.lon_min}) must be < lon_max ({self.lon_max})")
        if self.lat_min >= self.lat_max:
            raise ValueError(f"lat_min ({self.lat_min}) must be < lat_max ({self.lat_max})")
        return self

    def contains(self, lon, lat):
        """Boolean mask of points inside the box (edges included)."""
        return (lon >= self.lon_min) & (lon <= self.lon_max) & (lat >= self.lat_min) & (lat <= self.lat_max)


class Site(StrictModel):
    """A port and the box of hindcast points that represent it."""

    name: str
    description: str = ""
    box: Box


class SitesConfig(StrictModel):
    """``config/sites.yaml``: the study's ports."""

    rho: float = Field(1025.0, gt=0, description="sea water density [kg/m^3]")
    g: float = Field(9.81, gt=0, description="gravity [m/s^2]")
    sites: list[Site] = Field(min_length=1)

    def site(self, name: str) -> Site:
        for s in self.sites:
            if s.name.lower() == name.lower():
                return s
        known = ", ".join(s.name for s in self.sites)
        raise ConfigError(f"unknown site {name!r}; known sites: {known}")


# ------------------------------------------------------------------- devices
class FlapGeometry(StrictModel):
    """The flap: a box pitching about the y axis through its hinge.

    With a base, the box reaches down to ``base_gap`` above the base top: 0 (the
    default, as WEC-Sim's OSWEC) rests it on the base, so no water flows under
    it; a gap lets water through and removes much of the radiation damping.
    Without a base the box starts at the hinge. An STL flap brings its own bottom.
    """

    width: float = Field(gt=0, description="flap width along the crest (y) [m]")
    thickness: float = Field(1.8, gt=0, description="flap thickness in the wave direction (x) [m]")
    freeboard: float = Field(1.0, gt=0, description="flap top above still water [m]")
    hinge_height: float = Field(2.0, gt=0, description="hinge above the seabed [m]")
    base_gap: float = Field(0.0, ge=0, description="open gap from the base top to the flap bottom, "
                                                   "0 = the flap rests on the base [m]")
    stl: Path | None = Field(None, description="mesh file used instead of the generated box [-]")


class BaseGeometry(StrictModel):
    """The fixed base under the hinge (a box resting on the seabed)."""

    width: float = Field(18.0, gt=0, description="base width along y [m]")
    length: float = Field(1.8, gt=0, description="base length along x [m]")
    height: float = Field(1.8, gt=0, description="base height above the seabed [m]")
    stl: Path | None = Field(None, description="mesh file used instead of the generated box [-]")
    present: bool = Field(True, description="whether the base is in the BEM model [-]")


class MassProperties(StrictModel):
    """Rigid-body properties of the flap."""

    mass: float = Field(gt=0, description="flap mass [kg]")
    cog_z: float = Field(description="centre of gravity z (up, 0 at still water) [m]")
    pitch_inertia_cog: float = Field(gt=0, description="pitch inertia about the centre of gravity [kg m^2]")


class PtoLaw(StrictModel):
    """A device's PTO law: one of the passive laws of the controller registry
    (:mod:`oswec_ros.control.registry`) and its gains."""

    kind: PtoKind = Field("damper", description="control law [-]")
    damping: float = Field(12000.0, ge=0, description="damping c [N m s/rad]")
    stiffness: float = Field(0.0, description="stiffness k (spring_damper) [N m/rad]")


class PtoConfig(PtoLaw):
    """Power take-off at the hinge: its law and the machine's limits (the plant applies them,
    :class:`oswec_ros.pto.Limits`)."""

    torque_limit: float | None = Field(None, gt=0, description="saturation of the PTO torque [N m]")
    stroke_limit: float | None = Field(None, gt=0, lt=1.5707963267948966, description="pitch end stop [rad]")


class HydroSettings(StrictModel):
    """BEM settings: everything that changes the hydro database."""

    rho: float = Field(1000.0, gt=0, description="water density [kg/m^3]")
    g: float = Field(9.81, gt=0, description="gravity [m/s^2]")
    omega_min: float = Field(0.05, gt=0, description="lowest BEM frequency [rad/s]")
    omega_max: float = Field(5.0, gt=0, description="highest BEM frequency [rad/s]")
    n_omega: int = Field(60, ge=4, description="number of BEM frequencies [-]")
    wave_directions: list[float] = Field(default_factory=lambda: [0.0], description="BEM wave directions [rad]")
    panel_size: float = Field(0.5, gt=0, description="target panel edge [m]")
    lid: bool = Field(True, description="lid on the free surface against irregular frequencies [-]")
    symmetry: bool = Field(True, description="use the y-symmetry of the flap [-]")

    @model_validator(mode="after")
    def _range(self) -> "HydroSettings":
        if self.omega_min >= self.omega_max:
            raise ValueError(f"omega_min ({self.omega_min}) must be < omega_max ({self.omega_max})")
        return self


class DeviceConfig(StrictModel):
    """``config/devices/<name>.yaml``: one flap design at one water depth."""

    name: str = Field(description="device name [-]")
    water_depth: float = Field(gt=0, description="water depth at the device [m]")
    flap: FlapGeometry
    base: BaseGeometry = BaseGeometry()
    mass: MassProperties
    pto: PtoConfig = Field(PtoConfig(), description="the device's own PTO: what the twin and `oswec simulate` run [-]")
    hydro: HydroSettings = HydroSettings()

    @property
    def hinge_z(self) -> float:
        """Hinge z [m] (negative below still water)."""
        return -self.water_depth + self.flap.hinge_height

    @property
    def flap_height(self) -> float:
        """Flap height from hinge to top [m]."""
        return self.flap.freeboard - self.hinge_z

    @property
    def pitch_inertia_hinge(self) -> float:
        """Pitch inertia about the hinge [kg m^2], by the parallel-axis rule."""
        d = self.mass.cog_z - self.hinge_z
        return self.mass.pitch_inertia_cog + self.mass.mass * d**2

    @model_validator(mode="after")
    def _geometry(self) -> "DeviceConfig":
        if self.flap.hinge_height >= self.water_depth:
            raise ValueError(
                f"flap.hinge_height ({self.flap.hinge_height} m) must be below the surface "
                f"(water_depth {self.water_depth} m)"
            )
        if self.base.present and self.base.height > self.flap.hinge_height + 1e-9:
            raise ValueError(
                f"base.height ({self.base.height} m) is above the hinge "
                f"(flap.hinge_height {self.flap.hinge_height} m)"
            )
        if not (self.hinge_z < self.mass.cog_z < self.flap.freeboard):
            raise ValueError(
                f"mass.cog_z ({self.mass.cog_z} m) must lie on the flap, between the hinge "
                f"({self.hinge_z} m) and the top ({self.flap.freeboard} m)"
            )
        if self.flap.base_gap > 0 and not self.base.present:
            raise ValueError(f"flap.base_gap ({self.flap.base_gap} m) needs a base (base.present is false)")
        bottom_z = -self.water_depth + self.base.height + self.flap.base_gap
        if self.base.present and not bottom_z < min(0.0, self.mass.cog_z):
            raise ValueError(
                f"flap.base_gap ({self.flap.base_gap} m) puts the flap bottom at z = {bottom_z:g} m, "
                f"above the centre of gravity (mass.cog_z {self.mass.cog_z} m) or still water"
            )
        return self


# ---------------------------------------------------------------- sea state
class WaveSpec(StrictModel):
    """A sea state to synthesise: a regular wave, or an irregular sea from a spectrum.

    Used by ``oswec simulate``, the ``sea_state`` node and the studies, so that
    the same parameters always give the same wave field
    (:func:`oswec_ros.waves.wave_field`).
    """

    kind: Literal["regular", "irregular"] = Field("irregular", description="wave kind [-]")
    height: float = Field(2.5, gt=0, description="regular wave height H [m]")
    period: float = Field(8.0, gt=0, description="regular wave period T [s]")
    hs: float = Field(2.5, gt=0, description="significant wave height [m]")
    tp: float = Field(8.0, gt=0, description="peak period [s]")
    spectrum: SpectrumKind = Field("pm", description="spectrum shape [-]")
    gamma: float = Field(3.3, ge=1, description="JONSWAP peak enhancement [-]")
    seed: int = Field(0, ge=0, description="seed of the random phases [-]")
    n_components: int = Field(500, ge=1, description="number of wave components [-]")
    discretisation: DiscretisationKind = Field("fixed", description="frequency bins of the spectrum [-]")
    ramp_time: float = Field(100.0, ge=0, description="ramp-up time of the wave [s]")
    direction: float = Field(0.0, description="wave direction, 0 = head seas [rad]")


# ------------------------------------------------------- fields as parameters
@dataclass(frozen=True)
class FieldSchema:
    """What a field of a flat model accepts: what node parameters and command-line options are made of."""

    name: str
    kind: type  # of the value: float, int, str or bool
    default: Any
    description: str  # ends with the unit in brackets
    optional: bool = False  # None (off) allowed
    choices: tuple = ()  # of a Literal
    bounds: tuple = ()  # ((operator, value), ...), e.g. ((">", 0),)

    @property
    def unit(self) -> str:
        found = re.search(r"\[([^\]]*)\]\s*$", self.description)
        return found.group(1) if found else ""

    @property
    def expected(self) -> str:
        """What a value must be, as errors say it: "> 0 [m]", "'pm' or 'jonswap'"; "" if anything goes."""
        if self.choices:
            quoted = [repr(c) for c in self.choices]
            return " or ".join(quoted) if len(quoted) < 3 else f"{', '.join(quoted[:-1])} or {quoted[-1]}"
        return " and ".join(f"{op} {v:g}" for op, v in self.bounds) + f" [{self.unit}]" if self.bounds else ""


#: an optional field's None (off) as a node parameter or a command-line option: ``torque_limit: 0``
OFF = 0

_BOUNDS = (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<="))


def field_schemas(model: type[BaseModel], values: BaseModel | None = None) -> tuple[FieldSchema, ...]:
    """The fields of a flat ``model``; defaults from ``values`` (an instance) else the model's."""
    defaults = (values if values is not None else model()).model_dump()
    return tuple(_field_schema(name, info, defaults[name]) for name, info in model.model_fields.items())


def _field_schema(name: str, info, default) -> FieldSchema:
    annotation = info.annotation
    optional = get_origin(annotation) is not Literal and type(None) in get_args(annotation)
    if optional:  # X | None
        annotation = next(a for a in get_args(annotation) if a is not type(None))
    choices = get_args(annotation) if get_origin(annotation) is Literal else ()
    bounds = tuple((op, getattr(m, attr)) for m in info.metadata for attr, op in _BOUNDS if hasattr(m, attr))
    return FieldSchema(name, type(choices[0]) if choices else annotation, default, info.description or name,
                       optional, choices, bounds)


def field_errors(model: type[BaseModel], err: ValidationError, names: Mapping[str, str]) -> str:
    """One line for the errors of ``model`` built from user inputs; ``names`` maps a field to
    what the user calls it (``parameter 'wave.hs'``, ``--hs``)."""
    schemas = {f.name: f for f in field_schemas(model)}
    problems = []
    for e in err.errors():
        field = schemas.get(e["loc"][0]) if e["loc"] else None
        if field is None:  # a check across fields
            problems.append(e["msg"].removeprefix("Value error, "))
        elif field.expected:
            none = f" or {OFF} (none)" if field.optional else ""
            finite = "a finite number " if e["type"] == "finite_number" else ""
            problems.append(f"{names[field.name]} must be {finite}{field.expected}{none} (got {e['input']!r})")
        else:
            problems.append(f"{names[field.name]}: {e['msg']} (got {e['input']!r})")
    return "; ".join(problems)


# ------------------------------------------------------------------ loading
M = TypeVar("M", bound=BaseModel)


def format_errors(path: Path, err: ValidationError) -> str:
    lines = []
    for e in err.errors():
        key = ".".join(str(p) for p in e["loc"]) or "<top level>"
        got = f" (got {e['input']!r})" if e["type"] not in ("missing",) and "input" in e else ""
        if e["type"] == "extra_forbidden":
            lines.append(f"{path}: {key}: unknown key")
        else:
            lines.append(f"{path}: {key}: {e['msg']}{got}")
    return "\n".join(lines)


def yaml_value(text: str):
    """A command-line value (``--set``, ``--controller-param``): a number where Python reads one
    (YAML 1.1 reads '2e6' as a string), else YAML (booleans, strings, lists)."""
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return yaml.safe_load(text)


def read_yaml(path: str | Path) -> dict:
    """Read a YAML mapping; errors name the file and the line."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such configuration file")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ConfigError(f"{path}:{where}: malformed YAML: {getattr(e, 'problem', e)}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level, got {type(data).__name__}")
    return data


def load_yaml(path: str | Path, model: type[M]) -> M:
    """Read ``path`` and validate it into ``model``; relative STL paths resolve beside the file."""
    path = Path(path)
    data = read_yaml(path)
    try:
        obj = model.model_validate(data)
    except ValidationError as e:
        raise ConfigError(format_errors(path, e)) from None
    return obj


def load_device(path: str | Path) -> DeviceConfig:
    """Load a device file (:func:`resolve_data_path`), resolving relative STL paths against the file's folder."""
    path = resolve_data_path(path)
    dev = load_yaml(path, DeviceConfig)
    updates = {}
    for part in ("flap", "base"):
        geom = getattr(dev, part)
        if geom.stl is not None and not geom.stl.is_absolute():
            updates[part] = geom.model_copy(update={"stl": (path.parent / geom.stl).resolve()})
    return dev.model_copy(update=updates) if updates else dev


def load_sites(path: str | Path = CONFIG_DIR / "sites.yaml") -> SitesConfig:
    return load_yaml(path, SitesConfig)
