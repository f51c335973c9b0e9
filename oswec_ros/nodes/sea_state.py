"""sea_state node: builds the wave field and publishes it.

The sea state is a :class:`oswec_ros.config.WaveSpec`: its fields are the node's
``wave.*`` parameters (``wave.kind``, ``wave.hs``, ``wave.tp``, ...; see ``--help``).

Publishes ``/wave_spectrum`` (WaveSpectrum) once, transient-local, so late
joiners get it; then ``/sea_state`` (SeaState) at every step of the run, the
steps being those of the plant's ``/power`` (simulation time is owned by
``flap_dynamics``; its ``/clock`` cannot say which run it belongs to, a power
report can: its ``run_id``). Why ``/power`` and not ``/flap_state``: the plant
publishes the flap state first, on the lockstep loop's critical path, and every
reader of a topic costs its writer a delivery (~40-60 us per message measured
here); the power report goes out after it, while the controller computes. It
takes them raw, in batches (every ``POLL_PERIOD``, 20 ms of wall time), reads
only their stamp and run id, and computes their sea states together: the
lockstep loop does not wait for this node, and on a 2-core machine the CPU it
saves is the loop's. The run id is the ``run_id`` parameter, or a new one when
it is empty (it goes out in ``/wave_spectrum``, and the other nodes adopt it).
"""

from __future__ import annotations

import struct

from oswec_interfaces.msg import PowerReport, SeaState, WaveSpectrum

from ..config import WaveSpec
from ..power import incident_energy_flux
from .base import LATCHED_QOS, STEP_QOS, BatchReader, TwinNode, run
from ..messages import new_run_id
from ..record import run_id_of, stamp_ns
from .convert import RunGate, sea_state_msgs, wave_to_msg
from ..record.schema import flap_topic
from .params import ARRAY_PARAM, DEVICE_PARAM, DT_PARAM, RUN_ID_PARAM, declare_model, load_device_param, model_params

NAME = "sea_state"
STEPS_TOPIC = "/power"  # whose messages give the run's steps (their stamps)
MAX_TIME = 2.0**31  # [s] the range of a builtin_interfaces/Time (int32 seconds)


class SeaStateNode(TwinNode):
    """Publishes the wave field (/wave_spectrum, once) and the sea at the flap (/sea_state)."""

    PARAMS = (DEVICE_PARAM, ARRAY_PARAM, DT_PARAM, RUN_ID_PARAM)
    WAVE_PREFIX = "wave."  # the WaveSpec fields: wave.kind, wave.hs, ...

    @classmethod
    def help_params(cls):
        return cls.PARAMS + model_params(WaveSpec, cls.WAVE_PREFIX)

    def __init__(self):
        super().__init__(NAME)
        device = load_device_param(self.p["device"])
        spec = declare_model(self, WaveSpec, self.WAVE_PREFIX)
        self.wave = spec.build(water_depth=device.water_depth)
        self.dt = self.p["dt"]
        self.gate = RunGate(self.p["run_id"] or new_run_id())
        self.last_step, self.missed, self.published = None, 0, 0
        self.spectrum_pub = self.create_publisher(WaveSpectrum, "/wave_spectrum", LATCHED_QOS)
        self.sea_pub = self.create_publisher(SeaState, "/sea_state", STEP_QOS)
        flux = incident_energy_flux(self.wave, water_depth=device.water_depth, rho=device.hydro.rho,
                           g=device.hydro.g)
        self.spectrum_pub.publish(wave_to_msg(self.wave, flux, self.gate.run_id))
        self.reader = BatchReader(self, self.on_poll)
        # the steps' times: the flap's power reports (an array's: flap 1's, every flap steps together)
        self.steps_topic = flap_topic(STEPS_TOPIC, 1 if self.p["array"] else None)
        self.steps_sub = self.reader.subscribe(PowerReport, self.steps_topic, STEP_QOS, raw=True)
        self.get_logger().info(f"run {self.gate.run_id}, {self.wave.kind} sea: Hs {self.wave.hs} m, Tp {self.wave.tp} s, "
                               f"{len(self.wave.omega)} components, J {flux / 1e3:.2f} kW/m")

    def on_poll(self) -> None:
        self.on_step_reports([data for data, _ in BatchReader.take(self.steps_sub)])

    def on_step_reports(self, payloads: list[bytes]) -> None:
        """The serialized power reports taken: this run's go to :meth:`on_times`, the others are counted."""
        times = []
        for data in payloads:
            try:
                run_id, t = run_id_of(data), stamp_ns(data) * 1e-9
            except (ValueError, struct.error):
                self.gate.reject(self.steps_topic)
                continue
            if self.gate.admit(self.steps_topic, run_id):
                times.append(t)
        self.on_times(times)

    def on_times(self, times: list[float]) -> None:
        """Publish the sea state at each simulation time [s] of ``times`` (in the order they came);
        a time that is no step of a run (negative, not finite, beyond what a stamp holds) is counted
        as invalid."""
        valid = [t for t in times if 0 <= t < MAX_TIME]
        for _ in range(len(times) - len(valid)):
            self.gate.reject(self.steps_topic)
        times = valid
        if not times:
            return
        steps = [int(round(t / self.dt)) for t in times]
        for step in steps:
            if self.last_step is not None and step > self.last_step + 1:
                self.missed += step - self.last_step - 1  # a step we never heard of: no sea state for it
            self.last_step = step
        for msg in sea_state_msgs(self.wave, steps, times, self.gate.run_id):
            self.sea_pub.publish(msg)
        self.published += len(steps)

    def finish(self) -> None:
        self.reader.close()  # the last steps' clocks may still be waiting
        if self.missed:
            self.get_logger().error(f"MISSED {self.missed} steps (this node fell behind the run): "
                                    f"no /sea_state for them; published {self.published}")
        if self.gate.text():
            self.get_logger().warning(self.gate.text())


NODE_CLASS = SeaStateNode


def main(args=None) -> int:
    return run(NAME, SeaStateNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
