"""``oswec design``: size a port's flap (height from the depth, width from a BEM sweep) and print why."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import typer
from rich.console import Console, Group
from rich.markup import escape
from rich.table import Table

from ..config import CONFIG_DIR, ConfigError, load_sites
from ..design import CRITERIA, STUDY_DESIGNS
from .progress import progress_bar
from .site import DEFAULT_OUT, DEMO_HINDCAST

Criterion = Literal[CRITERIA]


def design_tables(design) -> Group:
    """Rich tables of a :class:`oswec_ros.design.Design`: the sweep (T_n vs width) and the design
    beside the study's."""
    s = design.sea
    sweep = Table(title=f"{s.port}: width sweep at depth {s.depth:.1f} m, sea state Hm0 {s.hm0:.2f} m, "
                        f"Tp {s.tp:.2f} s (point {s.point_id}); * = design")
    for col in ("width [m]", "T_n [s]", "PTO damping [MN m s/rad]", "P [kW]", "capture width [m]",
                "capture factor [-]"):
        sweep.add_column(col, justify="right")
    for r in sorted([*design.sweep, design.chosen], key=lambda r: (r.width, r is design.chosen)):
        mark = " *" if r is design.chosen else ""
        sweep.add_row(f"{r.width:.1f}{mark}", f"{r.natural_period:.2f}", f"{r.damping / 1e6:.3f}",
                      f"{r.power / 1e3:.1f}", f"{r.capture_width:.2f}", f"{r.capture_factor:.3f}")
    why = (f"T_n = {design.target_period:g} s" if design.criterion == "natural_period"
           else "highest capture factor")
    side = Table(title=f"Design ({why}) beside the study's")
    for col in ("", "width [m]", "height [m]", "depth [m]"):
        side.add_column(col, justify="right")
    side.add_row("oswec_ros", f"{design.device.flap.width:.1f}", f"{design.device.flap_height:.1f}",
                 f"{design.device.water_depth:.1f}")
    study = STUDY_DESIGNS.get(s.port)
    if study:
        side.add_row("study (Table 4-2)", f"{study[0]:.1f}", f"{study[1]:.1f}", f"{study[1] + 1:.1f}")
    return Group(sweep, side, *design.notes)


def design_command(
    site: str = typer.Option(..., "--site", help="Port name from the sites file."),
    sites: Path = typer.Option(CONFIG_DIR / "sites.yaml", "--sites"),
    assessment: Path = typer.Option(DEFAULT_OUT / "summary.json", "--assessment",
                                    help="summary.json of `oswec site assess` (depth, sea state)."),
    widths: str = typer.Option("10,14,18,22,26,30", help="Flap widths to sweep with the BEM [m]."),
    criterion: Criterion = typer.Option("natural_period", help="How the width is chosen."),
    target_period: float = typer.Option(15.0, help="Natural pitch period for --criterion natural_period [s]."),
    panel_size: float = typer.Option(1.0, help="BEM panel size for the sweep [m] (coarse)."),
    out: Path = typer.Option(None, help="Device file to write (default config/devices/<port>.yaml)."),
    progress: bool = typer.Option(True, help="Show a progress bar."),
) -> None:
    """Size the flap for a port: height from the depth, width from a BEM sweep (natural period)."""
    from ..design import DesignError, design_for_site, write_design
    from ..site import assess_file

    console = Console()
    try:
        site_cfg = load_sites(sites)
        name = site_cfg.site(site).name
        width_list = [float(w) for w in widths.split(",") if w.strip()]
        if not assessment.is_file():
            console.print(f"no assessment at {assessment}: assessing the default (SYNTHETIC demo) "
                          "hindcast first", soft_wrap=True)
            with progress_bar(enabled=progress) as bars:
                result = assess_file(DEMO_HINDCAST, sites=site_cfg, progress=bars)
            result.meta["synthetic"] = True
            assessment = result.write(assessment.parent)[-1]
        with progress_bar(enabled=progress) as bars:
            design = design_for_site(name, assessment, widths=width_list, criterion=criterion,
                                     target_period=target_period, panel_size=panel_size, progress=bars)
    except (DesignError, ConfigError, ValueError) as e:
        console.print(f"[bold red]error:[/] {escape(str(e))}", soft_wrap=True)
        raise typer.Exit(code=2)
    path = write_design(design, out)
    console.print(design_tables(design))
    console.print(f"wrote {path}", soft_wrap=True)


def register(app: typer.Typer) -> None:
    """Add ``design`` to the main ``oswec`` app."""
    app.command("design")(design_command)
