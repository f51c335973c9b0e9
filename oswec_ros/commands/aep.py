"""``oswec aep``: power matrices and annual energy of a port (IEC TS 62600-100), design sweep, on Dask.

    oswec aep --site Nowshahr [--hindcast PATH] [--widths 14,18,22,26] [--dampings opt,1e7]
        [--seeds 3] [--duration 600] [--workers N | --scheduler tcp://HOST:PORT] --out DIR

Writes aep.nc, CSV tables and PNG heat maps into DIR (see :mod:`oswec_ros.aep.report`),
keeps finished chunks in DIR/chunks so that a re-run resumes, and prints the
designs' MAEP beside the study's widths. Exit status 2 on bad input.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Optional

import typer
from rich.markup import escape

from ..config import CONFIG_DIR, SpectrumKind
from .site import DEMO_HINDCAST, HindcastFormat

HELP = "Power matrices and annual energy per port (IEC TS 62600-100) on Dask."
DEFAULT_WIDTHS = "14,18,22,26"
DEFAULT_DAMPINGS = "opt,1e7,2e7,4e7"


def run(site: str, out: Path, *, hindcast: Path = DEMO_HINDCAST, fmt: Optional[str] = None,
        sites: Path = CONFIG_DIR / "sites.yaml", widths: str = DEFAULT_WIDTHS, dampings: str = DEFAULT_DAMPINGS,
        settings=None, workers: Optional[int] = None, scheduler: Optional[str] = None,
        panel_size: float = 1.0, cache_dir: Optional[Path] = None, depth: Optional[float] = None,
        resume: bool = True, progress: bool = True) -> int:
    """Do the work of the command; returns the exit code."""
    import time

    from rich.console import Console

    from ..aep import (AepError, AepSettings, Engine, EngineError, parse_dampings, parse_widths, port_records,
                       run_sweep, study_flap_hydro)
    from ..aep.report import write_report
    from ..config import ConfigError, load_sites
    from ..design import DesignError
    from ..site import AssessmentError, HindcastError
    from .progress import progress_bar

    console, err = Console(), Console(stderr=True)
    t0 = time.perf_counter()
    try:
        settings = settings or AepSettings()
        widths, dampings = parse_widths(widths), parse_dampings(dampings)
        with progress_bar(enabled=progress) as bars:
            records = port_records(hindcast, site, fmt=fmt, sites=load_sites(sites), spectrum=settings.spectrum,
                                   gamma=settings.gamma, reader_options={"depth": depth} if depth else None,
                                   progress=bars)
        if records.synthetic:
            console.print(f"[bold yellow]{records.source}: SYNTHETIC demonstration hindcast[/]", soft_wrap=True)
        with Engine(workers=workers, scheduler=scheduler) as engine, progress_bar(enabled=progress) as bars:
            hydro_fn = study_flap_hydro(records, panel_size=panel_size, cache_dir=cache_dir, progress=bars)
            console.print(f"{records.site}: point {records.point_id}, {records.hm0.size:,} records; "
                          f"Dask: {engine.description}", soft_wrap=True)
            result = run_sweep(records, widths, dampings, engine, hydro_fn=hydro_fn, settings=settings,
                               store_dir=Path(out) / "chunks" if resume else None, progress=bars)
    except (AepError, EngineError, ConfigError, DesignError, HindcastError, AssessmentError, ValueError) as e:
        err.print(f"[red]error:[/] {escape(str(e))}", soft_wrap=True)
        return 2
    except KeyboardInterrupt:
        err.print(f"interrupted: the finished chunks are in {Path(out) / 'chunks'}; run the same command again "
                  "to resume", soft_wrap=True)
        return 130
    paths = write_report(result, out)
    console.print(summary(result))
    console.print(f"{result.stats.summary()}; total {time.perf_counter() - t0:.1f} s", soft_wrap=True)
    console.print(f"wrote {', '.join(p.name for p in paths)} to {out}", soft_wrap=True)
    return 0


def summary(result):
    """Rich renderables of a :class:`oswec_ros.aep.SweepResult`: the design table and the
    comparison with the study."""
    from rich.console import Group
    from rich.table import Table

    from ..aep.report import design_table

    ds, best = result.dataset, result.best
    a = ds.attrs
    mean_flux = float((ds.occurrence * ds.energy_flux).where(ds.occurrence > 0, 0.0).sum())
    table = Table(caption="MAEP +- its standard uncertainty (seed spread); FD: frequency-domain estimate; CWR: "
                          "capture width ratio; torque: peak PTO torque; pitch: largest |pitch| of the runs",
                  title=f"{a['site']}: MAEP per design (point {a['point_id']}, depth {a['water_depth']:.1f} m, "
                        f"{a['records']:,} records, {a['occupied_bins']} occupied bins, mean J "
                        f"{mean_flux / 1e3:.2f} kW/m)")
    for col in ("W [m]", "damping", "MAEP [MWh]", "FD [MWh]", "TD/FD-1", "CWR", "torque [MN m]", "pitch [deg]"):
        table.add_column(col, justify="right")
    chosen = best["maep"] and (best["maep"]["width"], best["maep"]["damping"])
    for _, r in design_table(ds).iterrows():
        mark = " *" if (r.width_m, r.damping) == chosen else ""
        if r.diverged_bins:
            table.add_row(f"{r.width_m:g}", _short(r.damping), f"[red]blew up in {r.diverged_bins} bins[/]",
                          f"{r.maep_fd_MWh:.4g}", "-", "-", "-", "-")
            continue
        table.add_row(f"{r.width_m:g}{mark}", _short(r.damping), f"{r.maep_MWh:.4g} +- {r.maep_uncertainty_MWh:.2g}",
                      f"{r.maep_fd_MWh:.4g}", f"{100 * r.td_fd_difference:+.1f} %",
                      f"{100 * r.capture_width_ratio:.0f} %", f"{r.peak_pto_torque_Nm / 1e6:.3g}",
                      f"{math.degrees(r.max_abs_pitch_rad):.3g}")
    return Group(table, *comparison_lines(ds, best))


def _short(damping: str) -> str:
    return "opt" if damping == "optimal" else damping


def comparison_lines(ds, best: dict) -> list[str]:
    """The best designs beside the study's recommended widths, and the TD/FD check (rich markup)."""
    import numpy as np

    lo, hi = best["study_range"]
    lines = []
    n_diverged = int((ds.diverged_bins > 0).sum())
    if n_diverged:
        lines.append(f"[yellow]{n_diverged} designs blew up (|pitch| > 90 degrees) in some sea state: linear "
                     "theory does not hold there, so they have no time-domain MAEP[/]")
    for key, what in (("maep", "MAEP"), ("capture_width_ratio", "capture width ratio")):
        b = best[key]
        if b is None:
            lines.append(f"no best {what}: every design blew up somewhere")
            continue
        inside = "inside" if lo <= b["width"] <= hi else "outside"
        edge = " (at the edge of the sweep: widen --widths)" if b["at_sweep_edge"] else ""
        lines.append(f"best {what}: width {b['width']:g} m, damping {b['damping']}{edge}; {inside} the "
                     f"study's {lo:g}-{hi:g} m (its {ds.attrs['site']} flap: {best['study_width']:g} m)")
    worst_bin = float(np.abs(ds.td_fd_difference).max())
    worst_maep = float(np.abs(ds.maep_td_fd_difference).max())
    lines.append(f"time vs frequency domain: MAEP within {100 * worst_maep:.2f} %, per bin within "
                 f"{100 * worst_bin:.1f} % (seed spread and finite windows)")
    if ds.attrs.get("synthetic"):
        lines.append("[yellow]the hindcast is SYNTHETIC demonstration data: do not draw conclusions[/]")
    return lines


def command(
    site: str = typer.Option(..., "--site", help="Port name from the sites file."),
    out: Path = typer.Option(..., "--out", help="Output folder (NetCDF, CSV, PNG; chunks/ for resuming)."),
    hindcast: Path = typer.Option(DEMO_HINDCAST, "--hindcast", help="Hindcast file (default: the SYNTHETIC demo)."),
    fmt: HindcastFormat = typer.Option(None, "--format", help="Hindcast format (default: guessed)."),
    sites: Path = typer.Option(CONFIG_DIR / "sites.yaml", "--sites", help="Ports and their boxes."),
    widths: str = typer.Option(DEFAULT_WIDTHS, "--widths", help="Flap widths \\[m], comma separated."),
    dampings: str = typer.Option(DEFAULT_DAMPINGS, "--dampings",
                                 help="PTO dampings \\[N m s/rad], comma separated; 'opt' = each bin's optimum."),
    seeds: int = typer.Option(3, "--seeds", help="Runs (wave seeds) per bin and design."),
    duration: float = typer.Option(600.0, "--duration", help="Simulated time per run \\[s]."),
    dt: float = typer.Option(0.1, "--dt", help="Time step \\[s]."),
    ramp: float = typer.Option(100.0, "--ramp", help="Wave ramp \\[s]; power is averaged after it."),
    spectrum: SpectrumKind = typer.Option("pm", "--spectrum", help="Spectral shape of the bins' seas."),
    gamma: float = typer.Option(3.3, "--gamma", help="JONSWAP peak enhancement."),
    hm0_bin: float = typer.Option(0.5, "--hm0-bin", help="Hm0 bin width \\[m] (at most 0.5)."),
    te_bin: float = typer.Option(1.0, "--te-bin", help="Te bin width \\[s] (at most 1.0)."),
    base_seed: int = typer.Option(0, "--base-seed", help="Root of the wave seeds."),
    workers: Optional[int] = typer.Option(None, "--workers", help="Local Dask worker processes (default: cores)."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler",
                                            help="Existing Dask scheduler tcp://HOST:PORT "
                                                 "(default: $OSWEC_DASK_SCHEDULER, else a local cluster)."),
    chunk_runs: Optional[int] = typer.Option(None, "--chunk-runs", help="Runs per Dask task (default: auto)."),
    panel_size: float = typer.Option(1.0, "--panel-size", help="BEM panel size of the flaps \\[m]."),
    cache_dir: Optional[Path] = typer.Option(None, "--cache-dir", help="Hydro cache folder."),
    depth: Optional[float] = typer.Option(None, "--depth", help="Water depth when the hindcast has none \\[m]."),
    resume: bool = typer.Option(True, "--resume/--no-resume", help="Reuse finished chunks in OUT/chunks."),
    progress: bool = typer.Option(True, "--progress/--no-progress", help="Show progress bars."),
    array: Optional[Path] = typer.Option(None, "--array",
                                         help="Array file: the array's power matrices, MAEP per flap and q instead."),
) -> None:
    """Power matrices, MAEP and a width x damping design sweep of a port, on Dask."""
    from rich.console import Console

    from ..aep import AepError, AepSettings

    if workers is not None and scheduler:
        Console(stderr=True).print("[red]error:[/] give --workers or --scheduler, not both")
        raise typer.Exit(2)
    try:
        settings = AepSettings(seeds=seeds, duration=duration, dt=dt, ramp_time=ramp, spectrum=spectrum,
                               gamma=gamma, hm0_bin=hm0_bin, te_bin=te_bin, base_seed=base_seed,
                               chunk_runs=chunk_runs)
    except AepError as e:
        Console(stderr=True).print(f"[red]error:[/] {escape(str(e))}", soft_wrap=True)
        raise typer.Exit(2)
    if array is not None:
        _array_aep(array, site, out, hindcast=hindcast, fmt=fmt, sites=sites, settings=settings,
                   cache_dir=cache_dir, depth=depth, progress=progress)
        return
    code = run(site, out, hindcast=hindcast, fmt=fmt, sites=sites, widths=widths,
               dampings=dampings, settings=settings, workers=workers, scheduler=scheduler, panel_size=panel_size,
               cache_dir=cache_dir, depth=depth, resume=resume, progress=progress)
    if code:
        raise typer.Exit(code)


def _array_aep(array: Path, site: str, out: Path, **options) -> None:
    """``--array FILE``: the array's matrices and MAEP (:func:`oswec_ros.commands.array.run_aep`)."""
    from .array import run_aep

    code = run_aep(array, site, out, **options)
    if code:
        raise typer.Exit(code)


def register(app: typer.Typer) -> None:
    """Add ``aep`` to the main ``oswec`` app."""
    app.command("aep", help=HELP)(command)
