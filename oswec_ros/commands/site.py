"""``oswec site assess``: hindcast -> port statistics and wave power."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Literal

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from ..config import CONFIG_DIR, REPO_ROOT, ConfigError, SpectrumKind, load_sites
from ..site.readers import READERS
from .progress import progress_bar

DEMO_HINDCAST = REPO_ROOT / "data" / "demo" / "caspian_demo_hindcast.nc"
DEFAULT_OUT = REPO_ROOT / "reports" / "site"


HindcastFormat = Literal[tuple(READERS)]


def _fail(console: Console, message: str) -> None:
    console.print(f"[bold red]error:[/] {escape(message)}", soft_wrap=True)
    raise typer.Exit(code=2)


def _summary_table(summary, meta: dict) -> Table:
    t = Table(title="Most energetic point per port (IEC TS 62600-101 quantities, record means)")
    for col, just in [("port", "left"), ("point", "left"), ("lon, lat [deg]", "right"),
                      ("depth [m]", "right"), ("Hm0 [m]", "right"), ("Te [s]", "right"),
                      ("Tp [s]", "right"), ("J [kW/m]", "right"), ("J deep [kW/m]", "right"),
                      ("used", "right"), ("dropped (missing/non-phys/steep/depth/outlier)", "right")]:
        t.add_column(col, justify=just)
    for r in summary.to_dict("records"):
        drops = "/".join(str(r[f"drop_{k}"]) for k in meta["qc_reasons"])
        if r["note"]:
            t.add_row(r["port"], f"[yellow]{r['note']}[/]", "", "", "", "", "", "", "",
                      f"{r['n_used']:,}", f"{r['n_dropped']:,} ({drops})")
            continue
        t.add_row(r["port"], str(r["point_id"]), f"{r['lon']:.3f}, {r['lat']:.3f}",
                  f"{r['depth']:.1f}", f"{r['Hm0']:.2f}", f"{r['Te']:.2f}", f"{r['Tp']:.2f}",
                  f"{r['J'] / 1e3:.2f}", f"{r['J_deep'] / 1e3:.2f}", f"{r['n_used']:,}",
                  f"{r['n_dropped']:,} ({drops})")
    return t


def assess_command(
    hindcast: Path = typer.Option(DEMO_HINDCAST, "--hindcast", help="Hindcast file (default: the SYNTHETIC demo)."),
    fmt: HindcastFormat = typer.Option(None, "--format", help="File format (default: guessed from the file)."),
    sites: Path = typer.Option(CONFIG_DIR / "sites.yaml", "--sites", help="Ports and their boxes."),
    out: Path = typer.Option(DEFAULT_OUT, "--out", help="Output folder for the CSV and JSON files."),
    spectrum: SpectrumKind = typer.Option("pm", help="Spectral shape for J and Te/Tp."),
    gamma: float = typer.Option(3.3, help="JONSWAP peak enhancement."),
    outlier_sigma: float = typer.Option(5.0, help="Outlier test on ln H in standard deviations (0: off)."),
    chunk_size: int = typer.Option(500_000, min=1000, help="Records per chunk (memory bound)."),
    lon: float = typer.Option(None, help="Longitude of a single-point file (NDBC) [deg E]."),
    lat: float = typer.Option(None, help="Latitude of a single-point file (NDBC) [deg N]."),
    depth: float = typer.Option(None, help="Water depth when the file has none [m]."),
    meta: Path = typer.Option(None, help="WPTO meta CSV (default: <file>_meta.csv)."),
    progress: bool = typer.Option(True, help="Show a progress bar."),
) -> None:
    """Read a hindcast, select each port's points, QC them, and report Hm0, Te, Tp and J."""
    from ..site import AssessmentError, HindcastError, assess_file
    from ..site.synthetic import synthetic_title

    console = Console()
    try:
        site_cfg = load_sites(sites)
        title = synthetic_title(hindcast, fmt)
        if title:
            console.print(f"[bold yellow]{title}[/]")
        options = {"chunk_size": chunk_size, "lon": lon, "lat": lat, "depth": depth, "meta": meta}
        t0 = time.perf_counter()
        with progress_bar(enabled=progress) as bars:
            result = assess_file(hindcast, fmt, site_cfg, reader_options=options,
                                 spectrum=spectrum, gamma=gamma,
                                 outlier_sigma=outlier_sigma or None, progress=bars)
        elapsed = time.perf_counter() - t0
    except (HindcastError, AssessmentError, ConfigError) as e:
        _fail(console, str(e))
    result.meta["synthetic"] = bool(title)
    paths = result.write(out)
    console.print(_summary_table(result.summary, result.meta))
    m = result.meta
    console.print(f"{m['records_read']:,} records read in {elapsed:.2f} s "
                  f"({m['records_read'] / elapsed:,.0f} records/s); {m['records_outside_boxes']:,} "
                  f"outside the port boxes; Te = {m['te_over_tp']:.3f} Tp where only Tp is given "
                  f"({m['spectrum']} shape).", soft_wrap=True)
    for note in result.summary["note"]:
        if note:
            console.print(f"[yellow]warning:[/] a port has {note}")
    console.print(f"wrote {', '.join(p.name for p in paths)} to {out}", soft_wrap=True)


def register(app: typer.Typer) -> None:
    site_app = typer.Typer(help="Site assessment: read hindcasts, port statistics, wave energy flux.",
                           no_args_is_help=True)
    site_app.command("assess")(assess_command)
    app.add_typer(site_app, name="site")
