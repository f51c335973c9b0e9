"""What the Rerun view of a twin run is made of: timelines, entity paths and the 3-D scene.

Timelines: ``sim_time`` (simulation time [s]) and ``step``. Entities of the single flap
(``/flap/pitch``, ``/pto/torque``, ``/world/hinge/flap``, ...); an array's flap N has its own
under ``/flap_N`` (:func:`flap_entity`). z is up and 0 at still water, as in the device YAML.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .record.schema import flap_namespace

TIMELINE = "sim_time"
PITCH, PITCH_RATE, PTO_TORQUE = "/flap/pitch", "/flap/pitch_rate", "/pto/torque"
POWER, POWER_MEAN, ELEVATION = "/power/absorbed", "/power/mean", "/sea/elevation"
TERMS = ("excitation", "radiation", "added_mass", "hydrostatic", "drag", "pto", "total")
HINGE, FLAP, WATER = "/world/hinge", "/world/hinge/flap", "/world/water"


def torque_entity(term: str, flap: int | None = None) -> str:
    return flap_entity(f"/torque/{term}", flap)


def flap_entity(entity: str, flap: int | None) -> str:
    """Flap ``flap``'s (numbered from 1) ``entity`` in an array run, under ``/flap_<flap>``:
    ``/flap/pitch`` -> ``/flap_2/pitch``, ``/pto/torque`` -> ``/flap_2/pto/torque``,
    ``/world/hinge/flap`` -> ``/world/flap_2/hinge/flap``; None: the single flap's, unchanged."""
    if flap is None:
        return entity
    ns = flap_namespace(flap)
    if entity.startswith("/flap/"):
        return ns + entity[len("/flap"):]
    if entity.startswith("/world/"):
        return "/world" + ns + entity[len("/world"):]
    return ns + entity


@dataclass(frozen=True)
class FlapScene:
    """Sizes of the 3-D scene [m] (z up, 0 at still water), and an array's flap centres."""

    width: float        # along the crest (y)
    thickness: float    # in the wave direction (x)
    height: float       # hinge to top
    hinge_z: float
    water_depth: float
    base: tuple[float, float, float] | None = None  # length (x), width (y), height (z) above the seabed
    below_hinge: float = 0.0  # the flap's bottom under its hinge (down to the base top)
    # an array's flap centres (x, y) [m], flap 1 first; None: the single flap, at the origin
    positions: tuple[tuple[float, float], ...] | None = None

    @classmethod
    def from_device(cls, device, positions=None) -> "FlapScene":
        """From a :class:`oswec_ros.config.DeviceConfig` (and an array's flap centres (N, 2) [m])."""
        from .hydro.geometry_checks import flap_bottom_z

        base = (device.base.length, device.base.width, device.base.height) if device.base.present else None
        centres = None if positions is None else tuple((float(x), float(y)) for x, y in np.reshape(positions, (-1, 2)))
        return cls(width=device.flap.width, thickness=device.flap.thickness, height=device.flap_height,
                   hinge_z=device.hinge_z, water_depth=device.water_depth, base=base,
                   below_hinge=device.hinge_z - flap_bottom_z(device), positions=centres)

    @classmethod
    def from_array(cls, array) -> "FlapScene":
        """From a :class:`oswec_ros.array.FlapArray`: its design at its flap centres."""
        return cls.from_device(array.device, array.positions)

    @property
    def flaps(self) -> list[tuple[int | None, float, float]]:
        """(flap, x, y [m]) of each flap drawn: flap None for the single flap (at the origin), 1..N in an array."""
        if self.positions is None:
            return [(None, 0.0, 0.0)]
        return [(i, x, y) for i, (x, y) in enumerate(self.positions, start=1)]

    @property
    def flap_numbers(self) -> list[int | None]:
        """[None] for the single flap, [1, ..., N] for an array (as in the topic names)."""
        return [flap for flap, _, _ in self.flaps]

    @property
    def half_span(self) -> tuple[float, float]:
        """Half extent of the water and seabed drawn around the flaps (x, y) [m]."""
        reach_x = max(abs(x) for _, x, _ in self.flaps)
        reach_y = max(abs(y) for _, _, y in self.flaps)
        return reach_x + max(self.water_depth, 2 * self.height), reach_y + 0.6 * self.width


def scene_from_bag(bag) -> FlapScene | None:
    """The 3-D scene from the device YAML stored in the bag's provenance (None if absent), at the
    flap centres of an array run's array file (also stored there)."""
    import yaml

    from .config import DeviceConfig
    from .record.summary import array_positions
    text = bag.provenance.get("device")
    if not text:
        return None
    return FlapScene.from_device(DeviceConfig.model_validate(yaml.safe_load(text)), array_positions(bag))
