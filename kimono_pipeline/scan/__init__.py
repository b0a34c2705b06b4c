"""A scan from its directory to the template frame: its files, the clean
(dress form, fragments, holes) and the registration."""

from .clean import CleanSettings
from .files import detect_unit, load_meta, load_scan, meta_body
from .register import RegisterSettings
from .summary import summarize_scan

__all__ = [
    "CleanSettings",
    "detect_unit",
    "load_meta",
    "load_scan",
    "meta_body",
    "RegisterSettings",
    "summarize_scan",
]
