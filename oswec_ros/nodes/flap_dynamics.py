"""flap_dynamics node: the plant. Owns simulation time, steps the flap's Cummins equation, meters the power.

Publishes ``/flap_state``, ``/clock``, ``/power`` (PowerReport: the plant's power meter, whatever
the controller) and ``/sea_state`` (the sea at the flap: elevation and ramp of the wave it steps
in) every step; listens to ``/wave_spectrum`` (sea_state) and ``/pto_command`` (one
controller: pto_controller or any node speaking the lockstep protocol of docs/control.md). When to
step, with which command, and what is a fault is :class:`oswec_ros.stepping.SteppingPolicy`; this
node maps it onto subscriptions, a timer, publishers.

The run starts once the sea is known and exactly one node publishes ``/pto_command`` and listens
to ``/flap_state``; a second command publisher blocks the start, and a second command for one
step ends the run (incomplete, *refused*): two controllers would race for the flap.

An array (parameter ``array``): N coupled flaps, each with its own topics in its namespace
(``/flap_1/flap_state``, ``/flap_1/pto_command``, ``/flap_1/power``, ...) and its own controller
(a pto_controller started in namespace ``/flap_1``); one /clock. A step is taken once every
flap's command for it is in (lockstep).

Why the plant publishes /sea_state, not the sea_state node: every process woken at every step
competes on a 2-core machine with the lockstep loop's two (measured: the sea_state node taking
the steps' stamps cost the loop ~25 % of its rate); the plant has the wave from /wave_spectrum
already, and publishes the sea after the flap state, while the controller computes.
"""

import json
import os
import time
from pathlib import Path

from rosgraph_msgs.msg import Clock

from oswec_interfaces.msg import FlapState, PowerReport, PtoCommand, SeaState, WaveSpectrum

from ..record.schema import flap_topic
from ..stepping import Advance, SteppingPolicy
from ..waves import SeaAtSteps
from .base import (LATCHED_READER_QOS, STEP_QOS, Param, TwinNode, not_yet_listening, one_of, positive,
                   run, unmatched)
from .convert import PTO_COMMAND, RunGate, StepMessages, admit_spectrum, command_from_msg, wave_from_msg
from .wire import Reader, WireError
from .params import (ARRAY_PARAM, DEVICE_PARAM, DT_PARAM, HYDRO_CACHE_PARAM, RUN_ID_PARAM, STROKE_LIMIT_PARAM,
                     TORQUE_LIMIT_PARAM, load_array_hydro_param, load_array_param, load_device_param,
                     load_hydro_param, plant_limits)

NAME = "flap_dynamics"
PTO_TOPIC = "/pto_command"
POLL_PERIOD = 0.005  # [s] the start's checks; lockstep: the command watchdog and fallback steps


class FlapDynamicsNode(TwinNode):
    """Steps the flap (Cummins equation) and publishes /clock and /flap_state."""

    PARAMS = (DEVICE_PARAM, ARRAY_PARAM, DT_PARAM, RUN_ID_PARAM, HYDRO_CACHE_PARAM, TORQUE_LIMIT_PARAM, STROKE_LIMIT_PARAM,
        Param("duration", 400.0, "simulated time [s]", positive, "> 0 [s]"),
        Param("mode", "lockstep", "lockstep | realtime", one_of("lockstep", "realtime"),
              "'lockstep' or 'realtime'"),
        Param("command_timeout", 2.0, "wall time to wait for a PTO command [s]", positive, "> 0 [s]"),
        Param("fallback", "zero", "torque when no command came: zero | hold", one_of("zero", "hold"),
              "'zero' or 'hold'"),
        Param("startup_timeout", 60.0, "wall time to wait for the other nodes [s]", positive, "> 0 [s]"),
        Param("summary_path", "", "write the run summary here (JSON); empty = don't"),
        Param("output_path", "", "write the time series here (NetCDF); empty = don't"),
        Param("realtime_priority", 50, "realtime mode: SCHED_FIFO priority 1-99 for the stepping "
              "threads (0 = normal scheduling)", lambda v: 0 <= v <= 99, "0-99"),
        Param("wait_for", ["pto_controller"],
              "nodes that must be subscribed to /clock or /flap_state before the run starts"),
    )

    def __init__(self):
        super().__init__(NAME)
        array = load_array_param(self.p["array"])
        self.device = array.device if array else load_device_param(self.p["device"])
        self.limits = [plant_limits(self.p, pto) for pto in (array.ptos if array else [self.device.pto])]
        self.hydro = (load_array_hydro_param(array, self.p["hydro_cache"]) if array
                      else load_hydro_param(self.device, self.p["hydro_cache"]))
        # flap numbers in topic names: None (the single flap: /flap_state) or 1..N (/flap_i/flap_state)
        self.flaps = list(range(1, array.n_flaps + 1)) if array else [None]
        self.dt, self.mode, self.n_steps = self.p["dt"], self.p["mode"], round(self.p["duration"] / self.p["dt"])
        self.clock_pub = self.create_publisher(Clock, "/clock", STEP_QOS)
        self.state_pubs = [self.create_publisher(FlapState, flap_topic("/flap_state", f), STEP_QOS) for f in self.flaps]
        self.power_pubs = [self.create_publisher(PowerReport, flap_topic("/power", f), STEP_QOS) for f in self.flaps]
        self.sea_pub = self.create_publisher(SeaState, "/sea_state", STEP_QOS)
        self.create_subscription(WaveSpectrum, "/wave_spectrum", self.on_wave, LATCHED_READER_QOS)
        # commands as bytes, read by nodes/wire.py (rclpy's conversion costs ~15 us on the critical path)
        self.command_subs = [self.create_subscription(PtoCommand, flap_topic(PTO_TOPIC, f),
                                                      lambda data, i=i: self.on_command(data, i), STEP_QOS, raw=True)
                             for i, f in enumerate(self.flaps)]
        self.command_readers = [Reader(PTO_COMMAND) for _ in self.flaps]
        self.done, self.policy, self.wave_msg = False, None, None  # policy: a SteppingPolicy once running
        self.gate = RunGate(self.p["run_id"])  # by hand (no run_id): the first spectrum's run
        self.started = time.monotonic()
        if self.mode == "realtime" and self.p["realtime_priority"]:
            self._request_realtime_priority()
        self.timer = self.create_timer(POLL_PERIOD, self.on_timer)
        self.step_timer = None  # realtime: one step per dt, from step 0's tick (created then)

    def _request_realtime_priority(self) -> None:
        """SCHED_FIFO, so that load does not delay the ticks; later threads (the executor's) inherit it."""
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.p["realtime_priority"]))
        except (PermissionError, OSError) as e:
            self.get_logger().warning(f"no real-time scheduling ({e}); ticks may jitter under load")

    def on_wave(self, msg: WaveSpectrum) -> None:  # (another run's is counted, also once running)
        if admit_spectrum(self.gate, msg, self.get_logger()) and self.policy is None:
            self.wave_msg = msg

    def missing_peers(self) -> list[str]:
        """The sea, one controller listening to /flap_state, ``wait_for`` nodes, subscribers our
        publishers have not matched yet."""
        missing = [] if self.wave_msg is not None else ["/wave_spectrum (sea_state)"]
        for i, f in enumerate(self.flaps):
            topic, controllers = flap_topic(PTO_TOPIC, f), self.controllers(i)
            if not controllers:
                missing.append(f"a {topic} publisher (pto_controller or your controller)")
            elif len(controllers) > 1:
                self.get_logger().error(self.two_controllers(i), throttle_duration_sec=5.0)
                missing.append(f"one controller on {topic}, not {len(controllers)}")
            elif self.command_subs[i].get_publisher_count() < 1:  # graph first, match later: step 0's answer
                missing.append(f"{topic} to match its publisher")   # would be lost in between
            missing += not_yet_listening(self, {flap_topic("/flap_state", f): self.state_pubs[i]}, controllers)
        first = self.flaps[0]  # listening: on a run topic (a follower subscribes to those last)
        missing += not_yet_listening(self, {"/clock": self.clock_pub, flap_topic("/flap_state", first):
                                            self.state_pubs[0]}, self.p["wait_for"])
        missing += unmatched(self, {flap_topic("/power", f): pub for f, pub in zip(self.flaps, self.power_pubs)}
                             | {"/sea_state": self.sea_pub})
        return missing

    def controllers(self, i: int = 0) -> list[str]:
        """The nodes publishing flap ``i``'s (from 0) PTO commands."""
        return [info.node_name for info in self.get_publishers_info_by_topic(flap_topic(PTO_TOPIC, self.flaps[i]))]

    def two_controllers(self, i: int) -> str:
        names, topic = self.controllers(i), flap_topic(PTO_TOPIC, self.flaps[i])
        return (f"{len(names)} publishers of {topic} (nodes {', '.join(sorted(names))}): the plant takes "
                "a flap's commands from one controller only; stop all but one")

    def try_start(self) -> None:
        missing = self.missing_peers()
        if missing:
            waiting = ", ".join(missing)
            self.get_logger().info(f"waiting for {waiting}", throttle_duration_sec=5.0)
            if time.monotonic() - self.started > self.p["startup_timeout"]:
                self.get_logger().error(f"gave up after {self.p['startup_timeout']} s waiting for {waiting}")
                self.exit_code, self.done = 3, True
            return
        rules = {name: self.p[name] for name in ("mode", "command_timeout", "fallback")}
        wave = wave_from_msg(self.wave_msg)
        self.sea = SeaAtSteps(wave, self.dt)
        self.policy = SteppingPolicy(self.hydro, wave, self.dt, self.n_steps,
                                     now=time.monotonic(), run_id=self.gate.run_id,
                                     foreign=self.gate.foreign, limits=self.limits,
                                     energy_flux=self.wave_msg.energy_flux, width=self.device.flap.width, **rules)
        self.messages = [StepMessages(self.gate.run_id, wave) for _ in self.flaps]
        flaps = f" of {len(self.flaps)} flaps" if self.flaps[0] else ""
        self.get_logger().info(f"{self.mode} run{flaps}: {self.n_steps} steps of {self.dt} s")
        self.publish(self.policy.begin(time.monotonic()))

    def publish(self, outputs) -> None:
        # the states first: the controllers' answers to them are the lockstep loop's critical path
        for pub, messages, out in zip(self.state_pubs, self.messages, outputs):
            pub.publish(messages.flap_state(out))
        self.clock_pub.publish(self.messages[0].clock_at(outputs[0].t))
        for pub, messages, reading, out in zip(self.power_pubs, self.messages, self.policy.readings, outputs):
            pub.publish(messages.power_report(reading, out))
        self.sea_pub.publish(self.messages[0].sea_state(outputs[0], *self.sea.at(outputs[0].step)))

    def apply(self, step: Advance | None) -> bool:
        """Publish a step's state (the last too, for the recorders); True while the run goes on."""
        if step is not None:
            if step.fallback:
                self.get_logger().warning(step.fallback, throttle_duration_sec=2.0)
            self.publish(step.outputs)
            self.done = step.last
        return step is not None and not self.done

    def on_command(self, data: bytes, i: int = 0) -> None:
        """Flap ``i``'s (from 0) command, as its bytes."""
        topic = flap_topic(PTO_TOPIC, self.flaps[i])
        try:
            msg = self.command_readers[i].read(data)
        except WireError as e:  # a command, unreadable: rejected (in the run's faults once it runs)
            self.gate.reject(topic)
            if self.policy is not None:
                self.policy.on_command(self.policy.outputs[i].step, f"unreadable {topic} message: {e}",
                                       time.monotonic(), flap=i)
            self.get_logger().error(f"rejected a {topic} message: {e}", throttle_duration_sec=5.0)
            return
        if self.gate.admit(topic, msg.run_id) and self.policy is not None:
            state = self.policy.outputs[i]
            try:
                cmd = command_from_msg(msg, state if msg.step == state.step else None)
            except ValueError as e:
                cmd = str(e)  # the policy counts it as rejected
            self.apply(self.policy.on_command(msg.step, cmd, time.monotonic(), msg.control_law,
                                              dict(zip(msg.gain_names, msg.gain_values)), flap=i))
            if self.policy.finished and not self.done:  # refused: two controllers
                self.get_logger().error(f"run ended: {self.policy.refused[-1]} ({self.two_controllers(i)})")
                self.done = True

    def on_timer(self) -> None:
        # done: finished or gave up (in one process a tick queued before the node was taken down
        # may still run, on a node whose handle is gone); once the step timer runs, a tick of this
        # one queued before it was cancelled is ignored
        if self.done or self.step_timer is not None:
            return None
        if self.policy is None:
            return self.try_start()
        if self.mode == "realtime" and not self.policy.waits_for_start(time.monotonic()):
            # The steps' wall-clock grid starts at step 0's tick, now. (A periodic timer from the
            # start would put a late step 0, the set-up overrunning a tick, on its grid: a short
            # first interval, 47-93 ms measured.)
            self.timer.cancel()
            self.step_timer = self.create_timer(self.dt, self.on_step_tick)
        self.advance()

    def on_step_tick(self) -> None:
        if not self.done:
            self.advance()

    def advance(self) -> None:
        """The policy's tick: the steps it takes now, published."""
        for _ in range(self.policy.steps_per_tick):
            connected = [self.count_publishers(flap_topic(PTO_TOPIC, f)) > 0 for f in self.flaps]
            if not self.apply(self.policy.on_tick(time.monotonic(), connected)):
                return

    def finish(self) -> None:
        if self.gate.text():
            self.get_logger().warning(self.gate.text())
        if self.policy is None or self.policy.steps_done == 0:
            return self.get_logger().error("no step was completed: no summary")
        try:
            result, summary = self.policy.outcome()
        except ValueError as e:  # e.g. a run ended after a step or two: too short to summarise
            return self.get_logger().error(f"no summary: {e}")
        self.get_logger().info("\n" + summary.text())
        if self.p["summary_path"]:
            Path(self.p["summary_path"]).write_text(json.dumps(summary.as_dict(), indent=2))
        if self.p["output_path"]:
            result.to_netcdf(self.p["output_path"])


NODE_CLASS = FlapDynamicsNode


def main(args=None) -> int:
    return run(NAME, FlapDynamicsNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
