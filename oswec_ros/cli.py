"""The ``oswec`` command line.

Each subcommand lives in ``oswec_ros/commands/<module>.py`` and registers
itself with ``register(app)``. A subcommand whose module is not built yet is
still listed; it says so and exits with status 2.
"""

from __future__ import annotations

import importlib

import typer

from . import __version__

app = typer.Typer(
    name="oswec",
    help="Digital twin of an oscillating surge wave energy converter (bottom-hinged flap).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

# command name -> (module under oswec_ros.commands, one-line help used while it is not built)
COMMANDS: dict[str, tuple[str, str]] = {
    "site": ("site", "Site assessment: read hindcasts, port statistics, wave energy flux."),
    "design": ("site", "Size the flap for a port (width from the natural pitch period)."),
    "hydro": ("hydro", "Capytaine BEM of a device into a BEMIO HDF5 hydro database."),
    "simulate": ("simulate", "Headless Cummins time-domain run of a device in waves."),
    "twin": ("twin", "Run the ROS 2 digital twin (sea state, flap dynamics, PTO controller)."),
    "replay": ("replay", "Replay a recorded MCAP run, or recompute its summary."),
    "study": ("study", "The three-port Caspian study end to end, with a report."),
    "aep": ("aep", "Power matrices and annual energy per port (IEC TS 62600-100) on Dask."),
}


def _not_built(name: str, summary: str) -> None:
    def command(ctx: typer.Context) -> None:
        typer.echo(f"oswec {name}: not built yet (see the project's open issues).", err=True)
        raise typer.Exit(code=2)

    command.__doc__ = f"{summary} [not built yet]"
    app.command(name, context_settings={"allow_extra_args": True, "ignore_unknown_options": True})(command)


def _register_all() -> None:
    registered: set[str] = set()
    for name, (module, summary) in COMMANDS.items():
        if module in registered:
            continue
        try:
            mod = importlib.import_module(f"oswec_ros.commands.{module}")
        except ModuleNotFoundError as e:
            if e.name != f"oswec_ros.commands.{module}":
                raise
            _not_built(name, summary)
            continue
        mod.register(app)
        registered.add(module)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"oswec_ros {__version__}")
        raise typer.Exit()


@app.callback()
def _main(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                       help="Print the version and exit.")) -> None:
    """Digital twin of an oscillating surge wave energy converter (bottom-hinged flap)."""


_register_all()


def main() -> None:
    app()


if __name__ == "__main__":
    main()
