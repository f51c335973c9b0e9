"""Typed configuration: YAML files in ``config/`` validated into pydantic models.

Every length is in metres, mass in kg, inertia in kg m^2, angles in radians
unless a field says otherwise. Vertical coordinates ``z`` are measured upwards
from the still-water level (z = 0 at the surface, z = -depth at the seabed),
as in Capytaine and WEC-Sim.

Errors from :func:`load_yaml` name the file, the key path and what was
expected, e.g. ``config/devices/x.yaml: flap.width: Input should be greater
than 0 (got -3)``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal, TypeVar

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

PACKAGE_ROOT = Path(__file__).resolve().parent
REPO_ROOT = PACKAGE_ROOT.parent
CONFIG_DIR = REPO_ROOT / "config"


class ConfigError(ValueError):
    """A configuration file is missing, malformed or fails validation."""


class _Strict(BaseModel):
    """Base model: unknown keys are errors, values are immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True)


# --------------------------------------------------------------------- sites
class Box(_Strict):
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


class Site(_Strict):
    """A port and the box of hindcast points that represent it."""

    name: str
    description: str = ""
    box: Box


class SitesConfig(_Strict):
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
class FlapGeometry(_Strict):
    """The flap: a box pitching about the y axis through its hinge.

    With a base, the box reaches down to ``base_gap`` above the base top: 0 (the
    default, as WEC-Sim's OSWEC) rests it on the base, so no water flows under
    it; a gap lets water through and removes much of the radiation damping.
    Without a base the box starts at the hinge. An STL flap brings its own bottom.
    """

    width: float = Field(gt=0, description="along the crest (y) [m]")
    thickness: float = Field(1.8, gt=0, description="in the wave direction (x) [m]")
    freeboard: float = Field(1.0, gt=0, description="flap top above still water [m]")
    hinge_height: float = Field(2.0, gt=0, description="hinge above the seabed [m]")
    base_gap: float = Field(0.0, ge=0, description="open gap from the base top to the flap bottom [m]; "
                                                   "0: the flap rests on the base")
    stl: Path | None = Field(None, description="mesh file used instead of the generated box")


class BaseGeometry(_Strict):
    """The fixed base under the hinge (a box resting on the seabed)."""

    width: float = Field(18.0, gt=0, description="along y [m]")
    length: float = Field(1.8, gt=0, description="along x [m]")
    height: float = Field(1.8, gt=0, description="above the seabed [m]")
    stl: Path | None = None
    present: bool = True


class MassProperties(_Strict):
    """Rigid-body properties of the flap."""

    mass: float = Field(gt=0, description="[kg]")
    cog_z: float = Field(description="centre of gravity z [m] (z up, 0 at still water)")
    pitch_inertia_cog: float = Field(gt=0, description="pitch inertia about the centre of gravity [kg m^2]")


class PtoConfig(_Strict):
    """Power take-off at the hinge."""

    kind: Literal["damper", "spring_damper", "optimal_passive"] = "damper"
    damping: float = Field(12000.0, ge=0, description="[N m s/rad]")
    stiffness: float = Field(0.0, description="[N m/rad]")
    torque_limit: float | None = Field(None, gt=0, description="[N m]")
    stroke_limit: float | None = Field(None, gt=0, description="pitch limit [rad]")


class HydroSettings(_Strict):
    """BEM settings: everything that changes the hydro database."""

    rho: float = Field(1000.0, gt=0, description="water density [kg/m^3]")
    g: float = Field(9.81, gt=0, description="[m/s^2]")
    omega_min: float = Field(0.05, gt=0, description="[rad/s]")
    omega_max: float = Field(5.0, gt=0, description="[rad/s]")
    n_omega: int = Field(60, ge=4)
    wave_directions: list[float] = Field(default_factory=lambda: [0.0], description="[rad]")
    panel_size: float = Field(0.5, gt=0, description="target panel edge [m]")
    lid: bool = True
    symmetry: bool = True

    @model_validator(mode="after")
    def _range(self) -> "HydroSettings":
        if self.omega_min >= self.omega_max:
            raise ValueError(f"omega_min ({self.omega_min}) must be < omega_max ({self.omega_max})")
        return self


class DeviceConfig(_Strict):
    """``config/devices/<name>.yaml``: one flap design at one water depth."""

    name: str
    water_depth: float = Field(gt=0, description="[m]")
    flap: FlapGeometry
    base: BaseGeometry = BaseGeometry()
    mass: MassProperties
    pto: PtoConfig = PtoConfig()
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
class WaveSpec(_Strict):
    """A sea state to synthesise: a regular wave, or an irregular sea from a spectrum.

    Used by ``oswec simulate``, the ``sea_state`` node and the studies, so that
    the same parameters always give the same wave field.
    """

    kind: Literal["regular", "irregular"] = "irregular"
    height: float = Field(2.5, gt=0, description="regular wave height H [m]")
    period: float = Field(8.0, gt=0, description="regular wave period T [s]")
    hs: float = Field(2.5, gt=0, description="significant wave height [m]")
    tp: float = Field(8.0, gt=0, description="peak period [s]")
    spectrum: Literal["pm", "jonswap"] = "pm"
    gamma: float = Field(3.3, ge=1, description="JONSWAP peak enhancement [-]")
    seed: int = Field(0, ge=0)
    n_components: int = Field(500, ge=1)
    discretisation: Literal["fixed", "equal_energy"] = "fixed"
    ramp_time: float = Field(100.0, ge=0, description="[s]")
    direction: float = Field(0.0, description="[rad]")

    def build(self, water_depth: float = float("inf")):
        """The :class:`oswec_ros.waves.WaveField` of this sea state in ``water_depth`` [m]."""
        from . import waves
        if self.kind == "regular":
            return waves.regular_wave(self.height, self.period, direction=self.direction,
                                      ramp_time=self.ramp_time, water_depth=water_depth)
        return waves.irregular_wave(self.hs, self.tp, spectrum=self.spectrum, gamma=self.gamma,
                                    seed=self.seed, n_components=self.n_components,
                                    discretisation=self.discretisation, ramp_time=self.ramp_time,
                                    direction=self.direction, water_depth=water_depth)


# ------------------------------------------------------------------ loading
M = TypeVar("M", bound=BaseModel)


def _format_errors(path: Path, err: ValidationError) -> str:
    lines = []
    for e in err.errors():
        key = ".".join(str(p) for p in e["loc"]) or "<top level>"
        got = f" (got {e['input']!r})" if e["type"] not in ("missing",) and "input" in e else ""
        if e["type"] == "extra_forbidden":
            lines.append(f"{path}: {key}: unknown key")
        else:
            lines.append(f"{path}: {key}: {e['msg']}{got}")
    return "\n".join(lines)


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
        raise ConfigError(_format_errors(path, e)) from None
    return obj


def load_device(path: str | Path) -> DeviceConfig:
    """Load a device file, resolving relative STL paths against the file's folder."""
    path = Path(path)
    dev = load_yaml(path, DeviceConfig)
    updates = {}
    for part in ("flap", "base"):
        geom = getattr(dev, part)
        if geom.stl is not None and not geom.stl.is_absolute():
            updates[part] = geom.model_copy(update={"stl": (path.parent / geom.stl).resolve()})
    return dev.model_copy(update=updates) if updates else dev


def load_sites(path: str | Path = CONFIG_DIR / "sites.yaml") -> SitesConfig:
    return load_yaml(path, SitesConfig)
