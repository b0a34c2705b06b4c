"""Cloth relaxation: the fitted kimono and its bolt UV made isometric, as woven cloth is.

Units: cm, for the 3D vertices and the bolt UV alike.

A kimono is sewn from straight pieces of a bolt that barely stretches along its
warp or weft, so on the real garment one centimetre of the bolt is one
centimetre of cloth in every direction. The fitted mesh is a blend of scanned
shapes and the corrected UV follows it edge by edge; neither is a flat cloth's
development of the other (with the global UV correction, the UV -> 3D map
stretches by 3.64-9.18 % p95 over the fresh bodies and the left-out scans,
``benchmarks/figures/texture.json``). :class:`ClothRelaxer` alternates two
as-rigid-as-possible steps (Liu et al. 2008 local/global, in both directions):

1. the 3D faces toward isometries of their bolt triangles, pulled toward the
   fitted shape with weight ``pull`` (per cm² of cloth); after the last one
   every tailoring dimension is put back to its length (``hold``, the fit's
   smoothest correction);
2. the bolt triangles toward isometries of the 3D faces, each chart held on its
   anchor line of the body's cutting layout and the ohashori jump held across
   the fold, as :class:`kimono_pipeline.texture.uv.UVCorrector` holds them (the
   charts it pins, the collar's, only loosely: ``pinned_weight``; their cloth
   is pulled to the fit with ``pinned_pull``).

Relaxed from the global UV, the UV -> 3D map stretches by 1.09-1.90 % p95
along warp and weft with 0.60-0.94 deg p95 of shear, and the mean vertex error
against the garment's truth grows by 0.19 mm over the fresh bodies, 0.08 mm
over the left-out scans, 0.30 mm at most on one body (M_wide, left out).
Relaxed from the local method's UV it stretches by 1.17-2.17 % p95, and on one
left-out scan (S_narrow) 12 flipped triangles stay flipped
(``benchmarks/figures/texture.json``, made by ``benchmarks/texture_report.py``).

Both system matrices are those of the library's base shape and base UV, so
they are factorised once per library; each face's rest shape enters through
the local step only: ``sum_f A_f |J_f - R_f T_f|^2``, where ``J_f`` is the
face's map from its base triangle and ``T_f`` the map from the base triangle to
its current rest triangle. At an isometry this energy is zero as the exact ARAP
energy is, so both have the same fixed point.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from ..errors import TextureError
from .uv import W_ANCHOR, W_FOLD

#: Gradient of the linear hat functions in a triangle's edge basis: J = P^T B E^-1.
_HAT = np.array([[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]])
#: The settings of :class:`ClothRelaxer` (config.yaml ``texture.cloth``, beside ``enabled``).
SETTINGS = ("pull", "pinned_pull", "rounds", "iterations", "pinned_weight")
#: The three systems are symmetric positive definite: no pivoting keeps the
#: minimum-degree ordering's fill (the shipped template's 3D system, 12 732
#: unknowns: 0.58 M nonzeros in L + U against 0.95 M with splu's defaults, COLAMD
#: and partial pivoting; a 3-column solve in 2.2 ms against 3.2 ms, medians of 15).
_SPD = {"permc_spec": "MMD_AT_PLUS_A", "diag_pivot_thresh": 0.0, "options": {"SymmetricMode": True}}
#: Floor of the determinants in the closed-form polar factor (the Jacobians are unitless):
#: it guards degenerate faces only.
_TINY = 1e-12


def _edges(P: np.ndarray) -> np.ndarray:
    """(m, d, 2) the two edges from corner 0 of triangles ``P`` ((m, 3, d)) as columns."""
    return np.stack([P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]], axis=2)


def _local_frame(P: np.ndarray) -> np.ndarray:
    """(m, 2, 2) the edges of 3D triangles ``P`` ((m, 3, 3)) in each face's own plane frame."""
    e1, e2 = P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]
    n = np.cross(e1, e2)
    x = e1 / np.linalg.norm(e1, axis=1, keepdims=True)
    y = np.cross(n / np.linalg.norm(n, axis=1, keepdims=True), x)
    out = np.zeros((len(P), 2, 2))
    out[:, 0, 0] = np.linalg.norm(e1, axis=1)
    out[:, 0, 1] = np.einsum("ij,ij->i", e2, x)
    out[:, 1, 1] = np.einsum("ij,ij->i", e2, y)
    return out


def _gradient(F: np.ndarray, E_rest: np.ndarray, n: int):
    """The rest areas (m,) and the sparse (2m, n) gradient operator of rest
    triangles with edges ``E_rest`` ((m, 2, 2)): ``(grad @ X)[j * m + f]`` is
    column j of face f's Jacobian ``X[F_f]^T G_f`` from its rest triangle."""
    m = len(F)
    area = 0.5 * np.abs(np.linalg.det(E_rest))
    G = np.einsum("ij,fjk->fik", _HAT, np.linalg.inv(E_rest))  # (m, 3, 2)
    rows = np.broadcast_to(np.arange(2)[None, None, :] * m + np.arange(m)[:, None, None], (m, 3, 2))
    cols = np.broadcast_to(F[:, :, None], (m, 3, 2))
    grad = sp.csr_matrix((G.ravel(), (rows.ravel(), cols.ravel())), shape=(2 * m, n))
    return area, grad


def _product_entries(A: np.ndarray, B: np.ndarray):
    """The four entries, each (m,), of ``A @ B`` for 2x2 matrices ``A``, ``B``
    ((m, 2, 2)), row by row."""
    a, b = A.reshape(-1, 4).T, B.reshape(-1, 4).T
    return (
        a[0] * b[0] + a[1] * b[2],
        a[0] * b[1] + a[1] * b[3],
        a[2] * b[0] + a[3] * b[2],
        a[2] * b[1] + a[3] * b[3],
    )


def _orthonormal_columns(a0: np.ndarray, a1: np.ndarray):
    """The nearest matrices with orthonormal columns to ``[a0 a1]`` (columns (3, m)):
    ``M (M^T M)^-1/2``, closed form for the 2x2 square root."""
    dot = "ij,ij->j"
    p, q, r = (
        np.einsum(dot, a0, a0),
        np.einsum(dot, a0, a1),
        np.einsum(dot, a1, a1),
    )  # M^T M = [[p, q], [q, r]]
    s = np.sqrt(np.maximum(p * r - q * q, 0.0))
    t = np.sqrt(np.maximum(p + r + 2 * s, _TINY))
    # sqrt(M^T M) = (M^T M + s I) / t = [[a, b], [b, d]]; M times its inverse
    a, b, d = (p + s) / t, q / t, (r + s) / t
    inv_det = 1.0 / np.maximum(a * d - b * b, _TINY)
    a, b, d = a * inv_det, b * inv_det, d * inv_det
    return a0 * d - a1 * b, a1 * a - a0 * b


def _rotations(a0: np.ndarray, a1: np.ndarray):
    """The nearest rotations (det +1) to ``[a0 a1]`` (columns (2, m)), as columns."""
    theta = np.arctan2(a0[1] - a1[0], a0[0] + a1[1])
    c, s = np.cos(theta), np.sin(theta)
    return np.stack([c, s]), np.stack([-s, c])


class ClothRelaxer:
    """Precompute-once cloth relaxation for one library and its UV corrector.

    Parameters
    ----------
    corrector : kimono_pipeline.texture.uv.UVCorrector
        Its split vertices (one per vertex and chart), anchors and fold links
        hold the bolt UV as the UV correction holds them; its base UV
        (``corrector.uv0``, (m, 3, 2) float, cm) is the 3D step's rest shape.
    V_base : (n, 3) float
        The library's base shape, cm (the UV step's rest shape).
    pull : float
        Weight (per cm² of cloth) of the pull toward the fitted shape, > 0;
        toward 0 the cloth finds its own shape, large keeps the fit.
    pinned_pull : float
        The same on the faces of the charts the corrector pins (the collar), >= 0.
    rounds, iterations : int
        Alternations of the 3D and the UV step, and local/global iterations per
        step, each >= 1.
    pinned_weight : float
        Weight per split vertex that holds a chart the corrector pins
        (``corrector.pinned``) at its place in the body's layout, beside its
        anchor line, >= 0.

    Attributes
    ----------
    F : (m, 3) int
        The library's faces.
    mass : (n,) float
        Pull weight times each vertex's share of the base bolt area (a third of
        each face around it, cm²).
    wu, wv : (k,) float
        Weights that hold each split vertex's u (weft) and v (warp) on its
        target in the body's layout (0 where free).

    Raises
    ------
    TextureError
        When a weight or count is out of its range above (the message names
        the ``texture.cloth`` setting).
    """

    def __init__(
        self,
        corrector,
        V_base,
        *,
        pull: float,
        pinned_pull: float,
        rounds: int,
        iterations: int,
        pinned_weight: float,
    ):
        if not pull > 0:
            raise TextureError(f"texture.cloth.pull: expected a weight > 0, got {pull!r}")
        if not pinned_pull >= 0:
            raise TextureError(f"texture.cloth.pinned_pull: expected a weight >= 0, got {pinned_pull!r}")
        if not pinned_weight >= 0:
            raise TextureError(f"texture.cloth.pinned_weight: expected a weight >= 0, got {pinned_weight!r}")
        if rounds < 1 or iterations < 1:
            raise TextureError(
                f"texture.cloth.rounds, iterations: expected >= 1, got {rounds!r}, {iterations!r}"
            )
        self.corrector = c = corrector
        self.pull, self.rounds, self.iterations = float(pull), int(rounds), int(iterations)
        self.pinned_pull, self.pinned_weight = float(pinned_pull), float(pinned_weight)
        self.F = c.F
        V_base = np.asarray(V_base, dtype=np.float64)
        n, k = len(V_base), len(c.vertex)
        # 3D step: unknowns the n vertices; rest triangles in the base bolt UV
        E_uv0 = _edges(c.uv0)
        self._inv_E_uv0 = np.linalg.inv(E_uv0)
        area, self.grad3 = _gradient(self.F, E_uv0, n)
        # the pull per vertex: its share of the cloth's area, the pinned charts' at pinned_pull
        pinned_face = c.pinned[c.chart[c.Fs[:, 0]]]
        pull_area = area * np.where(pinned_face, self.pinned_pull, self.pull) / 3.0
        self.mass = np.zeros(n)  # pull weight x area, per vertex
        np.add.at(self.mass, self.F.ravel(), np.repeat(pull_area, 3))
        self._w3 = np.tile(area, 2)  # face areas in the gradient's row order
        self._grad3_T = self.grad3.T.tocsr()
        K3 = self._grad3_T @ sp.diags(self._w3) @ self.grad3 + sp.diags(self.mass)
        self._lu3 = splu(K3.tocsc(), **_SPD)
        # UV step: unknowns the k split vertices; rest triangles the base shape's faces
        L0 = _local_frame(V_base[c.vertex][c.Fs])
        self._inv_L0 = np.linalg.inv(L0)
        area, self.gradu = _gradient(c.Fs, L0, k)
        self._wu = np.tile(area, 2)
        self._gradu_T = self.gradu.T.tocsr()
        Ku = (self._gradu_T @ sp.diags(self._wu) @ self.gradu).tocsr()

        p, q = c.fold[:, 0], c.fold[:, 1]
        fold = sp.coo_matrix(
            (np.repeat([W_FOLD, W_FOLD, -W_FOLD, -W_FOLD], len(p)), (np.r_[p, q, p, q], np.r_[p, q, q, p])),
            shape=(k, k),
        )
        self._w_fold = W_FOLD
        # the collar's charts, which the UV correction moves whole (its band folded
        # round the neck is no flat development of the template), hold their layout
        # only loosely (pinned_weight) and their cloth is pulled to the fit with
        # pinned_pull, so that the relaxation can take the collar's stretch out
        # along its length
        self.wu, self.wv = c.wu.copy(), c.wv.copy()
        for ch, (line, _, _) in enumerate(c.anchors):
            if c.pinned[ch]:
                mine = c.chart == ch
                self.wu[mine] = self.wv[mine] = self.pinned_weight
                self.wv[line] = W_ANCHOR
                self.wu[c.selvedge[ch]] = W_ANCHOR
        self._lu_u = splu((Ku + sp.diags(self.wu)).tocsc(), **_SPD)
        self._lu_v = splu((Ku + sp.diags(self.wv) + fold).tocsc(), **_SPD)

    def _step_3d(self, X: np.ndarray, V_fit: np.ndarray, uv: np.ndarray) -> np.ndarray:
        """``iterations`` local/global iterations of the faces toward their bolt triangles ``uv``."""
        # T_f: the base bolt triangle -> this body's; the target of J_f is R_f T_f
        t00, t01, t10, t11 = _product_entries(_edges(uv), self._inv_E_uv0)
        m = len(self.F)
        pull = self.mass[:, None] * V_fit
        for _ in range(self.iterations):
            Y = (self.grad3 @ X).T  # (3, 2m): the columns of every J_f
            j0, j1 = Y[:, :m], Y[:, m:]
            # argmin |J - R T| over R^T R = I is the orthonormal factor of J T^T
            r0, r1 = _orthonormal_columns(j0 * t00 + j1 * t01, j0 * t10 + j1 * t11)
            target = np.concatenate([r0 * t00 + r1 * t10, r0 * t01 + r1 * t11], axis=1)
            X = self._lu3.solve(self._grad3_T @ (self._w3 * target).T + pull)
        return X

    def _step_uv(self, u: np.ndarray, X: np.ndarray, anchor: tuple) -> np.ndarray:
        """``iterations`` local/global iterations of the bolt triangles toward the 3D faces ``X``."""
        c = self.corrector
        # T_f: the base shape's face -> this body's, in each face's plane frame
        t00, t01, t10, t11 = _product_entries(_local_frame(X[c.vertex][c.Fs]), self._inv_L0)
        m = len(c.Fs)
        bu, bv = anchor
        for _ in range(self.iterations):
            Y = (self.gradu @ u).T  # (2, 2m)
            j0, j1 = Y[:, :m], Y[:, m:]
            r0, r1 = _rotations(j0 * t00 + j1 * t01, j0 * t10 + j1 * t11)
            target = np.concatenate([r0 * t00 + r1 * t10, r0 * t01 + r1 * t11], axis=1)
            rhs = self._gradu_T @ (self._wu * target).T
            u = np.column_stack([self._lu_u.solve(rhs[:, 0] + bu), self._lu_v.solve(rhs[:, 1] + bv)])
        return u

    def relax(
        self,
        V: np.ndarray,
        uv_corners: np.ndarray,
        dims: dict,
        hold: Callable[[np.ndarray], np.ndarray] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Relax a fitted kimono and its corrected UV toward cloth.

        Parameters
        ----------
        V : (n, 3) float
            Fitted vertices, cm.
        uv_corners : (m, 3, 2) float
            Corrected bolt UV per face corner, cm (the start of the UV step).
        dims : dict
            The body's tailoring dimensions (cm): its cutting layout and ohashori.
        hold : callable, optional
            ``(n, 3) -> (n, 3)``: puts the tailoring dimensions back on the 3D
            shape (:meth:`kimono_pipeline.fit.Fitter.correct`), after the last
            3D step; the last UV step follows it.

        Returns
        -------
        X : (n, 3) float
            Relaxed vertices, cm.
        uv : (m, 3, 2) float
            Relaxed bolt UV per face corner, cm.

        Raises
        ------
        LayoutError
            When the body's pieces do not fit on the bolt (its cutting layout).
        """
        c = self.corrector
        V = np.asarray(V, dtype=np.float64)
        uv_corners = np.asarray(uv_corners, dtype=np.float64)
        u = np.zeros((len(c.vertex), 2))
        u[c.Fs.ravel()] = uv_corners.reshape(-1, 2)
        tgt = c.anchor_targets(dims)
        bv = self.wv * tgt[:, 1]
        jump = self._w_fold * c.fold_sign * dims["ohashori"]
        np.add.at(bv, c.fold[:, 0], jump)
        np.add.at(bv, c.fold[:, 1], -jump)
        anchor = (self.wu * tgt[:, 0], bv)
        X = V
        for r in range(self.rounds):
            X = self._step_3d(X, V, u[c.Fs])
            if hold is not None and r == self.rounds - 1:
                X = hold(X)  # once: holding after every round gains little for its time
            u = self._step_uv(u, X, anchor)
        return X, u[c.Fs]


def relax_cloth(corrector, V_base, V, uv_corners, dims, *, hold=None, **settings):
    """Relax one fitted kimono and its UV toward cloth: :meth:`ClothRelaxer.relax` in one call.

    Builds (and factorises) the relaxer every call; for many bodies make one
    :class:`ClothRelaxer` and call its :meth:`~ClothRelaxer.relax`.

    Parameters
    ----------
    corrector : kimono_pipeline.texture.uv.UVCorrector
        The library's UV corrector.
    V_base : (n, 3) float
        The library's base shape, cm.
    V : (n, 3) float
        Fitted vertices, cm.
    uv_corners : (m, 3, 2) float
        Corrected bolt UV per face corner, cm.
    dims : dict
        The body's tailoring dimensions (cm).
    hold : callable, optional
        ``(n, 3) -> (n, 3)``, as in :meth:`ClothRelaxer.relax`.
    **settings
        ``pull``, ``pinned_pull``, ``rounds``, ``iterations`` and
        ``pinned_weight`` of :class:`ClothRelaxer` (:data:`SETTINGS`), all required.

    Returns
    -------
    X : (n, 3) float
        Relaxed vertices, cm.
    uv : (m, 3, 2) float
        Relaxed bolt UV per face corner, cm.

    Raises
    ------
    TextureError
        When a setting is out of range.
    LayoutError
        When the body's pieces do not fit on the bolt.
    """
    return ClothRelaxer(corrector, V_base, **settings).relax(V, uv_corners, dims, hold=hold)
