"""flap_dynamics node: the plant. Owns simulation time, steps the flap's Cummins equation, meters the power.

Publishes ``/flap_state``, ``/clock`` and ``/power`` (PowerReport: the plant's power meter, whatever
the controller) every step; listens to ``/wave_spectrum`` (sea_state) and ``/pto_command`` (one
controller: pto_controller or any node speaking the lockstep protocol of docs/control.md). When to
step, with which command, and what is a fault is :class:`oswec_ros.stepping.SteppingPolicy`; this
node maps it onto subscriptions, a timer, publishers.

The run starts once the sea is known and exactly one node publishes ``/pto_command`` and listens
to ``/flap_state``; a second command publisher blocks the start, and a second command for one
step ends the run (incomplete, *refused*): two controllers would race for the flap.
"""

import json
import math
import os
import time
from pathlib import Path

from rosgraph_msgs.msg import Clock

from oswec_interfaces.msg import FlapState, PowerReport, PtoCommand, WaveSpectrum

from ..stepping import Advance, SteppingPolicy
from .base import LATCHED_READER_QOS, STEP_QOS, Param, TwinNode, non_negative, not_yet_listening, one_of, positive, run
from .convert import RunGate, StepMessages, admit_spectrum, command_from_msg, wave_from_msg
from .params import DEVICE_PARAM, DT_PARAM, HYDRO_CACHE_PARAM, RUN_ID_PARAM, load_device_param, load_hydro_param

NAME = "flap_dynamics"
PTO_TOPIC = "/pto_command"


class FlapDynamicsNode(TwinNode):
    """Steps the flap (Cummins equation) and publishes /clock and /flap_state."""

    PARAMS = (DEVICE_PARAM, DT_PARAM, RUN_ID_PARAM, HYDRO_CACHE_PARAM,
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
        Param("wait_for", ["sea_state", "pto_controller"],
              "nodes that must be subscribed to /clock or /flap_state before the run starts"),
        Param("torque_limit", 0.0, "the PTO machine's torque limit, applied to every command whatever the "
              "controller [N m]; 0 = none (a PTO law's own limit still applies)", non_negative, ">= 0 [N m]"),
    )

    def __init__(self):
        super().__init__(NAME)
        self.device = load_device_param(self.p["device"])
        self.hydro = load_hydro_param(self.device, self.p["hydro_cache"])
        self.dt, self.mode, self.n_steps = self.p["dt"], self.p["mode"], round(self.p["duration"] / self.p["dt"])
        self.clock_pub = self.create_publisher(Clock, "/clock", STEP_QOS)
        self.state_pub = self.create_publisher(FlapState, "/flap_state", STEP_QOS)
        self.power_pub = self.create_publisher(PowerReport, "/power", STEP_QOS)
        self.create_subscription(WaveSpectrum, "/wave_spectrum", self.on_wave, LATCHED_READER_QOS)
        self.create_subscription(PtoCommand, PTO_TOPIC, self.on_command, STEP_QOS)
        self.done, self.policy, self.wave_msg = False, None, None  # policy: a SteppingPolicy once running
        self.gate = RunGate(self.p["run_id"])  # by hand (no run_id): the first spectrum's run
        self.started = time.monotonic()
        if self.mode == "realtime" and self.p["realtime_priority"]:
            self._request_realtime_priority()
        self.create_timer(0.005 if self.mode == "lockstep" else self.dt, self.on_timer)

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
        controllers = self.controllers()
        if not controllers:
            missing.append(f"a {PTO_TOPIC} publisher (pto_controller or your controller)")
        elif len(controllers) > 1:
            self.get_logger().error(self.two_controllers(controllers), throttle_duration_sec=5.0)
            missing.append("one controller, not " + str(len(controllers)))
        missing += not_yet_listening(self, {"/flap_state": self.state_pub}, controllers)
        missing += not_yet_listening(self, {"/clock": self.clock_pub, "/flap_state": self.state_pub},
                                     self.p["wait_for"])
        return missing

    def controllers(self) -> list[str]:
        """The nodes publishing /pto_command."""
        return [info.node_name for info in self.get_publishers_info_by_topic(PTO_TOPIC)]

    @staticmethod
    def two_controllers(names: list[str]) -> str:
        return (f"{len(names)} publishers of {PTO_TOPIC} (nodes {', '.join(sorted(names))}): the plant takes "
                "commands from one controller only; stop all but one")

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
        self.policy = SteppingPolicy(self.hydro, wave_from_msg(self.wave_msg), self.dt, self.n_steps,
                                     now=time.monotonic(), run_id=self.gate.run_id,
                                     foreign=self.gate.foreign, torque_limit=self.p["torque_limit"] or math.inf,
                                     energy_flux=self.wave_msg.energy_flux, width=self.device.flap.width, **rules)
        self.messages = StepMessages(self.gate.run_id)
        self.get_logger().info(f"{self.mode} run: {self.n_steps} steps of {self.dt} s")
        self.publish(self.policy.begin(time.monotonic()))

    def publish(self, out) -> None:
        # the state first: the controller's answer to it is the lockstep loop's critical path
        self.state_pub.publish(self.messages.flap_state(out))
        self.clock_pub.publish(self.messages.clock_at(out.t))
        self.power_pub.publish(self.messages.power_report(self.policy.reading, out))

    def apply(self, step: Advance | None) -> bool:
        """Publish a step's state (the last too, for the recorders); True while the run goes on."""
        if step is not None:
            if step.fallback:
                self.get_logger().warning(step.fallback, throttle_duration_sec=2.0)
            self.publish(step.output)
            self.done = step.last
        return step is not None and not self.done

    def on_command(self, msg: PtoCommand) -> None:
        if self.gate.admit(PTO_TOPIC, msg.run_id) and self.policy is not None:
            try:
                cmd = command_from_msg(msg, self.policy.output if msg.step == self.policy.output.step else None)
            except ValueError as e:
                cmd = str(e)  # the policy counts it as rejected
            self.apply(self.policy.on_command(msg.step, cmd, time.monotonic(), msg.control_law,
                                              dict(zip(msg.gain_names, msg.gain_values))))
            if self.policy.finished and not self.done:  # refused: two controllers
                self.get_logger().error(f"run ended: {self.policy.record.fault_examples['refused'][-1]} "
                                        f"({self.two_controllers(self.controllers())})")
                self.done = True

    def on_timer(self) -> None:
        if self.policy is None:
            return None if self.done else self.try_start()  # done: gave up waiting
        for _ in range(self.policy.steps_per_tick):
            connected = self.count_publishers(PTO_TOPIC) > 0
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
