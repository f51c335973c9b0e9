"""sea_state node: builds the wave field and publishes it.

The sea state is a :class:`oswec_ros.config.WaveSpec`: its fields are the node's
``wave.*`` parameters (``wave.kind``, ``wave.hs``, ``wave.tp``, ...; see ``--help``).

Publishes ``/wave_spectrum`` (WaveSpectrum) once, transient-local, so late
joiners get it; then ``/sea_state`` (SeaState) at every step of ``/clock``,
the simulation time owned by ``flap_dynamics``. It takes ``/clock`` in batches
(every ``POLL_PERIOD``, 20 ms of wall time) and computes their sea states
together: the lockstep loop does not wait for this node, and on a 2-core
machine the CPU it saves is the loop's.
"""

from __future__ import annotations

from rosgraph_msgs.msg import Clock

from oswec_interfaces.msg import SeaState, WaveSpectrum

from ..config import WaveSpec
from ..power import incident_energy_flux
from .base import LATCHED_QOS, STEP_QOS, BatchReader, TwinNode, run
from .convert import from_time, sea_state_msgs, wave_to_msg
from .params import DEVICE_PARAM, DT_PARAM, declare_model, load_device_param, model_params

NAME = "sea_state"


class SeaStateNode(TwinNode):
    """Publishes the wave field (/wave_spectrum, once) and the sea at the flap (/sea_state)."""

    PARAMS = (DEVICE_PARAM, DT_PARAM)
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
        self.last_step, self.missed, self.published = None, 0, 0
        self.spectrum_pub = self.create_publisher(WaveSpectrum, "/wave_spectrum", LATCHED_QOS)
        self.sea_pub = self.create_publisher(SeaState, "/sea_state", STEP_QOS)
        flux = incident_energy_flux(self.wave, water_depth=device.water_depth, rho=device.hydro.rho,
                           g=device.hydro.g)
        self.spectrum_pub.publish(wave_to_msg(self.wave, flux))
        self.reader = BatchReader(self, self.on_poll)
        self.clock_sub = self.reader.subscribe(Clock, "/clock", STEP_QOS)
        self.get_logger().info(f"{self.wave.kind} sea: Hs {self.wave.hs} m, Tp {self.wave.tp} s, "
                               f"{len(self.wave.omega)} components, J {flux / 1e3:.2f} kW/m")

    def on_poll(self) -> None:
        self.on_clocks([msg for msg, _ in BatchReader.take(self.clock_sub)])

    def on_clocks(self, clocks: list[Clock]) -> None:
        """Publish the sea state of each step in ``clocks`` (in the order they came)."""
        times = [from_time(msg.clock) for msg in clocks]
        if not times:
            return
        steps = [int(round(t / self.dt)) for t in times]
        for step in steps:
            if self.last_step is not None and step > self.last_step + 1:
                self.missed += step - self.last_step - 1  # a /clock we never got: no sea state for it
            self.last_step = step
        for msg in sea_state_msgs(self.wave, steps, times):
            self.sea_pub.publish(msg)
        self.published += len(steps)

    def finish(self) -> None:
        self.reader.close()  # the last steps' clocks may still be waiting
        if self.missed:
            self.get_logger().error(f"MISSED {self.missed} /clock steps (this node fell behind the run): "
                                    f"no /sea_state for them; published {self.published}")


NODE_CLASS = SeaStateNode


def main(args=None) -> int:
    return run(NAME, SeaStateNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
