"""Mesh connectivity and normals: components, boundary loops, vertex normals."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components


def boundary_loops(F: np.ndarray) -> list[np.ndarray]:
    """Ordered vertex indices of every boundary loop of ``F`` (libigl).

    Parameters
    ----------
    F : (m, 3) int

    Returns
    -------
    list of (k,) int64
        One array per loop, its vertices in order along the loop.
    """
    import igl  # noqa: PLC0415

    return [np.asarray(L, dtype=np.int64) for L in igl.boundary_loop_all(np.asarray(F, dtype=np.int64))]


def _face_normals(X: np.ndarray, F: np.ndarray) -> np.ndarray:
    return np.cross(X[F[:, 1]] - X[F[:, 0]], X[F[:, 2]] - X[F[:, 0]])


def vertex_normals(X: np.ndarray, F: np.ndarray, VF=None) -> np.ndarray:
    """Unit area-weighted vertex normals.

    Parameters
    ----------
    X : (n, 3) float
        Vertices.
    F : (m, 3) int ndarray
        Triangles; their orientation gives the normals' side.
    VF : (n, m) scipy.sparse matrix, optional
        The vertex-face incidence, when it is precomputed.

    Returns
    -------
    (n, 3) float
        Unit normals (zero at a vertex on no face).
    """
    if VF is None:
        m = len(F)
        VF = sp.csr_matrix((np.ones(3 * m), (F.T.ravel(), np.tile(np.arange(m), 3))), shape=(len(X), m))
    N = VF @ _face_normals(X, F)
    return N / np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-12)


def vertex_components(F: np.ndarray, n: int) -> np.ndarray:
    """Connected-component label of every vertex (edges of ``F`` connect).

    Parameters
    ----------
    F : (m, 3) int
    n : int
        Number of vertices.

    Returns
    -------
    (n,) int
        Labels 0, 1, ...; a vertex on no face is a component of its own.
    """

    F = np.asarray(F, dtype=np.int64)
    i = np.concatenate([F[:, 0], F[:, 1], F[:, 2]])
    j = np.concatenate([F[:, 1], F[:, 2], F[:, 0]])
    return connected_components(sp.coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n)), directed=False)[1]


def edge_slots(X: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Edge vector of each face's slot k, from corner k+2 to corner k+1.

    That is the edge opposite corner k, as the cotangent weights are indexed.

    Parameters
    ----------
    X : (n, d) float
        Vertex coordinates (3D, or UV with d = 2).
    F : (m, 3) int ndarray

    Returns
    -------
    (m, 3, d) float
    """
    return np.stack([X[F[:, (k + 1) % 3]] - X[F[:, (k + 2) % 3]] for k in range(3)], 1)


def edge_chains(E: np.ndarray) -> list[np.ndarray]:
    """Vertex chains of edges ``E`` that form open paths.

    Parameters
    ----------
    E : (e, 2) int
        Edges; each vertex on at most two of them.

    Returns
    -------
    list of (k,) int64
        One chain per path, its vertices in order from the path's end with the
        smaller index; closed loops are left out.
    """
    adj: dict = {}
    for a, b in E:
        adj.setdefault(int(a), []).append(int(b))
        adj.setdefault(int(b), []).append(int(a))
    seen, out = set(), []
    for start in sorted(v for v, nb in adj.items() if len(nb) == 1):
        if start in seen:
            continue
        chain, prev, cur = [start], -1, start
        seen.add(start)
        while True:
            nxt = [v for v in adj[cur] if v != prev]
            if not nxt:
                break
            prev, cur = cur, nxt[0]
            chain.append(cur)
            seen.add(cur)
        out.append(np.asarray(chain, np.int64))
    return out
