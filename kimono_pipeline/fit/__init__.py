"""Fit a body: tailoring dimensions -> blend weights per part -> one kimono
(:class:`Fitter`, :func:`fit_body`; the stage :func:`run`)."""

from ..errors import FitError
from .blend import part_blend, seam_crease, seam_gaps, skirt_links
from .fitter import Fitter, fit_body
from .settings import FitSettings, settings_from_config
from .stage import fit_table, run

__all__ = [
    "fit_body",
    "fit_table",
    "FitError",
    "FitSettings",
    "Fitter",
    "part_blend",
    "run",
    "seam_crease",
    "seam_gaps",
    "settings_from_config",
    "skirt_links",
]
