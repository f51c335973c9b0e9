"""The three-port Caspian study end to end: site -> design -> BEM -> ROS 2 twin runs -> report.

``config`` (the study YAML), ``pipeline`` (:func:`run_study` -> :class:`StudyResult`),
``tables`` (DataFrames beside the study's published values), ``figures``
(matplotlib PNGs) and ``report`` (:func:`write_report`: report.md + results.json).
"""

from .config import DEFAULT_CONFIG, StudyConfig, load_study_config
from .pipeline import StudyError, StudyResult, TwinCase, run_study
from .report import Report, write_report

__all__ = ["DEFAULT_CONFIG", "StudyConfig", "load_study_config", "StudyError", "StudyResult", "TwinCase",
           "run_study", "Report", "write_report"]
