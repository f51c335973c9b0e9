"""``oswec array``: arrays of flaps (multi-body BEM, coupled time domain, interaction factor).

    oswec array hydro --array config/devices/arrays/wecsim_oswec_row3.yaml
    oswec array simulate --array FILE [--wave irregular --hs 2 --tp 8 | --height 1 --period 8] [--json F]
    oswec array sweep --array FILE --gaps 2,5,10,20,40 [--tp 6,8,10] [--hs 1] [--heading 0] [--out DIR]

and ``oswec aep --array FILE`` (:func:`run_aep`). Exit status 0 ok, 2 bad input, 1 a run that failed.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import numpy as np
import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from ..config import SpectrumKind
from .run_options import SETTINGS_OPTIONS, WAVE_OPTIONS, WaveKind, run_spec

ARRAY_OPTION = typer.Option(..., "--array", "-a", help="array file, e.g. config/devices/arrays/wecsim_oswec_row3.yaml")
CACHE_OPTION = typer.Option(None, "--cache-dir", help="hydro cache folder (default $OSWEC_HYDRO_CACHE)")


def _errors():
    from ..config import ConfigError
    from ..hydro import GeometryError, HydroFileError

    return ConfigError, GeometryError, HydroFileError, ValueError


def _fail(message: str, code: int = 2):
    Console(stderr=True).print(f"[red]error:[/] {escape(message)}", soft_wrap=True)
    raise typer.Exit(code)


def _floats(text: str, option: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        _fail(f"{option} {text!r}: expected numbers separated by commas")
    if not values:
        _fail(f"{option}: give at least one value")
    return values


def _hydro(array_file: Path, cache_dir, progress: bool, overrides: dict | None = None):
    """(FlapArray, ArrayHydro, isolated HingeHydro) of an array file, BEM runs with progress bars."""
    from ..hydro.database import get_array_hydro
    from ..array.layout import load_array
    from ..hydro import get_hydro
    from .progress import progress_bar

    array = load_array(array_file)
    if overrides:
        device = array.device.model_copy(update={"hydro": array.device.hydro.model_copy(update=overrides)})
        array = type(array)(array.name, device, array.positions, array.ptos, array.source)
    with progress_bar(enabled=progress) as bars:
        hydro = get_array_hydro(array, cache_dir=cache_dir, progress=bars)
        isolated = get_hydro(array.device, cache_dir=cache_dir, progress=bars)
    return array, hydro, isolated


def hydro_command(array_file: Path = ARRAY_OPTION, force: bool = typer.Option(False, "--force", help="recompute"),
                  cache_dir: Optional[Path] = CACHE_OPTION,
                  progress: bool = typer.Option(True, "--progress/--no-progress", help="progress bars")) -> None:
    """Build (or read from the cache) an array's multi-body hydro database."""
    from ..hydro.database import get_array_hydro
    from ..array.layout import load_array
    from .progress import progress_bar

    try:
        array = load_array(array_file)
        with progress_bar(enabled=progress) as bars:
            h = get_array_hydro(array, cache_dir=cache_dir, force=force, progress=bars)
    except _errors() as e:
        _fail(str(e))
    m = h.meta
    table = Table(title=f"array hydro database: {array.name}", show_header=False)
    table.add_column(style="bold")
    table.add_column()
    rows = [("flaps", f"{h.n_flaps} of {array.device.name} at (x, y) = "
                      + ", ".join(f"({x:g}, {y:g})" for x, y in h.positions) + " m"),
            ("panels", f"{m.get('nb_panels', '?')} ({m.get('nb_panels_per_flap', '?')} per flap and base) "
                       f"+ {m.get('nb_lid_panels', 0)} lid"),
            ("frequencies", f"{len(h.omega)} from {h.omega[0]:.3g} to {h.omega[-1]:.3g} rad/s, "
                            f"{len(h.wave_direction)} direction(s)"),
            ("largest coupling", f"{float((h.coupling() - np.eye(h.n_flaps)).max()):.3f} (|B_ij| / sqrt(B_ii B_jj))"),
            ("time", f"{m.get('time_total_s', float('nan')):.1f} s" + ("" if m.get("cache_hit") else
                     f" (BEM {m.get('time_solve_s', float('nan')):.1f} s, "
                     f"{m.get('time_per_frequency_s', float('nan')):.2f} s per frequency)")),
            ("HDF5 (BEMIO, body-to-body)", str(m.get("path", ""))), ("NetCDF", str(m.get("netcdf_path", "")))]
    for k, v in rows:
        table.add_row(k, v)
    Console().print(table)


def simulate_command(
    array_file: Path = ARRAY_OPTION,
    wave: Optional[WaveKind] = WAVE_OPTIONS["kind"],
    height: Optional[float] = WAVE_OPTIONS["height"],
    period: Optional[float] = WAVE_OPTIONS["period"],
    hs: Optional[float] = WAVE_OPTIONS["hs"],
    tp: Optional[float] = WAVE_OPTIONS["tp"],
    spectrum: Optional[SpectrumKind] = WAVE_OPTIONS["spectrum"],
    seed: Optional[int] = WAVE_OPTIONS["seed"],
    n_components: Optional[int] = WAVE_OPTIONS["n_components"],
    ramp: Optional[float] = WAVE_OPTIONS["ramp_time"],
    direction: Optional[float] = WAVE_OPTIONS["direction"],
    duration: Optional[float] = SETTINGS_OPTIONS["duration"],
    dt: Optional[float] = SETTINGS_OPTIONS["dt"],
    json_out: Optional[Path] = typer.Option(None, "--json", help="write the summary as JSON"),
    out: Optional[Path] = typer.Option(None, "--out", help="write the time series (NetCDF, dims time x flap)"),
    cache_dir: Optional[Path] = CACHE_OPTION,
    progress: bool = typer.Option(True, "--progress/--no-progress", help="progress bars"),
) -> None:
    """Run the array headless, each flap with its own PTO; per-flap power and q against the flap alone.
    The sea options are ``oswec simulate``'s (a :class:`oswec_ros.config.WaveSpec`), as the twin's sea_state."""
    from ..array.run import array_ptos, simulate_array
    from ..chain import simulate
    from ..control import controller_pto, pto_controller
    from ..dynamics import DivergenceError
    from ..pto import Limits
    from ..waves import wave_field

    try:
        spec = run_spec(wave=dict(kind=wave, height=height, period=period, hs=hs, tp=tp, spectrum=spectrum,
                                  seed=seed, n_components=n_components, ramp_time=ramp, direction=direction),
                        settings=dict(duration=duration, dt=dt))
        duration, dt = spec.settings.duration, spec.settings.dt
        array, hydro, isolated = _hydro(array_file, cache_dir, progress)
        wave = wave_field(spec.wave, water_depth=hydro.water_depth)
        laws, limits = array_ptos(array, hydro, dt, wave)
        result = simulate_array(hydro, wave, laws, duration, dt, limits=limits)
        alone = [simulate(isolated, wave, controller_pto(*pto_controller(cfg), isolated, dt, wave, Limits.of_pto(cfg)),
                          duration, dt, limits=Limits.of_pto(cfg)).summary.power.mean_power for cfg in array.ptos]
    except DivergenceError as e:
        _fail(str(e), 1)
    except _errors() as e:
        _fail(str(e))
    table = Table(title=f"{array.name}: {wave.kind} sea, {duration:g} s at {dt:g} s")
    for col in ("flap", "x, y (m)", "PTO", "mean power (kW)", "alone (kW)", "capture factor"):
        table.add_column(col)
    for i, r in enumerate(result.flaps):
        s = r.summary
        table.add_row(str(i + 1), f"{hydro.positions[i, 0]:g}, {hydro.positions[i, 1]:g}", s.pto,
                      f"{s.power.mean_power / 1e3:.2f}", f"{alone[i] / 1e3:.2f}", f"{s.power.capture_factor:.3f}")
    console = Console()
    console.print(table)
    q = result.interaction_factor(alone)
    console.print(f"array {result.total_mean_power / 1e3:.2f} kW; q = P_array / sum P_alone = {q:.3f}")
    if out is not None:
        result.dataset.to_netcdf(out)
    if json_out is not None:
        json_out.write_text(json.dumps({**result.summary(), "isolated_mean_power": alone, "q": q}, indent=2,
                                       default=float))


def sweep_command(
    array_file: Path = ARRAY_OPTION,
    gaps: str = typer.Option("2,5,10,20,40", "--gaps", help="gaps between flap edges [m], comma separated"),
    tp: str = typer.Option("6,8,10", "--tp", help="peak periods [s] (or periods with --regular), comma separated"),
    hs: float = typer.Option(1.0, "--hs", help="significant (or regular) wave height [m]"),
    heading: str = typer.Option("0", "--heading", help="wave directions [rad], comma separated (the BEM's)"),
    regular: bool = typer.Option(False, "--regular", help="regular waves instead of PM spectra"),
    panel_size: Optional[float] = typer.Option(None, "--panel-size", help="BEM panel size [m] (default: the file's)"),
    n_omega: Optional[int] = typer.Option(None, "--n-omega", help="BEM frequencies (default: the file's)"),
    out: Optional[Path] = typer.Option(None, "--out", help="folder for sweep.nc and sweep.csv"),
    cache_dir: Optional[Path] = CACHE_OPTION,
    progress: bool = typer.Option(True, "--progress/--no-progress", help="progress bars"),
) -> None:
    """Interaction factor q of the array's flaps in a transverse row, per gap, sea state and heading."""
    from ..hydro.database import get_array_hydro
    from ..array.interaction import spacing_sweep
    from ..waves import irregular_wave, regular_wave
    from .progress import progress_bar

    gap_list, periods, headings = _floats(gaps, "--gaps"), _floats(tp, "--tp"), _floats(heading, "--heading")
    overrides = {k: v for k, v in (("panel_size", panel_size), ("n_omega", n_omega)) if v is not None}
    overrides["wave_directions"] = headings
    try:
        array, _, isolated = _hydro(array_file, cache_dir, progress, overrides)
        depth = isolated.water_depth
        waves = [regular_wave(hs, t, direction=b, water_depth=depth) if regular else
                 irregular_wave(hs, t, direction=b, water_depth=depth) for b in headings for t in periods]
        with progress_bar(enabled=progress) as bars:
            ds = spacing_sweep(array, gap_list, waves, isolated=isolated, progress=bars,
                               hydro_fn=lambda layout: get_array_hydro(layout, cache_dir=cache_dir, progress=bars))
    except _errors() as e:
        _fail(str(e))
    table = Table(title=f"interaction factor q, {array.n_flaps} x {array.device.name} in a row "
                        f"({'regular, H' if regular else 'PM, Hs'} {hs:g} m)")
    table.add_column("gap (m)")
    for w in waves:
        table.add_column(f"{'T' if regular else 'Tp'} {w.tp:g} s, {w.direction:g} rad")
    table.add_column("max coupling")
    for a, gap in enumerate(ds.gap.values):
        table.add_row(f"{gap:g}", *[f"{v:.3f}" for v in ds.q.values[a]], f"{float(ds.max_coupling[a]):.3f}")
    Console().print(table)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        ds.to_netcdf(out / "sweep.nc")
        ds.q.to_dataframe().to_csv(out / "sweep.csv")
        Console().print(f"wrote {out / 'sweep.nc'} and {out / 'sweep.csv'}", soft_wrap=True)


def run_aep(array_file: Path, site: str, out: Path, *, hindcast, fmt, sites, settings, cache_dir=None,
            depth=None, progress: bool = True) -> int:
    """``oswec aep --array FILE``: the array's power matrices, MAEP per flap and q at a port -> exit code."""
    from ..aep import AepError, port_records
    from ..array.aep import array_power_matrices
    from ..config import load_sites
    from ..site import AssessmentError, HindcastError
    from .progress import progress_bar

    console = Console()
    try:
        array, hydro, isolated = _hydro(array_file, cache_dir, progress)
        with progress_bar(enabled=progress) as bars:
            records = port_records(hindcast, site, fmt=fmt, sites=load_sites(sites), spectrum=settings.spectrum,
                                   gamma=settings.gamma, reader_options={"depth": depth} if depth else None,
                                   progress=bars)
            if abs(records.depth - hydro.water_depth) > 0.05 * records.depth:
                raise AepError(f"{array_file}: the array stands in {hydro.water_depth:g} m of water, the port's "
                               f"point {records.point_id} in {records.depth:g} m: use an array of that port's design")
            ds = array_power_matrices(records, hydro, isolated, settings=settings, progress=bars)
    except (AepError, AssessmentError, HindcastError, *_errors()) as e:
        Console(stderr=True).print(f"[red]error:[/] {escape(str(e))}", soft_wrap=True)
        return 2
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ds.to_netcdf(out / "aep_array.nc")
    (ds.maep / 3.6e9).rename("maep_MWh").to_dataframe()[["maep_MWh"]].to_csv(out / "aep_array.csv")
    if records.synthetic:
        console.print(f"[bold yellow]{records.source}: SYNTHETIC demonstration hindcast[/]", soft_wrap=True)
    console.print(f"{records.site}: {array.n_flaps} flaps of {array.device.name}; MAEP per flap "
                  + ", ".join(f"{v / 3.6e9:.1f}" for v in ds.maep.values) + " MWh")
    console.print(f"array {float(ds.maep_array) / 3.6e9:.1f} MWh/year, {array.n_flaps} flaps alone "
                  f"{float(ds.maep_isolated) / 3.6e9:.1f} MWh/year: q_annual = {float(ds.q_annual):.3f}")
    console.print(f"wrote {out / 'aep_array.nc'} and {out / 'aep_array.csv'}", soft_wrap=True)
    return 0


def register(app: typer.Typer) -> None:
    """Add ``array`` (hydro, simulate, sweep) to the main ``oswec`` app."""
    array_app = typer.Typer(help="Arrays of flaps: multi-body BEM, coupled time domain, interaction factor.",
                            no_args_is_help=True)
    array_app.command("hydro")(hydro_command)
    array_app.command("simulate")(simulate_command)
    array_app.command("sweep")(sweep_command)
    app.add_typer(array_app, name="array")

