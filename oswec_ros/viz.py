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

z is up and 0 at still water, as in the device YAML. The blueprint puts the
pitch and PTO torque series beside the 3-D view, power, elevation and the
torque breakdown below.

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

APP_ID = "oswec_ros"
TIMELINE = "sim_time"
PITCH, PITCH_RATE, PTO_TORQUE = "/flap/pitch", "/flap/pitch_rate", "/pto/torque"
POWER, POWER_MEAN, ELEVATION = "/power/absorbed", "/power/mean", "/sea/elevation"
TERMS = ("excitation", "radiation", "added_mass", "hydrostatic", "drag", "pto", "total")
HINGE, FLAP, WATER = "/world/hinge", "/world/hinge/flap", "/world/water"
SINKS = ("spawn", "web", "connect", "save")
LOOPBACK = "127.0.0.1"

_STYLE = {  # entity -> (legend name, colour)
    PITCH: ("pitch [rad]", (31, 119, 180)), PITCH_RATE: ("pitch rate [rad/s]", (120, 170, 220)),
    PTO_TORQUE: ("PTO torque [N m]", (214, 39, 40)), POWER: ("absorbed power [W]", (44, 160, 44)),
    POWER_MEAN: ("running mean [W]", (255, 190, 60)), ELEVATION: ("elevation [m]", (23, 190, 207)),
}


def torque_entity(term: str) -> str:
    return f"/torque/{term}"


@dataclass(frozen=True)
class FlapScene:
    """Sizes of the 3-D scene [m] (z up, 0 at still water)."""

    width: float        # along the crest (y)
    thickness: float    # in the wave direction (x)
    height: float       # hinge to top
    hinge_z: float
    water_depth: float
    base: tuple[float, float, float] | None = None  # length (x), width (y), height (z) above the seabed
    below_hinge: float = 0.0  # the flap's bottom under its hinge (down to the base top)

    @classmethod
    def from_device(cls, device) -> "FlapScene":
        """From a :class:`oswec_ros.config.DeviceConfig`."""
        from .hydro.geometry import flap_bottom_z

        base = (device.base.length, device.base.width, device.base.height) if device.base.present else None
        return cls(width=device.flap.width, thickness=device.flap.thickness, height=device.flap_height,
                   hinge_z=device.hinge_z, water_depth=device.water_depth, base=base,
                   below_hinge=device.hinge_z - flap_bottom_z(device))

    @property
    def half_span(self) -> tuple[float, float]:
        """Half extent of the water and seabed drawn around the flap (x, y) [m]."""
        return max(self.water_depth, 2 * self.height), 0.6 * self.width


def blueprint() -> rrb.Blueprint:
    """Pitch and PTO torque beside the 3-D flap; power, elevation and the torque breakdown below."""
    # from the side (-y), a little up-wave and above: the pitch turns the flap in the picture plane
    side = rrb.EyeControls3D(position=(-14.0, -34.0, 4.0), look_target=(0.0, 0.0, -4.5), eye_up=(0.0, 0.0, 1.0))
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Horizontal(
                rrb.Vertical(rrb.TimeSeriesView(origin=PITCH, name="flap pitch [rad]"),
                             rrb.TimeSeriesView(origin=PTO_TORQUE, name="PTO torque [N m]")),
                rrb.Spatial3DView(origin="/world", name="flap about its hinge", eye_controls=side),
                column_shares=[1, 1]),
            rrb.Horizontal(rrb.TimeSeriesView(origin="/power", name="absorbed power [W]"),
                           rrb.TimeSeriesView(origin=ELEVATION, name="elevation at the flap [m]"),
                           rrb.TimeSeriesView(origin="/torque", name="torque breakdown [N m]")),
            row_shares=[3, 2]),
        rrb.TimePanel(timeline=TIMELINE, state="collapsed", play_state="following"),  # live: the newest step
        collapse_panels=True)


def log_scene(rec: rr.RecordingStream, scene: FlapScene) -> None:
    """The static part: axes, seabed, base, flap box, water surface, series names and colours."""
    lx, ly = scene.half_span
    rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log("/world/seabed", rr.Boxes3D(centers=[(0, 0, -scene.water_depth - 0.2)], half_sizes=[(lx, ly, 0.2)],
                                        colors=[(194, 178, 128)], fill_mode="solid"), static=True)
    if scene.base is not None:
        bx, by, bz = scene.base
        rec.log("/world/base", rr.Boxes3D(centers=[(0, 0, -scene.water_depth + bz / 2)],
                                          half_sizes=[(bx / 2, by / 2, bz / 2)], colors=[(110, 110, 110)],
                                          fill_mode="solid"), static=True)
    rec.log(HINGE, rr.Transform3D(translation=(0.0, 0.0, scene.hinge_z)), static=True)
    span = scene.height + scene.below_hinge
    rec.log(f"{FLAP}/box", rr.Boxes3D(centers=[(0, 0, (scene.height - scene.below_hinge) / 2)],
                                      half_sizes=[(scene.thickness / 2, scene.width / 2, span / 2)],
                                      colors=[(230, 140, 30)], fill_mode="solid"), static=True)
    rec.log(f"{WATER}/surface", rr.Boxes3D(centers=[(0, 0, 0)], half_sizes=[(lx, ly, 0.02)],
                                           colors=[(40, 120, 220, 90)], fill_mode="solid"), static=True)
    rec.log(f"{WATER}/line", rr.LineStrips3D([[(-lx, y, 0), (lx, y, 0)] for y in (-ly, ly)],
                                             colors=[(20, 60, 200)], radii=0.05), static=True)
    for entity, (name, colour) in _STYLE.items():
        rec.log(entity, rr.SeriesLines(names=name, colors=[colour]), static=True)
    for term in TERMS:
        rec.log(torque_entity(term), rr.SeriesLines(names=term), static=True)


class TwinLogger:
    """Buffers twin messages (``add``) and sends them to rerun as columns (``flush``)."""

    def __init__(self, rec: rr.RecordingStream):
        self.rec = rec
        self.rows: dict[str, list] = defaultdict(list)
        self.sent = 0

    def add(self, topic: str, msg) -> None:
        """A /flap_state, /sea_state or /power message; other topics are ignored."""
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        if topic == "/flap_state":
            self.rows[topic].append((t, msg.step, msg.pitch, msg.pitch_rate,
                                     *(getattr(msg, f"torque_{term}") for term in TERMS)))
        elif topic == "/sea_state":
            self.rows[topic].append((t, msg.step, msg.elevation))
        elif topic == "/power":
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

        def series(entity, values):
            self.rec.send_columns(entity, indexes=times, columns=rr.Scalars.columns(scalars=values))

        if topic == "/flap_state":
            series(PITCH, a[:, 2])
            series(PITCH_RATE, a[:, 3])
            for i, term in enumerate(TERMS):
                series(torque_entity(term), a[:, 4 + i])
            series(PTO_TORQUE, a[:, 4 + TERMS.index("pto")])
            half = a[:, 2] / 2  # rotation about +y by the pitch: the top moves towards +x
            zeros = np.zeros_like(half)
            self.rec.send_columns(FLAP, indexes=times, columns=rr.Transform3D.columns(
                quaternion=np.column_stack([zeros, np.sin(half), zeros, np.cos(half)])))
        elif topic == "/sea_state":
            series(ELEVATION, a[:, 2])
            zeros = np.zeros(len(a))
            self.rec.send_columns(WATER, indexes=times, columns=rr.Transform3D.columns(
                translation=np.column_stack([zeros, zeros, a[:, 2]])))
        elif topic == "/power":
            series(POWER, a[:, 2])
            series(POWER_MEAN, a[:, 3])


def open_recording(recording_id: str, sink: str, *, url: str = "",
                   rrd_path: str | Path = "") -> rr.RecordingStream:
    """A recording sent to a viewer (``connect``, gRPC ``url``) or saved (``save``, ``rrd_path``)."""
    rec = rr.RecordingStream(APP_ID, recording_id=recording_id)
    if sink == "save":
        if not rrd_path:
            raise ValueError("sink 'save' needs an .rrd path")
        Path(rrd_path).parent.mkdir(parents=True, exist_ok=True)
        rec.save(str(rrd_path), default_blueprint=blueprint())
    elif sink == "connect":
        if not url:
            raise ValueError("sink 'connect' needs a gRPC URL, e.g. rerun+http://127.0.0.1:9876/proxy")
        rec.connect_grpc(url, default_blueprint=blueprint())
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
    """The 3-D scene from the device YAML stored in the bag's provenance (None if absent)."""
    import yaml

    from .config import DeviceConfig
    text = bag.provenance.get("device")
    if not text:
        return None
    return FlapScene.from_device(DeviceConfig.model_validate(yaml.safe_load(text)))
