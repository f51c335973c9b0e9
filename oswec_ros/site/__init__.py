"""Site assessment: hindcast readers, port selection and QC, statistics, wave energy flux.

``readers`` -> tidy chunks; ``qc`` -> port boxes and QC codes; ``energy`` -> J;
``assess`` -> the streaming pass into an :class:`Assessment`.
"""

from .assess import Assessment, AssessmentError, assess
from .energy import energy_flux, energy_flux_deep, energy_flux_spectrum
from .readers import COLUMNS, READERS, HindcastError, guess_format, iter_hindcast, read_hindcast

__all__ = ["Assessment", "AssessmentError", "assess", "energy_flux", "energy_flux_deep",
           "energy_flux_spectrum", "COLUMNS", "READERS", "HindcastError", "guess_format",
           "iter_hindcast", "read_hindcast", "assess_file"]


def assess_file(path, fmt: str | None = None, sites=None, *, reader_options: dict | None = None,
                **kwargs) -> Assessment:
    """:func:`assess` of one hindcast file (format guessed when ``fmt`` is None)."""
    from ..config import load_sites

    sites = sites or load_sites()
    opts = reader_options or {}
    iter_hindcast(path, fmt, **opts)  # validate the format name before reading
    return assess(lambda columns: iter_hindcast(path, fmt, columns=columns, **opts), sites,
                  source=str(path), **kwargs)
