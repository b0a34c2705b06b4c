"""Key rows: the rows along the bolt that the tailoring puts at a known depth.

A body panel runs along the bolt from the front hem over the shoulder fold to
the back hem, a sleeve from its front over the top fold to its back; the fold
is the middle of the piece. Some rows of each lie at a depth below the fold
that the tailoring dimensions give (:func:`key_row_depths`): a kimono for a
body under 150 cm has a shorter 袖付 and 衽下がり but the same 身八つ口 and 袖口,
so its rows are not the template's rows scaled.

- :func:`template_rows`: depth (cm along the bolt) and piece family of the
  template's upper-body and sleeve faces and vertices, from its bolt UV.
- :func:`key_row_knots`: the piecewise-linear map of depths, template -> body.
- :func:`depth_derivative` and :func:`to_template_rows`: a mesh in the
  template's topology whose rows lie at the body's key rows, moved to the
  template's rows (first order, along the bolt direction on the surface), so
  that shapes of sizes whose key rows differ blend row by row.

Units: cm.
"""

from __future__ import annotations

import logging

import numpy as np
import scipy.sparse as sp

from ..errors import RowsError
from ..tailoring.bolt import cutting_layout
from .topology import vertex_components

log = logging.getLogger(__name__)

#: The pieces whose rows :func:`key_row_depths` places, by the family name it
#: uses: the body panels (their upper body; the skirt has no such rows) and the
#: sleeves.
KEY_ROW_PIECES = {"migoro": ("migoro_L", "migoro_R"), "sode": ("sode_L", "sode_R")}


#: cm: a smaller row shift is rounding (the template's own rows), not moved
SHIFT_TOL = 1e-6


def key_row_depths(dims: dict) -> dict:
    """Depth (cm along the bolt) of the rows the tailoring places, per piece
    family of :data:`KEY_ROW_PIECES`, for tailoring dimensions ``dims`` (cm).

    Below the body panel's shoulder fold: the back neckline (繰越), the collar
    band's lower edge (+ 衿幅 / 2, the collar worn folded), the armhole's bottom
    (袖付), the 剣先 (衽下がり) and the 身八つ口's bottom (袖付 + 身八つ口).
    Below the sleeve's top fold: the same rows down to the armhole's bottom
    (the sleeve is sewn on along them), the cuff opening's bottom (袖口), where
    the rounded corner starts (袖丈 - 袖の丸み) and the bottom fold (袖丈)
    (docs/tailoring.md 2.1, 2.6).
    """
    need = ("kurikoshi", "erihaba", "sodetsuke", "okumisagari", "miyatsuguchi", "sodeguchi", "sodetake")
    for k in (*need, "sode_marumi"):
        if k not in dims:
            raise RowsError(f"dims: no {k!r} (cm) for the key rows of the body and the sleeves")
    d = dims
    top = {
        "neckline": d["kurikoshi"],
        "collar_band": d["kurikoshi"] + 0.5 * d["erihaba"],
        "armhole_bottom": d["sodetsuke"],
    }
    return {
        "migoro": {
            **top,
            "kensaki": d["okumisagari"],
            "miyatsuguchi_bottom": d["sodetsuke"] + d["miyatsuguchi"],
        },
        "sode": {
            **top,
            "cuff_bottom": d["sodeguchi"],
            "corner_top": d["sodetake"] - d["sode_marumi"],
            "bottom_fold": d["sodetake"],
        },
    }


def template_rows(F, uv, face_part, part_names, template_dims: dict, skirt) -> dict:
    """Depth below the fold and piece family of the template's faces and vertices.

    Parameters
    ----------
    F : (m, 3) int
    uv : (m, 3, 2) float
        Bolt UV of every face corner, cm.
    face_part, part_names
        The bolt piece of every face and the pieces' names.
    template_dims : dict
        The template's tailoring dimensions (cm): its cutting layout puts each
        piece's fold in the middle of its rectangle.
    skirt : (m,) bool
        Faces of the skirt (the body panels' part under the ohashori fold).

    Returns
    -------
    dict
        ``face_depth`` (m,) float (NaN off the families), ``face_family`` (m,)
        int (index into :data:`KEY_ROW_PIECES`, -1: none), ``face_sign`` (m,)
        (+1 where the depth grows with the bolt's v), ``vertex_depth`` and
        ``vertex_family`` (n,): a vertex on both families (the armhole seam,
        where their rows agree) is the sleeve's.
    """

    F = np.asarray(F, np.int64)
    uv = np.asarray(uv, float)
    n = int(F.max()) + 1
    names = [str(p) for p in part_names]
    layout = cutting_layout(template_dims)
    out = {
        "face_depth": np.full(len(F), np.nan),
        "face_family": np.full(len(F), -1),
        "face_sign": np.zeros(len(F)),
        "vertex_depth": np.full(n, np.nan),
        "vertex_family": np.full(n, -1),
    }
    for fam, pieces in enumerate(KEY_ROW_PIECES.values()):
        for part in pieces:
            r = layout.rects[part]
            m = (np.asarray(face_part) == names.index(part)) & ~np.asarray(skirt, bool)
            dv = uv[m, :, 1] - (r.v0 + 0.5 * r.length)  # (k, 3)
            out["face_depth"][m] = np.abs(dv).mean(axis=1)
            out["face_family"][m] = fam
            out["face_sign"][m] = np.sign(dv.mean(axis=1))
            out["vertex_depth"][F[m].ravel()] = np.abs(dv).ravel()
            out["vertex_family"][F[m].ravel()] = fam
    out["key_depth"] = key_row_depths(template_dims)
    return out


def skirt_faces(V, F) -> np.ndarray:
    """(m,) bool: the faces of the connected piece of cloth the hem belongs to
    (the skirt under the ohashori fold; the hem is the garment's lowest edge)."""

    F = np.asarray(F, np.int64)
    comp = vertex_components(F, len(V))
    return comp[F[:, 0]] == comp[int(np.argmin(np.asarray(V)[:, 1]))]


def key_row_knots(template_key: dict, key: dict):
    """Per family of :data:`KEY_ROW_PIECES`, (template, body) depths (cm,
    increasing) of the fold and the key rows; None when the body's rows are
    not in the template's order (the map would fold back).

    ``template_key``, ``key``: :func:`key_row_depths` of the template and of
    the body.
    """
    out = []
    for fam in KEY_ROW_PIECES:
        tk, wk = template_key[fam], key[fam]
        rows = sorted(tk, key=tk.get)
        t = np.array([0.0] + [tk[r] for r in rows])
        b = np.array([0.0] + [wk[r] for r in rows])
        if np.any(np.diff(b) <= 0.0):
            log.warning("rows: the key rows of these dimensions are not in the template's order; not used")
            return None
        out.append((t, b))
    return out


def depth_derivative(F, uv, rows: dict) -> sp.csr_matrix:
    """(n, n) sparse: X ((n, 3) cm) -> the derivative of the surface along the
    depth below the fold at every vertex of the families (zero elsewhere): each
    face's UV -> 3D Jacobian along the bolt, area-weighted over the vertex's
    family faces."""
    F = np.asarray(F, np.int64)
    uv = np.asarray(uv, float)
    n = len(rows["vertex_depth"])
    fi = np.flatnonzero(rows["face_family"] >= 0)
    E = np.stack([uv[fi, 1] - uv[fi, 0], uv[fi, 2] - uv[fi, 0]], axis=2)  # (k, 2, 2), edge UVs as columns
    Einv = np.linalg.inv(E)
    c1, c2 = Einv[:, 0, 1], Einv[:, 1, 1]  # dX/dv = (X1 - X0) c1 + (X2 - X0) c2
    w = 0.5 * np.abs(np.linalg.det(E)) * rows["face_sign"][fi]
    coef = np.stack([-(c1 + c2), c1, c2], axis=1) * w[:, None]  # (k, 3)
    r = np.repeat(F[fi], 3, axis=1).ravel()  # every corner of the face ...
    c = np.tile(F[fi], (1, 3)).ravel()  # ... gets every corner's coefficient
    v = np.tile(coef, (1, 3)).ravel()
    W = sp.csr_matrix((v, (r, c)), shape=(n, n))
    area = np.bincount(F[fi].ravel(), np.repeat(0.5 * np.abs(np.linalg.det(E)), 3), n)
    return (sp.diags(1.0 / np.maximum(area, 1e-12)) @ W).tocsr()


def row_shift(rows: dict, knots, *, to_template: bool) -> np.ndarray:
    """(n,) cm: how far along its depth each vertex moves between the body's
    rows and the template's (``to_template``) or back; beyond the last key row
    the shift stays the last one's."""
    out = np.zeros(len(rows["vertex_depth"]))
    for fam, (t, b) in enumerate(knots):
        m = rows["vertex_family"] == fam
        d = rows["vertex_depth"][m]
        src, dst = (b, t) if to_template else (t, b)
        new = np.where(d < src[-1], np.interp(d, src, dst), d + dst[-1] - src[-1])
        out[m] = new - d
    return out


def dims_row_shift(rows: dict, dims: dict, *, to_template: bool) -> np.ndarray | None:
    """:func:`row_shift` between the template's rows and the key rows of
    tailoring dimensions ``dims`` (cm); None when there is nothing to move
    (no shift above :data:`SHIFT_TOL`, or rows not in the template's order)."""
    knots = key_row_knots(rows["key_depth"], key_row_depths(dims))
    if knots is None:
        return None
    shift = row_shift(rows, knots, to_template=to_template)
    return shift if np.abs(shift).max() >= SHIFT_TOL else None


def move_rows(X: np.ndarray, D: sp.csr_matrix, shift: np.ndarray | None) -> np.ndarray:
    """``X`` ((n, 3) cm) with every vertex moved along the surface by its
    ``shift`` ((n,) cm along its depth; None: ``X`` itself), first order: the
    shift times the surface's derivative along the depth (``D``,
    :func:`depth_derivative`)."""
    return X if shift is None else X + shift[:, None] * (D @ X)


def to_template_rows(X: np.ndarray, rows: dict, D: sp.csr_matrix, dims: dict) -> np.ndarray:
    """``X`` ((n, 3) cm, its rows at the key rows of ``dims``) with every
    upper-body and sleeve vertex moved along the surface to where the
    template's rows are (:func:`move_rows`)."""
    return move_rows(X, D, dims_row_shift(rows, dims, to_template=True))
