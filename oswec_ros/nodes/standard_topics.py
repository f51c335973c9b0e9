"""standard_topics node: the twin in standard ROS 2 types, for the tools people already run.

Follows the run like the recorder (:class:`~oswec_ros.nodes.follow.FollowsRun`: batches taken
every 20 ms, so the lockstep loop never waits for it) and publishes:

| topic | type | what |
|---|---|---|
| ``/joint_states`` | sensor_msgs/JointState | joint ``hinge``, one per step: position = pitch [rad], velocity = pitch rate [rad/s], effort = PTO torque on the flap [N m] |
| ``/markers`` | visualization_msgs/MarkerArray | frame ``world`` (z up, 0 at still water): the flap turned about its hinge by the pitch, the base, the seabed and the water line at the elevation, every ``marker_period`` of simulation time |
| ``/diagnostics`` | diagnostic_msgs/DiagnosticArray | every ``diagnostics_period`` of wall time: run id, steps, simulation time, step rate, and the faults seen on the topics (steps without a PTO command, invalid flap states, lost messages) |

Every message is stamped with the simulation time of its step. ``foxglove_port`` > 0 also
serves these topics and ``/power`` over the Foxglove WebSocket protocol on 127.0.0.1 (the
``foxglove-sdk`` server; messages as ROS 2 CDR with their ``ros2msg`` definitions, the same
bytes a bag holds): open ``ws://127.0.0.1:PORT`` in Foxglove with ``config/foxglove/oswec.json``.
"""

from __future__ import annotations

import math
import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, Pose, Quaternion, Vector3
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from oswec_interfaces.msg import FlapState, PowerReport, PtoCommand, SeaState

from ..messages import RunGate, from_time, invalid_flap_state
from ..record.schema import STANDARD_TOPICS, TWIN_TOPICS
from ..viz import FlapScene
from .base import STEP_QOS, Param, TwinNode, positive, run
from .follow import FOLLOW_PARAMS, FOLLOW_QOS, FollowsRun
from .params import DEVICE_PARAM, RUN_ID_PARAM, load_device_param

NAME = "standard_topics"
FRAME = "world"
JOINT = "hinge"
LOOPBACK = "127.0.0.1"
COMMAND_HORIZON = 50  # [steps] after which a flap state without its PTO command counts as a fault
# what a Foxglove client gets: this node's topics and the power
FOXGLOVE_TOPICS = {t: TWIN_TOPICS[t] for t in (*STANDARD_TOPICS, "/power")}


def _rgba(r: float, g: float, b: float, a: float = 1.0) -> ColorRGBA:
    return ColorRGBA(r=r, g=g, b=b, a=a)


def _box(mid: int, name: str, centre: tuple, size: tuple, colour: ColorRGBA, pitch: float = 0.0) -> Marker:
    """A CUBE marker of ``size`` [m] at ``centre`` [m], turned by ``pitch`` [rad] about +y."""
    pose = Pose(position=Point(x=centre[0], y=centre[1], z=centre[2]),
                orientation=Quaternion(y=math.sin(pitch / 2), w=math.cos(pitch / 2)))
    return Marker(ns=name, id=mid, type=Marker.CUBE, action=Marker.ADD, pose=pose,
                  scale=Vector3(x=size[0], y=size[1], z=size[2]), color=colour)


def scene_markers(scene: FlapScene, pitch: float, elevation: float, stamp: Time) -> MarkerArray:
    """The flap (top down-wave, +x, for a positive ``pitch`` [rad]), base, seabed and the water
    line at ``elevation`` [m], in frame ``world``."""
    lx, ly = scene.half_span
    h = scene.height
    markers = [
        _box(0, "flap", (0.5 * h * math.sin(pitch), 0.0, scene.hinge_z + 0.5 * h * math.cos(pitch)),
             (scene.thickness, scene.width, h), _rgba(0.9, 0.55, 0.12), pitch),
        _box(1, "seabed", (0.0, 0.0, -scene.water_depth - 0.2), (2 * lx, 2 * ly, 0.4), _rgba(0.76, 0.7, 0.5)),
    ]
    if scene.base is not None:
        bx, by, bz = scene.base
        markers.append(_box(2, "base", (0.0, 0.0, -scene.water_depth + bz / 2), (bx, by, bz),
                            _rgba(0.43, 0.43, 0.43)))
    water = Marker(ns="water_line", id=3, type=Marker.LINE_LIST, action=Marker.ADD,
                   pose=Pose(orientation=Quaternion(w=1.0)), scale=Vector3(x=0.1),
                   color=_rgba(0.08, 0.24, 0.8),
                   points=[Point(x=x, y=y, z=elevation) for y in (-ly, ly) for x in (-lx, lx)])
    markers.append(water)
    for m in markers:
        m.header = Header(stamp=stamp, frame_id=FRAME)
    return MarkerArray(markers=markers)


class StandardTopicsNode(FollowsRun, TwinNode):
    """Publishes the run as /joint_states, /markers and /diagnostics (standard ROS 2 types)."""

    PARAMS = (
        DEVICE_PARAM,
        RUN_ID_PARAM,
        Param("marker_period", 0.5, "simulation time between /markers [s]", positive, "> 0 [s]"),
        Param("diagnostics_period", 1.0, "wall time between /diagnostics [s]", positive, "> 0 [s]"),
        Param("foxglove_port", 0, "Foxglove WebSocket server port on 127.0.0.1 (0 = off)",
              lambda v: 0 <= v <= 65535, "0-65535"),
        *FOLLOW_PARAMS,
    )

    def __init__(self):
        super().__init__(NAME)
        self.scene = FlapScene.from_device(load_device_param(self.p["device"]))
        self.joint_pub = self.create_publisher(JointState, "/joint_states", STEP_QOS)
        self.marker_pub = self.create_publisher(MarkerArray, "/markers", STEP_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", STEP_QOS)
        self.steps = self.invalid = self.uncommanded = 0
        # steps seen on one of /flap_state, /pto_command and not yet on the other (they come in batches)
        self.waiting: set[int] = set()
        self.commands: set[int] = set()
        self.elevation, self.next_marker, self.last = 0.0, 0.0, None
        self.rate = _StepRate()
        self.gate = RunGate(self.p["run_id"])
        self.foxglove = FoxgloveBridge(self.p["foxglove_port"]) if self.p["foxglove_port"] else None
        topics = {"/sea_state": (SeaState, self.on_sea_state, FOLLOW_QOS, False),
                  "/pto_command": (PtoCommand, self.on_command, FOLLOW_QOS, False),
                  "/flap_state": (FlapState, self.on_flap_state, FOLLOW_QOS, False)}
        if self.foxglove is not None:
            topics["/power"] = (PowerReport, self.on_power, FOLLOW_QOS, True)
        self.follow(topics)
        self.create_timer(self.p["diagnostics_period"], self.publish_diagnostics)

    def _publish(self, pub, topic: str, msg, stamp_ns: int) -> None:
        pub.publish(msg)
        if self.foxglove is not None:
            self.foxglove.log(topic, serialize_message(msg), stamp_ns)

    def on_sea_state(self, msg: SeaState, info) -> bool:
        if not self.gate.admit("/sea_state", msg.run_id):
            return False
        self.elevation = msg.elevation
        return True

    def on_command(self, msg: PtoCommand, info) -> bool:
        if not self.gate.admit("/pto_command", msg.run_id):
            return False
        _match(msg.step, self.waiting, self.commands)
        return True

    def on_power(self, data: bytes, info) -> bool:
        self.foxglove.log("/power", data, info["source_timestamp"])
        return True

    def on_flap_state(self, msg: FlapState, info) -> bool:
        if not self.gate.admit("/flap_state", msg.run_id):
            return False
        if invalid_flap_state(msg):
            self.invalid += 1
            self.gate.reject("/flap_state")
            return False
        _match(msg.step, self.commands, self.waiting)
        self.steps += 1
        self.rate.add(1)
        stamp = msg.header.stamp
        stamp_ns = stamp.sec * 1_000_000_000 + stamp.nanosec
        self._publish(self.joint_pub, "/joint_states", JointState(
            header=Header(stamp=stamp), name=[JOINT], position=[msg.pitch],
            velocity=[msg.pitch_rate], effort=[msg.torque_pto]), stamp_ns)
        t = from_time(stamp)
        if t >= self.next_marker:
            self.next_marker = t + self.p["marker_period"]
            self._publish(self.marker_pub, "/markers",
                          scene_markers(self.scene, msg.pitch, self.elevation, stamp), stamp_ns)
        self.last = msg
        return True

    def _count_uncommanded(self) -> None:
        """A step whose command has not come ``COMMAND_HORIZON`` steps later got none (fallback, late)."""
        if self.last is None:
            return
        old = {k for k in self.waiting if k < self.last.step - COMMAND_HORIZON}
        self.uncommanded += len(old)
        self.waiting -= old
        self.commands = {k for k in self.commands if k >= self.last.step - COMMAND_HORIZON}

    def publish_diagnostics(self) -> None:
        self._count_uncommanded()
        stamp = self.last.header.stamp if self.last is not None else Time()
        faults = {"steps without a PTO command": self.uncommanded, "invalid flap states": self.invalid,
                  "lost messages": sum(self.lost.values())}
        values = {"run id": self.gate.run_id, "steps": self.steps,
                  "simulation time [s]": f"{from_time(stamp):.3f}",
                  "step rate [steps/s]": f"{self.rate.per_second():.1f}", **faults}
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if any(faults.values()) else DiagnosticStatus.OK,
            name="oswec_ros: twin run", hardware_id=self.gate.run_id or "oswec_twin",
            message="faults seen" if any(faults.values()) else "running",
            values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])
        self._publish(self.diag_pub, "/diagnostics", DiagnosticArray(header=Header(stamp=stamp), status=[status]),
                      stamp.sec * 1_000_000_000 + stamp.nanosec)

    def finish(self) -> None:
        self.stop_following()
        self.publish_diagnostics()
        if self.foxglove is not None:
            self.foxglove.stop()
        self.get_logger().info(f"published {self.steps} joint states")


def _match(step: int, other: set[int], mine: set[int]) -> None:
    """``step`` came on one topic: done if the other topic had it, else it waits in ``mine``."""
    if step in other:
        other.remove(step)
    else:
        mine.add(step)


class _StepRate:
    """Steps per second of wall time over the last diagnostics period."""

    def __init__(self):
        self.count, self.since = 0, time.monotonic()

    def add(self, n: int) -> None:
        self.count += n

    def per_second(self) -> float:
        now = time.monotonic()
        rate = self.count / max(now - self.since, 1e-9)
        self.count, self.since = 0, now
        return rate


class FoxgloveBridge:
    """A Foxglove WebSocket server on 127.0.0.1:``port`` with one channel per topic of
    :data:`FOXGLOVE_TOPICS` (CDR messages, ``ros2msg`` definitions as in a bag)."""

    def __init__(self, port: int):
        import foxglove

        from ..record.schema import message_definition

        self.server = foxglove.start_server(name="oswec_ros", host=LOOPBACK, port=port)
        self.channels = {
            topic: foxglove.Channel(topic, message_encoding="cdr", schema=foxglove.Schema(
                name=msgtype, encoding="ros2msg", data=message_definition(msgtype).encode()))
            for topic, msgtype in FOXGLOVE_TOPICS.items()}

    def log(self, topic: str, data: bytes, stamp_ns: int) -> None:
        self.channels[topic].log(data, log_time=stamp_ns)

    def stop(self) -> None:
        self.server.stop()


NODE_CLASS = StandardTopicsNode


def main(args=None) -> int:
    return run(NAME, StandardTopicsNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
