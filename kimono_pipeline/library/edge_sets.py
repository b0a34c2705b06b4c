"""Measurement edge sets: for every dimension, the template edges along the
tailor's measuring line, split by the part that carries it.

A dimension on a mesh is the sum of the lengths of a fixed set of its edges
(docs/published_method.md, step 2). The lines come from the template's own definitions: the
template's ``edges_<dimension>`` arrays, which the tailor (or a CAD template)
draws along the piece's rows and columns, from seam to seam. They are checked
here, not trusted: every edge must be an edge of the template, every set a
chain of paths, and each one measured on the template must give the tailoring
dimension the template was made from. Lengths in cm.
"""

from __future__ import annotations

import numpy as np

from ..errors import EdgeSetError
from ..io import load_template, round_floats, write_json, write_npz
from ..mesh.measure import EDGE_SET_SCALE, UV_EDGE_SETS, dimensions
from ..tailoring.constants import EDGE_SET_TEMPLATE_RTOL


def mesh_edges(F: np.ndarray) -> np.ndarray:
    """The unique undirected edges of a mesh.

    Parameters
    ----------
    F : (m, 3) int
        Faces.

    Returns
    -------
    (e, 2) int
        Each edge once, its row sorted, rows in lexicographic order.
    """
    F = np.asarray(F, dtype=np.int64)
    return np.unique(np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1), axis=0)


def _edge_keys(E: np.ndarray, n: int) -> np.ndarray:
    E = np.sort(np.asarray(E, dtype=np.int64), axis=1)
    return E[:, 0] * n + E[:, 1]


def edge_face_parts(F: np.ndarray, face_part: np.ndarray, n: int, edges: np.ndarray) -> np.ndarray:
    """How many faces of each part touch each of some edges.

    Parameters
    ----------
    F : (m, 3) int
        Faces.
    face_part : (m,) int
        Part of every face.
    n : int
        Vertex count.
    edges : (k, 2) int
        The edges, either orientation.

    Returns
    -------
    (k, p) int
        Faces of each part (``p = face_part.max() + 1``) at each edge.
    """
    F = np.asarray(F, dtype=np.int64)
    he = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    hp = np.tile(face_part, 3)
    keys = _edge_keys(he, n)
    want = _edge_keys(edges, n)
    order = np.argsort(keys, kind="stable")
    counts = np.zeros((len(edges), int(face_part.max()) + 1), dtype=np.int64)
    lo = np.searchsorted(keys[order], want, side="left")
    hi = np.searchsorted(keys[order], want, side="right")
    for j in range(counts.shape[1]):  # a handful of parts
        c = np.concatenate([[0], np.cumsum(hp[order] == j)])
        counts[:, j] = c[hi] - c[lo]
    return counts


def check_paths(name: str, edges: np.ndarray, F: np.ndarray, n: int) -> None:
    """Check that an edge set is made of template edges forming simple paths.

    Parameters
    ----------
    name : str
        The dimension's name, for messages.
    edges : (k, 2) int
        The edge set.
    F : (m, 3) int
        The template's faces.
    n : int
        The template's vertex count.

    Raises
    ------
    EdgeSetError
        An empty or misshapen array, a vertex index out of range, a repeated
        edge, an edge that is not the template's, or a vertex on more than two
        of the edges.
    """
    edges = np.asarray(edges, dtype=np.int64)
    if edges.ndim != 2 or edges.shape[1] != 2 or len(edges) == 0:
        raise EdgeSetError(f"edge set {name!r}: expected a (k, 2) array with k > 0, got shape {edges.shape}")
    if edges.min() < 0 or edges.max() >= n:
        raise EdgeSetError(f"edge set {name!r}: vertex index outside 0..{n - 1}")
    keys = _edge_keys(edges, n)
    if len(np.unique(keys)) != len(keys):
        raise EdgeSetError(f"edge set {name!r}: an edge is listed twice")
    missing = ~np.isin(keys, _edge_keys(mesh_edges(F), n))
    if missing.any():
        a, b = edges[np.argmax(missing)]
        raise EdgeSetError(
            f"edge set {name!r}: ({a}, {b}) and {int(missing.sum()) - 1} more are not template edges"
        )
    degree = np.bincount(edges.ravel(), minlength=n)
    if degree.max() > 2:
        raise EdgeSetError(
            f"edge set {name!r}: vertex {int(np.argmax(degree))} is on {degree.max()} of its edges"
        )


def build_edge_sets(V, F, definitions: dict, face_part, part_names, carried: dict) -> dict:
    """Edge sets per dimension and per part.

    Parameters
    ----------
    V : (n, 3) float
        Template vertices, cm.
    F : (m, 3) int
        Template faces.
    definitions : dict
        Dimension -> (k, 2) int template edges along its measuring line.
    face_part : (m,) int
        Part of every face (:func:`kimono_pipeline.library.parts.build_parts`).
    part_names : sequence of str
        The parts' names, in ``face_part``'s order.
    carried : dict
        Part name -> the dimensions it carries (config.yaml ``parts.<name>.dimensions``).

    Returns
    -------
    dict
        ``"edges"``: dimension -> (k, 2) int, the whole line (rows sorted along it
        as given); ``"part_edges"``: ``(part, dimension)`` -> the edges of that
        line that lie on the part. An edge on the seam of two parts that both
        carry the dimension goes to the part with more faces at the edge, then
        to the part named first.

    Raises
    ------
    EdgeSetError
        An invalid line, a dimension that no part carries, or a part that
        claims a dimension none of whose edges lies on it.
    """
    F = np.asarray(F, dtype=np.int64)
    n = len(V)
    part_names = list(part_names)
    for part, dims in carried.items():
        unknown = [d for d in dims if d not in definitions]
        if unknown:
            raise EdgeSetError(
                f"parts.{part}.dimensions: {unknown} have no measuring line; "
                f"the template has {sorted(definitions)}"
            )
    edges, part_edges = {}, {}
    for name in sorted(definitions):
        e = np.asarray(definitions[name], dtype=np.int64)
        check_paths(name, e, F, n)
        edges[name] = e
        owners = [p for p in part_names if name in carried.get(p, ())]
        if not owners:
            raise EdgeSetError(f"dimension {name!r}: no part carries it (parts.<part>.dimensions)")
        counts = edge_face_parts(F, face_part, n, e)[:, [part_names.index(p) for p in owners]]
        # argmax takes the first of equal counts: the part named first wins a tie
        owner = np.argmax(counts, axis=1)
        lost = counts[np.arange(len(e)), owner] == 0
        if lost.any():
            raise EdgeSetError(
                f"dimension {name!r}: {int(lost.sum())} of its edges lie on no part "
                f"that carries it ({owners})"
            )
        for j, p in enumerate(owners):
            mine = e[owner == j]
            if len(mine) == 0:
                raise EdgeSetError(f"parts.{p}.dimensions: {name!r} has no edge on part {p!r}")
            part_edges[(p, name)] = mine
    return {"edges": edges, "part_edges": part_edges}


def template_check(V, edges: dict, template_dims: dict, *, rel_tol: float = EDGE_SET_TEMPLATE_RTOL) -> dict:
    """Every 3D edge set measured on the template against the template's own
    tailoring dimension.

    Parameters
    ----------
    V : (n, 3) float
        Template vertices, cm.
    edges : dict
        Dimension -> (k, 2) int edge set; the UV-measured ones are left out.
    template_dims : dict
        The template's tailoring dimensions, name -> cm.
    rel_tol : float
        The largest relative error accepted.

    Returns
    -------
    dict
        Per 3D dimension: ``template_cm`` (measured), ``dimension_cm`` and
        ``rel_error``.

    Raises
    ------
    EdgeSetError
        An edge set with no tailoring dimension of its name, or one measuring
        more than ``rel_tol`` off it.
    """
    measured = dimensions(V, {k: e for k, e in edges.items() if k not in UV_EDGE_SETS})
    out = {}
    for name, value in sorted(measured.items()):
        if name not in template_dims:
            raise EdgeSetError(f"edge set {name!r}: the template has no tailoring dimension of that name")
        rel = (value - template_dims[name]) / template_dims[name]
        if abs(rel) > rel_tol:
            raise EdgeSetError(
                f"edge set {name!r}: measures {value:.3f} cm on the template, its dimension is "
                f"{template_dims[name]:.3f} cm ({100 * rel:+.2f} %, at most {100 * rel_tol:.2f} %)"
            )
        out[name] = {"template_cm": value, "dimension_cm": float(template_dims[name]), "rel_error": rel}
    return out


def load_edge_sets(path) -> dict:
    """Read :func:`run`'s npz back.

    Parameters
    ----------
    path : path
        edge_sets.npz.

    Returns
    -------
    dict
        ``"edges"``: dimension -> (k, 2) int; ``"part_edges"``: ``(part,
        dimension)`` -> (k, 2) int.
    """
    out = {"edges": {}, "part_edges": {}}
    with np.load(path) as z:
        for k in z.files:
            kind, *rest = k.split("__")
            if kind == "edges":
                out["edges"][rest[0]] = z[k]
            elif kind == "part_edges":
                out["part_edges"][(rest[0], rest[1])] = z[k]
    return out


def run(template_dir, parts_npz, out_npz, out_json, *, parts: dict) -> dict:
    """Stage ``build_edge_sets``: template + parts -> edge_sets.npz + figures JSON.

    Parameters
    ----------
    template_dir : path
        The directory of template.npz, whose ``edges_<dimension>`` arrays are the
        measuring lines.
    parts_npz : path
        ``build_parts``' npz.
    out_npz, out_json : path
        Get the edge sets (``edges__<dimension>``,
        ``part_edges__<part>__<dimension>``) and the figures.
    parts : dict
        config.yaml ``parts:`` (each part's ``dimensions``).

    Returns
    -------
    dict
        The figures written: ``unit``, ``template`` (:func:`template_check`),
        ``uv_measured``, ``edge_set_scale`` and ``parts`` (part -> dimension ->
        edge count).

    Raises
    ------
    EdgeSetError
        Naming the template: no measuring lines, or any error of
        :func:`build_edge_sets` or :func:`template_check`.
    """

    t = load_template(template_dir)
    with np.load(parts_npz) as z:
        face_part, part_names = z["face_part"], [str(p) for p in z["part_names"]]
    definitions = {k[len("edges_") :]: v for k, v in t.items() if k.startswith("edges_")}
    if not definitions:
        raise EdgeSetError(f"{t['path']}: no edges_<dimension> arrays (the template's measuring lines)")
    try:
        sets = build_edge_sets(
            t["V"], t["F"], definitions, face_part, part_names, {p: parts[p]["dimensions"] for p in parts}
        )
        check = template_check(t["V"], sets["edges"], t["dims"])
    except EdgeSetError as exc:
        raise EdgeSetError(f"{t['path']}: {exc}") from None
    arrays = {f"edges__{k}": e for k, e in sets["edges"].items()}
    arrays.update({f"part_edges__{p}__{d}": e for (p, d), e in sets["part_edges"].items()})
    write_npz(out_npz, **arrays)
    fig = {
        "unit": "cm",
        "template": check,
        "uv_measured": sorted(UV_EDGE_SETS),
        "edge_set_scale": dict(EDGE_SET_SCALE),
        "parts": {
            p: {d: int(len(e)) for (q, d), e in sorted(sets["part_edges"].items()) if q == p}
            for p in part_names
        },
    }
    write_json(out_json, round_floats(fig, 6))
    return fig
