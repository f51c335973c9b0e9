"""pto_controller node: the PTO control law, or any :class:`oswec_ros.control.Controller`.

Subscribes to ``/flap_state`` (and ``/wave_spectrum`` for laws tuned to the sea); answers every
flap state with a ``/pto_command`` (PtoCommand). The power meter is the plant's (flap_dynamics
publishes ``/power``), so replacing this node loses nothing.

Every law is a controller of the one registry (:mod:`oswec_ros.control.registry`), run as
``oswec simulate`` runs it (:func:`oswec_ros.control.controller_pto`), so the numbers are the same.
Two ways to say which:
- ``controller`` empty (default): the device's PTO law (:class:`oswec_ros.config.PtoLaw`), whose
  fields are the node's ``pto.*`` parameters (``pto.kind``, ``pto.damping``, ``pto.stiffness``)
  with the device file's ``pto`` block as defaults. During a run they may be changed
  (``ros2 param set /pto_controller pto.damping 20000.0``): checked as at start-up (a bad one is
  refused with the reason), used from the next /flap_state on; every /pto_command carries its
  law and gains, so a bag shows the change.
- ``controller``: a built-in controller name, ``path/to/file.py:ClassName`` or
  ``package.module:ClassName`` (docs/control.md), built with ``controller_params``
  (``['KEY=VALUE', ...]``) and reset with the plant's description once the sea is known.

The PTO machine's limits are the shared ``torque_limit`` and ``stroke_limit`` parameters: the
plant (flap_dynamics) applies them to every command; the controller is told them.

A flap state with NaN fields, or one whose command would not be finite, is rejected and
counted; so is an unusable ``/wave_spectrum``. Messages of another run (``run_id``) are ignored
and counted. The command publisher is created only once the law has what it needs (the sea
state, for ``optimal_passive`` and every controller): ``flap_dynamics`` starts when it sees it.
``summary_path``: where the node writes its law and the compute time per command (JSON).

Topic names are relative, so a namespace moves them: in an array (parameter ``array``) the
controller of flap N runs in namespace ``/flap_N`` (``--ros-args -r __ns:=/flap_N``), answers
``/flap_N/flap_state`` on ``/flap_N/pto_command``, and takes flap N's PTO block and coefficients.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np
from rcl_interfaces.msg import SetParametersResult

from oswec_interfaces.msg import FlapState, PtoCommand, WaveSpectrum

from ..config import PtoLaw
from .base import LATCHED_READER_QOS, STEP_QOS, Param, ParameterError, TwinNode, run
from .convert import FLAP_STATE, CommandMessage, RunGate, admit_spectrum, flap_motion, invalid_flap_state, wave_from_msg
from .wire import Reader, WireError
from ..record.schema import flap_namespace
from .params import (ARRAY_PARAM, DEVICE_PARAM, DT_PARAM, HYDRO_CACHE_PARAM, RUN_ID_PARAM, STROKE_LIMIT_PARAM,
                     TORQUE_LIMIT_PARAM, build_model, declare_model, load_array_hydro_param, load_array_param,
                     load_device_param, load_hydro_param, model_params, plant_limits)

NAME = "pto_controller"
DYNAMIC_PTO = ("kind", "damping", "stiffness")  # PtoLaw fields settable in a run


class PtoControllerNode(TwinNode):
    """Answers each /flap_state with a /pto_command."""

    PARAMS = (DEVICE_PARAM, ARRAY_PARAM, DT_PARAM, HYDRO_CACHE_PARAM, RUN_ID_PARAM, TORQUE_LIMIT_PARAM, STROKE_LIMIT_PARAM,
              Param("controller", "", "a Controller to run instead of the pto.* law: a built-in name, "
                    "path/to/file.py:ClassName or package.module:ClassName (docs/control.md)"),
              Param("controller_params", [], "the controller's parameters, ['KEY=VALUE', ...] "
                    "(values read as YAML, SI units)"),
              Param("summary_path", "", "write the law and its compute time per command here (JSON); "
                    "empty = don't"))
    PTO_PREFIX = "pto."  # the PtoLaw fields, defaults from the device file

    @classmethod
    def help_params(cls):
        return cls.PARAMS + model_params(PtoLaw, cls.PTO_PREFIX, dynamic=DYNAMIC_PTO)

    def __init__(self):
        super().__init__(NAME)
        self.array = load_array_param(self.p["array"])
        self.flap = self._flap_number()
        self.device = self.array.device if self.array else load_device_param(self.p["device"])
        self.pto_defaults = self.array.ptos[self.flap - 1] if self.array else self.device.pto
        self.cfg = declare_model(self, PtoLaw, self.PTO_PREFIX, self.pto_defaults, dynamic=DYNAMIC_PTO)
        self.limits = plant_limits(self.p, self.pto_defaults)
        self.hydro = (load_array_hydro_param(self.array, self.p["hydro_cache"]).flap(self.flap - 1) if self.array
                      else load_hydro_param(self.device, self.p["hydro_cache"]))
        self.wave, self.law = None, None
        self.controller_params = self.check_params(self.p)
        if not self.needs_sea:
            self.law = self._law(self.cfg)
        self.rejected = 0
        self.compute_times: list[float] = []  # [s] per command
        self.gate = RunGate(self.p["run_id"])
        self.cmd_pub, self.message = None, CommandMessage()
        self.create_subscription(WaveSpectrum, "/wave_spectrum", self.on_wave, LATCHED_READER_QOS)
        # states as bytes, read by nodes/wire.py (rclpy's conversion costs ~15 us on the critical path)
        self.state_reader = Reader(FLAP_STATE)
        self.create_subscription(FlapState, "flap_state", self.on_flap_state, STEP_QOS, raw=True)
        if not self.needs_sea:
            self.cmd_pub = self.create_publisher(PtoCommand, "pto_command", STEP_QOS)
            self.get_logger().info(f"control law {self.law.name} {self.law.gains or ''}")
        self.add_on_set_parameters_callback(self.on_set_parameters)

    def _flap_number(self) -> int | None:
        """An array's flap this node controls (1..N), from its namespace; None without an array."""
        if self.array is None:
            return None
        namespace = self.get_namespace()
        for flap in range(1, self.array.n_flaps + 1):
            if namespace == flap_namespace(flap):
                return flap
        raise ParameterError(f"{NAME}: parameter 'array': a controller of an array of {self.array.n_flaps} flaps "
                             f"runs in a flap's namespace (--ros-args -r __ns:=/flap_1 ... /flap_{self.array.n_flaps}), "
                             f"not {namespace!r}")

    @property
    def needs_sea(self) -> bool:
        return bool(self.p["controller"]) or self.cfg.kind == "optimal_passive"

    @classmethod
    def check_params(cls, p: dict) -> dict:
        """``controller_params`` as a mapping, once the controller is built with them (so a bad
        name, file, class or parameter stops the start, naming it)."""
        from ..control import ControllerError, load_controller, parse_params
        if not p["controller"]:
            return {}
        try:
            params = parse_params(p["controller_params"])
            load_controller(p["controller"], params)
        except (ControllerError, TypeError) as e:
            raise ParameterError(f"{NAME}: parameter 'controller': {e}") from None
        return params

    def _law(self, cfg: PtoLaw):
        """The ControllerPto of the device's law ``cfg``, or of the ``controller`` parameter's."""
        from ..control import controller_pto, pto_controller
        name, params = (self.p["controller"], self.controller_params) if self.p["controller"] else pto_controller(cfg)
        return controller_pto(name, params, self.hydro, self.p["dt"], self.wave, self.limits)

    def on_set_parameters(self, params) -> SetParametersResult:
        """A new PTO law from ``pto.*`` changes, used from the next /flap_state on; refused, with
        the reason, when PtoLaw or the law rejects it, or when a controller runs."""
        changes = {p.name: p.value for p in params if p.name.startswith(self.PTO_PREFIX)}
        if not changes:
            return SetParametersResult(successful=True)
        try:
            if self.p["controller"]:
                raise ValueError(f"controller {self.p['controller']} runs, not a pto.* law")
            cfg, law = self._law_with(changes)
        except (ParameterError, ValueError) as e:
            self.get_logger().warning(f"refused {changes}: {e}")
            return SetParametersResult(successful=False, reason=str(e))
        self.cfg, self.law = cfg, law
        self.get_logger().info(f"PTO changed {changes}: control law {law.name} {law.gains}, "
                               f"from the next step on")
        return SetParametersResult(successful=True)

    def _law_with(self, changes: dict):
        """The PtoLaw and law of the current ``pto.*`` values with ``changes`` applied."""
        specs = model_params(PtoLaw, self.PTO_PREFIX, self.pto_defaults, DYNAMIC_PTO)
        values = {p.name: p.validate(NAME, changes[p.name]) if p.name in changes
                  else self.get_parameter(p.name).value for p in specs}
        cfg = build_model(PtoLaw, specs, values, NAME)
        if cfg.kind == "optimal_passive" and self.wave is None:
            raise ValueError("pto.kind 'optimal_passive' needs the sea state: none received yet")
        return cfg, self._law(cfg)  # (tuned now, not at the next step)

    def on_wave(self, msg: WaveSpectrum) -> None:
        if not admit_spectrum(self.gate, msg, self.get_logger()) or self.cmd_pub is not None:
            return
        self.wave = wave_from_msg(msg)
        self.law = self._law(self.cfg)  # tuned to the sea now, not on the first step
        self.get_logger().info(f"tuned to the sea state: {self.law.name} {self.law.gains}")
        self.cmd_pub = self.create_publisher(PtoCommand, "pto_command", STEP_QOS)

    def on_flap_state(self, data: bytes) -> None:
        if self.cmd_pub is None:
            return
        try:
            msg = self.state_reader.read(data)
        except WireError as e:
            self.rejected += 1
            self.get_logger().warning(f"rejected a /flap_state message: {e}", throttle_duration_sec=5.0)
            return
        if not self.gate.admit("/flap_state", msg.run_id):
            return
        out, problem = self.answer(msg)
        if problem:
            self.rejected += 1
            self.get_logger().warning(f"rejected {problem}", throttle_duration_sec=5.0)
            return
        self.cmd_pub.publish(out)

    def answer(self, msg) -> tuple[bytes | None, str | None]:
        """The /pto_command (its bytes) answering a flap state (a FlapState or anything with its
        fields), or why there is none (a non-finite state field, or a law whose command would not
        be finite there: huge states)."""
        problem = invalid_flap_state(msg)
        if problem:
            return None, problem
        state = flap_motion(msg)
        t0 = time.perf_counter()
        try:
            cmd = self.law.command(state, self.wave)
        except (ValueError, TypeError, OverflowError) as e:
            return None, f"step {msg.step}: no valid command ({e})"
        finally:
            self.compute_times.append(time.perf_counter() - t0)
        torque = cmd.torque(msg.pitch, msg.pitch_rate)
        if not math.isfinite(torque):
            return None, f"step {msg.step}: command torque {torque} N m"
        return self.message.answer(cmd, self.law, msg, torque), None

    def summary(self) -> dict:
        """The law, its gains and its compute time per command [s]."""
        times = np.asarray(self.compute_times)
        law = self.law
        return {"run_id": self.gate.run_id, "law": law.name if law else None, "controller": self.p["controller"],
                "gains": law.gains if law else {}, "commands": int(times.size), "rejected": self.rejected,
                "compute_time_mean": float(times.mean()) if times.size else None,
                "compute_time_p95": float(np.percentile(times, 95)) if times.size else None,
                "compute_time_max": float(times.max()) if times.size else None}

    def finish(self) -> None:
        if self.rejected:
            self.get_logger().warning(f"rejected {self.rejected} invalid flap states")
        if self.gate.text():
            self.get_logger().warning(self.gate.text())
        if self.p["summary_path"]:
            Path(self.p["summary_path"]).write_text(json.dumps(self.summary(), indent=2))


NODE_CLASS = PtoControllerNode


def main(args=None) -> int:
    return run(NAME, PtoControllerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
