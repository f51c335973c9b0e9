"""sea_state node: builds the wave field and publishes it.

The sea state is a :class:`oswec_ros.config.WaveSpec`: its fields are the node's
``wave.*`` parameters (``wave.kind``, ``wave.hs``, ``wave.tp``, ...; see ``--help``).

Publishes ``/wave_spectrum`` (WaveSpectrum) once, transient-local, so late joiners
get it: the components (frequencies, amplitudes, phases), direction, depth, ramp and
the incident energy flux. Everything else follows from it: ``flap_dynamics`` builds
its excitation from this message (the sea the flap feels is exactly this one) and
publishes ``/sea_state`` (the elevation at the flap) at every step. The run id is the
``run_id`` parameter, or a new one when it is empty (it goes out in
``/wave_spectrum``, and the other nodes adopt it).
"""

from __future__ import annotations

from oswec_interfaces.msg import WaveSpectrum

from ..config import WaveSpec
from ..waves import wave_field
from ..messages import new_run_id
from ..power import incident_energy_flux
from .base import LATCHED_QOS, TwinNode, run
from .convert import wave_to_msg
from .params import DEVICE_PARAM, RUN_ID_PARAM, declare_model, load_device_param, model_params

NAME = "sea_state"


class SeaStateNode(TwinNode):
    """Publishes the wave field (/wave_spectrum, once, latched)."""

    PARAMS = (DEVICE_PARAM, RUN_ID_PARAM)  # the device: its water depth, rho and g
    LISTENS_TO_RUN = False  # it takes no step message: the plant need not wait for it
    WAVE_PREFIX = "wave."  # the WaveSpec fields: wave.kind, wave.hs, ...

    @classmethod
    def help_params(cls):
        return cls.PARAMS + model_params(WaveSpec, cls.WAVE_PREFIX)

    def __init__(self):
        super().__init__(NAME)
        device = load_device_param(self.p["device"])
        spec = declare_model(self, WaveSpec, self.WAVE_PREFIX)
        self.wave = wave_field(spec, water_depth=device.water_depth)
        self.run_id = self.p["run_id"] or new_run_id()
        self.spectrum_pub = self.create_publisher(WaveSpectrum, "/wave_spectrum", LATCHED_QOS)
        flux = incident_energy_flux(self.wave, water_depth=device.water_depth, rho=device.hydro.rho,
                                    g=device.hydro.g)
        self.spectrum_pub.publish(wave_to_msg(self.wave, flux, self.run_id))
        self.get_logger().info(f"run {self.run_id}, {self.wave.kind} sea: Hs {self.wave.hs} m, Tp {self.wave.tp} s, "
                               f"{len(self.wave.omega)} components, J {flux / 1e3:.2f} kW/m")


NODE_CLASS = SeaStateNode


def main(args=None) -> int:
    return run(NAME, SeaStateNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
