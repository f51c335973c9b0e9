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

z is up and 0 at still water, as in the device YAML. The blueprint puts the
pitch and PTO torque series beside the 3-D view, power, elevation and the
torque breakdown below (an array's: every flap's pitch, PTO torque and power
in one view each, one torque-breakdown tab per flap).

Messages are duck-typed (anything with the fields of the twin messages: rclpy
messages in the bridge node, messages decoded from a bag in replay), buffered
by :class:`TwinLogger` and sent as columns (``rr.send_columns``).
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from .record.schema import base_topic, flap_namespace

APP_ID = "oswec_ros"
TIMELINE = "sim_time"
PITCH, PITCH_RATE, PTO_TORQUE = "/flap/pitch", "/flap/pitch_rate", "/pto/torque"
POWER, POWER_MEAN, ELEVATION = "/power/absorbed", "/power/mean", "/sea/elevation"
TERMS = ("excitation", "radiation", "added_mass", "hydrostatic", "drag", "pto", "total")
HINGE, FLAP, WATER = "/world/hinge", "/world/hinge/flap", "/world/water"
LOGGED_TOPICS = ("/flap_state", "/sea_state", "/power")  # (an array's flaps: each flap's /flap_N/...)
SINKS = ("spawn", "web", "connect", "save")
LOOPBACK = "127.0.0.1"

_STYLE = {  # entity -> (legend name, colour)
    PITCH: ("pitch [rad]", (31, 119, 180)), PITCH_RATE: ("pitch rate [rad/s]", (120, 170, 220)),
    PTO_TORQUE: ("PTO torque [N m]", (214, 39, 40)), POWER: ("absorbed power [W]", (44, 160, 44)),
    POWER_MEAN: ("running mean [W]", (255, 190, 60)), ELEVATION: ("elevation [m]", (23, 190, 207)),
}


# an array's flaps, one colour each (matplotlib's tab10); a flap's rate and running mean a lighter shade
FLAP_COLOURS = ((31, 119, 180), (214, 39, 40), (44, 160, 44), (148, 103, 189), (255, 127, 14))
_LIGHTER = (PITCH_RATE, POWER_MEAN)


def torque_entity(term: str, flap: int | None = None) -> str:
    return flap_entity(f"/torque/{term}", flap)


def flap_entity(entity: str, flap: int | None) -> str:
    """Flap ``flap``'s (numbered from 1) ``entity`` in an array run, under ``/flap_<flap>``:
    ``/flap/pitch`` -> ``/flap_2/pitch``, ``/pto/torque`` -> ``/flap_2/pto/torque``,
    ``/world/hinge/flap`` -> ``/world/flap_2/hinge/flap``; None: the single flap's, unchanged."""
    if flap is None:
        return entity
    ns = flap_namespace(flap)
    if entity.startswith("/flap/"):
        return ns + entity[len("/flap"):]
    if entity.startswith("/world/"):
        return "/world" + ns + entity[len("/world"):]
    return ns + entity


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


@dataclass(frozen=True)
class FlapScene:
    """Sizes of the 3-D scene [m] (z up, 0 at still water), and an array's flap centres."""

    width: float        # along the crest (y)
    thickness: float    # in the wave direction (x)
    height: float       # hinge to top
    hinge_z: float
    water_depth: float
    base: tuple[float, float, float] | None = None  # length (x), width (y), height (z) above the seabed
    below_hinge: float = 0.0  # the flap's bottom under its hinge (down to the base top)
    # an array's flap centres (x, y) [m], flap 1 first; None: the single flap, at the origin
    positions: tuple[tuple[float, float], ...] | None = None

    @classmethod
    def from_device(cls, device, positions=None) -> "FlapScene":
        """From a :class:`oswec_ros.config.DeviceConfig` (and an array's flap centres (N, 2) [m])."""
        from .hydro.geometry import flap_bottom_z

        base = (device.base.length, device.base.width, device.base.height) if device.base.present else None
        centres = None if positions is None else tuple((float(x), float(y)) for x, y in np.reshape(positions, (-1, 2)))
        return cls(width=device.flap.width, thickness=device.flap.thickness, height=device.flap_height,
                   hinge_z=device.hinge_z, water_depth=device.water_depth, base=base,
                   below_hinge=device.hinge_z - flap_bottom_z(device), positions=centres)

    @classmethod
    def from_array(cls, array) -> "FlapScene":
        """From a :class:`oswec_ros.array.FlapArray`: its design at its flap centres."""
        return cls.from_device(array.device, array.positions)

    @property
    def flaps(self) -> list[tuple[int | None, float, float]]:
        """(flap, x, y [m]) of each flap drawn: flap None for the single flap (at the origin), 1..N in an array."""
        if self.positions is None:
            return [(None, 0.0, 0.0)]
        return [(i, x, y) for i, (x, y) in enumerate(self.positions, start=1)]

    @property
    def flap_numbers(self) -> list[int | None]:
        """[None] for the single flap, [1, ..., N] for an array (as in the topic names)."""
        return [flap for flap, _, _ in self.flaps]

    @property
    def half_span(self) -> tuple[float, float]:
        """Half extent of the water and seabed drawn around the flaps (x, y) [m]."""
        reach_x = max(abs(x) for _, x, _ in self.flaps)
        reach_y = max(abs(y) for _, _, y in self.flaps)
        return reach_x + max(self.water_depth, 2 * self.height), reach_y + 0.6 * self.width


def blueprint(scene: FlapScene | None = None) -> rrb.Blueprint:
    """Pitch and PTO torque beside the 3-D flap; power, elevation and the torque breakdown below
    (an array's ``scene``: every flap's series in the same views, one torque tab per flap)."""
    if scene is not None and scene.positions is not None:
        return _array_blueprint(scene)
    # from the side (-y), a little up-wave and above: the pitch turns the flap in the picture plane
    side = rrb.EyeControls3D(position=(-14.0, -34.0, 4.0), look_target=(0.0, 0.0, -4.5), eye_up=(0.0, 0.0, 1.0))
    return _layout(rrb.TimeSeriesView(origin=PITCH, name="flap pitch [rad]"),
                   rrb.TimeSeriesView(origin=PTO_TORQUE, name="PTO torque [N m]"),
                   rrb.Spatial3DView(origin="/world", name="flap about its hinge", eye_controls=side),
                   rrb.TimeSeriesView(origin="/power", name="absorbed power [W]"),
                   rrb.TimeSeriesView(origin="/torque", name="torque breakdown [N m]"))


def _array_blueprint(scene: FlapScene) -> rrb.Blueprint:
    """The single flap's layout with every flap's pitch, PTO torque and power overlaid."""
    flaps = scene.flap_numbers
    lx, ly = scene.half_span
    # up-wave, off to the side and above: the row is seen along its length, each flap turning
    oblique = rrb.EyeControls3D(position=(-1.2 * lx, -1.6 * ly - lx, 0.4 * lx),
                                look_target=(0.0, 0.0, -0.4 * scene.water_depth), eye_up=(0.0, 0.0, 1.0))

    def every_flap(entity: str, name: str, *more: str) -> rrb.TimeSeriesView:
        return rrb.TimeSeriesView(origin="/", name=name,
                                  contents=[flap_entity(e, f) for f in flaps for e in (entity, *more)])

    return _layout(every_flap(PITCH, "pitch of every flap [rad]"),
                   every_flap(PTO_TORQUE, "PTO torque of every flap [N m]"),
                   rrb.Spatial3DView(origin="/world", name="the flaps about their hinges", eye_controls=oblique),
                   every_flap(POWER, "absorbed power of every flap [W]", POWER_MEAN),
                   rrb.Tabs(*(rrb.TimeSeriesView(origin=flap_entity("/torque", f),
                                                 name=f"flap {f} torque breakdown [N m]") for f in flaps)))


def _layout(pitch, pto_torque, view3d, power, torques) -> rrb.Blueprint:
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Horizontal(rrb.Vertical(pitch, pto_torque), view3d, column_shares=[1, 1]),
            rrb.Horizontal(power, rrb.TimeSeriesView(origin=ELEVATION, name="elevation at the flap [m]"), torques),
            row_shares=[3, 2]),
        rrb.TimePanel(timeline=TIMELINE, state="collapsed", play_state="following"),  # live: the newest step
        collapse_panels=True)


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


def grpc_url(port: int) -> str:
    return f"rerun+http://{LOOPBACK}:{port}/proxy"


def free_port() -> int:
    with socket.socket() as s:
        s.bind((LOOPBACK, 0))
        return s.getsockname()[1]


@dataclass
class Viewer:
    """A rerun viewer (native window, or web viewer + gRPC server) listening on 127.0.0.1 only."""

    process: subprocess.Popen
    url: str            # gRPC URL loggers connect to
    web_url: str = ""   # the page to open (web)

    def serve(self, announce) -> None:
        """``announce(text)``, then wait until the viewer ends or Ctrl-C (which stops it); a Ctrl-C
        that lands while announcing stops it too."""
        try:
            announce(f"serving the Rerun web viewer at {self.web_url} (Ctrl-C to stop)")
            self.process.wait()
        except KeyboardInterrupt:
            self.stop()

    def stop(self) -> None:
        """SIGTERM to the viewer's process group (it runs in a session of its own), SIGKILL after 5 s."""
        for sig in (signal.SIGTERM, signal.SIGKILL):
            try:
                os.killpg(self.process.pid, sig)
                self.process.wait(timeout=5)
                return
            except ProcessLookupError:
                return
            except subprocess.TimeoutExpired:
                continue


@dataclass(frozen=True)
class RerunTarget:
    """Where a run goes: ``spawn`` (native viewer), ``web`` (web viewer), ``connect`` (a running
    viewer at ``url``) or ``save`` (an .rrd file)."""

    kind: str
    url: str = ""

    @classmethod
    def parse(cls, value: str, url: str = "") -> "RerunTarget":
        """``spawn``, ``web``, ``save``, ``connect`` (``url``, default 127.0.0.1:9876) or a gRPC URL."""
        if "://" in value:
            return cls("connect", value)
        if value not in SINKS:
            raise ValueError(f"--rerun {value!r}: expected one of {', '.join(SINKS)} or a gRPC URL "
                             "(rerun+http://HOST:PORT/proxy)")
        return cls(value, url or (grpc_url(9876) if value == "connect" else ""))

    def start(self, log_file: Path | None = None) -> tuple[Viewer | None, str]:
        """Start the viewer this target needs (spawn, web); returns it and the URL to log to."""
        if self.kind in ("spawn", "web"):
            viewer = start_viewer(self.kind, log_file=log_file)
            return viewer, viewer.url
        return None, self.url


def rerun_executable() -> str:
    """The viewer binary of rerun-sdk (not the ``rerun`` Python wrapper, which would outlive a stop)."""
    try:
        import rerun_cli
    except ImportError:
        rerun_cli = None
    binary = Path(rerun_cli.__file__).parent / "rerun" if rerun_cli is not None else None
    if binary is not None and binary.is_file():
        return str(binary)
    path = shutil.which("rerun")
    if path is None:
        raise FileNotFoundError("the rerun viewer (rerun-sdk's rerun_cli) is not installed")
    return path


def start_viewer(kind: str, *, grpc_port: int | None = None, web_port: int | None = None,
                 log_file: Path | None = None, extra_args: tuple = (), env: dict | None = None,
                 timeout: float = 20.0) -> Viewer:
    """``spawn``: the native viewer; ``web``: a web viewer and its gRPC proxy; ``headless``: a
    viewer without a window (screenshots). All bound to 127.0.0.1 (rerun's default is every
    interface). Waits until the gRPC port (and the web port) accepts."""
    grpc_port = grpc_port or free_port()
    cmd = [rerun_executable(), "--bind", LOOPBACK, "--port", str(grpc_port), "--expect-data-soon"]
    web_url = ""
    if kind == "web":
        web_port = web_port or free_port()
        cmd += ["--serve-web", "--web-viewer-port", str(web_port)]
        web_url = f"http://{LOOPBACK}:{web_port}/?url={grpc_url(grpc_port)}"
    elif kind == "headless":
        cmd += ["--headless", "--hide-welcome-screen"]
    elif kind != "spawn":
        raise ValueError(f"viewer kind {kind!r}: expected 'spawn', 'web' or 'headless'")
    out = open(log_file, "ab") if log_file else subprocess.DEVNULL
    process = subprocess.Popen([*cmd, *extra_args], stdout=out, stderr=subprocess.STDOUT,
                               start_new_session=True, env=env)
    wait_for_port(process, grpc_port, timeout)
    if kind == "web":
        wait_for_port(process, web_port, timeout)
    return Viewer(process, grpc_url(grpc_port), web_url)


def wait_for_port(process: subprocess.Popen, port: int, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise RuntimeError(f"the rerun viewer exited at start (code {process.returncode})")
        with socket.socket() as s:
            if s.connect_ex((LOOPBACK, port)) == 0:
                return
        time.sleep(0.1)
    process.kill()
    raise RuntimeError(f"the rerun viewer did not listen on {LOOPBACK}:{port} within {timeout} s")


def scene_from_bag(bag) -> FlapScene | None:
    """The 3-D scene from the device YAML stored in the bag's provenance (None if absent), at the
    flap centres of an array run's array file (also stored there)."""
    import yaml

    from .config import DeviceConfig
    from .record.summary import array_positions
    text = bag.provenance.get("device")
    if not text:
        return None
    return FlapScene.from_device(DeviceConfig.model_validate(yaml.safe_load(text)), array_positions(bag))
