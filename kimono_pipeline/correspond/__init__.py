"""Vertex correspondence: the base template deformed onto a registered scan,
anchored by the garment's openings (:class:`Corresponder`, :func:`correspond`)."""

from .openings import label_segments, opening_segments, scan_boundary_segments, template_openings
from .settings import HELD_LINES, OPENINGS, SIZED_STRETCH, CorrespondSettings
from .solver import Corresponder
from .stage import correspond, run

__all__ = [
    "correspond",
    "Corresponder",
    "CorrespondSettings",
    "HELD_LINES",
    "label_segments",
    "opening_segments",
    "OPENINGS",
    "run",
    "scan_boundary_segments",
    "SIZED_STRETCH",
    "template_openings",
]
