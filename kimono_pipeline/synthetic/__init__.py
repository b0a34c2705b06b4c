"""The virtual tailor and scanner that make ``raw_scans/``: kimono sewn to a
body's tailoring dimensions, a dress form, a range scanner. Only the data
generation and the benchmarks use it; no pipeline stage does."""

from .garment import Kimono, Pose, build_kimono, make_spec
from .mannequin import build_mannequin
from .scanner import ScannerSettings, scan
from .synth import make_raw_scans, run_synth, template_spec

__all__ = [
    "build_kimono",
    "build_mannequin",
    "Kimono",
    "make_raw_scans",
    "make_spec",
    "Pose",
    "run_synth",
    "scan",
    "ScannerSettings",
    "template_spec",
]
