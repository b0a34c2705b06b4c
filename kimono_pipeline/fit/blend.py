"""Joining the parts: each vertex's smooth blend of the part weights, the skirt
linked to the body it hangs under, and the seams' figures (crease, gaps)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.spatial import cKDTree


def part_blend(V, F, face_part, n_parts, *, screening, links=None) -> np.ndarray:
    """Smooth partition of unity of the parts over the vertices.

    Each vertex's membership is the share of its faces in each part; the blend
    solves ``(L + s I) m = s * membership`` on the mesh graph (the graph
    Laplacian ``L`` of the edges of ``F`` and ``links``), so that its rows sum
    to one and change smoothly across the seams.

    Parameters
    ----------
    V : (n, 3) float
        Vertices, cm (only their number is used).
    F : (m, 3) int
        Faces.
    face_part : (m,) int
        Part of every face, in ``0 .. n_parts - 1``.
    n_parts : int
        Number of parts ``K``.
    screening : float
        ``s``: larger is a narrower band at the seams.
    links : (l, 2) int, optional
        Extra graph edges (:func:`skirt_links`).

    Returns
    -------
    (n, K) float
        Each vertex's share of each part; rows sum to 1.
    """
    n = len(V)
    F = np.asarray(F, dtype=np.int64)
    member = np.zeros((n, n_parts))
    for c in range(3):
        np.add.at(member, (F[:, c], face_part), 1.0)
    member /= member.sum(axis=1, keepdims=True)
    E = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    if links is not None and len(links):
        E = np.concatenate([E, np.asarray(links, dtype=np.int64)])
    A = sp.coo_matrix((np.ones(len(E)), (E[:, 0], E[:, 1])), shape=(n, n)).tocsr()
    A = ((A + A.T) > 0).astype(np.float64)
    L = sp.diags(np.asarray(A.sum(axis=1)).ravel()) - A
    m = spla.splu((L + screening * sp.eye(n)).tocsc()).solve(screening * member)
    return m / m.sum(axis=1, keepdims=True)


def skirt_links(V, face_part, F, skirt_part: int, upper_parts, distance: float) -> np.ndarray:
    """Graph edges that link the skirt to the upper body it hangs under.

    Parameters
    ----------
    V : (n, 3) float
        Vertices, cm.
    face_part : (m,) int
        Part of every face.
    F : (m, 3) int
        Faces.
    skirt_part : int
        The skirt's part index.
    upper_parts : sequence of int
        The part indices to link it to.
    distance : float
        cm: skirt vertices farther than this from every vertex of ``upper_parts``
        get no link.

    Returns
    -------
    (l, 2) int
        Each linked skirt vertex and its nearest vertex of ``upper_parts``.
    """

    skirt = np.unique(F[face_part == skirt_part])
    upper = np.unique(F[np.isin(face_part, upper_parts)])
    d, j = cKDTree(V[upper]).query(V[skirt], distance_upper_bound=distance)
    ok = np.isfinite(d)
    return np.column_stack([skirt[ok], upper[j[ok]]])


def seam_crease(V, F, face_part, V_ref) -> dict:
    """How much the dihedral angles changed against a reference, at the seams and everywhere.

    A join that leaves a crease changes the dihedral angles at the seams more
    than anywhere else.

    Parameters
    ----------
    V : (n, 3) float
        The mesh, cm.
    F : (m, 3) int
        Faces.
    face_part : (m,) int
        Part of every face: an edge between faces of two parts is a seam edge.
    V_ref : (n, 3) float
        The reference mesh (the library's base), cm.

    Returns
    -------
    dict
        Degrees: ``seam_p95_deg``, ``seam_max_deg`` over the seam edges,
        ``all_p95_deg``, ``all_max_deg`` over every interior edge.
    """
    F = np.asarray(F, dtype=np.int64)
    he = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    face = np.tile(np.arange(len(F)), 3)
    key = np.sort(he, axis=1)
    order = np.lexsort((key[:, 1], key[:, 0]))
    k2 = key[order]
    same = (k2[1:] == k2[:-1]).all(axis=1)
    f1, f2 = face[order][:-1][same], face[order][1:][same]

    def angles(X):
        n = np.cross(X[F[:, 1]] - X[F[:, 0]], X[F[:, 2]] - X[F[:, 0]])
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        return np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", n[f1], n[f2]), -1, 1)))

    change = np.abs(angles(V) - angles(V_ref))
    seam = face_part[f1] != face_part[f2]
    return {
        "seam_p95_deg": float(np.percentile(change[seam], 95)),
        "seam_max_deg": float(change[seam].max()),
        "all_p95_deg": float(np.percentile(change, 95)),
        "all_max_deg": float(change.max()),
    }


def seam_gaps(parts_V: list, seams: dict) -> dict:
    """Largest distance between where two parts put their shared seam vertices.

    Parameters
    ----------
    parts_V : list of (n, 3) float
        Per part, the whole mesh as that part's own weights make it, cm.
    seams : dict
        ``(a, b)`` part-index pair -> (k,) int vertex indices shared by parts
        ``a`` and ``b``.

    Returns
    -------
    dict
        ``(a, b)`` -> the largest gap, cm.
    """
    return {
        (a, b): float(np.linalg.norm(parts_V[a][v] - parts_V[b][v], axis=1).max())
        for (a, b), v in seams.items()
    }
