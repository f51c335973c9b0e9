"""Flap sizing per port: height from the depth, width from a BEM sweep.

The study's rule: the flap stands 1 m above the local still water, its hinge
2 m above the bed, thickness 1.8 m, so its height is ``depth - 2 + 1`` [m].
Its base is the study's 18 x 1.8 x 1.8 m box (Table 4-2; the width does not
follow the flap). The flap reaches from the hinge up, leaving a 0.2 m open gap
over the 1.8 m base (:data:`BASE_GAP`): Table 4-2 gives the flap heights
(7.2, 8.7, 7.0 m) "from rotation point" (paper lines 268-271: exactly
``depth - 2 + 1``), the rotation point 2 m above the seafloor (line 278) and
the base 1.8 m high (line 277); nothing in the paper extends the flap below
its hinge onto the base, as WEC-Sim's reaches 0.5 m below its own.
The width was read off Folley & Whittaker's chart (natural pitch period vs
width and depth), which is not public. Here the relation is rebuilt by
sweeping the width with the BEM (``oswec_ros.hydro.get_hydro`` on coarse
meshes): each width gives its natural pitch period T_n(W, d) and, with the
optimal constant PTO damping, its mean absorbed power in the port's dominant
sea state (PM spectrum of the most energetic point's mean Hm0 and Tp,
frequency domain). Two criteria:

natural_period  (default) the width whose T_n equals ``target_period``. The
                default 15 s is about the mean T_n of the study's three designs
                under this BEM, on the study's base with its 0.2 m gap (Nowshahr
                21 m at 8.2 m: 15.0 s, Anzali 18 m at 9.7 m: 16.0 s, Amirabad 23 m
                at 8.0 m: 15.1 s; mean 15.4 s): the chart's criterion inferred
                from the study's choices. It gives 21, 15 and 22 m.
capture_factor  the width of the sweep with the highest P / (J W). For these
                short Caspian seas it falls monotonically with the width
                (0.72 at 10 m to 0.51 at 44 m, Nowshahr), so it picks the
                narrowest flap swept: use it with a cost model in mind.

Mass and inertia are scaled from the WEC-Sim flap (127 000 kg, 18 x 1.8 x 11 m
box from the hinge to the top: mean density 356.3 kg/m^3; centre of gravity
5/11 of the height above the hinge; pitch inertia about it 1.85e6 kg m^2,
1.407 times a uniform box's): same mean density, same relative centre of
gravity, inertia scaled with m (H^2 + t^2).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import yaml

from .config import (CONFIG_DIR, BaseGeometry, DeviceConfig, FlapGeometry, HydroSettings, MassProperties, PtoConfig,
                     WaveSpec)
from .progress import Progress

FREEBOARD = 1.0     # [m] flap top above still water (the study)
HINGE_HEIGHT = 2.0  # [m] hinge above the bed (the study)
THICKNESS = 1.8     # [m] (the study)
BASE = {"width": 18.0, "length": 1.8, "height": 1.8}  # [m] the study's base (Table 4-2)
BASE_GAP = round(HINGE_HEIGHT - BASE["height"], 9)  # [m] 0.2: the flap starts at its hinge (module docstring)
# the WEC-Sim flap the study scaled from (../shared/data/README.md)
WECSIM = {"mass": 127000.0, "width": 18.0, "thickness": 1.8, "height": 11.0,
          "cog_above_hinge": 5.0, "inertia_cog": 1.85e6}
WECSIM_DENSITY = WECSIM["mass"] / (WECSIM["width"] * WECSIM["thickness"] * WECSIM["height"])
STUDY_DESIGNS = {"Nowshahr": (21.0, 7.2), "Anzali": (18.0, 8.7), "Amirabad": (23.0, 7.0)}  # W x H [m]
TARGET_PERIOD = 15.0  # [s] mean natural period of the study's designs (module docstring)
CRITERIA = ("natural_period", "capture_factor")
WIDTH_STEP = 0.5      # [m] design widths are rounded to this


class DesignError(ValueError):
    """The port's data cannot give a design (no assessment, too shallow, ...)."""


@dataclass(frozen=True)
class SeaState:
    """A port's dominant sea state from the site assessment."""

    port: str
    point_id: str
    depth: float   # [m]
    hm0: float     # [m]
    tp: float      # [s]
    te: float      # [s]
    flux: float    # J [W/m] of the assessment
    source: str = ""


def scaled_mass(width: float, height: float, thickness: float, hinge_z: float) -> MassProperties:
    """Mass, centre of gravity and pitch inertia of a flap scaled from the WEC-Sim one.

    width, height (hinge to top), thickness [m]; hinge_z [m] (z up, 0 at still water).
    """
    mass = WECSIM_DENSITY * width * thickness * height
    cog_z = hinge_z + WECSIM["cog_above_hinge"] / WECSIM["height"] * height
    ref = WECSIM["mass"] * (WECSIM["height"] ** 2 + WECSIM["thickness"] ** 2)
    inertia = WECSIM["inertia_cog"] * mass * (height**2 + thickness**2) / ref
    return MassProperties(mass=mass, cog_z=cog_z, pitch_inertia_cog=inertia)


def flap_device(name: str, depth: float, width: float, *, rho: float, g: float,
                panel_size: float = 1.0, n_omega: int = 30, omega_min: float = 0.2,
                omega_max: float = 4.0, damping: float = 0.0) -> DeviceConfig:
    """The study's flap for ``depth`` [m] and ``width`` [m] as a DeviceConfig (coarse BEM settings)."""
    if depth <= HINGE_HEIGHT + 1.0:
        raise DesignError(f"depth {depth:.2f} m is too shallow for a flap hinged {HINGE_HEIGHT} m "
                          "above the bed")
    hinge_z = -depth + HINGE_HEIGHT
    height = FREEBOARD - hinge_z
    return DeviceConfig(
        name=name, water_depth=depth,
        flap=FlapGeometry(width=width, thickness=THICKNESS, freeboard=FREEBOARD, hinge_height=HINGE_HEIGHT,
                          base_gap=BASE_GAP),
        base=BaseGeometry(**BASE),
        mass=scaled_mass(width, height, THICKNESS, hinge_z),
        pto=PtoConfig(kind="optimal_passive", damping=damping),
        hydro=HydroSettings(rho=rho, g=g, omega_min=omega_min, omega_max=omega_max, n_omega=n_omega,
                            panel_size=panel_size))


def read_sea_state(summary_json, port: str) -> SeaState:
    """The port's most energetic point from a ``summary.json`` of ``oswec site assess``."""
    path = Path(summary_json)
    try:
        doc = json.loads(path.read_text())
        rows = {r["port"].lower(): r for r in doc["ports"]}
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise DesignError(f"{path}: not a site assessment summary ({e})") from None
    row = rows.get(port.lower())
    if row is None:
        raise DesignError(f"{path}: no port {port!r} (has {', '.join(r['port'] for r in rows.values())})")
    if row.get("note") or row.get("J") is None:
        raise DesignError(f"{path}: port {row['port']} has no usable point ({row.get('note')})")
    return SeaState(port=row["port"], point_id=str(row["point_id"]), depth=float(row["depth"]),
                    hm0=float(row["Hm0"]), tp=float(row["Tp"]), te=float(row["Te"]),
                    flux=float(row["J"]), source=_source(doc.get("meta", {}), path))


def _source(meta: dict, path: Path) -> str:
    """The assessed hindcast, relative to the repository when inside it."""
    from .config import REPO_ROOT

    label = Path(meta.get("source", path))
    label = str(label.relative_to(REPO_ROOT) if label.is_relative_to(REPO_ROOT) else label)
    return label + " (SYNTHETIC demonstration data)" if meta.get("synthetic") else label


@dataclass
class WidthResult:
    """One width of the sweep (SI)."""

    width: float
    natural_period: float  # T_n [s]
    damping: float         # optimal constant PTO damping [N m s/rad]
    power: float           # mean absorbed power [W]
    capture_width: float   # P / J [m]
    capture_factor: float  # P / (J W) [-]


def evaluate_width(hydro, sea: SeaState, *, n_components: int = 200) -> WidthResult:
    """Frequency-domain mean power of a flap with the optimal passive PTO in the sea state."""
    from .frequency import optimal_passive_damping, passive_mean_power
    from .power import capture_factor, capture_width, incident_energy_flux
    from .waves import wave_field

    wave = wave_field(WaveSpec(hs=sea.hm0, tp=sea.tp, n_components=n_components, ramp_time=0.0), water_depth=sea.depth)
    c = optimal_passive_damping(hydro, wave)
    power = passive_mean_power(hydro, wave, c)
    flux = incident_energy_flux(wave, water_depth=sea.depth, rho=hydro.rho, g=hydro.g)
    return WidthResult(width=hydro.flap_width, natural_period=hydro.natural_period, damping=c,
                       power=power, capture_width=capture_width(power, flux),
                       capture_factor=capture_factor(power, flux, hydro.flap_width))


@dataclass
class GapResult:
    """One flap-to-base gap of :func:`gap_sensitivity` (SI)."""

    gap: float              # [m] flap bottom above the base top
    added_mass: float       # A at T = 8 s [kg m^2]
    damping: float          # B at T = 8 s [N m s/rad]
    excitation: float       # |X| at T = 8 s [N m/m]
    natural_period: float   # T_n [s]
    pto_damping: float      # optimal constant PTO damping in the sea state [N m s/rad]
    capture_factor: float   # P / (J W) [-]


def gap_sensitivity(device: DeviceConfig, sea: SeaState, gaps=(0.0, 0.2, 0.5), *,
                    hydro_fn: Callable | None = None, period: float = 8.0) -> list[GapResult]:
    """The device with each flap-to-base gap [m] (``flap.base_gap``; mass, inertia and the
    rest of the file unchanged): A, B, |X| at ``period`` [s], T_n, the optimal constant
    damping and the capture factor in ``sea``."""
    if hydro_fn is None:
        from .hydro import get_hydro

        def hydro_fn(dev):
            return get_hydro(dev)

    rows, w = [], 2 * np.pi / period
    for gap in gaps:
        dev = device.model_copy(update={"flap": device.flap.model_copy(update={"base_gap": float(gap)})})
        h = hydro_fn(dev)
        r = evaluate_width(h, sea)
        rows.append(GapResult(gap=float(gap), added_mass=float(h.added_mass_at(w)), damping=float(h.damping_at(w)),
                              excitation=float(abs(h.excitation_at(w, float(h.wave_direction[0])))),
                              natural_period=h.natural_period, pto_damping=r.damping,
                              capture_factor=r.capture_factor))
    return rows


def _width_for_period(sweep: list[WidthResult], target: float) -> float:
    """Width [m] whose natural period is ``target`` [s], by linear interpolation in the sweep."""
    tn = np.array([r.natural_period for r in sweep])
    w = np.array([r.width for r in sweep])
    if not np.all(np.diff(tn) > 0):
        raise DesignError(f"natural period is not increasing with width in the sweep ({tn.round(2).tolist()} s)")
    if not tn[0] <= target <= tn[-1]:
        raise DesignError(f"target natural period {target:g} s is outside the sweep's "
                          f"{tn[0]:.2f}-{tn[-1]:.2f} s (widths {w[0]:g}-{w[-1]:g} m): widen --widths")
    return float(np.interp(target, tn, w))


@dataclass
class Design:
    """A port's flap design, the sweep behind it and the final width's figures."""

    sea: SeaState
    sweep: list[WidthResult]
    chosen: WidthResult
    device: DeviceConfig
    criterion: str
    target_period: float | None = None
    notes: list[str] = field(default_factory=list)


def design_for_site(port: str, assessment, *, widths=(10.0, 14.0, 18.0, 22.0, 26.0, 30.0),
                    criterion: str = "natural_period", target_period: float = TARGET_PERIOD,
                    panel_size: float = 1.0, n_omega: int = 30, rho: float | None = None,
                    g: float | None = None, hydro_fn: Callable | None = None,
                    progress: Progress | None = None) -> Design:
    """Size the flap of ``port`` from its assessment (a summary.json path or a SeaState).

    ``criterion`` one of :data:`CRITERIA`; ``hydro_fn(device) -> HingeHydro``
    (default :func:`oswec_ros.hydro.get_hydro`, cached) gives each width's
    hydrodynamics; rho, g default to the sites file's. With ``progress``
    (:mod:`oswec_ros.progress`, given to the default ``hydro_fn``'s BEM) each width of the
    sweep is announced on stdout.
    """
    from .config import load_sites

    if criterion not in CRITERIA:
        raise DesignError(f"unknown sizing criterion {criterion!r}; known: {', '.join(CRITERIA)}")
    sites = load_sites()
    rho, g = rho or sites.rho, g or sites.g
    sea = assessment if isinstance(assessment, SeaState) else read_sea_state(assessment, port)
    if len(widths) < 2 or any(w <= 0 for w in widths):
        raise DesignError(f"the width sweep needs at least two positive widths, got {list(widths)}")
    if hydro_fn is None:
        from .hydro import get_hydro

        def hydro_fn(device):
            return get_hydro(device, progress=progress)

    depth = round(sea.depth, 1)

    def evaluate(w):
        dev = flap_device(f"{sea.port.lower()}_w{w:g}", depth, w, rho=rho, g=g,
                          panel_size=panel_size, n_omega=n_omega)
        return evaluate_width(hydro_fn(dev), sea)

    sweep = []
    for i, w in enumerate(sorted(widths), start=1):
        if progress is not None:
            print(f"width sweep {i}/{len(widths)}: {w:g} m (BEM, cached after the first run)", flush=True)
        sweep.append(evaluate(w))
    notes = []
    if criterion == "natural_period":
        width = WIDTH_STEP * round(_width_for_period(sweep, target_period) / WIDTH_STEP)
        chosen = next((r for r in sweep if r.width == width), None) or evaluate(width)
    else:
        chosen = max(sweep, key=lambda r: r.capture_factor)
        if chosen is sweep[0] or chosen is sweep[-1]:
            notes.append(f"note: the best capture factor is at the edge of the sweep ({chosen.width:g} m).")
    device = flap_device(sea.port.lower(), depth, chosen.width, rho=rho, g=g, panel_size=0.5,
                         n_omega=60, omega_min=0.05, omega_max=5.0, damping=chosen.damping)
    return Design(sea=sea, sweep=sweep, chosen=chosen, device=device, criterion=criterion,
                  target_period=target_period if criterion == "natural_period" else None, notes=notes)


def write_design(design: Design, path=None) -> Path:
    """Write the design as ``config/devices/<port>.yaml`` (or ``path``), with its provenance."""
    path = Path(path) if path else CONFIG_DIR / "devices" / f"{design.sea.port.lower()}.yaml"
    s, c = design.sea, design.chosen
    header = [
        f"# Flap designed by `oswec design --site {s.port}` for its most energetic point {s.point_id}",
        f"# (depth {s.depth:.2f} m; Hm0 {s.hm0:.2f} m, Tp {s.tp:.2f} s, J {s.flux / 1e3:.2f} kW/m;"
        f" from {s.source}).",
        "# Height: 1 m above still water, hinge 2 m above the bed, thickness 1.8 m (the study's rule).",
        f"# Base {BASE['width']:g} x {BASE['length']:g} x {BASE['height']:g} m (the study's, Table 4-2). The flap"
        f" starts at its hinge,",
        f"# {BASE_GAP:.1f} m above the base top (an open gap): the study's flap heights are measured from the"
        f" rotation point",
        "# (paper lines 268-271 and 277-278; docs/hydro.md, 'Port designs: the gap over the base').",
        f"# Width {c.width:g} m by the {design.criterion} criterion"
        + (f" (T_n = {design.target_period:g} s)" if design.target_period else "")
        + f" from the BEM sweep {', '.join(f'{r.width:g}' for r in design.sweep)} m (coarse mesh):",
        f"# natural pitch period {c.natural_period:.2f} s, capture factor {c.capture_factor:.3f} in that sea state.",
        "# Mass and inertia scaled from the WEC-Sim flap (mean density 356.3 kg/m^3, centre of gravity",
        "# 5/11 of the height above the hinge, inertia about it scaled with m (H^2 + t^2)).",
        "# PTO damping: the optimal constant damping in that sea state (frequency domain).",
    ]
    data = design.device.model_dump(mode="json", exclude_none=True)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(header) + "\n" + yaml.safe_dump(data, sort_keys=False))
    return path
