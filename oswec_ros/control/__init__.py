"""Bring your own PTO controller: the controller API, built-in controllers and a scorecard (no ROS).

Users write to :class:`Controller` (``command(obs)`` -> torque [N m] or an
:class:`oswec_ros.pto.ImpedanceCommand``; ``reset(plant)``), see docs/control.md.
:class:`ControllerPto` runs one under the :class:`oswec_ros.pto.PtoModel` protocol, so
:class:`oswec_ros.dynamics.FlapSimulator` and :func:`oswec_ros.chain.simulate` run it
unchanged. Built-ins: :mod:`.passive`, :mod:`.reactive`, :mod:`.latching`, :mod:`.mpc`;
theoretical limits in :mod:`.limits`; the scorecard in :mod:`.score`.
"""

from ..pto import ImpedanceCommand
from .adapter import ControllerPto, controller_pto, plant_description
from .base import Controller, Limits, Observation, PlantDescription
from .loader import ControllerError, builtin_controllers, controller_class, load_controller, parse_params

__all__ = ["Controller", "Observation", "PlantDescription", "Limits", "ImpedanceCommand", "ControllerPto", "controller_pto",
           "plant_description", "ControllerError", "builtin_controllers", "controller_class", "load_controller",
           "parse_params"]
