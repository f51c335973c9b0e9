"""The `oswec` command: every subcommand has --help; units and node names in brackets are printed as text."""

import subprocess
import sys

import pytest
from typer.testing import CliRunner

from oswec_ros.cli import COMMANDS, app
from oswec_ros.config import CONFIG_DIR

runner = CliRunner()


@pytest.mark.parametrize("name", list(COMMANDS))
def test_every_subcommand_has_help(name):
    result = runner.invoke(app, [name, "--help"])
    assert result.exit_code == 0, result.output
    assert "Usage" in result.output


def test_version_from_the_installed_script():
    out = subprocess.run([sys.executable, "-m", "oswec_ros.cli", "--version"], capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0 and out.stdout.startswith("oswec_ros ")


def test_help_keeps_bracketed_units():
    """Typer's help is plain text: the units in brackets survive (rich markup would eat "[s]")."""
    result = runner.invoke(app, ["simulate", "--help"], env={"COLUMNS": "200"})
    assert result.exit_code == 0, result.output
    assert "regular wave height H [m]" in result.output
    assert "simulated time [s]" in result.output
    assert "\\[" not in result.output  # no escape left visible


def test_error_message_keeps_its_unit():
    device = str(CONFIG_DIR / "devices" / "wecsim_oswec.yaml")
    result = runner.invoke(app, ["simulate", "--device", device, "--wave", "regular", "--height", "-1",
                                 "--period", "8", "--no-progress"], env={"COLUMNS": "200"})
    assert result.exit_code == 2
    assert "--height must be > 0 [m] (got -1.0)" in result.output


def test_twin_log_tail_keeps_node_prefixes():
    """A failed twin run prints each node's log tail; its "[flap_dynamics]"-style prefixes are text."""
    from rich.console import Console

    from oswec_ros.commands.twin_report import report as _report

    class FailedRun:
        summary, problem = None, ""
        exit_codes = {"flap_dynamics": 1}

        def log_tail(self, node):
            return f"[INFO] [1700000000.1] [{node}]: step 12 late [s]\n[{node}] Traceback: boom"

    console = Console(record=True, width=200)
    _report(console, FailedRun(), None)
    text = console.export_text()
    assert "[INFO] [1700000000.1] [flap_dynamics]: step 12 late [s]" in text
    assert "[flap_dynamics] Traceback: boom" in text
