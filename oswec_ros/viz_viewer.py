"""The Rerun viewer process, and where a run's recording goes (``--rerun``).

A target is ``spawn`` (native viewer), ``web`` (web viewer), ``connect`` (a running
viewer) or ``save`` (an .rrd file); the viewers this module starts listen on
127.0.0.1 only and run in a process group of their own.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

SINKS = ("spawn", "web", "connect", "save")
LOOPBACK = "127.0.0.1"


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
