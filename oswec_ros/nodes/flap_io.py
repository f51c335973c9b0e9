"""The plant node's ROS side (:mod:`oswec_ros.nodes.flap_dynamics`): its parameters, its
publishers, what it waits for before a run starts, and what it writes at the end.

Why the plant publishes /sea_state, not the sea_state node: every process woken at every step
competes on a 2-core machine with the lockstep loop's two (measured: the sea_state node taking
the steps' stamps cost the loop ~25 % of its rate); the plant has the wave from /wave_spectrum
already, and publishes the sea after the flap state, while the controller computes.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

from rosgraph_msgs.msg import Clock

from oswec_interfaces.msg import FlapState, PowerReport, SeaState

from ..record.schema import flap_topic
from ..spec import DEFAULT_SETTINGS
from ..waves import SeaAtSteps
from .base import STEP_QOS, Param, not_yet_listening, one_of, positive, unmatched
from .convert import StepMessages
from .params import (ARRAY_PARAM, DEVICE_PARAM, DT_PARAM, HYDRO_CACHE_PARAM, RUN_ID_PARAM, STROKE_LIMIT_PARAM,
                     TORQUE_LIMIT_PARAM, load_array_hydro_param, load_array_param, load_device_param,
                     load_hydro_param, plant_limits)

PTO_TOPIC = "/pto_command"

FLAP_PARAMS = (
    DEVICE_PARAM, ARRAY_PARAM, DT_PARAM, RUN_ID_PARAM, HYDRO_CACHE_PARAM, TORQUE_LIMIT_PARAM, STROKE_LIMIT_PARAM,
    Param("duration", DEFAULT_SETTINGS.duration, "simulated time [s]", positive, "> 0 [s]"),
    Param("mode", "lockstep", "lockstep | realtime", one_of("lockstep", "realtime"), "'lockstep' or 'realtime'"),
    Param("command_timeout", 2.0, "wall time to wait for a PTO command [s]", positive, "> 0 [s]"),
    Param("fallback", "zero", "torque when no command came: zero | hold", one_of("zero", "hold"), "'zero' or 'hold'"),
    Param("startup_timeout", 60.0, "wall time to wait for the other nodes [s]", positive, "> 0 [s]"),
    Param("summary_path", "", "write the run summary here (JSON); empty = don't"),
    Param("output_path", "", "write the time series here (NetCDF); empty = don't"),
    Param("realtime_priority", 50, "realtime mode: SCHED_FIFO priority 1-99 for the stepping "
          "threads (0 = normal scheduling)", lambda v: 0 <= v <= 99, "0-99"),
    Param("wait_for", ["pto_controller"],
          "nodes that must be subscribed to /clock or /flap_state before the run starts"),
)


def load_plant(p: dict) -> tuple:
    """(device, hydro, each flap's limits, flap numbers) of the plant's parameters ``p``; the flap
    numbers in topic names are None (the single flap: /flap_state) or 1..N (/flap_N/flap_state)."""
    array = load_array_param(p["array"])
    device = array.device if array else load_device_param(p["device"])
    limits = [plant_limits(p, pto) for pto in (array.ptos if array else [device.pto])]
    hydro = load_array_hydro_param(array, p["hydro_cache"]) if array else load_hydro_param(device, p["hydro_cache"])
    return device, hydro, limits, list(range(1, array.n_flaps + 1)) if array else [None]


class PlantPublishers:
    """/clock and /sea_state once, /flap_state and /power per flap (``flaps``: None, the single
    flap's topics, or 1..N: /flap_N/flap_state, ...)."""

    def __init__(self, node, flaps: list):
        self.clock = node.create_publisher(Clock, "/clock", STEP_QOS)
        self.states = [node.create_publisher(FlapState, flap_topic("/flap_state", f), STEP_QOS) for f in flaps]
        self.powers = [node.create_publisher(PowerReport, flap_topic("/power", f), STEP_QOS) for f in flaps]
        self.sea = node.create_publisher(SeaState, "/sea_state", STEP_QOS)
        self.messages, self.sea_at = [], None  # set by begin

    def begin(self, run_id: str, wave, dt: float) -> None:
        """The run's messages: each flap's, and the sea at the flap at each step of ``dt`` [s]."""
        self.messages = [StepMessages(run_id, wave) for _ in self.states]
        self.sea_at = SeaAtSteps(wave, dt)

    def publish(self, outputs, readings) -> None:
        # the states first: the controllers' answers to them are the lockstep loop's critical path
        for pub, messages, out in zip(self.states, self.messages, outputs):
            pub.publish(messages.flap_state(out))
        self.clock.publish(self.messages[0].clock_at(outputs[0].t))
        for pub, messages, reading, out in zip(self.powers, self.messages, readings, outputs):
            pub.publish(messages.power_report(reading, out))
        self.sea.publish(self.messages[0].sea_state(outputs[0], *self.sea_at.at(outputs[0].step)))


def controllers(node, flap) -> list[str]:
    """The nodes publishing the PTO commands of ``flap`` (None or 1..N, as in topic names)."""
    return [info.node_name for info in node.get_publishers_info_by_topic(flap_topic(PTO_TOPIC, flap))]


def two_controllers(node, flap) -> str:
    names, topic = controllers(node, flap), flap_topic(PTO_TOPIC, flap)
    return (f"{len(names)} publishers of {topic} (nodes {', '.join(sorted(names))}): the plant takes "
            "a flap's commands from one controller only; stop all but one")


def missing_peers(node) -> list[str]:
    """What the plant ``node`` waits for: the sea, one controller listening to each /flap_state,
    its ``wait_for`` nodes, subscribers its publishers have not matched yet."""
    pubs = node.pubs
    missing = [] if node.wave_msg is not None else ["/wave_spectrum (sea_state)"]
    for i, f in enumerate(node.flaps):
        topic, found = flap_topic(PTO_TOPIC, f), controllers(node, f)
        if not found:
            missing.append(f"a {topic} publisher (pto_controller or your controller)")
        elif len(found) > 1:
            node.get_logger().error(two_controllers(node, f), throttle_duration_sec=5.0)
            missing.append(f"one controller on {topic}, not {len(found)}")
        elif node.command_subs[i].get_publisher_count() < 1:  # graph first, match later: step 0's answer
            missing.append(f"{topic} to match its publisher")   # would be lost in between
        missing += not_yet_listening(node, {flap_topic("/flap_state", f): pubs.states[i]}, found)
    first = node.flaps[0]  # listening: on a run topic (a follower subscribes to those last)
    missing += not_yet_listening(node, {"/clock": pubs.clock, flap_topic("/flap_state", first): pubs.states[0]},
                                 node.p["wait_for"])
    missing += unmatched(node, {flap_topic("/power", f): pub for f, pub in zip(node.flaps, pubs.powers)}
                         | {"/sea_state": pubs.sea})
    return missing


def still_waiting(node) -> bool:
    """Whether the plant ``node`` still waits for :func:`missing_peers` (said every 5 s); past its
    ``startup_timeout`` it gives up: done, exit status 3."""
    missing = missing_peers(node)
    if missing:
        waiting = ", ".join(missing)
        node.get_logger().info(f"waiting for {waiting}", throttle_duration_sec=5.0)
        if time.monotonic() - node.started > node.p["startup_timeout"]:
            node.get_logger().error(f"gave up after {node.p['startup_timeout']} s waiting for {waiting}")
            node.exit_code, node.done = 3, True
    return bool(missing)


def reject_unreadable(node, i: int, error: Exception) -> None:
    """Flap ``i``'s (from 0) command was unreadable: rejected (in the run's faults once it runs)."""
    topic = flap_topic(PTO_TOPIC, node.flaps[i])
    node.gate.reject(topic)
    if node.policy is not None:
        node.policy.on_command(node.policy.outputs[i].step, f"unreadable {topic} message: {error}",
                               time.monotonic(), flap=i)
    node.get_logger().error(f"rejected a {topic} message: {error}", throttle_duration_sec=5.0)


def request_realtime_priority(node, priority: int) -> None:
    """SCHED_FIFO at ``priority``, so that load does not delay the ticks; later threads (the
    executor's) inherit it."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, OSError) as e:
        node.get_logger().warning(f"no real-time scheduling ({e}); ticks may jitter under load")


def write_outputs(policy, p: dict, logger) -> None:
    """The run's summary (logged, and as JSON at ``summary_path``) and its time series (NetCDF at
    ``output_path``), from the stepping ``policy`` (None: the run never started)."""
    if policy is None or policy.steps_done == 0:
        return logger.error("no step was completed: no summary")
    try:
        result, summary = policy.outcome()
    except ValueError as e:  # e.g. a run ended after a step or two: too short to summarise
        return logger.error(f"no summary: {e}")
    logger.info("\n" + summary.text())
    if p["summary_path"]:
        Path(p["summary_path"]).write_text(json.dumps(summary.as_dict(), indent=2))
    if p["output_path"]:
        result.to_netcdf(p["output_path"])
