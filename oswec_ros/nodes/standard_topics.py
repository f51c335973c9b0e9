"""standard_topics node: the twin in standard ROS 2 types, for the tools people already run.

Follows the run like the recorder (:class:`~oswec_ros.nodes.follow.FollowsRun`: batches taken
every 20 ms, so the lockstep loop never waits for it) and publishes:

| topic | type | what |
|---|---|---|
| ``/joint_states`` | sensor_msgs/JointState | joint ``hinge``, one per step: position = pitch [rad], velocity = pitch rate [rad/s], effort = PTO torque on the flap [N m] |
| ``/markers`` | visualization_msgs/MarkerArray | frame ``world`` (z up, 0 at still water): the flap turned about its hinge by the pitch, the base, the seabed and the water line at the elevation, every ``marker_period`` of simulation time |
| ``/diagnostics`` | diagnostic_msgs/DiagnosticArray | every ``diagnostics_period`` of wall time: run id, steps, simulation time, step rate, and the faults seen on the topics (steps without a PTO command, invalid flap states, lost messages) |

With ``array`` set it follows every flap's ``/flap_N/flap_state`` and ``/flap_N/pto_command``:
one JointState per step once every flap's state of the step has come, joints ``flap_1_hinge``
... ``flap_N_hinge`` in flap order; the markers draw each flap (namespaces ``flap_N``,
``flap_N_base``) at its centre; the diagnostics hold the run's status (faults summed over the
flaps) and one status per flap (``oswec_ros: flap_N``, its faults).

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
from ..record.schema import PER_FLAP_TOPICS, STANDARD_TOPICS, expand_topics, flap_topic, topic_type
from ..viz_scene import FlapScene
from .base import STEP_QOS, Param, TwinNode, positive, run
from .convert import FLAP_STATE, PTO_COMMAND, SEA_STATE
from .follow import FOLLOW_PARAMS, FOLLOW_QOS, FollowsRun
from .params import ARRAY_PARAM, DEVICE_PARAM, RUN_ID_PARAM, load_array_param, load_device_param
from .wire import Frame, Layout, Reader, WireError

NAME = "standard_topics"
FRAME = "world"
JOINT = "hinge"
LOOPBACK = "127.0.0.1"
COMMAND_HORIZON = 50  # [steps] after which a flap state without its PTO command counts as a fault
# what a Foxglove client gets: this node's topics and the power (an array's: every flap's)
FOXGLOVE_TOPICS = (*STANDARD_TOPICS, "/power")
JOINT_STATE = Layout(JointState)


def joint_name(flap: int | None) -> str:
    """The hinge joint of the single flap (``hinge``) or of an array's flap ``flap`` (``flap_2_hinge``)."""
    return JOINT if flap is None else f"flap_{flap}_{JOINT}"


def marker_namespace(name: str, flap: int | None) -> str:
    """A flap's marker namespace: ``flap``/``base`` for the single flap, ``flap_2``/``flap_2_base`` in an array."""
    if flap is None:
        return name
    return f"flap_{flap}" if name == "flap" else f"flap_{flap}_{name}"


def _rgba(r: float, g: float, b: float, a: float = 1.0) -> ColorRGBA:
    return ColorRGBA(r=r, g=g, b=b, a=a)


def _box(mid: int, name: str, centre: tuple, size: tuple, colour: ColorRGBA, pitch: float = 0.0) -> Marker:
    """A CUBE marker of ``size`` [m] at ``centre`` [m], turned by ``pitch`` [rad] about +y."""
    pose = Pose(position=Point(x=centre[0], y=centre[1], z=centre[2]),
                orientation=Quaternion(y=math.sin(pitch / 2), w=math.cos(pitch / 2)))
    return Marker(ns=name, id=mid, type=Marker.CUBE, action=Marker.ADD, pose=pose,
                  scale=Vector3(x=size[0], y=size[1], z=size[2]), color=colour)


def scene_markers(scene: FlapScene, pitches, elevation: float, stamp: Time) -> MarkerArray:
    """Each flap of ``scene`` at its centre, turned about its hinge by its pitch of ``pitches`` [rad]
    (top down-wave, +x, for a positive pitch), the seabed, each flap's base and the water line at
    ``elevation`` [m], in frame ``world``."""
    lx, ly = scene.half_span
    flaps = list(zip(scene.flaps, pitches, strict=True))
    markers = [_flap_box(scene, flap, x, y, pitch) for (flap, x, y), pitch in flaps]
    markers.append(_box(1, "seabed", (0.0, 0.0, -scene.water_depth - 0.2), (2 * lx, 2 * ly, 0.4),
                        _rgba(0.76, 0.7, 0.5)))
    if scene.base is not None:
        bx, by, bz = scene.base
        markers += [_box(2, marker_namespace("base", flap), (x, y, -scene.water_depth + bz / 2), (bx, by, bz),
                         _rgba(0.43, 0.43, 0.43)) for flap, x, y in scene.flaps]
    water = Marker(ns="water_line", id=3, type=Marker.LINE_LIST, action=Marker.ADD,
                   pose=Pose(orientation=Quaternion(w=1.0)), scale=Vector3(x=0.1),
                   color=_rgba(0.08, 0.24, 0.8),
                   points=[Point(x=x, y=y, z=elevation) for y in (-ly, ly) for x in (-lx, lx)])
    markers.append(water)
    for m in markers:
        m.header = Header(stamp=stamp, frame_id=FRAME)
    return MarkerArray(markers=markers)


def _flap_box(scene: FlapScene, flap: int | None, x: float, y: float, pitch: float) -> Marker:
    """A flap, hinged at (``x``, ``y``, hinge_z) [m], turned about its hinge by ``pitch`` [rad]."""
    h = scene.height
    return _box(0, marker_namespace("flap", flap), (x + 0.5 * h * math.sin(pitch), y, scene.hinge_z + 0.5 * h * math.cos(pitch)),
                (scene.thickness, scene.width, h), _rgba(0.9, 0.55, 0.12), pitch)


class StandardTopicsNode(FollowsRun, TwinNode):
    """Publishes the run as /joint_states, /markers and /diagnostics (standard ROS 2 types)."""

    PARAMS = (
        DEVICE_PARAM,
        ARRAY_PARAM,
        RUN_ID_PARAM,
        Param("marker_period", 0.5, "simulation time between /markers [s]", positive, "> 0 [s]"),
        Param("diagnostics_period", 1.0, "wall time between /diagnostics [s]", positive, "> 0 [s]"),
        Param("foxglove_port", 0, "Foxglove WebSocket server port on 127.0.0.1 (0 = off)",
              lambda v: 0 <= v <= 65535, "0-65535"),
        *FOLLOW_PARAMS,
    )

    def __init__(self):
        super().__init__(NAME)
        array = load_array_param(self.p["array"])
        self.scene = FlapScene.from_array(array) if array else FlapScene.from_device(load_device_param(self.p["device"]))
        self.tracks = [_FlapTrack(flap) for flap in self.scene.flap_numbers]
        self.joint_names = [joint_name(flap) for flap in self.scene.flap_numbers]
        zeros = [0.0] * len(self.joint_names)  # a step's JointState: its numbers packed into these bytes
        self.joint_frame = Frame(JOINT_STATE, JOINT_STATE.values_of(
            JointState(name=self.joint_names, position=zeros, velocity=zeros, effort=zeros)))
        self.joint_pub = self.create_publisher(JointState, "/joint_states", STEP_QOS)
        self.marker_pub = self.create_publisher(MarkerArray, "/markers", STEP_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", STEP_QOS)
        self.steps = 0
        self.gathering: dict[int, dict] = {}  # step -> flap index -> state, until every flap's came
        self.elevation, self.next_marker, self.last_stamp = 0.0, 0.0, Time()
        self.rate = _StepRate()
        self.gate = RunGate(self.p["run_id"])
        foxglove_topics = expand_topics(FOXGLOVE_TOPICS, array.n_flaps if array else None)
        self.foxglove = FoxgloveBridge(self.p["foxglove_port"], foxglove_topics) if self.p["foxglove_port"] else None
        # every step's messages read as bytes (rclpy's deserialisation took ~60 us a step, on the
        # 2 cores the lockstep loop runs on: nodes/wire.py)
        self.sea_reader = Reader(SEA_STATE)
        topics = {"/sea_state": (SeaState, self.on_sea_state, FOLLOW_QOS, True)}
        for i, track in enumerate(self.tracks):
            topics[track.topic("/pto_command")] = (PtoCommand, self._on_command(i), FOLLOW_QOS, True)
            topics[track.topic("/flap_state")] = (FlapState, self._on_flap_state(i), FOLLOW_QOS, True)
            if self.foxglove is not None:
                topics[track.topic("/power")] = (PowerReport, self._on_power(track.topic("/power")), FOLLOW_QOS, True)
        self.follow(topics)
        self.create_timer(self.p["diagnostics_period"], self.publish_diagnostics)

    def _publish(self, pub, topic: str, msg, stamp_ns: int) -> None:
        """``msg``: a message object or its bytes."""
        pub.publish(msg)
        if self.foxglove is not None:
            self.foxglove.log(topic, msg if isinstance(msg, bytes) else serialize_message(msg), stamp_ns)

    def _read(self, reader: Reader, topic: str, data: bytes):
        """A message's bytes read (attributes as the message's), or None: unreadable, counted."""
        try:
            return reader.read(data)
        except WireError as e:
            self.gate.reject(topic)
            self.get_logger().error(f"rejected a {topic} message: {e}", throttle_duration_sec=5.0)
            return None

    def on_sea_state(self, data: bytes, info) -> bool:
        msg = self._read(self.sea_reader, "/sea_state", data)
        if msg is None or not self.gate.admit("/sea_state", msg.run_id):
            return False
        self.elevation = msg.elevation
        return True

    def _on_command(self, i: int):
        track = self.tracks[i]
        topic, reader = track.topic("/pto_command"), Reader(PTO_COMMAND)

        def on_command(data: bytes, info) -> bool:
            msg = self._read(reader, topic, data)
            if msg is None or not self.gate.admit(topic, msg.run_id):
                return False
            _match(msg.step, track.waiting, track.commands)
            return True
        return on_command

    def _on_power(self, topic: str):
        def on_power(data: bytes, info) -> bool:
            self.foxglove.log(topic, data, info["source_timestamp"])
            return True
        return on_power

    def _on_flap_state(self, i: int):
        track = self.tracks[i]
        topic, reader = track.topic("/flap_state"), Reader(FLAP_STATE)

        def on_flap_state(data: bytes, info) -> bool:
            msg = self._read(reader, topic, data)
            if msg is None or not self.gate.admit(topic, msg.run_id):
                return False
            if invalid_flap_state(msg):
                track.invalid += 1
                self.gate.reject(topic)
                return False
            track.on_state(msg.step)
            states = self._gather(i, msg)
            if states is not None:
                self.on_step(states)
            return True
        return on_flap_state

    def _gather(self, i: int, msg) -> list | None:
        """Flap ``i``'s (from 0) state of its step; every flap's states of that step, in flap order,
        once the last has come. Older steps still incomplete lost a flap's state (counted as lost
        or invalid): their joint states are not published."""
        states = self.gathering.setdefault(msg.step, {})
        states[i] = msg
        if len(states) < len(self.tracks):
            return None
        self.gathering = {step: got for step, got in self.gathering.items() if step > msg.step}
        return [states[j] for j in range(len(self.tracks))]

    def on_step(self, states: list) -> None:
        """Every flap's state of one step (as read from its bytes): its joint state and, every
        ``marker_period``, the markers."""
        self.steps += 1
        self.rate.add(1)
        self.last_stamp = stamp = states[0].header.stamp
        stamp_ns = stamp.sec * 1_000_000_000 + stamp.nanosec
        self._publish(self.joint_pub, "/joint_states", self.joint_frame.pack(
            [stamp.sec, stamp.nanosec, *[s.pitch for s in states], *[s.pitch_rate for s in states],
             *[s.torque_pto for s in states]]), stamp_ns)
        t = from_time(stamp)
        if t >= self.next_marker:
            self.next_marker = t + self.p["marker_period"]
            self._publish(self.marker_pub, "/markers", scene_markers(
                self.scene, [s.pitch for s in states], self.elevation, _time(stamp)), stamp_ns)

    def publish_diagnostics(self) -> None:
        for track in self.tracks:
            track.count_uncommanded()
        stamp = _time(self.last_stamp)
        per_flap = [track.faults(sum(n for topic, n in self.lost.items() if track.owns(topic)))
                    for track in self.tracks]
        faults = {key: sum(f[key] for f in per_flap) for key in per_flap[0]}
        faults["lost messages"] = sum(self.lost.values())  # the sea's too
        hardware = self.gate.run_id or "oswec_twin"
        values = {"run id": self.gate.run_id, "steps": self.steps,
                  "simulation time [s]": f"{from_time(stamp):.3f}",
                  "step rate [steps/s]": f"{self.rate.per_second():.1f}", **faults}
        status = [_status("oswec_ros: twin run", hardware, values, faults)]
        if self.scene.positions is not None:  # an array: each flap's own status too
            status += [_status(f"oswec_ros: flap_{track.flap}", hardware, {"steps": track.states, **f}, f)
                       for track, f in zip(self.tracks, per_flap)]
        self._publish(self.diag_pub, "/diagnostics", DiagnosticArray(header=Header(stamp=stamp), status=status),
                      stamp.sec * 1_000_000_000 + stamp.nanosec)

    def finish(self) -> None:
        self.stop_following()
        if self.context.ok():  # (after Ctrl-C rclpy has shut the context down: nothing can be published)
            self.publish_diagnostics()
        if self.foxglove is not None:
            self.foxglove.stop()
        self.get_logger().info(f"published {self.steps} joint states")


def _time(stamp) -> Time:
    """A stamp read from a message's bytes (sec, nanosec) as a builtin_interfaces/Time."""
    return Time(sec=stamp.sec, nanosec=stamp.nanosec)


def _status(name: str, hardware_id: str, values: dict, faults: dict) -> DiagnosticStatus:
    """OK, or WARN when one of ``faults`` is not 0."""
    bad = any(faults.values())
    return DiagnosticStatus(level=DiagnosticStatus.WARN if bad else DiagnosticStatus.OK, name=name,
                            hardware_id=hardware_id, message="faults seen" if bad else "running",
                            values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])


class _FlapTrack:
    """One flap's faults as seen on its topics (the single flap's: ``flap`` None)."""

    def __init__(self, flap: int | None):
        self.flap = flap
        self.states = self.invalid = self.uncommanded = 0
        # steps seen on one of its flap_state, pto_command and not yet on the other (they come in batches)
        self.waiting: set[int] = set()
        self.commands: set[int] = set()
        self.last_step: int | None = None

    def topic(self, name: str) -> str:
        return flap_topic(name, self.flap)

    def owns(self, topic: str) -> bool:
        return topic in {self.topic(t) for t in PER_FLAP_TOPICS}

    def on_state(self, step: int) -> None:
        _match(step, self.commands, self.waiting)
        self.states += 1
        self.last_step = step

    def count_uncommanded(self) -> None:
        """A step whose command has not come ``COMMAND_HORIZON`` steps later got none (fallback, late)."""
        if self.last_step is None:
            return
        horizon = self.last_step - COMMAND_HORIZON
        old = {k for k in self.waiting if k < horizon}
        self.uncommanded += len(old)
        self.waiting -= old
        self.commands = {k for k in self.commands if k >= horizon}

    def faults(self, lost: int) -> dict:
        return {"steps without a PTO command": self.uncommanded, "invalid flap states": self.invalid,
                "lost messages": lost}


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
    """A Foxglove WebSocket server on 127.0.0.1:``port`` with one channel per twin topic of ``topics``
    (:data:`FOXGLOVE_TOPICS`, an array's flaps' each; CDR messages, ``ros2msg`` definitions as in a bag)."""

    def __init__(self, port: int, topics=FOXGLOVE_TOPICS):
        import foxglove

        from ..record.schema import message_definition

        self.server = foxglove.start_server(name="oswec_ros", host=LOOPBACK, port=port)
        self.channels = {
            topic: foxglove.Channel(topic, message_encoding="cdr", schema=foxglove.Schema(
                name=topic_type(topic), encoding="ros2msg", data=message_definition(topic_type(topic)).encode()))
            for topic in topics}

    def log(self, topic: str, data: bytes, stamp_ns: int) -> None:
        self.channels[topic].log(data, log_time=stamp_ns)

    def stop(self) -> None:
        self.server.stop()


NODE_CLASS = StandardTopicsNode


def main(args=None) -> int:
    return run(NAME, StandardTopicsNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
