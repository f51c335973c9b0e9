"""The ``oswec`` command line.

Each subcommand lives in ``oswec_ros/commands/<module>.py`` and registers
itself with ``register(app)``.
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
    rich_markup_mode=None,  # help texts are plain: "[m]", "[s]" are units, not markup
)

# command name -> its module under oswec_ros.commands (one module may register several)
COMMANDS: dict[str, str] = {
    "site": "site", "design": "site", "hydro": "hydro", "simulate": "simulate", "twin": "twin",
    "replay": "replay", "study": "study", "aep": "aep", "score": "score",
    "array": "array",
}


def _register_all() -> None:
    for module in dict.fromkeys(COMMANDS.values()):
        importlib.import_module(f"oswec_ros.commands.{module}").register(app)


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
