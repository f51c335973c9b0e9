"""PTO controllers: the controller API, the one registry of PTO laws, the limits and a scorecard (no ROS).

Every PTO law is a :class:`Controller` (``command(obs)`` -> torque [N m] or an
:class:`oswec_ros.pto.ImpedanceCommand`; ``reset(plant)``; ``fixed_command()`` for a linear
law), the built-in ones (:mod:`.registry`: :mod:`.passive`, :mod:`.reactive`, :mod:`.latching`,
:mod:`.mpc`) as much as a user's; see docs/control.md. :class:`ControllerPto` runs one under
the :class:`oswec_ros.pto.PtoModel` protocol, so :class:`oswec_ros.dynamics.plant.Plant` and
:func:`oswec_ros.chain.simulate` run it unchanged. The plant applies the machine's
:class:`Limits`; theoretical bounds in :mod:`.limits`; the scorecard in :mod:`.score`.
"""

from ..pto import ImpedanceCommand, Limits
from .adapter import ControllerPto, controller_pto, plant_description
from .base import Controller, Observation, PlantDescription
from .registry import (ALIASES, ControllerError, builtin_controllers, controller_class, load_controller, parse_params,
                       pto_controller)

__all__ = ["Controller", "Observation", "PlantDescription", "Limits", "ImpedanceCommand", "ControllerPto", "controller_pto",
           "plant_description", "ControllerError", "builtin_controllers", "controller_class", "load_controller",
           "parse_params", "pto_controller", "ALIASES"]
