"""The study's figures (matplotlib, Agg backend, PNG).

Per twin run, the panels of the study's figures: radiation force (surge) and
torque (pitch), added-mass force and torque, PTO torque, total torque, flap
top surge displacement and rotation, and the capture factor over time. Then
the capture factor against flap width, and the capture factors of the ports
beside the study's.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import pandas as pd  # noqa: E402
import xarray as xr  # noqa: E402

# (variable of the run's dataset, panel title, scale, unit)
RUN_PANELS = (
    ("force_surge_radiation", "radiation damping force (surge)", 1e-3, "kN"),
    ("torque_radiation", "radiation damping torque (pitch)", 1e-3, "kN m"),
    ("force_surge_added_mass", "added-mass force (surge)", 1e-3, "kN"),
    ("torque_added_mass", "added-mass torque (pitch)", 1e-3, "kN m"),
    ("torque_pto", "PTO torque", 1e-3, "kN m"),
    ("torque_total", "total torque", 1e-3, "kN m"),
    ("surge_top", "flap top surge displacement", 1.0, "m"),
    ("pitch", "flap rotation", 1.0, "rad"),
    ("capture_factor_step", "capture factor P(t) / (J W)", 100.0, "%"),
)


def run_figure(ds: xr.Dataset, title: str, path: Path, window_start: float) -> Path:
    """The nine time-series panels of one run; the power window's start is marked."""
    fig, axes = plt.subplots(3, 3, figsize=(15, 9.5), sharex=True, constrained_layout=True)
    t = ds["time"].values
    for ax, (name, label, scale, unit) in zip(axes.flat, RUN_PANELS):
        ax.plot(t, ds[name].values * scale, lw=0.7)
        ax.axvline(window_start, color="0.6", ls="--", lw=0.8)
        ax.set_title(label, fontsize=10)
        ax.set_ylabel(unit)
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(title + "   (dashed: end of the ramp, start of the power window)", fontsize=11)
    return _save(fig, path)


def width_figure(sweep: pd.DataFrame, path: Path, study_widths: dict) -> Path:
    """Capture factor [%] against flap width, one panel per PTO case; the study's widths marked."""
    cases = list(dict.fromkeys(sweep["case"]))
    fig, axes = plt.subplots(1, len(cases), figsize=(6 * len(cases), 4.2), constrained_layout=True, squeeze=False)
    for ax, case in zip(axes[0], cases):
        for port, rows in sweep[sweep["case"] == case].groupby("port", sort=False):
            line, = ax.plot(rows["width"], 100 * rows["capture_factor"], "o-", label=port)
            if port in study_widths:
                ax.axvline(study_widths[port], color=line.get_color(), ls=":", lw=1)
        ax.set_title(f"PTO case '{case}'", fontsize=10)
        ax.set_xlabel("flap width [m]")
        ax.set_ylabel("capture factor [%]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("capture factor against flap width (headless runs; dotted: the study's width)", fontsize=11)
    return _save(fig, path)


def ports_figure(power: pd.DataFrame, path: Path) -> Path:
    """Capture factor [%] of each port per PTO case (log scale), beside the study's Table 4-4."""
    ports = list(dict.fromkeys(power["port"]))
    cases = list(dict.fromkeys(power["case"]))
    width = 0.8 / (len(cases) + 1)
    fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
    for i, case in enumerate(cases):
        rows = power[power["case"] == case].set_index("port").loc[ports]
        ax.bar([k + i * width for k in range(len(ports))], rows["capture factor [%]"], width, label=f"oswec_ros: {case}")
    study = power.drop_duplicates("port").set_index("port").loc[ports, "study capture factor [%]"]
    ax.bar([k + len(cases) * width for k in range(len(ports))], study, width, label="study, Table 4-4", color="0.5")
    ax.set_xticks([k + width * len(cases) / 2 for k in range(len(ports))], ports)
    ax.set_yscale("log")
    ax.set_ylabel("capture factor [%] (log scale)")
    ax.grid(alpha=0.3, axis="y", which="both")
    ax.legend(fontsize=8)
    return _save(fig, path)


def _save(fig, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
