"""What a twin run needs before its nodes start: their environment and the device's hydro database.

The environment holds the run's ROS domain, locked so that no other twin run on this machine
takes it (:mod:`oswec_ros.domain`); the hydro database is built (or found in the cache) here,
with progress, so that no node has to.
"""

from __future__ import annotations

import os
import tempfile

from ..config import ConfigError, load_device
from ..domain import HOLDER_ENV, DomainError, hold_domain_id, holder_pid, reserve_domain_id
from ..progress import Progress
from ..rosenv import apply_defaults
from .base import ParameterError
from .params import load_array_param, resolve_path
from .twin_config import TwinError


def ros_environment(domain_id: int | None = None, log_dir: str | None = None) -> dict:
    """The nodes' environment: discovery on this machine unless the user widened it."""
    env = apply_defaults(dict(os.environ))
    domain = _domain(env, domain_id)
    env["ROS_DOMAIN_ID"] = str(domain)
    if holder_pid(domain) == os.getpid():
        env[HOLDER_ENV] = str(os.getpid())  # the launchers we start may use it (oswec_ros.domain)
    env["ROS_LOG_DIR"] = log_dir or env.get("ROS_LOG_DIR") or tempfile.mkdtemp(prefix="oswec-roslog-")
    env["PYTHONUNBUFFERED"] = "1"
    return env


def _domain(env: dict, domain_id: int | None) -> int:
    """The domain of this run, locked (or handed down to us): a domain another twin run holds is
    refused, whether from ``--domain-id`` or the environment."""
    try:
        if domain_id is not None:
            return hold_domain_id(domain_id, "--domain-id", env)
        if "ROS_DOMAIN_ID" not in env:
            return reserve_domain_id()
        try:
            domain = int(env["ROS_DOMAIN_ID"])
        except ValueError:
            raise TwinError(f"ROS_DOMAIN_ID {env['ROS_DOMAIN_ID']!r} in the environment: not an integer") from None
        return hold_domain_id(domain, "from the environment", env)
    except DomainError as e:
        raise TwinError(str(e)) from None


def prepare_hydro(params: dict, progress: Progress | None = None):
    """Build (or find in the cache) the device's hydro database before any node starts
    (``progress``: the BEM's, :mod:`oswec_ros.progress`)."""
    from ..hydro import get_array_hydro, get_hydro

    device_path = params.get("device")
    if not device_path:
        raise TwinError("the twin config sets no 'device' parameter")
    path = resolve_path(device_path)
    try:
        cache = params.get("hydro_cache") or None
        if params.get("array"):
            return get_array_hydro(load_array_param(params["array"]), cache_dir=cache, progress=progress)
        return get_hydro(load_device(path), cache_dir=cache, progress=progress)
    except ParameterError as e:
        raise TwinError(str(e)) from None
    except ConfigError as e:
        raise TwinError(f"parameter 'device': {e}") from None
    except OSError as e:  # e.g. the device's mesh file is missing
        raise TwinError(f"parameter 'device' ({path}): {e.strerror or e}: {e.filename or ''}") from None
