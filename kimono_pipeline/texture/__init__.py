"""The bolt on the fitted kimono: the prints, the UV correction
(:class:`UVCorrector`), the relaxation toward cloth (:class:`ClothRelaxer`),
the ``correct_texture`` stage (:func:`run`) and the renders."""

from .cloth import ClothRelaxer, relax_cloth
from .prints import ASANOHA_CM, CHECK_CM, PATTERNS, SEIGAIHA_CM, TILE_CM, bolt_color, bolt_image
from .render import bolt_layout, render_all
from .stage import run
from .uv import METHODS, UVCorrector, correct, corrector_for, ohashori_jump, template_features

__all__ = [
    "ASANOHA_CM",
    "bolt_color",
    "bolt_image",
    "bolt_layout",
    "CHECK_CM",
    "ClothRelaxer",
    "correct",
    "corrector_for",
    "METHODS",
    "ohashori_jump",
    "PATTERNS",
    "relax_cloth",
    "render_all",
    "run",
    "SEIGAIHA_CM",
    "template_features",
    "TILE_CM",
    "UVCorrector",
]
