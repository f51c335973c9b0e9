"""``oswec twin``: run the ROS 2 digital twin and print its summary."""

from __future__ import annotations

import json
import shutil
import tempfile
from enum import Enum
from pathlib import Path

import typer

from ..config import CONFIG_DIR

DEFAULT_CONFIG = CONFIG_DIR / "twin" / "default.yaml"


class Mode(str, Enum):
    lockstep = "lockstep"
    realtime = "realtime"


def twin(
    config: Path = typer.Option(DEFAULT_CONFIG, "--config", "-c", help="ROS params file of the twin's nodes."),
    mode: Mode = typer.Option(None, help="Stepping mode (default: the config's, lockstep)."),
    duration: float = typer.Option(None, help="Simulated time [s] (default: the config's)."),
    json_out: Path = typer.Option(None, "--json", help="Write the run summary here (JSON)."),
    output: Path = typer.Option(None, "--out", help="Write the flap time series here (NetCDF)."),
    set_: list[str] = typer.Option([], "--set", help="Override a parameter: NODE.PARAM=VALUE (repeatable)."),
    in_process: bool = typer.Option(False, "--in-process", help="All nodes in this process (one executor)."),
    domain_id: int = typer.Option(None, help="ROS_DOMAIN_ID for the nodes (default: env or per process)."),
    keep: bool = typer.Option(False, help="Keep the work folder (params file, node logs)."),
) -> None:
    """Run the digital twin: sea_state, pto_controller and flap_dynamics nodes over ROS 2."""
    from rich.console import Console

    from ..nodes import launch

    console = Console(stderr=True)
    overrides = list(set_)
    if mode is not None:
        overrides.append(f"flap_dynamics.mode={mode.value}")
    if duration is not None:
        overrides.append(f"flap_dynamics.duration={duration}")
    if output is not None:
        overrides.append(f"flap_dynamics.output_path={output.resolve()}")
    cfg = launch.TwinConfig(config, overrides)
    work_dir = Path(tempfile.mkdtemp(prefix="oswec-twin-"))
    try:
        params = cfg.node_params(cfg.parameters(), "flap_dynamics")
        console.print(f"[bold]hydro database[/] for {params.get('device')}")
        launch.prepare_hydro(params)
        env = launch.ros_environment(domain_id)
        console.print(f"starting the twin ({'one process' if in_process else 'one process per node'}, "
                      f"ROS_DOMAIN_ID {env['ROS_DOMAIN_ID']}, discovery {env['ROS_AUTOMATIC_DISCOVERY_RANGE']})")
        result = (launch.run_in_process(cfg, work_dir=work_dir) if in_process
                  else launch.run_processes(cfg, work_dir=work_dir, env=env))
    except launch.TwinError as e:
        console.print(f"[red]error:[/] {e}")
        raise typer.Exit(2)
    _report(console, result, json_out)
    if keep:
        console.print(f"work folder kept: {work_dir}")
    else:
        shutil.rmtree(work_dir, ignore_errors=True)
    if result.summary is None or not result.summary["complete"]:
        raise typer.Exit(1)


def _report(console, result, json_out: Path | None) -> None:
    from ..run import summary_text

    if result.summary is None:
        console.print("[red]the run produced no summary[/]")
        for node, code in result.exit_codes.items():
            console.print(f"--- {node} (exit code {code}):\n{result.log_tail(node)}")
        return
    console.print(summary_text(result.summary))
    failed = {n: c for n, c in result.exit_codes.items() if c not in (0, None, -2)}
    for node, code in failed.items():
        console.print(f"[yellow]{node} exited with code {code}[/]; last lines:\n{result.log_tail(node)}")
    if json_out is not None:
        json_out.write_text(json.dumps(result.summary, indent=2))


def register(app: typer.Typer) -> None:
    app.command("twin")(twin)
