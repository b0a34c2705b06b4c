"""The tailor's side: body measurements -> tailoring dimensions (the sizing
formulas), the bolt and the cutting layout of the eight pieces on it."""

from .bolt import PART_ID, PART_NAMES, Layout, Rect, cutting_layout
from .constants import BOLT_LENGTH, BOLT_WIDTH, SHAKU
from .sizing import (
    BODY_LIMITS,
    DIMENSION_NAMES,
    FORMULAS,
    Body,
    body_dimensions,
    sizing_options,
    tailoring_dimensions,
)

__all__ = [
    "Body",
    "body_dimensions",
    "BODY_LIMITS",
    "BOLT_LENGTH",
    "BOLT_WIDTH",
    "cutting_layout",
    "DIMENSION_NAMES",
    "FORMULAS",
    "Layout",
    "PART_ID",
    "PART_NAMES",
    "Rect",
    "SHAKU",
    "sizing_options",
    "tailoring_dimensions",
]
