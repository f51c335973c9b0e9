"""``oswec study``: the three-port Caspian study end to end, with a report.

    oswec study [--config config/study/caspian.yaml] [--hindcast PATH] [--out reports/caspian]
                [--hydro-cache DIR] [--bags DIR] [--domain-id N] [--no-progress]

Site assessment -> chosen points -> flap design per port -> BEM per design
(cached) -> twin runs through the ROS 2 nodes, recorded to bags/ -> headless
width sweep -> ``<out>/report.md`` (+ figures/, results.json). Exit status 1
when a step fails, 2 on a configuration error.
"""

from __future__ import annotations

from pathlib import Path

import typer
from rich.markup import escape

from ..config import REPO_ROOT, ConfigError

DEFAULT_OUT = REPO_ROOT / "reports" / "caspian"


def study(
    config: Path = typer.Option(None, "--config", "-c", help="Study YAML (default config/study/caspian.yaml)."),
    hindcast: Path = typer.Option(None, "--hindcast", help="Hindcast file (default: the config's; the SYNTHETIC demo)."),
    out: Path = typer.Option(DEFAULT_OUT, "--out", help="Report folder (report.md, figures/, results.json, runs/)."),
    hydro_cache: Path = typer.Option(None, "--hydro-cache", help="Hydro database cache (default $OSWEC_HYDRO_CACHE "
                                     "or ~/.cache/oswec_ros/hydro)."),
    bags: Path = typer.Option(None, "--bags", help="Folder for the twin runs' bags (default: the config's, bags/)."),
    domain_id: int = typer.Option(None, help="ROS_DOMAIN_ID of the nodes (default: env or per process)."),
    progress: bool = typer.Option(True, help="Show progress bars."),
) -> None:
    """The three-port Caspian study end to end: sites, designs, BEM, ROS 2 twin runs, report."""
    from rich.console import Console

    from ..study import DEFAULT_CONFIG, StudyError, load_study_config, run_study, write_report
    from ..study.tables import to_markdown
    from .progress import progress_bar

    console = Console(stderr=True)
    try:
        cfg = load_study_config(config or DEFAULT_CONFIG)
    except ConfigError as e:
        console.print(f"[red]error:[/] {escape(str(e))}", soft_wrap=True)
        raise typer.Exit(2)
    if bags is not None:
        cfg = cfg.model_copy(update={"bags_dir": bags.resolve()})
    if hindcast is not None and not hindcast.is_file():
        console.print(f"[red]error:[/] --hindcast {hindcast}: no such file", soft_wrap=True)
        raise typer.Exit(2)
    try:
        with progress_bar(console, enabled=progress) as bars:
            result = run_study(cfg, out, hydro_cache=hydro_cache, hindcast=hindcast, domain_id=domain_id,
                               progress=bars, notify=_printer(console))
        report = write_report(result)
    except StudyError as e:
        console.print(f"[red]error:[/] {escape(str(e))}", soft_wrap=True)
        raise typer.Exit(1)
    _summary(console, result, report, to_markdown)


def _printer(console):
    """The study's :data:`oswec_ros.study.pipeline.Notify` on ``console``: a rule per step."""
    labels = {"note": "[yellow]note:[/] ", "warning": "[yellow]warning:[/] "}

    def notify(kind: str, text: str) -> None:
        if kind == "step":
            console.rule(f"[bold]{escape(text)}")
        else:
            console.print(labels.get(kind, "") + escape(text), soft_wrap=True)
    return notify


def _summary(console, result, report, to_markdown) -> None:
    cols = ["port", "case", "capture factor [%]", "absorbed power [kW]", "incident power [kW]",
            "study capture factor [%]"]
    console.rule("[bold]study summary")
    if result.synthetic:
        console.print("[bold yellow]sea states from the SYNTHETIC demonstration hindcast[/]")
    console.print(to_markdown(report.power[cols], ".4g"), soft_wrap=True, markup=False)
    for case, ports in report.ranking.items():
        console.print(f"ranking by capture factor, case {case}: {' > '.join(ports)}")
    bags = [str(r.bag) for r in result.runs if r.bag is not None]
    console.print(f"bags: {', '.join(bags) if bags else 'none (no recorder installed)'}", soft_wrap=True)
    console.print("wall time: " + ", ".join(f"{k.split(' ', 1)[1]} {v:.0f} s" for k, v in result.timings.items()),
                  soft_wrap=True)
    console.print(f"report: {report.markdown}", soft_wrap=True)


def register(app: typer.Typer) -> None:
    app.command("study")(study)
