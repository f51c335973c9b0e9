"""pto_controller node: the PTO control law and the power meter.

Subscribes to ``/flap_state`` (and ``/wave_spectrum`` for laws tuned to the
sea); answers every flap state with a ``/pto_command`` (PtoCommand) from the
control law of its :class:`oswec_ros.config.PtoConfig`, and publishes the power
meter's ``/power`` (PowerReport). A flap state with NaN fields is rejected and
counted.

The PtoConfig's fields are the node's ``pto.*`` parameters (``pto.kind``,
``pto.damping``, ``pto.stiffness``, ``pto.torque_limit``, ``pto.stroke_limit``;
0 = no limit) and their defaults are the device file's ``pto`` block: the twin
runs a device's own PTO unless a parameter overrides it.

The command publisher is created only once the law has what it needs (the sea
state for ``optimal_passive``): ``flap_dynamics`` starts when it sees it.
"""

from __future__ import annotations

from oswec_interfaces.msg import FlapState, PowerReport, PtoCommand, WaveSpectrum

from ..config import PtoConfig
from ..power import PowerMeter, absorbed_power, capture_factor, capture_width
from ..pto import fixed_command, pto_from_config
from .base import LATCHED_QOS, STEP_QOS, TwinNode, run
from .convert import from_time, invalid_flap_state, pto_command_msg, wave_from_msg
from .params import (DEVICE_PARAM, DT_PARAM, HYDRO_CACHE_PARAM, declare_model, load_device_param,
                     load_hydro_param, model_params)

NAME = "pto_controller"


class PtoControllerNode(TwinNode):
    """Answers each /flap_state with a /pto_command and publishes /power."""

    PARAMS = (DEVICE_PARAM, DT_PARAM, HYDRO_CACHE_PARAM)
    PTO_PREFIX = "pto."  # the PtoConfig fields, defaults from the device file

    @classmethod
    def help_params(cls):
        return cls.PARAMS + model_params(PtoConfig, cls.PTO_PREFIX)

    def __init__(self):
        super().__init__(NAME)
        self.device = load_device_param(self.p["device"])
        self.cfg = declare_model(self, PtoConfig, self.PTO_PREFIX, self.device.pto)
        needs_hydro = self.cfg.kind == "optimal_passive" or self.cfg.stroke_limit is not None
        hydro = load_hydro_param(self.device, self.p["hydro_cache"]) if needs_hydro else None
        self.law = pto_from_config(self.cfg, hydro)
        self.needs_sea = self.cfg.kind == "optimal_passive"
        self.wave = None
        self.meter: PowerMeter | None = None
        self.rejected = 0
        self.cmd_pub = None
        self.power_pub = self.create_publisher(PowerReport, "/power", STEP_QOS)
        self.create_subscription(WaveSpectrum, "/wave_spectrum", self.on_wave, LATCHED_QOS)
        self.create_subscription(FlapState, "/flap_state", self.on_flap_state, STEP_QOS)
        if not self.needs_sea:
            self.cmd_pub = self.create_publisher(PtoCommand, "/pto_command", STEP_QOS)
        self.get_logger().info(f"control law {self.law.name} {self.law.gains or ''}")

    def on_wave(self, msg: WaveSpectrum) -> None:
        self.wave = wave_from_msg(msg)
        self.flux = msg.energy_flux
        self.meter = PowerMeter()
        if self.cmd_pub is None:
            fixed_command(self.law, self.wave)  # tune to the sea now, not on the first step
            self.get_logger().info(f"tuned to the sea state: {self.law.gains}")
            self.cmd_pub = self.create_publisher(PtoCommand, "/pto_command", STEP_QOS)

    def on_flap_state(self, msg: FlapState) -> None:
        if self.cmd_pub is None:
            return
        problem = invalid_flap_state(msg)
        if problem:
            self.rejected += 1
            self.get_logger().warning(f"rejected {problem}", throttle_duration_sec=5.0)
            return
        cmd = self.law.command(msg, self.wave)
        out = pto_command_msg(cmd, self.law, msg)
        self.cmd_pub.publish(out)
        if self.meter is not None:
            self.power_pub.publish(self.power_report(msg))

    def power_report(self, msg: FlapState) -> PowerReport:
        power = float(absorbed_power(msg.torque_pto, msg.pitch_rate))
        mean, energy = self.meter.update(from_time(msg.stamp), power)
        return PowerReport(stamp=msg.stamp, step=msg.step, power=power, power_mean=mean, energy=energy,
                           wave_power_per_metre=self.flux, capture_width=capture_width(mean, self.flux),
                           capture_factor=capture_factor(mean, self.flux, self.device.flap.width))

    def finish(self) -> None:
        if self.rejected:
            self.get_logger().warning(f"rejected {self.rejected} invalid flap states")


NODE_CLASS = PtoControllerNode


def main(args=None) -> int:
    return run(NAME, PtoControllerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
