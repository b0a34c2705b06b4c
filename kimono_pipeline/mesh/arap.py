"""As-rigid-as-possible deformation toward per-face rest shapes (Sorkine & Alexa 2007).

The rest shape of each triangle is given per face corner (``(m, 3, d)``, d = 2
for a flat cloth pattern in bolt cm, or 3), so a surface can be relaxed toward
being isometric to its UV layout. Fixed vertices are Dirichlet constraints; the
system matrix is factorised once (:class:`ARAP`) and reused every iteration.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

#: Smallest cotangent weight kept (obtuse rest triangles give negative weights).
MIN_COT = 1e-3


def _cot_weights(P: np.ndarray) -> np.ndarray:
    """Half-cotangent weights (m, 3) of rest triangles ``P`` ((m, 3, d)); weight k is of
    the edge opposite corner k."""
    w = np.empty(P.shape[:2])
    for k in range(3):
        a = P[:, (k + 1) % 3] - P[:, k]
        b = P[:, (k + 2) % 3] - P[:, k]
        dot = np.einsum("ij,ij->i", a, b)
        cross = np.linalg.norm(
            np.cross(np.pad(a, ((0, 0), (0, 3 - a.shape[1]))), np.pad(b, ((0, 0), (0, 3 - b.shape[1])))),
            axis=1,
        )
        w[:, k] = 0.5 * dot / np.maximum(cross, 1e-12)
    return np.maximum(w, MIN_COT)


class ARAP:
    """Precomputed ARAP solver: the cotangent Laplacian of the rest shapes, factorised once.

    Parameters
    ----------
    F : (m, 3) int
        Triangles (only these enter the energy).
    rest : (m, 3, d) float
        Rest coordinates of every face corner, d = 2 (a flat pattern, bolt cm)
        or 3, in the unit of the positions solved for.
    fixed : (n,) bool
        Vertices that keep their position; its length is the number of vertices.

    Attributes
    ----------
    w : (m, 3) float
        Half-cotangent weight of the edge opposite each corner (at least :data:`MIN_COT`).
    free, cons : (k,) int
        Indices of the free and of the fixed vertices.
    """

    def __init__(self, F: np.ndarray, rest: np.ndarray, fixed: np.ndarray):
        self.F = np.asarray(F, dtype=np.int64)
        self.rest = np.asarray(rest, dtype=float)
        self.fixed = np.asarray(fixed, dtype=bool)
        n = len(self.fixed)
        self.w = _cot_weights(self.rest)
        # edges (i, j) opposite corner k: i = corner k+1, j = corner k+2
        self.ei = np.concatenate([self.F[:, (k + 1) % 3] for k in range(3)])
        self.ej = np.concatenate([self.F[:, (k + 2) % 3] for k in range(3)])
        self.ew = np.concatenate([self.w[:, k] for k in range(3)])
        L = sp.coo_matrix(
            (
                np.concatenate([self.ew, self.ew, -self.ew, -self.ew]),
                (
                    np.concatenate([self.ei, self.ej, self.ei, self.ej]),
                    np.concatenate([self.ei, self.ej, self.ej, self.ei]),
                ),
            ),
            shape=(n, n),
        ).tocsr()
        self.free = np.nonzero(~self.fixed)[0]
        self.cons = np.nonzero(self.fixed)[0]
        self.L_fc = L[self.free][:, self.cons]
        self.lu = splu(L[self.free][:, self.free].tocsc())
        # rest edge vectors per face and edge slot
        self.dp = np.stack(
            [self.rest[:, (k + 1) % 3] - self.rest[:, (k + 2) % 3] for k in range(3)], 1
        )  # (m, 3, d)

    def _rotations(self, X: np.ndarray) -> np.ndarray:
        F = self.F
        dx = np.stack([X[F[:, (k + 1) % 3]] - X[F[:, (k + 2) % 3]] for k in range(3)], 1)
        S = np.einsum("mk,mki,mkj->mij", self.w, dx, self.dp)  # (m, 3, d)
        U, _, Vt = np.linalg.svd(S, full_matrices=False)
        return U @ Vt  # closest matrix with orthonormal columns (no reflection for d = 2)

    def solve(self, X0: np.ndarray, iters: int = 30) -> np.ndarray:
        """Relax ``X0`` for ``iters`` local-global iterations.

        Parameters
        ----------
        X0 : (n, 3) float
            Start positions, cm; the fixed vertices keep theirs.
        iters : int
            Iterations (each: best rotations per face, then one linear solve).

        Returns
        -------
        (n, 3) float
            The relaxed positions, cm (a new array).
        """
        X = np.array(X0, dtype=float, copy=True)
        for _ in range(iters):
            R = self._rotations(X)
            rhs_e = np.einsum("mij,mkj->mki", R, self.dp)  # (m, 3, 3): R (p_i - p_j)
            b = np.zeros_like(X)
            for k in range(3):
                contrib = self.w[:, k, None] * rhs_e[:, k]
                np.add.at(b, self.F[:, (k + 1) % 3], contrib)
                np.add.at(b, self.F[:, (k + 2) % 3], -contrib)
            rhs = b[self.free] - self.L_fc @ X[self.cons]
            X[self.free] = self.lu.solve(rhs)
        return X


def arap(V, F, rest, fixed, iters: int = 30) -> np.ndarray:
    """One call: relax ``V`` toward the per-corner ``rest`` shapes, ``fixed`` vertices kept.

    Parameters
    ----------
    V : (n, 3) float
        Start positions, cm.
    F : (m, 3) int
    rest : (m, 3, d) float
        Rest coordinates of every face corner (d = 2 or 3), cm.
    fixed : (n,) bool
    iters : int

    Returns
    -------
    (n, 3) float
        The relaxed positions, cm (see :class:`ARAP`).
    """
    return ARAP(F, rest, fixed).solve(V, iters)
