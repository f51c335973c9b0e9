"""``oswec hydro``: build (or fetch from the cache) a device's hydro database.

    oswec hydro --device config/devices/wecsim_oswec.yaml [--out FILE.h5] [--force]

Prints a summary: panels, frequencies, A_inf, C_h, I_h, T_n, time taken,
cache hit, and where the files are. ``--out FILE.h5`` also copies the
database to FILE.h5 (BEMIO layout + hinge group) and FILE.nc (Capytaine
NetCDF). ``--stl DIR`` writes the flap and base surfaces as STL.

Register in the main CLI with ``register(app)`` (typer), or run this module
directly: ``python -m oswec_ros.commands.hydro --device ...``.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path
from typing import Optional

import typer
from rich.markup import escape

HELP = "Build the hydrodynamic database of a device (Capytaine BEM about the hinge, cached)."


def summary_rows(h) -> list[tuple[str, str]]:
    """The summary lines (label, value) of a :class:`HingeHydro`."""
    m = h.meta
    tn = m["natural_period_s"] if "natural_period_s" in m else h.natural_period
    rows = [
        ("device", str(m.get("device", "?"))),
        ("panels", f"{m.get('nb_panels', '?')} hull (flap {m.get('nb_flap_panels', '?')}, base "
                   f"{m.get('nb_base_panels', '?')}) + {m.get('nb_lid_panels', 0)} lid"
                   f"{', symmetric' if m.get('symmetric') else ''}"),
        ("frequencies", f"{len(h.omega)} from {h.omega[0]:.3g} to {h.omega[-1]:.3g} rad/s, "
                        f"{len(h.wave_direction)} direction(s)"),
        ("A_inf", f"{h.added_mass_inf:.4g} kg m^2 (pitch about the hinge)"),
        ("C_h", f"{h.hydrostatic_stiffness:.4g} N m/rad (buoyancy - gravity, about the hinge)"),
        ("I_h", f"{h.inertia_hinge:.4g} kg m^2 (about the hinge, parallel-axis rule)"),
        ("T_n", f"{tn:.3f} s (self-consistent with A(w_n))"),
        ("Ogilvie round trip", f"A {100 * m.get('ogilvie_error_added_mass', float('nan')):.2f} %, "
                               f"B {100 * m.get('ogilvie_error_damping', float('nan')):.2f} % of peak"),
        ("time", f"{m.get('time_total_s', float('nan')):.2f} s"
                 + ("" if m.get("cache_hit") else f" (BEM sweep {m.get('time_solve_s', float('nan')):.1f} s)")),
        ("database", {"cache": "from the cache", "shipped": "shipped with the device file",
                      "bem": "computed now (cached)"}.get(m.get("source"), "?")),
        ("hash", str(m.get("hash", ""))[:16]),
        ("HDF5 (BEMIO)", str(m.get("path", ""))),
        ("NetCDF", str(m.get("netcdf_path", ""))),
    ]
    return rows


def run(device: Path, out: Optional[Path] = None, force: bool = False, cache_dir: Optional[Path] = None,
        progress: bool = True, stl: Optional[Path] = None) -> int:
    """Do the work of the command; returns the exit code."""
    from rich.console import Console
    from rich.table import Table

    from ..config import ConfigError, load_device
    from ..hydro import GeometryError, HydroFileError, get_hydro
    from .progress import progress_bar

    err = Console(stderr=True)
    try:
        dev = load_device(device)
        if stl is not None:
            from ..hydro.geometry import build_geometry

            paths = build_geometry(dev).export_stl(stl)
            err.print(f"STL written: {', '.join(str(p) for p in paths.values())}")
        with progress_bar(err, enabled=progress) as bars:
            h = get_hydro(dev, cache_dir=cache_dir, force=force, progress=bars)
    except (ConfigError, GeometryError, HydroFileError) as e:
        err.print(f"[red]error:[/] {escape(str(e))}")
        return 2
    if out is not None:
        out = Path(out)
        if out.suffix.lower() not in (".h5", ".hdf5"):
            err.print(f"[red]error:[/] --out {out}: expected a .h5 file name")
            return 2
        out.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(h.meta["path"], out)
        shutil.copyfile(h.meta["netcdf_path"], out.with_suffix(".nc"))
    table = Table(title=f"hydro database: {h.meta.get('device', dev.name)}", show_header=False)
    table.add_column(style="bold")
    table.add_column()
    for k, v in summary_rows(h):
        table.add_row(k, v)
    if out is not None:
        table.add_row("written", f"{out} and {out.with_suffix('.nc')}")
    Console().print(table)
    return 0


def command(
    device: Path = typer.Option(..., "--device", "-d", help="device YAML, e.g. config/devices/wecsim_oswec.yaml"),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="also write the database to FILE.h5 (+ FILE.nc)"),
    force: bool = typer.Option(False, "--force", help="recompute even if the cache has it"),
    cache_dir: Optional[Path] = typer.Option(None, "--cache-dir",
                                             help="cache folder (default $OSWEC_HYDRO_CACHE or ~/.cache/oswec_ros/hydro)"),
    stl: Optional[Path] = typer.Option(None, "--stl", help="write flap.stl and base.stl into this folder"),
    no_progress: bool = typer.Option(False, "--no-progress", help="no progress bar"),
) -> None:
    """Build the hydrodynamic database of a device (Capytaine BEM about the hinge, cached)."""
    code = run(device, out=out, force=force, cache_dir=cache_dir, progress=not no_progress, stl=stl)
    if code:
        raise typer.Exit(code)


def register(app: typer.Typer) -> None:
    """Add ``hydro`` to the main ``oswec`` app."""
    app.command("hydro", help=HELP)(command)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(typer.run(command))
