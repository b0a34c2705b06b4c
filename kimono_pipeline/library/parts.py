"""Parts of the template: the regions that one group of body measurements drives.

The method (docs/published_method.md, step 2) fits blend weights per part because each body
measurement moves some regions of a kimono and not others: height the lengths,
hip the skirt's widths, bust the upper body, arm length the sleeves. A part is
a set of garment pieces (the eight bolt pieces, :data:`bolt.PART_NAMES`),
optionally limited to one layer of the worn garment: the ``skirt`` (the
component that reaches the hem, under the ohashori fold) or the ``upper`` body
(everything else). The mapping lives in ``config.yaml`` ``parts:``.

Seams are the template vertices shared by the faces of two parts; after a
per-part fit they are where the parts must meet again. Lengths in cm.
"""

from __future__ import annotations

import numpy as np

from ..errors import PartsError
from ..io import load_template, write_json, write_npz
from ..mesh.topology import vertex_components

#: The layers a part may be limited to: ``any`` (the pieces' every face), the
#: ``upper`` body or the ``skirt`` (:func:`face_layers`).
LAYERS = ("any", "upper", "skirt")


def face_layers(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Which faces are the skirt's.

    The skirt is the connected component holding the template's lowest vertex
    (the hem); the upper body hangs over it.

    Parameters
    ----------
    V : (n, 3) float
        Template vertices, cm (y up).
    F : (m, 3) int
        Template faces.

    Returns
    -------
    (m,) bool
        True for the skirt's faces.
    """
    comp = vertex_components(F, len(V))
    return comp[F[:, 0]] == comp[int(np.argmin(V[:, 1]))]


def build_parts(V, F, face_piece, piece_names, definitions: dict, *, key: str = "parts"):
    """Face label per part and the seam vertex sets between parts.

    Parameters
    ----------
    V : (n, 3) float
        Template vertices, cm.
    F : (m, 3) int
        Template faces.
    face_piece : (m,) int
        Bolt piece of every face (index into ``piece_names``).
    piece_names : sequence of str
        The bolt pieces' names.
    definitions : dict
        Part name -> ``{"pieces": [...], "layer": "any"|"upper"|"skirt",
        "measurements": [...], "dimensions": [...]}`` (config.yaml ``parts:``).
    key : str
        Where ``definitions`` came from, for error messages.

    Returns
    -------
    face_part : (m,) int
        Index into ``names`` for every face.
    names : list of str
        Part names in definition order.
    seams : dict
        ``(a, b)`` part-index pair (a < b) -> sorted (k,) int vertex indices
        shared by faces of both parts.

    Raises
    ------
    PartsError
        A piece name unknown to the template, a face claimed by two parts or
        by none, or a part with no face.
    """
    F = np.asarray(F, dtype=np.int64)
    piece_names = [str(p) for p in piece_names]
    skirt = face_layers(V, F)
    names = list(definitions)
    face_part = np.full(len(F), -1, dtype=np.int64)
    for i, name in enumerate(names):
        d = definitions[name]
        unknown = [p for p in d["pieces"] if p not in piece_names]
        if unknown:
            raise PartsError(f"{key}.{name}.pieces: {unknown} are not pieces of the template {piece_names}")
        layer = d.get("layer", "any")
        if layer not in LAYERS:
            raise PartsError(f"{key}.{name}.layer: expected one of {list(LAYERS)}, got {layer!r}")
        mine = np.isin(face_piece, [piece_names.index(p) for p in d["pieces"]])
        if layer != "any":
            mine &= skirt if layer == "skirt" else ~skirt
        if not mine.any():
            raise PartsError(f"{key}.{name}: no face of the template is in pieces {d['pieces']} ({layer})")
        twice = mine & (face_part >= 0)
        if twice.any():
            other = names[face_part[np.argmax(twice)]]
            raise PartsError(f"{key}.{name}: {int(twice.sum())} faces are also in part {other!r}")
        face_part[mine] = i
    if (face_part < 0).any():
        left = sorted({piece_names[p] for p in face_piece[face_part < 0]})
        raise PartsError(f"{key}: {int((face_part < 0).sum())} faces of pieces {left} are in no part")
    return face_part, names, seam_vertices(F, face_part, len(V))


def seam_vertices(F: np.ndarray, face_part: np.ndarray, n: int) -> dict:
    """The vertices shared by the faces of two parts, for every pair of parts.

    Parameters
    ----------
    F : (m, 3) int
        Faces.
    face_part : (m,) int
        Part of every face.
    n : int
        Vertex count.

    Returns
    -------
    dict
        ``(a, b)`` part-index pair (a < b) -> sorted (k,) int vertex indices on
        faces of both; pairs that share none are left out.
    """
    k = int(face_part.max()) + 1
    on = np.zeros((n, k), dtype=bool)
    for c in range(3):
        on[F[:, c], face_part] = True
    seams = {}
    for a in range(k):
        for b in range(a + 1, k):
            shared = np.flatnonzero(on[:, a] & on[:, b])
            if len(shared):
                seams[(a, b)] = shared
    return seams


def run(template_dir, out_npz, out_json, *, parts: dict) -> dict:
    """Stage ``build_parts``: template -> parts.npz (face labels, seams) + figures JSON.

    Parameters
    ----------
    template_dir : path
        The directory of template.npz.
    out_npz, out_json : path
        Get ``face_part``, ``part_names`` and ``seam__<a>__<b>``, and the figures.
    parts : dict
        config.yaml ``parts:`` (:func:`build_parts` ``definitions``).

    Returns
    -------
    dict
        The figures written: ``unit``, ``faces_per_part``, ``seam_vertices``
        (``"a|b"`` -> count) and ``parts`` (the definitions).

    Raises
    ------
    PartsError
        As :func:`build_parts`.
    """

    t = load_template(template_dir)
    face_part, names, seams = build_parts(t["V"], t["F"], t["face_part"], t["part_names"], parts)
    arrays = {"face_part": face_part, "part_names": np.array(names)}
    for (a, b), idx in seams.items():
        arrays[f"seam__{names[a]}__{names[b]}"] = idx
    write_npz(out_npz, **arrays)
    fig = {
        "unit": "cm",
        "faces_per_part": {n: int((face_part == i).sum()) for i, n in enumerate(names)},
        "seam_vertices": {f"{names[a]}|{names[b]}": int(len(idx)) for (a, b), idx in seams.items()},
        "parts": {n: dict(parts[n]) for n in names},
    }
    write_json(out_json, fig)
    return fig
