"""``oswec simulate``: a headless Cummins time-domain run of a device in waves.

    oswec simulate [--device config/devices/wecsim_oswec.yaml]
        [--wave regular --height H --period T | --wave irregular --hs HS --tp TP --spectrum pm|jonswap --seed N]
        [--duration 400] [--dt 0.1] [--ramp 100] [--pto damper --damping 12000] [--torque-limit M]
        [--radiation convolution|state_space] [--controller SPEC [--controller-param k=v ...]]
        [--out run.nc] [--json summary.json]

The options are the fields of one :class:`oswec_ros.spec.RunSpec` (:mod:`.run_options`, shared
with ``oswec twin``): an option not given keeps the spec's one default, so with no option this is
the twin's default run (the WEC-Sim flap with its damper in PM Hs 2.5 m, Tp 8 s, 400 s), and
the same options give the same numbers on both paths. It runs :class:`oswec_ros.model_chain.Chain`;
coefficients come from :func:`oswec_ros.hydro.get_hydro` (cached BEM). Writes the time series
(NetCDF, units on every variable) and a JSON summary when asked, and prints a short summary.
Exit status 2 on bad input.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path
from typing import Optional

import typer
from rich.markup import escape

from ..config import DiscretisationKind, PtoKind, SpectrumKind
from ..spec import RunSpec
from .run_options import (DEVICE_OPTION, LIMIT_OPTIONS, PTO_OPTIONS, SETTINGS_OPTIONS, WAVE_OPTIONS, RadiationKind,
                          WaveKind, run_spec)

HELP = "Headless Cummins time-domain run of a device in regular or irregular waves."


def summary_rows(device_name: str, result, wall_time: float) -> list[tuple[str, str]]:
    """The printed summary (label, value) of a :class:`oswec_ros.chain.SimulationResult`."""
    from ..chain import validity_note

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
        ("max |pitch|", f"{math.degrees(s.max_abs_pitch):.3g} deg"
                        + (f" [yellow]({escape(note)})[/]" if (note := validity_note(s.to_dict())) else "")),
        ("max |PTO torque|", f"{s.max_abs_torque_pto / 1e3:.4g} kN m"),
    ]


def run(spec: RunSpec, *, out: Optional[Path] = None, json_path: Optional[Path] = None,
        cache_dir: Optional[Path] = None, progress: bool = True) -> int:
    """Run ``spec`` headless, print its summary, write the files asked for; returns the exit code."""
    from rich.console import Console
    from rich.table import Table

    from ..config import ConfigError
    from ..dynamics import DivergenceError
    from ..model_chain import Chain
    from .progress import progress_bar

    err = Console(stderr=True)
    t0 = time.perf_counter()
    try:
        with progress_bar(err, enabled=progress) as bars:
            chain = Chain(spec, cache_dir=cache_dir, progress=bars)
            result = chain.run(progress=bars)
    except (ConfigError, ValueError, DivergenceError) as e:  # HydroError is a ValueError
        err.print(f"[red]error:[/] {escape(str(e))}")
        return 2
    except OSError as e:  # a file the device names (e.g. its mesh) is missing or unreadable
        err.print(f"[red]error:[/] device {escape(str(spec.device))}: {escape(e.strerror or str(e))}: "
                  f"{escape(str(e.filename or ''))}")
        return 2
    wall = time.perf_counter() - t0
    name = chain.device.name
    table = Table(title=f"oswec simulate: {name}", show_header=False)
    table.add_column(style="bold")
    table.add_column()
    for k, v in summary_rows(name, result, wall):
        table.add_row(k, v)
    if out is not None:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        result.dataset.attrs["device"] = name
        result.to_netcdf(out)
        table.add_row("time series", str(out))
    if json_path is not None:
        Path(json_path).parent.mkdir(parents=True, exist_ok=True)
        Path(json_path).write_text(json.dumps({"device": name, **result.summary.to_dict()}, indent=2) + "\n")
        table.add_row("summary", str(json_path))
    Console().print(table)
    return 0


def command(
    device: Path = DEVICE_OPTION,
    wave: Optional[WaveKind] = WAVE_OPTIONS["kind"],
    height: Optional[float] = WAVE_OPTIONS["height"],
    period: Optional[float] = WAVE_OPTIONS["period"],
    hs: Optional[float] = WAVE_OPTIONS["hs"],
    tp: Optional[float] = WAVE_OPTIONS["tp"],
    spectrum: Optional[SpectrumKind] = WAVE_OPTIONS["spectrum"],
    gamma: Optional[float] = WAVE_OPTIONS["gamma"],
    seed: Optional[int] = WAVE_OPTIONS["seed"],
    n_components: Optional[int] = WAVE_OPTIONS["n_components"],
    discretisation: Optional[DiscretisationKind] = WAVE_OPTIONS["discretisation"],
    ramp: Optional[float] = WAVE_OPTIONS["ramp_time"],
    direction: Optional[float] = WAVE_OPTIONS["direction"],
    duration: Optional[float] = SETTINGS_OPTIONS["duration"],
    dt: Optional[float] = SETTINGS_OPTIONS["dt"],
    window_start: Optional[float] = SETTINGS_OPTIONS["window_start"],
    drag: Optional[float] = SETTINGS_OPTIONS["drag"],
    radiation: Optional[RadiationKind] = SETTINGS_OPTIONS["radiation"],
    pto: Optional[PtoKind] = PTO_OPTIONS["kind"],
    damping: Optional[float] = PTO_OPTIONS["damping"],
    stiffness: Optional[float] = PTO_OPTIONS["stiffness"],
    torque_limit: Optional[float] = LIMIT_OPTIONS["torque_limit"],
    stroke_limit: Optional[float] = LIMIT_OPTIONS["stroke_limit"],
    controller: Optional[str] = typer.Option(None, "--controller",
                                             help="a controller instead of --pto: a built-in name, "
                                                  "path/to/file.py:Class or package.module:Class (docs/control.md)"),
    controller_param: list[str] = typer.Option([], "--controller-param",
                                               help="a controller parameter KEY=VALUE (repeatable)"),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="write the time series to this NetCDF file"),
    json_path: Optional[Path] = typer.Option(None, "--json", help="write the summary to this JSON file"),
    cache_dir: Optional[Path] = typer.Option(None, "--cache-dir", help="hydro cache folder"),
    no_progress: bool = typer.Option(False, "--no-progress", help="no progress bars"),
) -> None:
    """Headless Cummins time-domain run of a device in regular or irregular waves."""
    try:
        spec = run_spec(device, wave=dict(kind=wave, height=height, period=period, hs=hs, tp=tp, spectrum=spectrum,
                                          gamma=gamma, seed=seed, n_components=n_components,
                                          discretisation=discretisation, ramp_time=ramp, direction=direction),
                        pto=dict(kind=pto, damping=damping, stiffness=stiffness),
                        limits=dict(torque_limit=torque_limit, stroke_limit=stroke_limit),
                        settings=dict(duration=duration, dt=dt, window_start=window_start, drag=drag,
                                      radiation=radiation),
                        controller=controller, controller_params=controller_param)
    except ValueError as e:
        from rich.console import Console
        Console(stderr=True).print(f"[red]error:[/] {escape(str(e))}")
        raise typer.Exit(2)
    code = run(spec, out=out, json_path=json_path, cache_dir=cache_dir, progress=not no_progress)
    if code:
        raise typer.Exit(code)


def register(app: typer.Typer) -> None:
    """Add ``simulate`` to the main ``oswec`` app."""
    app.command("simulate", help=HELP)(command)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(typer.run(command))
