"""What a twin run produced: the summaries its nodes wrote, read back for this run only.

flap_dynamics writes the run's summary (``summary.json``) tagged with the ``run_id`` the launcher
gave it; each controller writes its own beside it (:func:`controller_summary_file`). A file of
another run, or one cut short, is no summary of this run: :func:`read_summary` says why.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from ..record.schema import flap_namespace
from .twin_config import CONTROLLER, node_namespace


@dataclass
class TwinRun:
    """What a twin run produced."""

    summary: dict | None
    exit_codes: dict
    work_dir: Path
    log_files: dict
    problem: str = ""  # why there is no summary (a foreign or damaged summary file)
    #: nodes whose rclpy teardown hung after they had finished: ended by their watchdog, their
    #: outputs written, their own exit status in exit_codes (nodes/base.py _exit_after_teardown)
    teardown_hung: tuple = ()

    def log_tail(self, node: str, lines: int = 60) -> str:
        path = self.log_files.get(node)
        if path is None or not Path(path).exists():
            return ""
        return "\n".join(Path(path).read_text(errors="replace").splitlines()[-lines:])


def controller_summary_file(node: str) -> str:
    """The file a controller writes its summary to (``controller.json``; an array's: ``flap_2.controller.json``)."""
    return "controller.json" if "/" not in node else f"{node_namespace(node)[1:]}.controller.json"


def read_summary(path: Path, run_id: str, work_dir: Path | None = None) -> tuple[dict | None, str]:
    """This run's summary (with pto_controller's from ``work_dir``, under "controller", or each
    flap's under its ``flaps`` entry, when they wrote one) and, when there is none, why."""
    summary, problem = _read_json(path, run_id)
    if summary is None or work_dir is None:
        return summary, problem
    flaps = summary.get("flaps") or []
    for entry, node in [(summary, CONTROLLER)] + [(f, f"{flap_namespace(i)[1:]}/{CONTROLLER}")
                                                  for i, f in enumerate(flaps, 1)]:
        controller, _ = _read_json(work_dir / controller_summary_file(node), run_id)
        if controller is not None:
            entry["controller"] = controller
    return summary, problem


def _read_json(path: Path, run_id: str) -> tuple[dict | None, str]:
    """A node's summary file of run ``run_id`` and, when there is none, why."""
    try:
        summary = json.loads(path.read_text())
    except FileNotFoundError:
        return None, ""
    except (OSError, ValueError) as e:  # a summary cut short, e.g. on a full disk
        return None, f"the summary {path} is unreadable ({e})"
    if summary.get("run_id") != run_id:
        return None, (f"the summary {path} is another run's (run id {summary.get('run_id')!r}, "
                      f"this run's {run_id!r}): ignored")
    return summary, ""
