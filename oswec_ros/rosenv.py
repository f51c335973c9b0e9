"""The environment every ROS 2 process of the twin runs in (no ROS imports).

Discovery stays on this machine unless the user widens it: ``ROS_AUTOMATIC_DISCOVERY_RANGE``
defaults to LOCALHOST. With LOCALHOST, rmw_fastrtps (Jazzy) still adds a UDP transport of
its own that binds sockets on every network interface; so, unless the user chose a Fast DDS
profile or another middleware, the processes get the project's loopback profile
(``oswec_ros/dds/loopback.xml``: shared memory and UDP on 127.0.0.1 only) and hand rmw the
SUBNET range, with which rmw keeps the profile's transports as they are. Discovery is then
exactly LOCALHOST's: peers on 127.0.0.1, multicast announcements only on the loopback
interface. ``OSWEC_DDS_LOOPBACK=1`` marks a process set up this way (the range the user asked
for is LOCALHOST).

Every entry point calls :func:`apply_defaults` before ``rclpy.init``: the launcher for its
node processes, each node's ``main()``, replay, and the test session.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path
from typing import MutableMapping

RANGE = "ROS_AUTOMATIC_DISCOVERY_RANGE"
LOOPBACK_MARK = "OSWEC_DDS_LOOPBACK"
PROFILE_VARS = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")


def loopback_profile() -> Path:
    """The packaged Fast DDS profile that keeps every transport on 127.0.0.1."""
    return Path(str(resources.files("oswec_ros") / "dds" / "loopback.xml"))


def discovery_range(env: MutableMapping[str, str] = os.environ) -> str:
    """The discovery range the user asked for (LOCALHOST also for a loopback-profile process)."""
    return "LOCALHOST" if env.get(LOOPBACK_MARK) == "1" else env.get(RANGE, "LOCALHOST")


def apply_defaults(env: MutableMapping[str, str] = os.environ) -> MutableMapping[str, str]:
    """Set the project's ROS 2 defaults in ``env`` (in place; returns it). Idempotent."""
    env.setdefault(RANGE, "LOCALHOST")
    own_profile = any(env.get(v) for v in PROFILE_VARS)
    fastrtps = env.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp") == "rmw_fastrtps_cpp"
    if env[RANGE] == "LOCALHOST" and fastrtps and not own_profile:
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(loopback_profile())
        env[RANGE] = "SUBNET"
        env[LOOPBACK_MARK] = "1"
    return env
