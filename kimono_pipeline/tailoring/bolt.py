"""Cutting layout (裁ち方) of one bolt into the eight parts; UV in bolt cm.

Bolt frame: ``u`` across the bolt (weft, 0..width), ``v`` along it (warp,
0..length), both cm, seen from the printed face. Every part is a rectangle of
the bolt (nothing is cut away: docs/tailoring.md 3.1); inside it the
generator places the visible cloth by part-local coordinates ``(u_l, v_l)``
which :meth:`Layout.to_bolt` translates onto the bolt.

Order along the bolt (docs/tailoring.md 3.2, canonical order for synthetic
data): sode_L, sode_R, migoro_L, migoro_R, then one length split lengthwise in
two half-width strips: eri + tomoeri end to end | okumi_L + okumi_R end to end.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import LayoutError
from .constants import BOLT_LENGTH, BOLT_WIDTH, SA_HALF_STRIP, SA_HEM, SA_SLEEVE_BOTTOM

#: The eight parts; the index is the part label stored per face.
PART_NAMES = ("migoro_L", "migoro_R", "sode_L", "sode_R", "okumi_L", "okumi_R", "eri", "tomoeri")
PART_ID = {name: i for i, name in enumerate(PART_NAMES)}


@dataclass(frozen=True)
class Rect:
    """A cut piece on the bolt: a rectangle of the bolt frame, cm.

    Parameters
    ----------
    u0, v0 : float
        Corner of the rectangle with the smallest ``u`` (across the bolt) and
        ``v`` (along it), bolt cm.
    width : float
        Extent across the bolt (along ``u``), cm.
    length : float
        Extent along the bolt (along ``v``), cm.
    """

    u0: float
    v0: float
    width: float
    length: float

    def contains(self, uv: np.ndarray, tol: float = 1e-6) -> np.ndarray:
        """Which bolt points lie in the rectangle (borders included).

        Parameters
        ----------
        uv : (..., 2) float
            Points of the bolt, bolt cm.
        tol : float
            Slack around the rectangle, cm.

        Returns
        -------
        (...) bool
            True where the point lies within ``tol`` of the rectangle or inside it.
        """
        uv = np.asarray(uv, dtype=float)
        return (
            (uv[..., 0] >= self.u0 - tol)
            & (uv[..., 0] <= self.u0 + self.width + tol)
            & (uv[..., 1] >= self.v0 - tol)
            & (uv[..., 1] <= self.v0 + self.length + tol)
        )


@dataclass(frozen=True)
class Layout:
    """Where each part is cut from the bolt (:func:`cutting_layout`).

    Parameters
    ----------
    bolt_width, bolt_length : float
        The bolt's size, cm.
    rects : dict
        ``{part name: Rect}`` for each name of :data:`PART_NAMES`.
    used_length : float
        Bolt length the parts take, from ``v = 0``, cm.
    """

    bolt_width: float
    bolt_length: float
    rects: dict
    used_length: float

    def to_bolt(self, part: str, uv_local: np.ndarray) -> np.ndarray:
        """Part-local coordinates -> bolt coordinates (a translation).

        Parameters
        ----------
        part : str
            One of :data:`PART_NAMES`.
        uv_local : (n, 2) float
            Coordinates from the part's rectangle corner ``(u0, v0)``, cm.

        Returns
        -------
        (n, 2) float
            The same points in the bolt frame, bolt cm.
        """
        r = self.rects[part]
        return np.asarray(uv_local, dtype=float) + np.array([r.u0, r.v0])

    def as_dict(self) -> dict:
        """The layout as plain data for JSON.

        Returns
        -------
        dict
            ``unit`` (``"cm"``), ``bolt_width``, ``bolt_length``, ``used_length``
            (rounded to 4 decimals), all cm, and ``parts``: ``{part name: {"u0",
            "v0", "width", "length"}}`` in cm.
        """
        return {
            "unit": "cm",
            "bolt_width": self.bolt_width,
            "bolt_length": self.bolt_length,
            "used_length": round(self.used_length, 4),
            "parts": {
                k: {"u0": r.u0, "v0": r.v0, "width": r.width, "length": r.length}
                for k, r in self.rects.items()
            },
        }


def cut_lengths(dims: dict) -> dict:
    """Cut length (裁ち切り丈) of each kind of piece, cm (docs/tailoring.md 3.2).

    The body panel runs front hem -> shoulder fold -> back hem; from the fold to
    the hem it is 身丈 (背から) + 繰越, the 付け込み being taken into the collar
    seam. No 揚げ (inner tuck) is cut. A sleeve likewise runs over its top fold;
    the collar and the 共衿 are cut in one length over the back centre.

    Parameters
    ----------
    dims : dict
        Tailoring dimensions ``{name: cm}``
        (:func:`~kimono_pipeline.tailoring.sizing.tailoring_dimensions`).

    Returns
    -------
    dict
        ``{"migoro", "sode", "okumi", "eri", "tomoeri": cm}``: the length along
        the bolt of one piece of each kind, seam allowances included.
    """
    mitake_kata = dims["mitake"] + dims["kurikoshi"]
    okumi = mitake_kata - dims["okumisagari"] + SA_HEM + 2.0
    eri_half = collar_half_length(dims)
    return {
        "migoro": 2.0 * (mitake_kata + SA_HEM),
        "sode": 2.0 * (dims["sodetake"] + SA_SLEEVE_BOTTOM),
        "okumi": okumi,
        "eri": 2.0 * (eri_half + 2.0),
        "tomoeri": 2.0 * (dims["tomoeri_take"] + 1.0),
    }


def collar_half_length(dims: dict) -> float:
    """Finished collar length from the back centre to the 衿先, cm.

    Along the seam: half the back neck slit, up the 繰越, down the front
    neckline to the 剣先 and down the 衽's slanted edge to the 衿先.

    Parameters
    ----------
    dims : dict
        Tailoring dimensions ``{name: cm}``
        (:func:`~kimono_pipeline.tailoring.sizing.tailoring_dimensions`).

    Returns
    -------
    float
        Length, cm.
    """
    e = dims["erikata_aki"]
    drop = dims["ushirohaba"] - dims["maehaba"]
    neckline = np.hypot(e - drop, dims["okumisagari"])
    okumi_len = dims["mitake"] + dims["kurikoshi"] - dims["okumisagari"]
    slant = np.hypot(dims["aizumahaba"], okumi_len - dims["tsumashita"])
    return float(e + dims["kurikoshi"] + neckline + slant)


def cutting_layout(
    dims: dict, *, bolt_width: float | None = None, bolt_length: float = BOLT_LENGTH
) -> Layout:
    """Lay the eight parts on the bolt.

    Parameters
    ----------
    dims : dict
        Tailoring dimensions from :func:`kimono_pipeline.tailoring.sizing.tailoring_dimensions`.
    bolt_width, bolt_length : float
        Bolt size, cm (width defaults to ``dims["bolt_width"]`` or 37.88).

    Returns
    -------
    Layout
        The rectangle of every part, in the order of the module docstring.

    Raises
    ------
    LayoutError
        When the bolt is too narrow for a half-width piece or too short for all.
    """
    W = float(bolt_width or dims.get("bolt_width", BOLT_WIDTH))
    L = cut_lengths(dims)
    half = W / 2.0
    need_okumi = dims["okumihaba"] + 2 * SA_HALF_STRIP
    need_eri = dims["erihaba"] + 2 * SA_HALF_STRIP
    for name, need in (("okumi", need_okumi), ("eri", need_eri)):
        if need > half:
            raise LayoutError(
                f"{name} needs a half-width strip of {need:.2f} cm but the bolt of width "
                f"{W:g} cm gives {half:.2f} cm"
            )
    rects = {}
    v = 0.0
    for name in ("sode_L", "sode_R"):
        rects[name] = Rect(0.0, v, W, L["sode"])
        v += L["sode"]
    for name in ("migoro_L", "migoro_R"):
        rects[name] = Rect(0.0, v, W, L["migoro"])
        v += L["migoro"]
    rects["eri"] = Rect(0.0, v, half, L["eri"])
    rects["tomoeri"] = Rect(0.0, v + L["eri"], half, L["tomoeri"])
    rects["okumi_L"] = Rect(half, v, half, L["okumi"])
    rects["okumi_R"] = Rect(half, v + L["okumi"], half, L["okumi"])
    v += max(L["eri"] + L["tomoeri"], 2 * L["okumi"])
    if v > bolt_length:
        raise LayoutError(f"the parts need {v:.1f} cm of bolt but bolt_length is {bolt_length:g} cm")
    return Layout(W, float(bolt_length), rects, v)
