"""What a rosbag2 MCAP file says about each topic: message definitions, type hashes, QoS (no ROS).

The twin's topics and their types are fixed (:data:`TWIN_TOPICS`). A message
definition is written the way rosbag2 writes it (schema encoding ``ros2msg``):
the ``.msg`` text of the type as installed (``share/<pkg>/msg/<Type>.msg``,
found through the ament index), then every type it depends on, each after a
line of 80 ``=`` and ``MSG: pkg/Type``. The type hash (RIHS01) and the
nested field types come from the type description rosidl generated
(``share/<pkg>/msg/<Type>.json``): neither rclpy nor rosidl is imported here.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cache
from pathlib import Path

SEPARATOR = "=" * 80

# topic -> message type; /wave_spectrum is published once, transient-local (late joiners get it).
TWIN_TOPICS = {
    "/clock": "rosgraph_msgs/msg/Clock",
    "/wave_spectrum": "oswec_interfaces/msg/WaveSpectrum",
    "/sea_state": "oswec_interfaces/msg/SeaState",
    "/flap_state": "oswec_interfaces/msg/FlapState",
    "/pto_command": "oswec_interfaces/msg/PtoCommand",
    "/power": "oswec_interfaces/msg/PowerReport",
    # standard types, published by the standard_topics node
    "/joint_states": "sensor_msgs/msg/JointState",
    "/markers": "visualization_msgs/msg/MarkerArray",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
}
STANDARD_TOPICS = ("/joint_states", "/markers", "/diagnostics")  # recorded when standard_topics runs
# An array run has these once per flap, each in the flap's namespace (/flap_2/flap_state): a
# controller or tool written for one flap serves any flap of an array by its namespace alone.
PER_FLAP_TOPICS = ("/flap_state", "/pto_command", "/power")
LATCHED_TOPICS = frozenset({"/wave_spectrum"})
STEP_DEPTH = 1000  # as the twin's nodes (nodes/base.py STEP_QOS)


class SchemaError(LookupError):
    """A message type whose definition is not installed."""


def flap_namespace(flap: int) -> str:
    """The ROS namespace of an array's flap ``flap`` (numbered from 1): ``/flap_2``."""
    return f"/flap_{flap}"


def flap_topic(topic: str, flap: int | None) -> str:
    """Flap ``flap``'s (from 1) own ``topic`` in an array (``/flap_2/flap_state``); None: the single flap's."""
    return topic if flap is None else flap_namespace(flap) + topic


def base_topic(topic: str) -> str:
    """The twin topic a flap's own topic is an instance of (``/flap_2/power`` -> ``/power``)."""
    parts = topic.split("/")
    if len(parts) == 3 and parts[1].startswith("flap_") and parts[1][5:].isdigit() and "/" + parts[2] in PER_FLAP_TOPICS:
        return "/" + parts[2]
    return topic


def is_twin_topic(topic: str) -> bool:
    return base_topic(topic) in TWIN_TOPICS


def topic_type(topic: str) -> str:
    """The message type of a twin topic (a flap's own one included)."""
    try:
        return TWIN_TOPICS[base_topic(topic)]
    except KeyError:
        raise SchemaError(f"{topic!r} is not a twin topic; twin topics: {', '.join(TWIN_TOPICS)} "
                          f"(and, in an array, {', '.join(PER_FLAP_TOPICS)} under /flap_N)") from None


def expand_topics(topics, n_flaps: int | None) -> list[str]:
    """The run's topics for ``topics`` (twin topic names): in an array of ``n_flaps``, each per-flap
    topic stands for every flap's (None: the single flap's topics, unchanged)."""
    out = []
    for t in topics:
        if n_flaps is not None and t in PER_FLAP_TOPICS:
            out += [flap_topic(t, i) for i in range(1, n_flaps + 1)]
        else:
            out.append(t)
    return out


def qos_profile(topic: str) -> dict:
    """The offered QoS of a twin topic, in rosbag2's metadata form (version 9)."""
    latched = topic in LATCHED_TOPICS
    zero = {"sec": 0, "nsec": 0}
    return {"history": "keep_last", "depth": 1 if latched else STEP_DEPTH, "reliability": "reliable",
            "durability": "transient_local" if latched else "volatile", "deadline": zero,
            "lifespan": zero, "liveliness": "automatic", "liveliness_lease_duration": zero,
            "avoid_ros_namespace_conventions": False}


def _share_dir(package: str) -> Path:
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    try:
        return Path(get_package_share_directory(package))
    except (PackageNotFoundError, LookupError, KeyError) as e:
        raise SchemaError(f"message package {package!r} is not installed (ament index): {e}") from None


def split_type(msgtype: str) -> tuple[str, str]:
    """'pkg/msg/Type' or 'pkg/Type' -> ('pkg', 'Type')."""
    parts = msgtype.split("/")
    if len(parts) not in (2, 3) or (len(parts) == 3 and parts[1] != "msg"):
        raise SchemaError(f"not a ROS 2 message type: {msgtype!r} (expected pkg/msg/Type)")
    return parts[0], parts[-1]


@cache
def msg_text(msgtype: str) -> str:
    """The installed ``.msg`` text of ``pkg/msg/Type``."""
    package, name = split_type(msgtype)
    path = _share_dir(package) / "msg" / f"{name}.msg"
    if not path.is_file():
        raise SchemaError(f"{msgtype}: no message definition at {path}")
    return path.read_text()


def _dependencies(msgtype: str) -> list[str]:
    """Non-primitive field types of ``msgtype``, in field order, as 'pkg/msg/Type' (from the type
    description rosidl generated, so no .msg parser is needed)."""
    fields = _type_description(msgtype)["type_description_msg"]["type_description"]["fields"]
    return [f["type"]["nested_type_name"] for f in fields if f["type"]["nested_type_name"]]


@cache
def message_definition(msgtype: str) -> str:
    """``ros2msg`` schema text: the type's .msg, then each dependency once (depth first)."""
    seen: list[str] = []

    def visit(t: str) -> None:
        for dep in _dependencies(t):
            if dep not in seen:
                seen.append(dep)
                visit(dep)

    visit(msgtype)
    parts = [msg_text(msgtype).rstrip("\n")]
    for dep in seen:
        package, name = split_type(dep)
        parts.append(f"{SEPARATOR}\nMSG: {package}/{name}\n{msg_text(dep).rstrip(chr(10))}")
    return "\n".join(parts) + "\n"


@cache
def _type_description(msgtype: str) -> dict:
    """The type description rosidl generated for ``msgtype`` (``share/<pkg>/msg/<Type>.json``)."""
    package, name = split_type(msgtype)
    path = _share_dir(package) / "msg" / f"{name}.json"
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise SchemaError(f"{msgtype}: no type description at {path}: {e}") from None


@cache
def type_hash(msgtype: str) -> str:
    """The RIHS01 type description hash rosidl generated for ``msgtype``."""
    package, name = split_type(msgtype)
    try:
        hashes = _type_description(msgtype)["type_hashes"]
        return next(h["hash_string"] for h in hashes if h["type_name"] == f"{package}/msg/{name}")
    except (KeyError, StopIteration) as e:
        raise SchemaError(f"{msgtype}: no type hash in its type description: {e!r}") from None


@dataclass(frozen=True)
class TopicInfo:
    """A recorded topic: name, type, definition, hash, offered QoS."""

    name: str
    msgtype: str
    definition: str
    type_hash: str
    qos: dict

    @classmethod
    def for_twin_topic(cls, topic: str) -> "TopicInfo":
        msgtype = topic_type(topic)
        return cls(topic, msgtype, message_definition(msgtype), type_hash(msgtype), qos_profile(topic))
