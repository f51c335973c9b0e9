"""The ``oswec`` command line.

Each subcommand lives in ``oswec_ros/commands/<module>.py`` and registers itself with
``register(app)``. A module is imported only when its command runs or shows its help: the
command modules pull in numpy, pandas, the physics; ``oswec --help`` lists the commands from
:data:`COMMANDS` and imports none of them (``tests/test_structure.py`` checks both).
"""

from __future__ import annotations

import functools
import importlib
from collections.abc import Mapping

import typer
from typer.core import TyperCommand, TyperGroup

from . import __version__

# command name -> (its module under oswec_ros.commands, the one-line help `oswec --help` lists)
COMMANDS: dict[str, tuple[str, str]] = {
    "site": ("site", "Site assessment: read hindcasts, port statistics, wave energy flux."),
    "design": ("design", "Size the flap for a port: height from the depth, width from a BEM sweep (natural period)."),
    "hydro": ("hydro", "Build the hydrodynamic database of a device (Capytaine BEM about the hinge, cached)."),
    "simulate": ("simulate", "Headless Cummins time-domain run of a device in regular or irregular waves."),
    "twin": ("twin", "Run the digital twin: sea_state, pto_controller and flap_dynamics nodes over ROS 2, recorded."),
    "replay": ("replay", "Replay a recorded run over ROS 2 with /clock, recompute its summary, or recover it."),
    "study": ("study", "The three-port Caspian study end to end: sites, designs, BEM, ROS 2 twin runs, report."),
    "aep": ("aep", "Power matrices and annual energy per port (IEC TS 62600-100) on Dask."),
    "score": ("score", "Score a PTO controller in a fixed set of sea states against the theoretical limits."),
    "array": ("array", "Arrays of flaps: multi-body BEM, coupled time domain, interaction factor."),
}


@functools.cache
def loaded_command(name: str):
    """The click command ``name``, its module imported and registered on an app of its own."""
    module, _ = COMMANDS[name]
    own = typer.Typer(rich_markup_mode=None)  # as the main app: "[m]", "[s]" are units, not markup
    importlib.import_module(f"oswec_ros.commands.{module}").register(own)
    return typer.main.get_group(own).commands[name]


class _LoadedOnUse(Mapping):
    """The commands by name, each loaded when it is looked up (:func:`loaded_command`)."""

    def __getitem__(self, name: str):
        if name not in COMMANDS:
            raise KeyError(name)
        return loaded_command(name)

    def __iter__(self):
        return iter(COMMANDS)

    def __len__(self) -> int:
        return len(COMMANDS)


class LazyCommands(TyperGroup):
    """The ``oswec`` group: subcommands loaded on use, listed from :data:`COMMANDS`."""

    def __init__(self, **attrs):
        super().__init__(**attrs)
        self.commands = _LoadedOnUse()

    def format_commands(self, ctx, formatter) -> None:
        """As click lists commands (one line each, cut to the width), from the helps in :data:`COMMANDS`."""
        limit = formatter.width - 6 - max(map(len, COMMANDS))
        with formatter.section("Commands"):
            formatter.write_dl([(name, TyperCommand(name, help=short_help).get_short_help_str(limit))
                                for name, (_, short_help) in COMMANDS.items()])


app = typer.Typer(
    name="oswec",
    cls=LazyCommands,
    help="Digital twin of an oscillating surge wave energy converter (bottom-hinged flap).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # help texts are plain: "[m]", "[s]" are units, not markup
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"oswec_ros {__version__}")
        raise typer.Exit()


@app.callback()
def _main(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                       help="Print the version and exit.")) -> None:
    """Digital twin of an oscillating surge wave energy converter (bottom-hinged flap)."""


def main() -> None:
    app()


if __name__ == "__main__":
    main()
