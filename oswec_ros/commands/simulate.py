"""``oswec simulate``: a headless Cummins time-domain run of a device in waves.

    oswec simulate --device config/devices/wecsim_oswec.yaml \\
        (--wave regular --height H --period T | --wave irregular --hs HS --tp TP
         --spectrum pm|jonswap --seed N) [--duration 400] [--dt 0.1] [--ramp 100]
        [--pto damper --damping 12000] [--radiation convolution|state_space]
        [--out run.nc] [--json summary.json]

Coefficients come from :func:`oswec_ros.hydro.get_hydro` (cached BEM). Writes
the time series (NetCDF, units on every variable) and a JSON summary when
asked, and prints a short summary. Exit status 2 on bad input.
"""

from __future__ import annotations

import json
import math
import sys
import time
from enum import Enum
from pathlib import Path
from typing import Optional

import typer

from .site import Shape

HELP = "Headless Cummins time-domain run of a device in regular or irregular waves."


class WaveKind(str, Enum):
    regular = "regular"
    irregular = "irregular"


class RadiationKind(str, Enum):
    convolution = "convolution"
    state_space = "state_space"


class PtoKind(str, Enum):
    damper = "damper"
    spring_damper = "spring_damper"
    optimal_passive = "optimal_passive"


def make_wave(kind: WaveKind, *, height, period, hs, tp, spectrum, seed, ramp, water_depth):
    """The WaveField the options describe; ValueError naming the missing option."""
    from ..waves import irregular_wave, regular_wave

    if kind is WaveKind.regular:
        if height is None or period is None:
            raise ValueError("--wave regular needs --height H [m] and --period T [s]")
        return regular_wave(height, period, ramp_time=ramp, water_depth=water_depth)
    if hs is None or tp is None:
        raise ValueError("--wave irregular needs --hs HS [m] and --tp TP [s]")
    return irregular_wave(hs, tp, spectrum=spectrum.value, seed=seed, ramp_time=ramp, water_depth=water_depth)


def make_pto(device, hydro, kind: Optional[PtoKind], damping, stiffness):
    """The device's PTO law, with the options overriding its config."""
    from pydantic import ValidationError

    from ..pto import pto_from_config

    update = {k: v for k, v in (("kind", kind.value if kind else None), ("damping", damping),
                                ("stiffness", stiffness)) if v is not None}
    try:
        cfg = type(device.pto).model_validate({**device.pto.model_dump(), **update})
    except ValidationError as e:
        raise ValueError("; ".join(f"--{'-'.join(map(str, x['loc']))}: {x['msg']}" for x in e.errors())) from None
    return pto_from_config(cfg, hydro)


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
        ("capture factor", f"{100 * p.capture_factor:.4g} % (study's per-step series mean: "
                           f"{100 * p.capture_factor_series_mean:.4g} %)"),
        ("max |pitch|", f"{math.degrees(s.max_abs_pitch):.3g} deg"),
        ("max |PTO torque|", f"{s.max_abs_torque_pto / 1e3:.4g} kN m"),
    ]


def run(device: Path, *, wave: WaveKind = WaveKind.regular, height=None, period=None, hs=None, tp=None,
        spectrum: Shape = Shape.pm, seed: int = 0, duration: float = 400.0, dt: float = 0.1,
        ramp: float = 100.0, pto: Optional[PtoKind] = None, damping=None, stiffness=None,
        drag: float = 0.0, radiation: RadiationKind = RadiationKind.convolution, out: Optional[Path] = None, json_path: Optional[Path] = None,
        cache_dir: Optional[Path] = None, progress: bool = True) -> int:
    """Do the work of the command; returns the exit code."""
    from rich.console import Console
    from rich.table import Table

    from .. import hydro as hydro_pkg
    from ..chain import simulate
    from ..config import ConfigError, load_device
    from ..dynamics import DivergenceError
    from .progress import progress_bar

    err = Console(stderr=True)
    t0 = time.perf_counter()
    try:
        dev = load_device(device)
        sea = make_wave(wave, height=height, period=period, hs=hs, tp=tp, spectrum=spectrum, seed=seed,
                        ramp=ramp, water_depth=dev.water_depth)
        with progress_bar(err, enabled=progress) as bars:
            h = hydro_pkg.get_hydro(dev, cache_dir=cache_dir, progress=bars)
            law = make_pto(dev, h, pto, damping, stiffness)
            result = simulate(h, sea, law, duration, dt, drag=drag, water_depth=dev.water_depth,
                              radiation=radiation.value, progress=bars)
    except (ConfigError, ValueError, DivergenceError) as e:  # HydroError is a ValueError
        err.print(f"[red]error:[/] {e}")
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
    wave: WaveKind = typer.Option(WaveKind.regular, "--wave", help="regular or irregular waves"),
    height: Optional[float] = typer.Option(None, "--height", help="regular wave height H [m]"),
    period: Optional[float] = typer.Option(None, "--period", help="regular wave period T [s]"),
    hs: Optional[float] = typer.Option(None, "--hs", help="significant wave height Hs [m]"),
    tp: Optional[float] = typer.Option(None, "--tp", help="peak period Tp [s]"),
    spectrum: Shape = typer.Option(Shape.pm, "--spectrum", help="irregular spectrum shape"),
    seed: int = typer.Option(0, "--seed", help="random seed of the wave phases"),
    duration: float = typer.Option(400.0, "--duration", help="simulated time [s]"),
    dt: float = typer.Option(0.1, "--dt", help="time step [s]"),
    ramp: float = typer.Option(100.0, "--ramp", help="wave ramp-up time [s]; the power window starts there"),
    pto: Optional[PtoKind] = typer.Option(None, "--pto", help="PTO law (default: the device's pto.kind)"),
    damping: Optional[float] = typer.Option(None, "--damping", help="PTO damping [N m s/rad]"),
    stiffness: Optional[float] = typer.Option(None, "--stiffness", help="PTO stiffness [N m/rad] (spring_damper)"),
    drag: float = typer.Option(0.0, "--drag", help="quadratic drag coefficient [N m s^2/rad^2] (0 = off)"),
    radiation: RadiationKind = typer.Option(RadiationKind.convolution, "--radiation",
                                            help="radiation memory: kernel convolution or a state-space fit"),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="write the time series to this NetCDF file"),
    json_path: Optional[Path] = typer.Option(None, "--json", help="write the summary to this JSON file"),
    cache_dir: Optional[Path] = typer.Option(None, "--cache-dir", help="hydro cache folder"),
    no_progress: bool = typer.Option(False, "--no-progress", help="no progress bars"),
) -> None:
    """Headless Cummins time-domain run of a device in regular or irregular waves."""
    code = run(device, wave=wave, height=height, period=period, hs=hs, tp=tp, spectrum=spectrum, seed=seed,
               duration=duration, dt=dt, ramp=ramp, pto=pto, damping=damping, stiffness=stiffness, drag=drag,
               radiation=radiation, out=out, json_path=json_path, cache_dir=cache_dir, progress=not no_progress)
    if code:
        raise typer.Exit(code)


def register(app: typer.Typer) -> None:
    """Add ``simulate`` to the main ``oswec`` app."""
    app.command("simulate", help=HELP)(command)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(typer.run(command))
