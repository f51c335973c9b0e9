"""What every twin node shares: typed, validated parameters and a clean main loop.

Nodes are thin: parameters in, core objects built, messages out. Each node
class lists its parameters as :class:`Param` (name, default, unit/meaning,
check); ``--help`` prints them, and a bad value stops the node with a message
naming the parameter, before anything runs.
"""

from __future__ import annotations

import faulthandler
import importlib
import math
import os
import signal
import sys
import traceback
from dataclasses import dataclass
from typing import Any, Callable

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..record.schema import SchemaError, split_type
from ..rosenv import apply_defaults

# Every step's messages: reliable, deep enough that a slow subscriber never drops one in a run.
STEP_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                      history=HistoryPolicy.KEEP_LAST)
# Published once, delivered to late joiners.
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         history=HistoryPolicy.KEEP_LAST)
# Its readers: a reader's history is per topic, not per publisher, so at depth 1 a stray node's
# latched message (another run on the domain) arriving together with this run's could displace
# it, and the run would never start or its bag miss its spectrum. Depth is no matching criterion.
LATCHED_READER_QOS = QoSProfile(depth=64, reliability=ReliabilityPolicy.RELIABLE,
                                durability=DurabilityPolicy.TRANSIENT_LOCAL,
                                history=HistoryPolicy.KEEP_LAST)


class ParameterError(ValueError):
    """A node parameter has a bad value; the message names the parameter."""


@dataclass(frozen=True)
class Param:
    """One declared node parameter."""

    name: str
    default: Any
    help: str
    check: Callable[[Any], bool] | None = None
    expected: str = ""
    # False: read-only once declared (ParameterDescriptor.read_only), so `ros2 param set` is refused
    # instead of "succeeding" without effect; True only where the node applies a change at once.
    dynamic: bool = False

    def validate(self, node_name: str, value: Any) -> Any:
        if isinstance(self.default, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if isinstance(self.default, list):
            value = [] if value is None else list(value)  # `[]` in a params file has no ROS type: read as unset
            if not all(isinstance(v, str) for v in value):
                raise ParameterError(f"{node_name}: parameter '{self.name}' must be a list of strings, "
                                     f"got {value!r}")
        elif type(value) is not type(self.default):
            raise ParameterError(f"{node_name}: parameter '{self.name}' must be "
                                 f"{type(self.default).__name__}, got {value!r}")
        if isinstance(value, float) and math.isnan(value):
            raise ParameterError(f"{node_name}: parameter '{self.name}' is NaN")
        if self.check is not None and not self.check(value):
            raise ParameterError(f"{node_name}: parameter '{self.name}' must be {self.expected} "
                                 f"(got {value!r})")
        return value


def positive(v) -> bool:
    return v > 0


def non_negative(v) -> bool:
    return v >= 0


def one_of(*choices):
    return lambda v: v in choices


class TwinNode(Node):
    """A node with declared, validated parameters in ``self.p`` (a dict)."""

    PARAMS: tuple[Param, ...] = ()
    LISTENS_TO_RUN = True  # False: takes no step message, so flap_dynamics does not wait for it (wait_for)

    def __init__(self, name: str, **kwargs):
        super().__init__(name, automatically_declare_parameters_from_overrides=False, **kwargs)
        self.p = {}
        for spec in self.PARAMS:
            # dynamic typing: `duration: 400` in a params file is fine for a float parameter;
            # Param.validate converts it, and rejects real type errors with the parameter's name.
            descriptor = ParameterDescriptor(description=spec.help, dynamic_typing=True,
                                             read_only=not spec.dynamic)
            value = self.declare_parameter(spec.name, spec.default, descriptor).value
            self.p[spec.name] = spec.validate(name, value)

    @classmethod
    def help_params(cls) -> tuple[Param, ...]:
        """What ``--help`` lists: PARAMS, and in a subclass the parameters it declares from a model."""
        return cls.PARAMS

    @classmethod
    def check_params(cls, p: dict):
        """Checks of the declared values ``p`` beyond each :class:`Param`'s (ParameterError); the
        launcher runs them before any node starts."""

    def finish(self) -> None:
        """Called once on the way out (end of run, Ctrl-C, shutdown): print summaries here."""


POLL_PERIOD = 0.02  # [s] between the takes of a BatchReader


def reader_name(node_name: str) -> str:
    """The name of ``node_name``'s BatchReader node: hidden (a leading ``_``), so that neither
    ``ros2 node list`` nor ``ros2 param list`` shows it."""
    return f"_{node_name}_reader"


class BatchReader:
    """Subscriptions taken in batches instead of one callback per message.

    They live on a reader node that no executor spins (hidden, :func:`reader_name`); every
    ``POLL_PERIOD`` a timer of ``node`` calls ``on_poll``, which takes everything that came with
    :meth:`take`, and :meth:`close` calls it a last time. Dispatching a message through rclpy's
    executor costs ~40 us of CPU (measured), taking it in a batch ~5-12 us: for the nodes that only
    watch the lockstep loop (sea state, recorder, Rerun bridge), that CPU is what the loop would
    otherwise lose on a 2-core machine.

    A node nobody spins cannot answer a service, so the reader node offers none: no parameter
    services (a ``ros2 param list`` would wait for its answer for ever) and no type description
    service; no /rosout publisher either (it logs nothing).
    """

    def __init__(self, node: Node, on_poll: Callable[[], None]):
        self.node = rclpy.create_node(
            reader_name(node.get_name()), context=node.context, start_parameter_services=False,
            enable_rosout=False,
            parameter_overrides=[Parameter("start_type_description_service", value=False)])
        self.on_poll = on_poll
        node.create_timer(POLL_PERIOD, on_poll)

    def subscribe(self, msg_type, topic: str, qos: QoSProfile, raw: bool = False):
        return self.node.create_subscription(msg_type, topic, _taken_by_batch, qos, raw=raw)

    @staticmethod
    def take(sub) -> list[tuple[Any, dict]]:
        """Every message waiting on ``sub``, oldest first: (message or bytes, message info)."""
        taken = []
        with sub.handle:  # what rclpy's executors do to take a message (internal API of rclpy)
            while (one := sub.handle.take_message(sub.msg_type, sub.raw)) is not None:
                taken.append(one)
        return taken

    def close(self) -> None:
        """Take what is left (unless Ctrl-C has shut ROS down) and drop the reader node."""
        if self.node.context.ok():
            self.on_poll()
        self.node.destroy_node()


def _taken_by_batch(msg) -> None:
    """Never called: no executor spins a BatchReader's node."""


def not_yet_listening(node: Node, publishers: dict, names) -> list[str]:
    """What keeps ``node`` from publishing a run on ``publishers`` (topic -> publisher) without a
    listener missing its first messages: every node in ``names`` must subscribe to one of the
    topics (a follower subscribes to /clock last, so seeing it there means it is on every run
    topic), and each publisher must have matched every subscription the graph shows: the graph
    shows a subscription before our writer matches its reader, and a message published in
    between is lost to it."""
    subscriptions = {topic: node.get_subscriptions_info_by_topic(topic) for topic in publishers}
    listening = {info.node_name for infos in subscriptions.values() for info in infos}
    listening |= {name for name in names if reader_name(name) in listening}  # through its BatchReader
    return [f"node {n}" for n in names if n not in listening] + _unmatched(publishers, subscriptions)


def unmatched(node: Node, publishers: dict) -> list[str]:
    """The topics (topic -> publisher) whose publisher has not matched every subscription the graph shows."""
    return _unmatched(publishers, {topic: node.get_subscriptions_info_by_topic(topic) for topic in publishers})


def _unmatched(publishers: dict, subscriptions: dict) -> list[str]:
    return [f"{topic} to match its {len(subscriptions[topic])} subscribers" for topic, pub in publishers.items()
            if pub.get_subscription_count() < len(subscriptions[topic])]


def message_class(msgtype: str):
    """The generated Python class of ``pkg/msg/Type`` (what a raw subscription or a replay publisher
    needs)."""
    package, name = split_type(msgtype)
    try:
        return getattr(importlib.import_module(f"{package}.msg"), name)
    except (ImportError, AttributeError) as e:
        raise SchemaError(f"{msgtype}: no Python message class installed ({e})") from None


def make_executor():
    """rclpy's EventsExecutor (Jazzy, experimental): several times less overhead per callback
    than the SingleThreadedExecutor, which is what lets the lockstep loop reach 1000s of steps/s."""
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:
        return SingleThreadedExecutor()
    return EventsExecutor()


def print_help(node_name: str, cls: type[TwinNode], doc: str) -> None:
    print(f"{node_name}: {doc.strip().splitlines()[0]}\n")
    print(f"usage: ros2 run oswec_ros {node_name} [--ros-args -p NAME:=VALUE "
          f"| --params-file FILE]\n\nparameters:")
    for spec in cls.help_params():
        print(f"  {spec.name:<24} {spec.default!r:<14} {spec.help}")


# Set in a node's environment by the launcher: the node ends when that process dies.
LAUNCHER_PID = "OSWEC_LAUNCHER_PID"


def die_with_launcher() -> None:
    """A node started by the launcher (``LAUNCHER_PID`` set) gets SIGTERM when the launcher
    dies, even SIGKILLed: an orphan would keep publishing on a ROS domain that the launcher's
    reservation no longer holds, into the next run that takes it."""
    launcher = os.environ.get(LAUNCHER_PID)
    if not launcher or not sys.platform.startswith("linux"):
        return
    import ctypes
    PR_SET_PDEATHSIG = 1
    ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    if os.getppid() != int(launcher):  # it died before we asked
        sys.exit(1)


def run(node_name: str, cls: type[TwinNode], args: list[str] | None = None) -> int:
    """Entry point of a node process: init, spin until done or Ctrl-C, finish, shut down."""
    argv = sys.argv if args is None else args
    if "--help" in argv[1:] or "-h" in argv[1:]:
        print_help(node_name, cls, cls.__doc__ or "")
        return 0
    die_with_launcher()
    # SIGUSR1 prints every thread's stack to the log: the launcher sends it to a node that does not
    # stop within its grace (a rare hang after SIGINT, seen in CI), before it kills the node
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    apply_defaults()
    rclpy.init(args=argv)
    node = executor = code = None
    try:
        try:
            node = cls()
            executor = make_executor()
            executor.add_node(node)
            while rclpy.ok() and not getattr(node, "done", False):
                executor.spin_once(timeout_sec=0.1)
            if rclpy.ok():
                wait_for_acks(node.publishers)
        except ParameterError as e:
            print(f"error: {e}", file=sys.stderr)
            code = 2
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except _rclpy.RCLError:
            if rclpy.ok():  # a real failure; otherwise Ctrl-C came while the node was being built
                traceback.print_exc()
                code = 1
        except Exception:  # noqa: BLE001 - said in full, then the same teardown and a failed status
            traceback.print_exc()
            code = 1
        finally:
            # A second Ctrl-C (or the launcher's stop signal) must not cut the summary short.
            _ignore_interrupts()
            if node is not None:
                node.finish()
    except KeyboardInterrupt:  # a second one while the first was handled (before it was ignored): the
        pass                   # node has finished all the same
    _exit_after_teardown(node_name, int(getattr(node, "exit_code", 0) or 0) if code is None else code,
                         executor, node)


def _ignore_interrupts() -> None:
    """SIGINT ignored from here on, even when one arrives while this is being set (seen in CI: a
    second Ctrl-C within microseconds of the first raised inside ``signal.signal``, and the plant
    never wrote its summary). Once set, a SIGINT already received is not raised either."""
    while True:
        try:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            return
        except KeyboardInterrupt:
            continue


TEARDOWN_GRACE = 3.0  # [s] for rclpy's teardown once the node has finished (its outputs are written)
#: printed before the teardown, with the node's exit status: the launcher reads that status from it
#: when the teardown watchdog had to end the process (:func:`teardown_status`)
TEARDOWN_MARK = "finished; rclpy teardown, exit status"
TEARDOWN_TIMEOUT = "Timeout ("  # how faulthandler's watchdog starts its dump
ACK_TIMEOUT = 5.0     # [s] at the end, for reliable subscribers to acknowledge the last messages


def wait_for_acks(publishers) -> None:
    """Let every reliable subscriber acknowledge what ``publishers`` sent (up to ACK_TIMEOUT each):
    a process that ends at once can take the run's last messages with it, unsent to a reader that
    lags (a recorder on a loaded machine: CI once lost the last 167 steps of an array run so)."""
    for pub in publishers:
        pub.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT))


def _exit_after_teardown(node_name: str, code: int, executor, node) -> None:
    """Tear rclpy down and end the process with ``code``. The node's outputs (summary, bag, logs)
    are written by now; rclpy's teardown has hung in CI and in 1 of 60 short runs here (a Fast DDS
    deadlock inside ``destroy_node`` that holds the GIL, so no Python thread can act). faulthandler's
    watchdog, a C thread that needs no GIL, ends the process after TEARDOWN_GRACE with every thread's
    stack in the log and status 1; the line printed before it (:data:`TEARDOWN_MARK`) keeps the
    node's own status, which the launcher reads (:func:`teardown_status`). The interpreter's own
    finalisation (where such hangs also happen) is skipped."""
    print(f"[INFO] {node_name}: {TEARDOWN_MARK} {code}", file=sys.stderr, flush=True)
    faulthandler.dump_traceback_later(TEARDOWN_GRACE, exit=True)
    if executor is not None:  # its threads end before the node goes (a hang at exit otherwise)
        executor.shutdown(timeout_sec=2.0)
    if node is not None:
        node.destroy_node()
    rclpy.try_shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


def teardown_status(returncode: int | None, log: str) -> tuple[int | None, bool]:
    """A node process's exit status, and whether its rclpy teardown hung: status 1 after the
    teardown watchdog's dump is the status the node had when it finished (:data:`TEARDOWN_MARK`)."""
    at = log.rfind(TEARDOWN_MARK)
    if returncode != 1 or at < 0 or TEARDOWN_TIMEOUT not in log[at:]:
        return returncode, False
    status = log[at + len(TEARDOWN_MARK):].split(maxsplit=1)[0]
    return (int(status), True) if status.lstrip("-").isdigit() else (returncode, False)
