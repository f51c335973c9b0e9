"""Parameters that several nodes share (same name, default and meaning everywhere)."""

from pathlib import Path

from ..config import CONFIG_DIR, REPO_ROOT, ConfigError, DeviceConfig, load_device
from .base import Param, ParameterError, positive

DEVICE_PARAM = Param("device", str(CONFIG_DIR / "devices" / "wecsim_oswec.yaml"),
                     "device YAML (geometry, mass, hydro settings)")
DT_PARAM = Param("dt", 0.1, "simulation time step [s]", positive, "> 0 [s]")


def resolve_path(value: str) -> Path:
    """A path as given, else relative to the repository root (params files use repo paths)."""
    path = Path(value)
    if path.is_absolute() or path.exists():
        return path
    return REPO_ROOT / path


def load_device_param(value: str) -> DeviceConfig:
    try:
        return load_device(resolve_path(value))
    except ConfigError as e:
        raise ParameterError(f"parameter 'device': {e}") from None
