"""The run of a :class:`oswec_ros.spec.RunSpec`: spec -> device -> hydro -> sea -> controller ->
plant -> result (no ROS; pvlib's ModelChain is the model).

``Chain(spec).run()`` is what ``oswec simulate`` does; the twin's nodes build the same objects from
the same spec (its parameters, :meth:`RunSpec.twin_overrides`), so both give the same numbers.
Each step is an attribute, for a caller who wants to look at or replace one::

    chain = Chain(RunSpec(wave={"hs": 1.5, "tp": 7.0}))
    chain.device, chain.hydro, chain.sea, chain.limits, chain.pto   # what the run is made of
    result = chain.run()                                            # a SimulationResult
"""

from __future__ import annotations

from pathlib import Path

from .chain import SimulationResult, simulate
from .control import controller_pto
from . import hydro
from .progress import Progress
from .spec import RunSpec
from .waves import wave_field


class Chain:
    """The objects of one run of ``spec`` (hydro from ``cache_dir``: the cached or shipped BEM)."""

    def __init__(self, spec: RunSpec, *, cache_dir: Path | None = None, progress: Progress | None = None):
        self.spec = spec
        self.device = spec.load_device()
        self.hydro = hydro.get_hydro(self.device, cache_dir=cache_dir, progress=progress)
        self.sea = wave_field(spec.wave, water_depth=self.device.water_depth)
        self.limits = spec.limits(self.device)
        name, params = spec.controller_call(self.device)
        self.pto = controller_pto(name, params, self.hydro, spec.settings.dt, self.sea, self.limits)

    def run(self, progress: Progress | None = None) -> SimulationResult:
        """Step the plant for the spec's duration -> the run's time series and summary."""
        s = self.spec.settings
        return simulate(self.hydro, self.sea, self.pto, s.duration, s.dt, limits=self.limits,
                        window_start=s.window_start, drag=s.drag, water_depth=self.device.water_depth,
                        radiation=s.radiation, progress=progress)
