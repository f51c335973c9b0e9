"""The `oswec` command: every subcommand has --help."""

import subprocess
import sys

import pytest
from typer.testing import CliRunner

from oswec_ros.cli import COMMANDS, app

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
