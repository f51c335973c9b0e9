"""Array device files: N flaps of one design, each on its own base, sharing one water depth.

An array file (``config/devices/arrays/*.yaml``) names a single-flap device file for the
design (``device``, relative to the array file), and places copies of it either as a
transverse row (``row``: ``count`` flaps along y, ``gap`` [m] between neighbouring flap
edges, centred on y = 0) or at given points (``flaps``: a list of x, y [m]); each flap may
bring its own PTO (``flaps[i].pto``, else the top-level ``pto``, else the device's).
``hydro`` overrides some of the device's BEM settings for the array (a multi-body BEM is
N^2 times dearer per frequency: a coarser mesh or fewer frequencies are common).
Units are SI; x is the wave direction, y along the crest.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from pydantic import Field, ValidationError, model_validator

from ..config import (ConfigError, DeviceConfig, PtoConfig, format_errors, StrictModel, load_device, load_yaml,
                      resolve_data_path)

#: most flaps an array may hold (the multi-body BEM grows as N^2 in memory, N^3 in time)
MAX_FLAPS = 5
#: two footprints closer than this [m] count as overlapping
FOOTPRINT_TOL = 1e-6


class RowLayout(StrictModel):
    """A transverse row: ``count`` flaps along y at x = ``x``, centred on y = 0."""

    count: int = Field(ge=1, le=MAX_FLAPS, description="number of flaps [-]")
    gap: float = Field(ge=0, description="gap between neighbouring flap edges along y [m]")
    x: float = Field(0.0, description="x of the row [m]")


class FlapPlacement(StrictModel):
    """One flap of an x-y layout: its hinge-axis centre and optionally its own PTO."""

    x: float = Field(0.0, description="x of the flap centre [m]")
    y: float = Field(0.0, description="y of the flap centre [m]")
    pto: PtoConfig | None = Field(None, description="this flap's PTO (default: the array's / device's) [-]")


class HydroOverrides(StrictModel):
    """BEM settings of the array that replace the device's (unset: the device's)."""

    omega_min: float | None = Field(None, gt=0, description="lowest BEM frequency [rad/s]")
    omega_max: float | None = Field(None, gt=0, description="highest BEM frequency [rad/s]")
    n_omega: int | None = Field(None, ge=4, description="number of BEM frequencies [-]")
    wave_directions: list[float] | None = Field(None, description="BEM wave directions [rad]")
    panel_size: float | None = Field(None, gt=0, description="target panel edge [m]")
    lid: bool | None = Field(None, description="lid on the free surface against irregular frequencies [-]")


class ArrayConfig(StrictModel):
    """``config/devices/arrays/<name>.yaml``: N copies of one flap design."""

    name: str = Field(description="array name [-]")
    device: Path = Field(description="single-flap device file, relative to the array file [-]")
    row: RowLayout | None = Field(None, description="transverse row layout [-]")
    flaps: list[FlapPlacement] | None = Field(None, description="x-y layout, one entry per flap [-]")
    pto: PtoConfig | None = Field(None, description="PTO of every flap without its own (default: the device's) [-]")
    hydro: HydroOverrides = Field(HydroOverrides(), description="array BEM settings over the device's [-]")

    @model_validator(mode="after")
    def _one_layout(self) -> "ArrayConfig":
        if (self.row is None) == (self.flaps is None):
            raise ValueError("give exactly one layout: 'row' (count, gap) or 'flaps' (a list of x, y)")
        if self.flaps is not None and not 1 <= len(self.flaps) <= MAX_FLAPS:
            raise ValueError(f"flaps: an array holds 1 to {MAX_FLAPS} flaps, got {len(self.flaps)}")
        return self


@dataclass(frozen=True)
class FlapArray:
    """A resolved array: the design (``device``, with the array's hydro settings), the flap centres
    ``positions`` (N, 2) [m] (x, y), and each flap's PTO."""

    name: str
    device: DeviceConfig
    positions: np.ndarray
    ptos: tuple[PtoConfig, ...]
    source: str = ""
    device_source: str = ""  # the design's device file, when loaded from one

    @property
    def n_flaps(self) -> int:
        return len(self.positions)

    def with_positions(self, positions, name: str | None = None) -> "FlapArray":
        """The same design and PTOs at other flap centres (N unchanged), checked for overlaps."""
        positions = np.asarray(positions, float).reshape(-1, 2)
        if len(positions) != self.n_flaps:
            raise ValueError(f"{len(positions)} positions for an array of {self.n_flaps} flaps")
        check_footprints(self.device, positions, self.source or self.name)
        return FlapArray(name or self.name, self.device, positions, self.ptos, self.source, self.device_source)


def row_positions(device: DeviceConfig, count: int, gap: float, x: float = 0.0) -> np.ndarray:
    """Centres (count, 2) [m] of a transverse row: centre spacing = flap width + ``gap`` [m]."""
    spacing = device.flap.width + gap
    return np.column_stack([np.full(count, float(x)), spacing * (np.arange(count) - 0.5 * (count - 1))])


def footprint(device: DeviceConfig) -> tuple[float, float]:
    """Half sizes (x, y) [m] of one flap on its base, seen from above."""
    half_x = 0.5 * max(device.flap.thickness, device.base.length if device.base.present else 0.0)
    half_y = 0.5 * max(device.flap.width, device.base.width if device.base.present else 0.0)
    return half_x, half_y


def check_footprints(device: DeviceConfig, positions: np.ndarray, where: str) -> None:
    """Raise :class:`ConfigError` when two flaps (or their bases) would overlap."""
    hx, hy = footprint(device)
    for i in range(len(positions)):
        for j in range(i + 1, len(positions)):
            dx, dy = np.abs(positions[i] - positions[j])
            if dx < 2 * hx - FOOTPRINT_TOL and dy < 2 * hy - FOOTPRINT_TOL:
                raise ConfigError(f"{where}: flaps {i + 1} and {j + 1} overlap (centres {dx:g} m apart in x, "
                                  f"{dy:g} m in y; one flap on its base covers {2 * hx:g} x {2 * hy:g} m)")


def _array_device(device: DeviceConfig, overrides: HydroOverrides) -> DeviceConfig:
    update = {k: v for k, v in overrides.model_dump().items() if v is not None}
    if not update:
        return device
    try:
        hydro = device.hydro.model_validate({**device.hydro.model_dump(), **update})
    except ValidationError as e:
        raise ConfigError(format_errors(Path("hydro"), e)) from None
    return device.model_copy(update={"hydro": hydro})


def resolve_array(cfg: ArrayConfig, device: DeviceConfig, source: str = "") -> FlapArray:
    """The :class:`FlapArray` of a validated array file and its loaded single-flap device."""
    device = _array_device(device, cfg.hydro)
    default_pto = cfg.pto or device.pto
    if cfg.row is not None:
        positions = row_positions(device, cfg.row.count, cfg.row.gap, cfg.row.x)
        ptos = (default_pto,) * cfg.row.count
    else:
        positions = np.array([[f.x, f.y] for f in cfg.flaps], float)
        ptos = tuple(f.pto or default_pto for f in cfg.flaps)
    check_footprints(device, positions, source or cfg.name)
    return FlapArray(cfg.name, device, positions, ptos, source)


def load_array(path: str | Path) -> FlapArray:
    """Load an array file; its ``device`` is looked up beside the file first, then as a data path."""
    path = resolve_data_path(path)
    cfg = load_yaml(path, ArrayConfig)
    device_path = cfg.device if cfg.device.is_absolute() else path.parent / cfg.device
    if not device_path.is_file():
        device_path = resolve_data_path(cfg.device)
    if not Path(device_path).is_file():
        raise ConfigError(f"{path}: device: no such device file {cfg.device} (looked beside the array file "
                          f"and in the data folder)")
    return replace(resolve_array(cfg, load_device(device_path), str(path)), device_source=str(device_path))


def single_flap_array(device: DeviceConfig) -> FlapArray:
    """One flap of ``device`` at the origin with its own PTO: the array that is today's single flap."""
    return FlapArray(device.name, device, np.zeros((1, 2)), (device.pto,), device.name)
