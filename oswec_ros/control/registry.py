"""The one registry of PTO laws: every built-in law is a :class:`Controller` with one name; a
user's controller is ``path/to/file.py:ClassName`` or ``package.module:ClassName``; parameters
from ``k=v`` strings or a mapping.

Built-in names (:func:`builtin_controllers`): ``damper``, ``spring_damper``, ``optimal_passive``,
``reactive``, ``pi_velocity``, ``latching``, ``mpc``. Old names still load, with a warning that
names the new one (:data:`ALIASES`). A device file's ``pto`` block names one of the passive laws
(:func:`pto_controller`).

Every failure is a :class:`ControllerError` with one line naming the spec, the file,
the class or the parameter.
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import sys
import warnings
from pathlib import Path
from typing import Any

import yaml

from ..config import yaml_value
from .base import Controller


class ControllerError(ValueError):
    """A controller that cannot be found, built or is not a Controller (one clear line)."""


#: old name -> its registry name (the pto module's ``damper`` and the controllers' ``passive_damper``
#: were one law under two names before issue 24)
ALIASES = {"passive_damper": "damper"}


def builtin_controllers() -> dict[str, type[Controller]]:
    """Name -> class of the built-in controllers (the registry; aliases not included)."""
    from .latching import Latching
    from .mpc import MPC
    from .passive import Damper, OptimalPassive, SpringDamper
    from .reactive import PIVelocity, Reactive
    return {c.name: c for c in (Damper, SpringDamper, OptimalPassive, Reactive, PIVelocity, Latching, MPC)}


def pto_controller(pto) -> tuple[str, dict[str, float]]:
    """(registry name, parameters) of a device file's ``pto`` block (:class:`oswec_ros.config.PtoConfig`):
    its law; its limits are the plant's (:meth:`oswec_ros.pto.Limits.of_pto`)."""
    params = {"damper": {"damping": pto.damping}, "spring_damper": {"damping": pto.damping, "stiffness": pto.stiffness},
              "optimal_passive": {}}
    return pto.kind, params[pto.kind]


def parse_params(pairs: list[str] | tuple[str, ...]) -> dict[str, Any]:
    """``['k=v', ...]`` -> {k: v}, v read as YAML (numbers, booleans, strings, lists)."""
    params = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key.strip():
            raise ControllerError(f"--controller-param {pair!r}: expected KEY=VALUE")
        try:
            params[key.strip()] = yaml_value(value)
        except yaml.YAMLError:
            raise ControllerError(f"--controller-param {pair!r}: the value is not a number, "
                                  "boolean or string") from None
    return params


def controller_class(spec: str) -> type[Controller]:
    """The class a spec names (see the module docstring)."""
    builtins = builtin_controllers()
    if spec in ALIASES:
        warnings.warn(f"controller {spec!r} is the old name of {ALIASES[spec]!r}", FutureWarning, stacklevel=3)
        spec = ALIASES[spec]
    if spec in builtins:
        return builtins[spec]
    where, sep, class_name = spec.rpartition(":")
    if not sep or not where or not class_name:
        raise ControllerError(f"controller {spec!r}: expected a built-in name ({', '.join(builtins)}), "
                              "path/to/file.py:ClassName or package.module:ClassName")
    module = _module_from_file(where, spec) if where.endswith(".py") else _module(where, spec)
    cls = getattr(module, class_name, None)
    if cls is None:
        raise ControllerError(f"controller {spec!r}: no class {class_name!r} in {where}")
    if not (inspect.isclass(cls) and issubclass(cls, Controller)):
        raise ControllerError(f"controller {spec!r}: {class_name} is not a subclass of "
                              "oswec_ros.control.Controller")
    return cls


def load_controller(spec: str, params: dict[str, Any] | None = None) -> Controller:
    """An instance of the controller ``spec`` built with ``params``."""
    cls = controller_class(spec)
    params = dict(params or {})
    try:
        return cls(**params)
    except TypeError as e:
        raise ControllerError(f"controller {spec!r}: bad parameter: {e}") from None
    except ValueError as e:
        raise ControllerError(f"controller {spec!r}: {e}") from None


def _module_from_file(path: str, spec: str):
    file = Path(path)
    if not file.is_file():
        raise ControllerError(f"controller {spec!r}: file {path} not found")
    name = f"oswec_user_controller_{abs(hash(file.resolve()))}"
    module_spec = importlib.util.spec_from_file_location(name, file)
    module = importlib.util.module_from_spec(module_spec)
    sys.modules[name] = module  # dataclasses and pickling look the module up here
    try:
        module_spec.loader.exec_module(module)
    except Exception as e:  # noqa: BLE001 - a user's file: any error is reported on one line
        del sys.modules[name]
        raise ControllerError(f"controller {spec!r}: {path} failed to import: {type(e).__name__}: {e}") from None
    return module


def _module(name: str, spec: str):
    try:
        return importlib.import_module(name)
    except ImportError as e:
        raise ControllerError(f"controller {spec!r}: cannot import module {name}: {e}") from None
