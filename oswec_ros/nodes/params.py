"""Parameters that several nodes share (same name, default and meaning everywhere)."""

from pathlib import Path

from ..config import CONFIG_DIR, REPO_ROOT, ConfigError, DeviceConfig, load_device
from .base import Param, ParameterError, positive

DEVICE_PARAM = Param("device", str(CONFIG_DIR / "devices" / "wecsim_oswec.yaml"),
                     "device YAML (geometry, mass, hydro settings)")
DT_PARAM = Param("dt", 0.1, "simulation time step [s]", positive, "> 0 [s]")
HYDRO_CACHE_PARAM = Param("hydro_cache", "", "hydro database cache folder; empty = the default")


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


def load_hydro_param(device: DeviceConfig, cache: str):
    """The device's :class:`~oswec_ros.hydro.HingeHydro` from the ``hydro_cache`` parameter's folder
    (empty = the default cache), built there if missing: ``oswec twin`` builds it before any node
    starts, so for its nodes this is a cache hit."""
    from ..hydro import get_hydro
    return get_hydro(device, cache_dir=cache or None)
