"""Rerun view of a twin run (pure rerun, no ROS).

What is logged, on the ``sim_time`` timeline (simulation time [s]) and a ``step`` timeline:

| entity | from | unit |
|---|---|---|
| ``/flap/pitch``, ``/flap/pitch_rate`` | FlapState | rad, rad/s |
| ``/pto/torque`` | FlapState.torque_pto (on the flap) | N m |
| ``/torque/<term>`` | the torque breakdown (``TERMS``: excitation ... total) | N m |
| ``/power/absorbed``, ``/power/mean`` | PowerReport (absorbed > 0) | W |
| ``/sea/elevation`` | SeaState, at the flap | m |
| ``/world/hinge/flap`` | a box rotating about the hinge by the pitch (y axis; + = top down-wave) | |
| ``/world/water`` | the water line: a surface at z = elevation | |

An array run (``FlapScene.positions`` set; topics ``/flap_N/flap_state``, ``/flap_N/power``)
logs each flap's series under ``/flap_N`` (:func:`flap_entity`): ``/flap_2/pitch``,
``/flap_2/pitch_rate``, ``/flap_2/pto/torque``, ``/flap_2/torque/<term>``,
``/flap_2/power/absorbed``, ``/flap_2/power/mean``, and its 3-D flap and base at its centre
under ``/world/flap_2`` (``/world/flap_2/hinge/flap``, ``/world/flap_2/base``); the sea
(``/sea/elevation``, ``/world/water``, ``/world/seabed``) is shared.

Messages are duck-typed (anything with the fields of the twin messages: rclpy
messages in the bridge node, messages decoded from a bag in replay), buffered
by :class:`TwinLogger` and sent as columns (``rr.send_columns``).

The timelines, entity paths and 3-D scene are in :mod:`oswec_ros.viz_scene`, the
layout in :mod:`oswec_ros.viz_blueprint`, the viewer process in
:mod:`oswec_ros.viz_viewer`; this module re-exports them (``from oswec_ros import
viz``; ``viz.RerunTarget``, ``viz.FlapScene``, ...).
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np
import rerun as rr

from .record.schema import base_topic
from .viz_blueprint import blueprint
from .viz_scene import (ELEVATION, FLAP, HINGE, PITCH, PITCH_RATE, POWER, POWER_MEAN, PTO_TORQUE, TERMS,
                        TIMELINE, WATER, FlapScene, flap_entity, scene_from_bag, torque_entity)
from .viz_viewer import (LOOPBACK, SINKS, RerunTarget, Viewer, free_port, grpc_url, rerun_executable,
                         start_viewer, wait_for_port)

__all__ = ["APP_ID", "LOGGED_TOPICS", "FLAP_COLOURS", "flap_of", "logs", "log_scene", "TwinLogger",
           "open_recording", "blueprint", "TIMELINE", "PITCH", "PITCH_RATE", "PTO_TORQUE", "POWER",
           "POWER_MEAN", "ELEVATION", "TERMS", "HINGE", "FLAP", "WATER", "FlapScene", "flap_entity",
           "torque_entity", "scene_from_bag", "SINKS", "LOOPBACK", "RerunTarget", "Viewer", "free_port",
           "grpc_url", "rerun_executable", "start_viewer", "wait_for_port"]

APP_ID = "oswec_ros"
LOGGED_TOPICS = ("/flap_state", "/sea_state", "/power")  # (an array's flaps: each flap's /flap_N/...)

_STYLE = {  # entity -> (legend name, colour)
    PITCH: ("pitch [rad]", (31, 119, 180)), PITCH_RATE: ("pitch rate [rad/s]", (120, 170, 220)),
    PTO_TORQUE: ("PTO torque [N m]", (214, 39, 40)), POWER: ("absorbed power [W]", (44, 160, 44)),
    POWER_MEAN: ("running mean [W]", (255, 190, 60)), ELEVATION: ("elevation [m]", (23, 190, 207)),
}


# an array's flaps, one colour each (matplotlib's tab10); a flap's rate and running mean a lighter shade
FLAP_COLOURS = ((31, 119, 180), (214, 39, 40), (44, 160, 44), (148, 103, 189), (255, 127, 14))
_LIGHTER = (PITCH_RATE, POWER_MEAN)


def flap_of(topic: str) -> int | None:
    """The flap of an array flap's own topic (``/flap_2/power`` -> 2); None for any other topic."""
    base = base_topic(topic)
    return None if base == topic else int(topic[len("/flap_"):-len(base)])


def logs(topic: str) -> bool:
    """Whether :class:`TwinLogger` logs ``topic`` (a flap's own topic in an array included)."""
    return base_topic(topic) in LOGGED_TOPICS


def _series_style(entity: str, flap: int | None) -> tuple[str, tuple]:
    """Legend name and colour of a series: the single flap's, or flap ``flap``'s colour and name."""
    name, colour = _STYLE[entity]
    if flap is None:
        return name, colour
    colour = FLAP_COLOURS[(flap - 1) % len(FLAP_COLOURS)]
    if entity in _LIGHTER:
        colour = tuple(int(c + 0.5 * (255 - c)) for c in colour)
    return f"flap {flap} {name}", colour


def log_scene(rec: rr.RecordingStream, scene: FlapScene) -> None:
    """The static part: axes, seabed, each flap's base and box, water surface, series names and colours."""
    lx, ly = scene.half_span
    rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log("/world/seabed", rr.Boxes3D(centers=[(0, 0, -scene.water_depth - 0.2)], half_sizes=[(lx, ly, 0.2)],
                                        colors=[(194, 178, 128)], fill_mode="solid"), static=True)
    for flap, x, y in scene.flaps:
        _log_flap(rec, scene, flap, x, y)
    rec.log(f"{WATER}/surface", rr.Boxes3D(centers=[(0, 0, 0)], half_sizes=[(lx, ly, 0.02)],
                                           colors=[(40, 120, 220, 90)], fill_mode="solid"), static=True)
    rec.log(f"{WATER}/line", rr.LineStrips3D([[(-lx, y, 0), (lx, y, 0)] for y in (-ly, ly)],
                                             colors=[(20, 60, 200)], radii=0.05), static=True)
    for flap in scene.flap_numbers:
        for entity in _STYLE:
            if entity != ELEVATION:
                name, colour = _series_style(entity, flap)
                rec.log(flap_entity(entity, flap), rr.SeriesLines(names=name, colors=[colour]), static=True)
        for term in TERMS:
            rec.log(torque_entity(term, flap), rr.SeriesLines(names=term), static=True)
    name, colour = _STYLE[ELEVATION]
    rec.log(ELEVATION, rr.SeriesLines(names=name, colors=[colour]), static=True)


def _log_flap(rec: rr.RecordingStream, scene: FlapScene, flap: int | None, x: float, y: float) -> None:
    """One flap's base (on the seabed) and box (about its hinge), centred at (``x``, ``y``) [m]."""
    if scene.base is not None:
        bx, by, bz = scene.base
        rec.log(flap_entity("/world/base", flap), rr.Boxes3D(
            centers=[(x, y, -scene.water_depth + bz / 2)], half_sizes=[(bx / 2, by / 2, bz / 2)],
            colors=[(110, 110, 110)], fill_mode="solid"), static=True)
    rec.log(flap_entity(HINGE, flap), rr.Transform3D(translation=(x, y, scene.hinge_z)), static=True)
    span = scene.height + scene.below_hinge
    rec.log(flap_entity(f"{FLAP}/box", flap), rr.Boxes3D(
        centers=[(0, 0, (scene.height - scene.below_hinge) / 2)],
        half_sizes=[(scene.thickness / 2, scene.width / 2, span / 2)], colors=[(230, 140, 30)],
        fill_mode="solid"), static=True)


class TwinLogger:
    """Buffers twin messages (``add``) and sends them to rerun as columns (``flush``)."""

    def __init__(self, rec: rr.RecordingStream):
        self.rec = rec
        self.rows: dict[str, list] = defaultdict(list)
        self.sent = 0

    def add(self, topic: str, msg) -> None:
        """A /flap_state, /sea_state or /power message (an array's: /flap_N/flap_state, /flap_N/power);
        other topics are ignored."""
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        kind = base_topic(topic)
        if kind == "/flap_state":
            self.rows[topic].append((t, msg.step, msg.pitch, msg.pitch_rate,
                                     *(getattr(msg, f"torque_{term}") for term in TERMS)))
        elif kind == "/sea_state":
            self.rows[topic].append((t, msg.step, msg.elevation))
        elif kind == "/power":
            self.rows[topic].append((t, msg.step, msg.power, msg.power_mean))

    def flush(self) -> int:
        """Send what was buffered; returns the number of rows sent."""
        n = 0
        for topic, rows in self.rows.items():
            if rows:
                self._send(topic, np.array(rows))
                n += len(rows)
        self.rows.clear()
        self.sent += n
        return n

    def _send(self, topic: str, a: np.ndarray) -> None:
        times = [rr.TimeColumn(TIMELINE, duration=a[:, 0]),
                 rr.TimeColumn("step", sequence=a[:, 1].astype(np.int64))]
        kind, flap = base_topic(topic), flap_of(topic)

        def series(entity, values):
            self.rec.send_columns(flap_entity(entity, flap), indexes=times,
                                  columns=rr.Scalars.columns(scalars=values))

        if kind == "/flap_state":
            series(PITCH, a[:, 2])
            series(PITCH_RATE, a[:, 3])
            for i, term in enumerate(TERMS):
                series(torque_entity(term), a[:, 4 + i])
            series(PTO_TORQUE, a[:, 4 + TERMS.index("pto")])
            half = a[:, 2] / 2  # rotation about +y by the pitch: the top moves towards +x
            zeros = np.zeros_like(half)
            self.rec.send_columns(flap_entity(FLAP, flap), indexes=times, columns=rr.Transform3D.columns(
                quaternion=np.column_stack([zeros, np.sin(half), zeros, np.cos(half)])))
        elif kind == "/sea_state":
            series(ELEVATION, a[:, 2])
            zeros = np.zeros(len(a))
            self.rec.send_columns(WATER, indexes=times, columns=rr.Transform3D.columns(
                translation=np.column_stack([zeros, zeros, a[:, 2]])))
        elif kind == "/power":
            series(POWER, a[:, 2])
            series(POWER_MEAN, a[:, 3])


def open_recording(recording_id: str, sink: str, *, url: str = "", rrd_path: str | Path = "",
                   scene: FlapScene | None = None) -> rr.RecordingStream:
    """A recording sent to a viewer (``connect``, gRPC ``url``) or saved (``save``, ``rrd_path``),
    with the :func:`blueprint` of ``scene`` (an array's lays out every flap)."""
    rec = rr.RecordingStream(APP_ID, recording_id=recording_id)
    if sink == "save":
        if not rrd_path:
            raise ValueError("sink 'save' needs an .rrd path")
        Path(rrd_path).parent.mkdir(parents=True, exist_ok=True)
        rec.save(str(rrd_path), default_blueprint=blueprint(scene))
    elif sink == "connect":
        if not url:
            raise ValueError("sink 'connect' needs a gRPC URL, e.g. rerun+http://127.0.0.1:9876/proxy")
        rec.connect_grpc(url, default_blueprint=blueprint(scene))
    else:
        raise ValueError(f"sink {sink!r}: expected 'connect' or 'save' (spawn and web start a viewer "
                         "first: start_viewer)")
    return rec
