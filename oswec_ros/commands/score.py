"""``oswec score``: a PTO controller's scorecard against the theoretical limits (headless).

    oswec score --controller SPEC [--controller-param k=v ...] [--seas config/score/seas.yaml]
                [--limits config/score/limits.yaml] [--device FILE] --out reports/score/NAME
    oswec score --compare DIR [DIR ...]

Runs the controller with :func:`oswec_ros.chain.simulate` (this round; the lockstep twin
later) in every sea of the seas file and writes score.json, score.md and PNG plots
(see docs/control.md). ``--compare`` ranks reports by their mean ratio to the unconstrained
limit. Exit status 2 on bad input, 1 when a run fails.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer
from rich.markup import escape

HELP = "Score a PTO controller in a fixed set of sea states against the theoretical limits."
ROOT = Path(__file__).resolve().parents[2]


def run(controller: Optional[str], params: list[str], seas: Path, limits_file: Path, device: Optional[Path],
        out: Optional[Path], compare: list[Path], cache_dir: Optional[Path] = None) -> int:
    """Do the work of the command; returns the exit code."""
    from rich.console import Console
    from rich.table import Table

    from .. import hydro as hydro_pkg
    from ..config import ConfigError, load_device
    from ..control import ControllerError, parse_params
    from ..control.score import markdown, rank, read_limits, score_controller, write_report
    from ..dynamics import DivergenceError

    err, con = Console(stderr=True), Console()
    try:
        if compare:
            table = Table(title="oswec score --compare")
            for col in ("rank", "controller", "/ unconstrained", "/ constrained", "report"):
                table.add_column(col)
            for i, (name, ru, rc, d) in enumerate(rank(compare), 1):
                table.add_row(str(i), name, f"{ru:.3f}", f"{rc:.3f}", d)
            con.print(table)
            return 0
        if controller is None or out is None:
            raise ValueError("oswec score needs --controller SPEC and --out DIR (or --compare DIR ...)")
        params = parse_params(params)
        limits, limits_device = read_limits(limits_file)
        dev_path = device or (ROOT / limits_device if limits_device else None)
        if dev_path is None:
            raise ValueError(f"{limits_file}: no 'device' and no --device")
        dev = load_device(dev_path)
        h = hydro_pkg.get_hydro(dev, cache_dir=cache_dir)
        runs = score_controller(h, controller, params, seas, limits)
    except (ConfigError, ControllerError, ValueError) as e:
        err.print(f"[red]error:[/] {escape(str(e))}")
        return 2
    except DivergenceError as e:
        err.print(f"[red]error:[/] the run diverged: {escape(str(e))}")
        return 1
    doc = write_report(Path(out), controller, params, limits, runs, dev.name)
    con.print(markdown(doc))
    return 0


def command(
    controller: Optional[str] = typer.Option(None, "--controller", help="built-in name, file.py:Class or module:Class"),
    controller_param: list[str] = typer.Option([], "--controller-param", help="KEY=VALUE (repeatable)"),
    seas: Path = typer.Option(ROOT / "config/score/seas.yaml", "--seas", help="the sea states (YAML)"),
    limits: Path = typer.Option(ROOT / "config/score/limits.yaml", "--limits", help="the PTO limits and device (YAML)"),
    device: Optional[Path] = typer.Option(None, "--device", help="device YAML (default: the limits file's)"),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="report folder, e.g. reports/score/NAME"),
    compare: list[Path] = typer.Option([], "--compare", help="report folders to rank (repeatable)"),
    cache_dir: Optional[Path] = typer.Option(None, "--cache-dir", help="hydro cache folder"),
) -> None:
    """Score a PTO controller in a fixed set of sea states against the theoretical limits."""
    code = run(controller, controller_param, seas, limits, device, out, compare, cache_dir)
    if code:
        raise typer.Exit(code)


def register(app: typer.Typer) -> None:
    """Add ``score`` to the main ``oswec`` app."""
    app.command("score", help=HELP)(command)
