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
    """Depth (cm along the bolt) of the rows the tailoring places, per piece family.

    Below the body panel's shoulder fold: the back neckline (繰越), the collar
    band's lower edge (+ 衿幅 / 2, the collar worn folded), the armhole's bottom
    (袖付), the 剣先 (衽下がり) and the 身八つ口's bottom (袖付 + 身八つ口).
    Below the sleeve's top fold: the same rows down to the armhole's bottom
    (the sleeve is sewn on along them), the cuff opening's bottom (袖口), where
    the rounded corner starts (袖丈 - 袖の丸み) and the bottom fold (袖丈)
    (docs/tailoring.md 2.1, 2.6).

    Parameters
    ----------
    dims : dict
        Tailoring dimensions ``{name: cm}``.

    Returns
    -------
    dict
        ``{"migoro": {row: cm}, "sode": {row: cm}}`` (the families of
        :data:`KEY_ROW_PIECES`); rows ``neckline``, ``collar_band``,
        ``armhole_bottom`` for both, ``kensaki`` and ``miyatsuguchi_bottom`` for
        the body panels, ``cuff_bottom``, ``corner_top`` and ``bottom_fold`` for
        the sleeves.

    Raises
    ------
    RowsError
        When ``dims`` lacks a dimension the rows need.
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
    face_part : (m,) int
        The bolt piece of every face (index into ``part_names``).
    part_names : sequence of str
        The pieces' names (:data:`~kimono_pipeline.tailoring.bolt.PART_NAMES`).
    template_dims : dict
        The template's tailoring dimensions (cm): its cutting layout puts each
        piece's fold in the middle of its rectangle.
    skirt : (m,) bool
        Faces of the skirt (the body panels' part under the ohashori fold).

    Returns
    -------
    dict
        ``face_depth`` (m,) float, cm (NaN off the families), ``face_family``
        (m,) int (index into :data:`KEY_ROW_PIECES`, -1: none), ``face_sign``
        (m,) float (+1 where the depth grows with the bolt's v, -1 where it
        shrinks, 0 off the families), ``vertex_depth`` (n,) float, cm and
        ``vertex_family`` (n,) int: a vertex on both families (the armhole seam,
        where their rows agree) is the sleeve's; ``key_depth``:
        :func:`key_row_depths` of ``template_dims``.

    Raises
    ------
    RowsError
        When ``template_dims`` lacks a dimension the key rows need.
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
    """The faces of the connected piece of cloth the hem belongs to.

    That is the skirt under the ohashori fold: the hem is the garment's lowest
    edge.

    Parameters
    ----------
    V : (n, 3) float
        Vertices, cm, y up.
    F : (m, 3) int

    Returns
    -------
    (m,) bool
    """

    F = np.asarray(F, np.int64)
    comp = vertex_components(F, len(V))
    return comp[F[:, 0]] == comp[int(np.argmin(np.asarray(V)[:, 1]))]


def key_row_knots(template_key: dict, key: dict):
    """The piecewise-linear map of depths below the fold, template -> body, per family.

    Parameters
    ----------
    template_key, key : dict
        :func:`key_row_depths` of the template and of the body.

    Returns
    -------
    list of (t, b) or None
        Per family of :data:`KEY_ROW_PIECES`, in order: the template's depths
        ``t`` and the body's ``b`` ((r + 1,) float each, cm, increasing) of the
        fold (0) and the key rows, sorted by the template's depth. None (and a
        warning logged) when the body's rows are not in the template's order
        (the map would fold back).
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
    """The operator that gives the derivative of the surface along the depth below the fold.

    Each face's UV -> 3D Jacobian along the bolt, signed so that it points to
    growing depth, area-weighted over the vertex's family faces; zero at
    vertices off the families.

    Parameters
    ----------
    F : (m, 3) int
    uv : (m, 3, 2) float
        Bolt UV of every face corner, cm.
    rows : dict
        :func:`template_rows`.

    Returns
    -------
    (n, n) scipy.sparse.csr_matrix
        ``D @ X`` for vertices ``X`` ((n, 3), cm) is the (n, 3) derivative
        dX / d(depth) (cm per cm of bolt).
    """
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
    """How far along its depth each vertex moves between the body's rows and the template's.

    Beyond the last key row the shift stays the last one's.

    Parameters
    ----------
    rows : dict
        :func:`template_rows`.
    knots : list of (t, b)
        :func:`key_row_knots` (not None).
    to_template : bool
        True: from the body's rows to the template's; False: back.

    Returns
    -------
    (n,) float
        Shift along the depth, cm (0 off the families).
    """
    out = np.zeros(len(rows["vertex_depth"]))
    for fam, (t, b) in enumerate(knots):
        m = rows["vertex_family"] == fam
        d = rows["vertex_depth"][m]
        src, dst = (b, t) if to_template else (t, b)
        new = np.where(d < src[-1], np.interp(d, src, dst), d + dst[-1] - src[-1])
        out[m] = new - d
    return out


def dims_row_shift(rows: dict, dims: dict, *, to_template: bool) -> np.ndarray | None:
    """:func:`row_shift` between the template's rows and the key rows of tailoring dimensions ``dims``.

    Parameters
    ----------
    rows : dict
        :func:`template_rows` (its ``key_depth`` is the template's).
    dims : dict
        Tailoring dimensions ``{name: cm}``.
    to_template : bool
        As :func:`row_shift`.

    Returns
    -------
    (n,) float or None
        Shift along the depth, cm; None when there is nothing to move (no shift
        above :data:`SHIFT_TOL`, or rows not in the template's order).

    Raises
    ------
    RowsError
        When ``dims`` lacks a dimension the key rows need.
    """
    knots = key_row_knots(rows["key_depth"], key_row_depths(dims))
    if knots is None:
        return None
    shift = row_shift(rows, knots, to_template=to_template)
    return shift if np.abs(shift).max() >= SHIFT_TOL else None


def move_rows(X: np.ndarray, D: sp.csr_matrix, shift: np.ndarray | None) -> np.ndarray:
    """``X`` with every vertex moved along the surface by its shift, to first order.

    The move is the shift times the surface's derivative along the depth
    (``D``, :func:`depth_derivative`).

    Parameters
    ----------
    X : (n, 3) float
        Vertices, cm.
    D : (n, n) scipy.sparse.csr_matrix
        :func:`depth_derivative`.
    shift : (n,) float or None
        cm along each vertex's depth (:func:`dims_row_shift`); None: no move.

    Returns
    -------
    (n, 3) float
        Moved vertices, cm (``X`` itself when ``shift`` is None).
    """
    return X if shift is None else X + shift[:, None] * (D @ X)


def to_template_rows(X: np.ndarray, rows: dict, D: sp.csr_matrix, dims: dict) -> np.ndarray:
    """``X``, whose rows lie at the key rows of ``dims``, moved to the template's rows.

    Every upper-body and sleeve vertex moves along the surface to where the
    template's rows are (:func:`move_rows`), so that shapes of sizes whose key
    rows differ blend row by row.

    Parameters
    ----------
    X : (n, 3) float
        Vertices in the template's topology, cm.
    rows : dict
        :func:`template_rows`.
    D : (n, n) scipy.sparse.csr_matrix
        :func:`depth_derivative`.
    dims : dict
        Tailoring dimensions ``{name: cm}`` of the body ``X`` was made for.

    Returns
    -------
    (n, 3) float
        Vertices, cm.

    Raises
    ------
    RowsError
        When ``dims`` lacks a dimension the key rows need.
    """
    return move_rows(X, D, dims_row_shift(rows, dims, to_template=True))
