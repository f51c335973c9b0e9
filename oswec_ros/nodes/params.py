"""Parameters that several nodes share (same name, default and meaning everywhere)."""

from ..config import CONFIG_DIR
from .base import Param, positive

DEVICE_PARAM = Param("device", str(CONFIG_DIR / "devices" / "wecsim_oswec.yaml"),
                     "device YAML (geometry, mass, hydro settings)")
DT_PARAM = Param("dt", 0.1, "simulation time step [s]", positive, "> 0 [s]")
