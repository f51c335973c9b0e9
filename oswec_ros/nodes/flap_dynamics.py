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
flap's command for it is in (lockstep). Its parameters, publishers, start checks and outputs:
:mod:`oswec_ros.nodes.flap_io`.
"""

import time

from oswec_interfaces.msg import PtoCommand, WaveSpectrum

from ..record.schema import flap_topic
from ..stepping import Advance, SteppingPolicy
from .base import LATCHED_READER_QOS, STEP_QOS, TwinNode, run
from .convert import PTO_COMMAND, RunGate, admit_spectrum, command_from_msg, wave_from_msg
from .flap_io import (FLAP_PARAMS, PTO_TOPIC, PlantPublishers, load_plant, reject_unreadable,
                      request_realtime_priority, still_waiting, two_controllers, write_outputs)
from .wire import Reader, WireError

NAME = "flap_dynamics"
POLL_PERIOD = 0.005  # [s] the start's checks; lockstep: the command watchdog and fallback steps


class FlapDynamicsNode(TwinNode):
    """Steps the flap (Cummins equation) and publishes /clock and /flap_state."""

    PARAMS = FLAP_PARAMS

    def __init__(self):
        super().__init__(NAME)
        self.device, self.hydro, self.limits, self.flaps = load_plant(self.p)
        self.dt, self.mode, self.n_steps = self.p["dt"], self.p["mode"], round(self.p["duration"] / self.p["dt"])
        self.pubs = PlantPublishers(self, self.flaps)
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
            request_realtime_priority(self, self.p["realtime_priority"])
        self.timer = self.create_timer(POLL_PERIOD, self.on_timer)
        self.step_timer = None  # realtime: one step per dt, from step 0's tick (created then)

    def on_wave(self, msg: WaveSpectrum) -> None:  # (another run's is counted, also once running)
        if admit_spectrum(self.gate, msg, self.get_logger()) and self.policy is None:
            self.wave_msg = msg

    def try_start(self) -> None:
        if still_waiting(self):
            return
        rules = {name: self.p[name] for name in ("mode", "command_timeout", "fallback")}
        wave = wave_from_msg(self.wave_msg)
        self.policy = SteppingPolicy(self.hydro, wave, self.dt, self.n_steps,
                                     now=time.monotonic(), run_id=self.gate.run_id,
                                     foreign=self.gate.foreign, limits=self.limits,
                                     energy_flux=self.wave_msg.energy_flux, width=self.device.flap.width, **rules)
        self.pubs.begin(self.gate.run_id, wave, self.dt)
        flaps = f" of {len(self.flaps)} flaps" if self.flaps[0] else ""
        self.get_logger().info(f"{self.mode} run{flaps}: {self.n_steps} steps of {self.dt} s")
        self.pubs.publish(self.policy.begin(time.monotonic()), self.policy.readings)

    def apply(self, step: Advance | None) -> bool:
        """Publish a step's state (the last too, for the recorders); True while the run goes on."""
        if step is not None:
            if step.fallback:
                self.get_logger().warning(step.fallback, throttle_duration_sec=2.0)
            self.pubs.publish(step.outputs, self.policy.readings)
            self.policy.sent(time.monotonic())
            self.done = step.last
        return step is not None and not self.done

    def on_command(self, data: bytes, i: int = 0) -> None:
        """Flap ``i``'s (from 0) command, as its bytes."""
        topic = flap_topic(PTO_TOPIC, self.flaps[i])
        try:
            msg = self.command_readers[i].read(data)
        except WireError as e:
            return reject_unreadable(self, i, e)
        if self.gate.admit(topic, msg.run_id) and self.policy is not None:
            state = self.policy.outputs[i]
            try:
                cmd = command_from_msg(msg, state if msg.step == state.step else None)
            except ValueError as e:
                cmd = str(e)  # the policy counts it as rejected
            self.apply(self.policy.on_command(msg.step, cmd, time.monotonic(), msg.control_law,
                                              dict(zip(msg.gain_names, msg.gain_values)), flap=i))
            if self.policy.finished and not self.done:  # refused: two controllers
                self.get_logger().error(f"run ended: {self.policy.refused[-1]} "
                                        f"({two_controllers(self, self.flaps[i])})")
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
        write_outputs(self.policy, self.p, self.get_logger())


NODE_CLASS = FlapDynamicsNode


def main(args=None) -> int:
    return run(NAME, FlapDynamicsNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
