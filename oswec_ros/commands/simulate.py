"""``oswec simulate``: a headless Cummins time-domain run of a device in waves.

    oswec simulate --device config/devices/wecsim_oswec.yaml \\
        (--wave regular --height H --period T | --wave irregular --hs HS --tp TP
         --spectrum pm|jonswap --seed N) [--duration 400] [--dt 0.1] [--ramp 100]
        [--pto damper --damping 12000] [--radiation convolution|state_space]
        [--controller SPEC [--controller-param k=v ...]]
        [--out run.nc] [--json summary.json]

The sea is a :class:`oswec_ros.config.WaveSpec` and the PTO a
:class:`oswec_ros.config.PtoConfig` (the device's ``pto`` block, overridden by the
PTO options), the models the twin's nodes are made from: the same options give
the same run in both. Choices (PTO laws, spectra, radiation models) are the names
of their registries. Coefficients come from :func:`oswec_ros.hydro.get_hydro` (cached BEM). Writes
the time series (NetCDF, units on every variable) and a JSON summary when
asked, and prints a short summary. Exit status 2 on bad input.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path
from typing import Literal, Optional

import typer
from pydantic import ValidationError
from rich.markup import escape

from ..config import OFF, DiscretisationKind, PtoConfig, PtoKind, SpectrumKind, WaveSpec, field_errors, field_schemas
from ..dynamics import RADIATION_MODELS

WaveKind = WaveSpec.model_fields["kind"].annotation
RadiationKind = Literal[tuple(RADIATION_MODELS)]

HELP = "Headless Cummins time-domain run of a device in regular or irregular waves."

# The options of the models' fields: what the errors name.
WAVE_FLAGS = {"kind": "--wave", "height": "--height", "period": "--period", "hs": "--hs", "tp": "--tp",
              "spectrum": "--spectrum", "gamma": "--gamma", "seed": "--seed", "n_components": "--n-components",
              "discretisation": "--discretisation", "ramp_time": "--ramp", "direction": "--direction"}
PTO_FLAGS = {"kind": "--pto", "damping": "--damping", "stiffness": "--stiffness",
             "torque_limit": "--torque-limit", "stroke_limit": "--stroke-limit"}
# The wave options a kind of wave cannot do without (the model's defaults are for the twin's sea).
NEEDED = {"regular": ("height", "period"), "irregular": ("hs", "tp")}


def _build(model, flags: dict, values: dict):
    try:
        return model(**values)
    except ValidationError as e:
        raise ValueError(field_errors(model, e, flags)) from None


def wave_spec(kind: str = "regular", **options) -> WaveSpec:
    """The :class:`WaveSpec` of the wave options (``None``: the model's default); ValueError naming
    the option."""
    missing = [f for f in NEEDED[kind] if options.get(f) is None]
    if missing:
        units = {f.name: f.unit for f in field_schemas(WaveSpec)}
        needs = " and ".join(f"{WAVE_FLAGS[f]} {f.upper()} [{units[f]}]" for f in NEEDED[kind])
        raise ValueError(f"--wave {kind} needs {needs}")
    return _build(WaveSpec, WAVE_FLAGS, {"kind": kind, **{k: v for k, v in options.items() if v is not None}})


def pto_config(device, **options) -> PtoConfig:
    """The device's :class:`PtoConfig` with the PTO options given (not ``None``) overriding it;
    an optional field's ``OFF`` (0) is none. ValueError naming the option."""
    optional = {f.name for f in field_schemas(PtoConfig) if f.optional}
    given = {k: None if k in optional and v == OFF else v for k, v in options.items() if v is not None}
    return _build(PtoConfig, PTO_FLAGS, {**device.pto.model_dump(), **given})


def field_help(model, field: str, default: str = "") -> str:
    """An option's help: the field's description (with its unit) and its default."""
    f = next(f for f in field_schemas(model) if f.name == field)
    off = f"; {OFF} = none" if f.optional else ""
    return f"{f.description}{off} ({default or f'default: {f.default!r}'})"


# The sea-state options: one definition for every command that builds a WaveSpec (oswec simulate,
# oswec array simulate), as the twin's sea_state node has one parameter per field.
WAVE_OPTIONS = {
    "wave": typer.Option("regular", "--wave", help="regular or irregular waves"),
    "height": typer.Option(None, "--height", help=field_help(WaveSpec, "height", "needed by --wave regular")),
    "period": typer.Option(None, "--period", help=field_help(WaveSpec, "period", "needed by --wave regular")),
    "hs": typer.Option(None, "--hs", help=field_help(WaveSpec, "hs", "needed by --wave irregular")),
    "tp": typer.Option(None, "--tp", help=field_help(WaveSpec, "tp", "needed by --wave irregular")),
    "spectrum": typer.Option(None, "--spectrum", help=field_help(WaveSpec, "spectrum")),
    "gamma": typer.Option(None, "--gamma", help=field_help(WaveSpec, "gamma")),
    "seed": typer.Option(None, "--seed", help=field_help(WaveSpec, "seed")),
    "n_components": typer.Option(None, "--n-components", help=field_help(WaveSpec, "n_components")),
    "discretisation": typer.Option(None, "--discretisation", help=field_help(WaveSpec, "discretisation")),
    "ramp": typer.Option(None, "--ramp", help=field_help(WaveSpec, "ramp_time") + "; the power window starts there"),
    "direction": typer.Option(None, "--direction", help=field_help(WaveSpec, "direction")),
}


def _check_time(option: str, value: float) -> None:
    """A duration or step: finite and > 0 (0, inf or NaN would divide by zero or never end)."""
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{option} {value}: must be a finite number > 0 [s]")


def summary_rows(device_name: str, result, wall_time: float) -> list[tuple[str, str]]:
    """The printed summary (label, value) of a :class:`oswec_ros.chain.SimulationResult`."""
    s, p = result.summary, result.summary.power
    wave = (f"regular H = {s.hs:g} m, T = {s.tp:g} s" if s.wave_kind == "regular"
            else f"{s.wave_kind} Hs = {s.hs:g} m, Tp = {s.tp:g} s, seed {s.seed}")
    gains = ", ".join(f"{k} = {v:.4g}" for k, v in s.pto_gains.items())
    return [
        ("device", device_name),
        ("wave", wave),
        ("PTO", f"{s.pto} ({gains})"),
        ("run", f"{s.duration:g} s at dt = {s.dt:g} s ({s.n_steps} steps), wall {wall_time:.2f} s"),
        ("mean power", f"{p.mean_power / 1e3:.4g} kW (window {p.window_start:g}-{p.window_end:g} s)"),
        ("energy", f"{p.energy / 1e6:.4g} MJ in the window, {p.energy_total / 1e6:.4g} MJ in all"),
        ("wave power J", f"{p.energy_flux / 1e3:.4g} kW/m; incident J x {s.flap_width:g} m = "
                         f"{p.incident_power / 1e3:.4g} kW"),
        ("capture width", f"{p.capture_width:.4g} m"),
        ("capture factor", f"{100 * p.capture_factor:.4g} % (with its optimal passive damping: "
                           f"{100 * s.optimal_passive_capture_factor:.3g} %, frequency domain; study's "
                           f"per-step series mean: {100 * p.capture_factor_series_mean:.4g} %)"),
        ("max |pitch|", f"{math.degrees(s.max_abs_pitch):.3g} deg"),
        ("max |PTO torque|", f"{s.max_abs_torque_pto / 1e3:.4g} kN m"),
    ]


def _law(pto_cfg, hydro, dt: float, sea, controller: str | None, controller_params):
    """The controller ``controller`` (:mod:`oswec_ros.control.registry`), else the device's PTO law
    (its ``pto`` block with the options), reset on the plant under that PTO's limits."""
    from ..control import Limits, controller_pto, parse_params, pto_controller
    name, params = (controller, parse_params(controller_params)) if controller else pto_controller(pto_cfg)
    return controller_pto(name, params, hydro, dt, sea, Limits.of_pto(pto_cfg))


def run(device: Path, *, wave: str = "regular", height=None, period=None, hs=None, tp=None, spectrum=None,
        gamma=None, seed=None, n_components=None, discretisation=None, ramp=None, direction=None,
        duration: float = 400.0, dt: float = 0.1, pto: Optional[str] = None, damping=None, stiffness=None,
        torque_limit=None, stroke_limit=None, drag: float = 0.0, radiation: str = "convolution",
        out: Optional[Path] = None, json_path: Optional[Path] = None, cache_dir: Optional[Path] = None,
        progress: bool = True, controller: Optional[str] = None, controller_params=()) -> int:
    """Do the work of the command; returns the exit code. The wave and PTO options are the
    fields of :class:`WaveSpec` and :class:`PtoConfig` (None: the model's or the device's value)."""
    from rich.console import Console
    from rich.table import Table

    from .. import hydro as hydro_pkg
    from ..chain import simulate
    from ..config import ConfigError, load_device
    from ..dynamics import DivergenceError
    from ..waves import wave_field
    from .progress import progress_bar

    err = Console(stderr=True)
    t0 = time.perf_counter()
    try:
        _check_time("--duration", duration)
        _check_time("--dt", dt)
        dev = load_device(device)
        sea = wave_field(wave_spec(wave, height=height, period=period, hs=hs, tp=tp, spectrum=spectrum, gamma=gamma,
                                   seed=seed, n_components=n_components, discretisation=discretisation,
                                   ramp_time=ramp, direction=direction), water_depth=dev.water_depth)
        pto_cfg = pto_config(dev, kind=pto, damping=damping, stiffness=stiffness, torque_limit=torque_limit,
                             stroke_limit=stroke_limit)
        with progress_bar(err, enabled=progress) as bars:
            h = hydro_pkg.get_hydro(dev, cache_dir=cache_dir, progress=bars)
            law = _law(pto_cfg, h, dt, sea, controller, controller_params)
            result = simulate(h, sea, law, duration, dt, drag=drag, limits=law.plant.limits,
                              water_depth=dev.water_depth, radiation=radiation, progress=bars)
    except (ConfigError, ValueError, DivergenceError) as e:  # HydroError is a ValueError
        err.print(f"[red]error:[/] {escape(str(e))}")
        return 2
    except OSError as e:  # a file the device names (e.g. its mesh) is missing or unreadable
        err.print(f"[red]error:[/] device {escape(str(device))}: {escape(e.strerror or str(e))}: "
                  f"{escape(str(e.filename or ''))}")
        return 2
    wall = time.perf_counter() - t0
    table = Table(title=f"oswec simulate: {dev.name}", show_header=False)
    table.add_column(style="bold")
    table.add_column()
    for k, v in summary_rows(dev.name, result, wall):
        table.add_row(k, v)
    if out is not None:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        result.dataset.attrs["device"] = dev.name
        result.to_netcdf(out)
        table.add_row("time series", str(out))
    if json_path is not None:
        Path(json_path).parent.mkdir(parents=True, exist_ok=True)
        Path(json_path).write_text(json.dumps({"device": dev.name, **result.summary.to_dict()}, indent=2) + "\n")
        table.add_row("summary", str(json_path))
    Console().print(table)
    return 0


def command(
    device: Path = typer.Option(..., "--device", "-d", help="device YAML, e.g. config/devices/wecsim_oswec.yaml"),
    wave: WaveKind = WAVE_OPTIONS["wave"],
    height: Optional[float] = WAVE_OPTIONS["height"],
    period: Optional[float] = WAVE_OPTIONS["period"],
    hs: Optional[float] = WAVE_OPTIONS["hs"],
    tp: Optional[float] = WAVE_OPTIONS["tp"],
    spectrum: Optional[SpectrumKind] = WAVE_OPTIONS["spectrum"],
    gamma: Optional[float] = WAVE_OPTIONS["gamma"],
    seed: Optional[int] = WAVE_OPTIONS["seed"],
    n_components: Optional[int] = WAVE_OPTIONS["n_components"],
    discretisation: Optional[DiscretisationKind] = WAVE_OPTIONS["discretisation"],
    ramp: Optional[float] = WAVE_OPTIONS["ramp"],
    direction: Optional[float] = WAVE_OPTIONS["direction"],
    duration: float = typer.Option(400.0, "--duration", help="simulated time [s]"),
    dt: float = typer.Option(0.1, "--dt", help="time step [s]"),
    pto: Optional[PtoKind] = typer.Option(None, "--pto", help=field_help(PtoConfig, "kind", "default: the device's pto.kind")),
    damping: Optional[float] = typer.Option(None, "--damping", help=field_help(PtoConfig, "damping", "default: the device's")),
    stiffness: Optional[float] = typer.Option(None, "--stiffness", help=field_help(PtoConfig, "stiffness", "default: the device's")),
    torque_limit: Optional[float] = typer.Option(None, "--torque-limit",
                                                 help=field_help(PtoConfig, "torque_limit", "default: the device's")),
    stroke_limit: Optional[float] = typer.Option(None, "--stroke-limit",
                                                 help=field_help(PtoConfig, "stroke_limit", "default: the device's")),
    drag: float = typer.Option(0.0, "--drag", help="quadratic drag coefficient [N m s^2/rad^2] (0 = off)"),
    radiation: RadiationKind = typer.Option("convolution", "--radiation",
                                            help="radiation memory: kernel convolution or a state-space fit"),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="write the time series to this NetCDF file"),
    json_path: Optional[Path] = typer.Option(None, "--json", help="write the summary to this JSON file"),
    cache_dir: Optional[Path] = typer.Option(None, "--cache-dir", help="hydro cache folder"),
    no_progress: bool = typer.Option(False, "--no-progress", help="no progress bars"),
    controller: Optional[str] = typer.Option(None, "--controller",
                                             help="a controller instead of --pto: a built-in name, "
                                                  "path/to/file.py:Class or package.module:Class (docs/control.md)"),
    controller_param: list[str] = typer.Option([], "--controller-param",
                                               help="a controller parameter KEY=VALUE (repeatable)"),
) -> None:
    """Headless Cummins time-domain run of a device in regular or irregular waves."""
    code = run(device, wave=wave, height=height, period=period, hs=hs, tp=tp, spectrum=spectrum, gamma=gamma,
               seed=seed, n_components=n_components, discretisation=discretisation, ramp=ramp,
               direction=direction, duration=duration, dt=dt, pto=pto, damping=damping, stiffness=stiffness,
               torque_limit=torque_limit, stroke_limit=stroke_limit, drag=drag, radiation=radiation, out=out,
               json_path=json_path, cache_dir=cache_dir, progress=not no_progress, controller=controller,
               controller_params=controller_param)
    if code:
        raise typer.Exit(code)


def register(app: typer.Typer) -> None:
    """Add ``simulate`` to the main ``oswec`` app."""
    app.command("simulate", help=HELP)(command)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(typer.run(command))
