"""flap_dynamics node: owns simulation time and steps the flap's Cummins equation.

Publishes ``/clock`` (rosgraph_msgs/Clock) and ``/flap_state`` (FlapState) at
every step; listens to ``/wave_spectrum`` (the sea, from ``sea_state``) and
``/pto_command`` (from ``pto_controller``). The physics is
:class:`oswec_ros.dynamics.FlapSimulator`, the same one the headless runs use.

Stepping modes
- ``lockstep`` (default): step k -> k+1 only once the PTO command answering
  state k has arrived; as fast as the nodes go; deterministic.
- ``realtime``: one step every ``dt`` of wall-clock time; a command that has not
  arrived by then is counted as late and the last one is held.

Faults: a command that does not come within ``command_timeout`` (or at once,
when no controller is connected) is replaced by the ``fallback`` torque (zero,
or the last command held); every such step is counted, and a restarted
controller rejoins at the next step. Commands with NaN or invalid gains, or for
another step, are rejected and counted.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np
from rosgraph_msgs.msg import Clock

from oswec_interfaces.msg import FlapState, PtoCommand, WaveSpectrum

from .. import pto
from ..dynamics import FlapSimulator
from ..run import RunRecord
from .base import LATCHED_QOS, STEP_QOS, Param, TwinNode, not_yet_listening, one_of, positive, run
from .convert import command_from_msg, flap_state_msg, to_time, wave_from_msg
from .params import DEVICE_PARAM, DT_PARAM, HYDRO_CACHE_PARAM, load_device_param, load_hydro_param

NAME = "flap_dynamics"
PTO_TOPIC = "/pto_command"


class FlapDynamicsNode(TwinNode):
    """Steps the flap (Cummins equation) and publishes /clock and /flap_state."""

    PARAMS = (
        DEVICE_PARAM, DT_PARAM,
        Param("duration", 400.0, "simulated time [s]", positive, "> 0 [s]"),
        Param("mode", "lockstep", "lockstep | realtime", one_of("lockstep", "realtime"),
              "'lockstep' or 'realtime'"),
        Param("command_timeout", 2.0, "wall time to wait for a PTO command [s]", positive, "> 0 [s]"),
        Param("fallback", "zero", "torque when no command came: zero | hold", one_of("zero", "hold"),
              "'zero' or 'hold'"),
        Param("startup_timeout", 60.0, "wall time to wait for the other nodes [s]", positive, "> 0 [s]"),
        Param("summary_path", "", "write the run summary here (JSON); empty = don't"),
        Param("output_path", "", "write the time series here (NetCDF); empty = don't"),
        HYDRO_CACHE_PARAM,
        Param("realtime_priority", 50, "realtime mode: SCHED_FIFO priority 1-99 for the stepping "
              "threads (0 = normal scheduling)", lambda v: 0 <= v <= 99, "0-99"),
        Param("wait_for", ["sea_state", "pto_controller"],
              "nodes that must be subscribed to /clock or /flap_state before the run starts"),
    )

    def __init__(self):
        super().__init__(NAME)
        self.done = False
        self.device = load_device_param(self.p["device"])
        self.hydro = load_hydro_param(self.device, self.p["hydro_cache"])
        self.dt, self.mode = self.p["dt"], self.p["mode"]
        self.n_steps = int(round(self.p["duration"] / self.dt))
        self.clock_pub = self.create_publisher(Clock, "/clock", STEP_QOS)
        self.state_pub = self.create_publisher(FlapState, "/flap_state", STEP_QOS)
        self.create_subscription(WaveSpectrum, "/wave_spectrum", self.on_wave, LATCHED_QOS)
        self.create_subscription(PtoCommand, PTO_TOPIC, self.on_command, STEP_QOS)
        self.sim: FlapSimulator | None = None
        self.wave_msg: WaveSpectrum | None = None
        self.record: RunRecord | None = None
        self.last_cmd = pto.PtoCommand()
        self.pending: dict[int, pto.PtoCommand] = {}
        self.started = time.monotonic()
        self.waiting_since = self.started
        self.last_wait_log = 0.0
        self.tick_times: list[float] = []
        if self.mode == "realtime":
            self._request_realtime_priority()
        self.create_timer(0.005 if self.mode == "lockstep" else self.dt, self.on_timer)

    def _request_realtime_priority(self) -> None:
        """Ask the OS for real-time scheduling, so that other load on the machine does not delay
        the ticks; threads started afterwards (the executor's timer thread) inherit it."""
        prio = self.p["realtime_priority"]
        if prio == 0:
            return
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))
        except (PermissionError, OSError) as e:
            self.get_logger().warning(f"no real-time scheduling ({e}); ticks may jitter under load")

    # ------------------------------------------------------------ start-up
    def on_wave(self, msg: WaveSpectrum) -> None:
        if self.sim is None:
            self.wave_msg = msg

    def missing_peers(self) -> list[str]:
        """What the run still waits for: the sea, a controller, and every node in ``wait_for``
        on a run topic, and our publishers matched to every subscriber (so a recorder misses nothing)."""
        missing = []
        if self.wave_msg is None:
            missing.append("/wave_spectrum (sea_state)")
        if self.count_publishers(PTO_TOPIC) == 0:
            missing.append(f"{PTO_TOPIC} (pto_controller)")
        missing += not_yet_listening(self, {"/clock": self.clock_pub, "/flap_state": self.state_pub},
                                     self.p["wait_for"])
        return missing

    def try_start(self) -> None:
        missing = self.missing_peers()
        now = time.monotonic()
        if missing:
            if now - self.last_wait_log > 5.0:
                self.get_logger().info("waiting for " + ", ".join(missing))
                self.last_wait_log = now
            if now - self.started > self.p["startup_timeout"]:
                self.get_logger().error(f"gave up after {self.p['startup_timeout']} s waiting for "
                                        + ", ".join(missing))
                self.exit_code, self.done = 3, True
            return
        wave = wave_from_msg(self.wave_msg)
        self.sim = FlapSimulator(self.hydro, wave, self.dt)
        self.record = RunRecord(self.hydro, wave, self.dt, mode=self.mode)
        self.get_logger().info(f"{self.mode} run: {self.n_steps} steps of {self.dt} s")
        self.record.append(self.sim.output)
        self.last_heard = time.monotonic()
        self.publish(self.sim.output)

    # ------------------------------------------------------------ stepping
    def publish(self, out) -> None:
        # the state first: the controller's answer is the lockstep loop's critical path, and it
        # can compute while /clock goes out
        self.state_pub.publish(flap_state_msg(out))
        self.clock_pub.publish(Clock(clock=to_time(out.t)))
        self.waiting_since = time.monotonic()

    def advance(self, cmd: pto.PtoCommand) -> None:
        out = self.sim.step(cmd)
        self.last_cmd = cmd
        self.record.append(out)
        self.publish(out)  # the final state too, so recorders and the power meter see every step
        if out.step >= self.n_steps:
            self.end()

    def on_command(self, msg: PtoCommand) -> None:
        if self.sim is None or self.done:
            return
        k = self.sim.step_index
        try:
            cmd = command_from_msg(msg)
        except ValueError as e:
            self.record.count("rejected", f"step {msg.step}: {e}")
            return
        if msg.step != k:
            self.record.count("stale", f"command for step {msg.step} while at step {k}")
            return
        self.record.pto_name = msg.control_law
        self.record.pto_gains = dict(zip(msg.gain_names, msg.gain_values))
        if self.mode == "lockstep":
            self.advance(cmd)
        else:
            self.pending[k] = cmd

    def fallback(self) -> pto.PtoCommand:
        return self.last_cmd if self.p["fallback"] == "hold" else pto.PtoCommand()

    def on_timer(self) -> None:
        if self.done:
            return
        if self.sim is None:
            self.try_start()
        elif self.mode == "lockstep":
            self.lockstep_watchdog()
        else:
            self.realtime_tick()

    def lockstep_watchdog(self) -> None:
        """Fallback steps: at once while no controller is connected, else after the timeout."""
        for _ in range(100):  # bounded, so the executor keeps serving callbacks
            controller_gone = self.count_publishers(PTO_TOPIC) == 0
            timed_out = time.monotonic() - self.waiting_since > self.p["command_timeout"]
            if self.done or not (controller_gone or timed_out):
                return
            why = "no controller connected" if controller_gone else \
                f"no command within {self.p['command_timeout']} s"
            self.advance(self.fault("fallback", f"step {self.sim.step_index}: {why}"))

    def realtime_tick(self) -> None:
        """One step per tick: a missing command is late (the last one held), or, once none came
        for ``command_timeout``, replaced by the fallback. The clock starts with the first
        command, so the loop's one-off start-up latency is not counted as lateness."""
        k = self.sim.step_index
        if k == 0 and 0 not in self.pending and time.monotonic() - self.last_heard < self.p["command_timeout"]:
            return
        self.tick_times.append(time.perf_counter())
        cmd = self.pending.pop(k, None)
        self.pending.clear()
        if cmd is not None:
            self.last_heard = time.monotonic()
        elif time.monotonic() - self.last_heard > self.p["command_timeout"]:
            cmd = self.fault("fallback", f"step {k}: no command for {self.p['command_timeout']} s")
        else:
            self.record.count("late", f"step {k}: command late, holding the last one")
            cmd = self.last_cmd
        self.advance(cmd)

    def fault(self, kind: str, detail: str) -> pto.PtoCommand:
        """Count a fallback step, say so (throttled), and return the fallback command."""
        self.record.count(kind, detail)
        self.get_logger().warning(f"{detail}: applying the {self.p['fallback']} fallback torque",
                                  throttle_duration_sec=2.0)
        return self.fallback()

    # ------------------------------------------------------------- the end
    def end(self) -> None:
        self.done = True

    def finish(self) -> None:
        if self.record is None or len(self.record.outputs) < 2:
            self.get_logger().error("no step was completed: no summary")
            return
        if self.tick_times:
            self.record.jitter = np.diff(self.tick_times) - self.dt
        result = self.record.result()
        summary = self.record.summary(self.sim.step_index >= self.n_steps, result)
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
