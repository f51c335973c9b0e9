"""The study configuration: ``config/study/<name>.yaml`` validated into :class:`StudyConfig`.

Paths are relative to the repository root unless absolute. Units: SI (m, s,
N m s/rad). Errors name the file, the key and what was expected, as for every
configuration file of oswec_ros (:func:`oswec_ros.config.load_yaml`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..config import CONFIG_DIR, REPO_ROOT, HydroSettings, SpectrumKind, WaveSpec, load_yaml
from ..design import CRITERIA
from ..spec import DEFAULT_SETTINGS

_SEA = WaveSpec()  # the one default sea: the study's settings default to its fields

DEFAULT_CONFIG = CONFIG_DIR / "study" / "caspian.yaml"


class StrictModel(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class AssessmentSettings(StrictModel):
    """How the hindcast is assessed (:func:`oswec_ros.site.assess_file`)."""

    spectrum: SpectrumKind = "pm"
    gamma: float = Field(3.3, ge=1, description="JONSWAP peak enhancement [-]")
    outlier_sigma: float | None = Field(5.0, gt=0, description="outlier test on ln H [std]; null = off")


class SeaStateSettings(StrictModel):
    """Each port's representative irregular sea state for the twin runs.

    ``point_mean``: a spectrum of the record-mean Hm0 and Tp of the port's chosen
    point (its most energetic one), the sea state the flap design is sized for.
    """

    choice: Literal["point_mean"] = "point_mean"
    spectrum: SpectrumKind = _SEA.spectrum
    gamma: float = Field(_SEA.gamma, ge=1, description="JONSWAP peak enhancement [-]")
    seed: int = Field(_SEA.seed, ge=0, description="seed of the random phases [-]")
    n_components: int = Field(_SEA.n_components, ge=10, description="number of wave components [-]")

    def wave_spec(self, hs: float, tp: float, ramp_time: float) -> WaveSpec:
        """The :class:`WaveSpec` of a port's sea: Hm0 ``hs`` [m], peak period ``tp`` [s], ramp [s]."""
        return WaveSpec(kind="irregular", hs=hs, tp=tp, spectrum=self.spectrum, gamma=self.gamma, seed=self.seed,
                        n_components=self.n_components, ramp_time=ramp_time)


class DesignSettings(StrictModel):
    """Flap sizing per port (:func:`oswec_ros.design.design_for_site`)."""

    criterion: Literal[CRITERIA] = "natural_period"
    target_period: float = Field(15.0, gt=0, description="[s]")
    widths: list[float] = Field(default_factory=lambda: [10.0, 14.0, 18.0, 22.0, 26.0, 30.0],
                                min_length=2, description="BEM sweep [m]")
    panel_size: float = Field(1.0, gt=0, description="BEM panel edge of the sweep [m]")
    n_omega: int = Field(30, ge=4)


class BemSettings(StrictModel):
    """BEM settings of the databases the runs use (the designs, and the width sweep's flaps)."""

    panel_size: float = Field(0.5, gt=0, description="[m]")
    n_omega: int = Field(60, ge=4)
    omega_min: float = Field(0.05, gt=0, description="[rad/s]")
    omega_max: float = Field(5.0, gt=0, description="[rad/s]")

    @model_validator(mode="after")
    def _as_hydro_settings(self) -> "BemSettings":
        HydroSettings(**self.model_dump())  # the device files' own checks (frequency range, ...)
        return self


class RunSettings(StrictModel):
    """Time-domain runs (the twin's and the width sweep's)."""

    duration: float = Field(DEFAULT_SETTINGS.duration, gt=0, description="simulated time [s]")
    ramp_time: float = Field(_SEA.ramp_time, ge=0, description="wave ramp [s]; the power window starts here")
    dt: float = Field(DEFAULT_SETTINGS.dt, gt=0, description="[s]")
    twin_config: Path = Field(CONFIG_DIR / "twin" / "default.yaml", description="ROS params file")
    mode: Literal["lockstep", "realtime"] = "lockstep"
    record_retries: int = Field(2, ge=0, description="runs repeated when the recorder's bag misses messages")

    @model_validator(mode="after")
    def _window(self) -> "RunSettings":
        if self.ramp_time >= self.duration:
            raise ValueError(f"ramp_time ({self.ramp_time} s) must be shorter than duration "
                             f"({self.duration} s): the power is averaged after the ramp")
        return self


class PtoCase(StrictModel):
    """One PTO setting run at every port."""

    name: str = Field(pattern=r"^[A-Za-z0-9_-]+$")
    law: Literal["damper", "optimal_passive"]
    damping: float = Field(0.0, ge=0, description="[N m s/rad] (law 'damper')")

    @model_validator(mode="after")
    def _damping(self) -> "PtoCase":
        if self.law == "damper" and self.damping <= 0:
            raise ValueError(f"PTO case {self.name!r}: a damper needs damping > 0 [N m s/rad]")
        return self


class WidthSweepSettings(StrictModel):
    """Flap widths swept at each port with headless chain runs (no ROS)."""

    widths: list[float] = Field(default_factory=lambda: [18.0, 19.0, 20.0, 21.0, 22.0, 23.0], min_length=2)
    bem: BemSettings = BemSettings(panel_size=1.0, n_omega=30)


class StudyConfig(StrictModel):
    """``config/study/<name>.yaml``: the three-port study end to end."""

    name: str = Field(pattern=r"^[A-Za-z0-9_-]+$")
    description: str = ""
    hindcast: Path = Field(REPO_ROOT / "data" / "demo" / "caspian_demo_hindcast.nc")
    sites: Path = CONFIG_DIR / "sites.yaml"
    ports: list[str] = Field(default_factory=lambda: ["Nowshahr", "Anzali", "Amirabad"], min_length=1)
    assessment: AssessmentSettings = AssessmentSettings()
    sea_state: SeaStateSettings = SeaStateSettings()
    design: DesignSettings = DesignSettings()
    bem: BemSettings = BemSettings()
    runs: RunSettings = RunSettings()
    pto_cases: list[PtoCase] = Field(min_length=1)
    width_sweep: WidthSweepSettings = WidthSweepSettings()
    bags_dir: Path = Field(REPO_ROOT / "bags", description="where the twin runs' bags go")

    @model_validator(mode="after")
    def _unique(self) -> "StudyConfig":
        names = [c.name for c in self.pto_cases]
        if len(set(names)) != len(names):
            raise ValueError(f"pto_cases: names must be unique, got {names}")
        if len({p.lower() for p in self.ports}) != len(self.ports):
            raise ValueError(f"ports: listed twice in {self.ports}")
        return self

    def resolved(self) -> "StudyConfig":
        """The same configuration with every path made absolute (relative = to the repo root)."""
        def absolute(p: Path) -> Path:
            return p if p.is_absolute() else REPO_ROOT / p
        runs = self.runs.model_copy(update={"twin_config": absolute(self.runs.twin_config)})
        return self.model_copy(update={"hindcast": absolute(self.hindcast), "sites": absolute(self.sites),
                                       "bags_dir": absolute(self.bags_dir), "runs": runs})


def load_study_config(path: str | Path = DEFAULT_CONFIG) -> StudyConfig:
    """Read and validate a study file; raises :class:`oswec_ros.config.ConfigError`."""
    return load_yaml(path, StudyConfig).resolved()
