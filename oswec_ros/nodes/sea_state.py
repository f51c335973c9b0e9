"""sea_state node: builds the wave field and publishes it.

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
from ..power import energy_flux
from .base import LATCHED_QOS, STEP_QOS, BatchReader, Param, TwinNode, non_negative, one_of, positive, run
from .convert import from_time, sea_state_msgs, wave_to_msg
from .params import DEVICE_PARAM, DT_PARAM, load_device_param

NAME = "sea_state"


class SeaStateNode(TwinNode):
    """Publishes the wave field (/wave_spectrum, once) and the sea at the flap (/sea_state)."""

    PARAMS = (
        DEVICE_PARAM, DT_PARAM,
        Param("wave.kind", "irregular", "regular | irregular", one_of("regular", "irregular"),
              "'regular' or 'irregular'"),
        Param("wave.height", 2.5, "regular wave height H [m]", positive, "> 0 [m]"),
        Param("wave.period", 8.0, "regular wave period T [s]", positive, "> 0 [s]"),
        Param("wave.hs", 2.5, "significant wave height [m]", positive, "> 0 [m]"),
        Param("wave.tp", 8.0, "peak period [s]", positive, "> 0 [s]"),
        Param("wave.spectrum", "pm", "pm | jonswap", one_of("pm", "jonswap"), "'pm' or 'jonswap'"),
        Param("wave.gamma", 3.3, "JONSWAP peak enhancement [-]", lambda v: v >= 1, ">= 1"),
        Param("wave.seed", 0, "seed of the random phases", non_negative, ">= 0"),
        Param("wave.n_components", 500, "number of wave components", positive, "> 0"),
        Param("wave.ramp_time", 100.0, "ramp duration [s]", non_negative, ">= 0 [s]"),
        Param("wave.direction", 0.0, "direction [rad], 0 = head seas"),
    )

    def __init__(self):
        super().__init__(NAME)
        device = load_device_param(self.p["device"])
        spec = WaveSpec(**{k.split(".", 1)[1]: v for k, v in self.p.items() if k.startswith("wave.")})
        self.wave = spec.build(water_depth=device.water_depth)
        self.dt = self.p["dt"]
        self.last_step, self.missed, self.published = None, 0, 0
        self.spectrum_pub = self.create_publisher(WaveSpectrum, "/wave_spectrum", LATCHED_QOS)
        self.sea_pub = self.create_publisher(SeaState, "/sea_state", STEP_QOS)
        flux = energy_flux(self.wave, water_depth=device.water_depth, rho=device.hydro.rho,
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
