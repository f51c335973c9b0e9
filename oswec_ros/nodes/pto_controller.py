"""pto_controller node: the PTO control law and the power meter.

Subscribes to ``/flap_state`` (and ``/wave_spectrum`` for laws tuned to the
sea); answers every flap state with a ``/pto_command`` (PtoCommand) from the
control law of its :class:`oswec_ros.config.PtoConfig`, and publishes the power
meter's ``/power`` (PowerReport). A flap state with NaN fields (or one whose
command would not be finite) is rejected and counted; so is an unusable
``/wave_spectrum``. Messages of another run (``run_id``) are ignored and counted.

The PtoConfig's fields are the node's ``pto.*`` parameters (``pto.kind``,
``pto.damping``, ``pto.stiffness``, ``pto.torque_limit``, ``pto.stroke_limit``;
0 = no limit) and their defaults are the device file's ``pto`` block: the twin
runs a device's own PTO unless a parameter overrides it.

During a run, ``pto.kind``, ``pto.damping``, ``pto.stiffness`` and ``pto.torque_limit`` may be
changed (``ros2 param set /pto_controller pto.damping 20000.0``): the new values are checked
by PtoConfig as at start-up (a bad one is refused with the reason), logged, and the law
answers the next /flap_state. Every /pto_command carries its law and gains, so a bag shows
the change at that step. The other parameters are read-only.

The command publisher is created only once the law has what it needs (the sea
state for ``optimal_passive``): ``flap_dynamics`` starts when it sees it.
"""

from __future__ import annotations

import math

from rcl_interfaces.msg import SetParametersResult
from std_msgs.msg import Header

from oswec_interfaces.msg import FlapState, PowerReport, PtoCommand, WaveSpectrum

from ..config import PtoConfig
from ..power import PowerMeter, absorbed_power, capture_factor, capture_width
from ..pto import fixed_command, pto_from_config
from .base import LATCHED_QOS, STEP_QOS, ParameterError, TwinNode, run
from .convert import RunGate, admit_spectrum, invalid_flap_state, pto_command_msg, stamp_of, wave_from_msg
from .params import (DEVICE_PARAM, DT_PARAM, HYDRO_CACHE_PARAM, RUN_ID_PARAM, build_model, declare_model,
                     load_device_param, load_hydro_param, model_params)

NAME = "pto_controller"
DYNAMIC_PTO = ("kind", "damping", "stiffness", "torque_limit")  # PtoConfig fields settable in a run


class PtoControllerNode(TwinNode):
    """Answers each /flap_state with a /pto_command and publishes /power."""

    PARAMS = (DEVICE_PARAM, DT_PARAM, HYDRO_CACHE_PARAM, RUN_ID_PARAM)
    PTO_PREFIX = "pto."  # the PtoConfig fields, defaults from the device file

    @classmethod
    def help_params(cls):
        return cls.PARAMS + model_params(PtoConfig, cls.PTO_PREFIX, dynamic=DYNAMIC_PTO)

    def __init__(self):
        super().__init__(NAME)
        self.device = load_device_param(self.p["device"])
        self.cfg = declare_model(self, PtoConfig, self.PTO_PREFIX, self.device.pto, dynamic=DYNAMIC_PTO)
        self.hydro = None
        self.law = pto_from_config(self.cfg, self._hydro_for(self.cfg))
        self.needs_sea = self.cfg.kind == "optimal_passive"
        self.wave = None
        self.meter: PowerMeter | None = None
        self.rejected = 0
        self.gate = RunGate(self.p["run_id"])
        self.cmd_pub = None
        self.power_pub = self.create_publisher(PowerReport, "/power", STEP_QOS)
        self.create_subscription(WaveSpectrum, "/wave_spectrum", self.on_wave, LATCHED_QOS)
        self.create_subscription(FlapState, "/flap_state", self.on_flap_state, STEP_QOS)
        if not self.needs_sea:
            self.cmd_pub = self.create_publisher(PtoCommand, "/pto_command", STEP_QOS)
        self.get_logger().info(f"control law {self.law.name} {self.law.gains or ''}")
        self.add_on_set_parameters_callback(self.on_set_parameters)

    def _hydro_for(self, cfg: PtoConfig):
        """The hydro data, loaded the first time a law needs it (optimal damping, an end stop)."""
        if self.hydro is None and (cfg.kind == "optimal_passive" or cfg.stroke_limit is not None):
            self.hydro = load_hydro_param(self.device, self.p["hydro_cache"])
        return self.hydro

    def on_set_parameters(self, params) -> SetParametersResult:
        """A new PTO law from ``pto.*`` changes, used from the next /flap_state on; refused, with
        the reason, when PtoConfig or the law rejects it."""
        changes = {p.name: p.value for p in params if p.name.startswith(self.PTO_PREFIX)}
        if not changes:
            return SetParametersResult(successful=True)
        try:
            cfg, law = self._law_with(changes)
        except (ParameterError, ValueError) as e:
            self.get_logger().warning(f"refused {changes}: {e}")
            return SetParametersResult(successful=False, reason=str(e))
        self.cfg, self.law = cfg, law
        self.get_logger().info(f"PTO changed {changes}: control law {law.name} {law.gains}, "
                               f"from the next step on")
        return SetParametersResult(successful=True)

    def _law_with(self, changes: dict):
        """The PtoConfig and law of the current ``pto.*`` values with ``changes`` applied."""
        specs = model_params(PtoConfig, self.PTO_PREFIX, self.device.pto, DYNAMIC_PTO)
        values = {p.name: p.validate(NAME, changes[p.name]) if p.name in changes
                  else self.get_parameter(p.name).value for p in specs}
        cfg = build_model(PtoConfig, specs, values, NAME)
        law = pto_from_config(cfg, self._hydro_for(cfg))
        if cfg.kind == "optimal_passive":
            if self.wave is None:
                raise ValueError("pto.kind 'optimal_passive' needs the sea state: none received yet")
            fixed_command(law, self.wave)  # tuned now, not at the next step
        return cfg, law

    def on_wave(self, msg: WaveSpectrum) -> None:
        if not admit_spectrum(self.gate, msg, self.get_logger()):
            return
        self.wave = wave_from_msg(msg)
        self.flux = msg.energy_flux
        self.meter = PowerMeter()
        if self.cmd_pub is None:
            fixed_command(self.law, self.wave)  # tune to the sea now, not on the first step
            self.get_logger().info(f"tuned to the sea state: {self.law.gains}")
            self.cmd_pub = self.create_publisher(PtoCommand, "/pto_command", STEP_QOS)

    def on_flap_state(self, msg: FlapState) -> None:
        if self.cmd_pub is None or not self.gate.admit("/flap_state", msg.run_id):
            return
        out, problem = self.answer(msg)
        if problem:
            self.rejected += 1
            self.get_logger().warning(f"rejected {problem}", throttle_duration_sec=5.0)
            return
        self.cmd_pub.publish(out)
        if self.meter is not None:
            self.power_pub.publish(self.power_report(msg))

    def answer(self, msg: FlapState) -> tuple[PtoCommand | None, str | None]:
        """The command answering a flap state, or why there is none (a non-finite state field, or
        a law whose command would not be finite there: huge states)."""
        problem = invalid_flap_state(msg)
        if problem:
            return None, problem
        try:
            out = pto_command_msg(self.law.command(msg, self.wave), self.law, msg)
        except (ValueError, OverflowError) as e:
            return None, f"step {msg.step}: no valid command ({e})"
        if not math.isfinite(out.torque):
            return None, f"step {msg.step}: command torque {out.torque} N m"
        return out, None

    def power_report(self, msg: FlapState) -> PowerReport:
        power = float(absorbed_power(msg.torque_pto, msg.pitch_rate))
        mean, energy = self.meter.update(stamp_of(msg), power)
        return PowerReport(header=Header(stamp=msg.header.stamp, frame_id=msg.header.frame_id),
                           run_id=msg.run_id, step=msg.step, power=power, power_mean=mean, energy=energy,
                           wave_power_per_metre=self.flux, capture_width=capture_width(mean, self.flux),
                           capture_factor=capture_factor(mean, self.flux, self.device.flap.width))

    def finish(self) -> None:
        if self.rejected:
            self.get_logger().warning(f"rejected {self.rejected} invalid flap states")
        if self.gate.text():
            self.get_logger().warning(self.gate.text())


NODE_CLASS = PtoControllerNode


def main(args=None) -> int:
    return run(NAME, PtoControllerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
