"""Fit a body: tailoring dimensions -> blend weights per part -> one kimono.

The method (docs/published_method.md, step 2): per part ``k`` blend weights ``W_k`` (one per
target) minimise the weighted L1 of the relative dimension residuals,
``sum_i lambda_i |d_i(W) - d*_i| / d*_i``, where ``d*`` are the tailoring
dimensions of the body (:mod:`kimono_pipeline.tailoring.sizing`) and ``d(W)`` the same
dimensions measured along the edge sets of the blended mesh.

What we add, from the measured fit spike (docs/research/fit_spike.md):

- **Prior.** The dimensions leave the shape between the measured edges free;
  weights are pulled toward a linear regression of the library's shapes on the
  body measurements that drive each part (``config.yaml parts.<k>.measurements``),
  with a metric that counts vertex motion (``Q``), not weight change.
- **Join.** Parts share their seam vertices; each vertex takes a smooth blend
  of the part weights (a screened-Poisson partition of unity on the mesh graph,
  the skirt linked to the body it hangs under), and all part weights are solved
  together on that blended mesh. Seams therefore coincide and the dimensions
  are met on the joined garment, not on loose parts.
- **Rows.** The library's shapes are in the template's rows
  (:func:`kimono_pipeline.mesh.rows.to_template_rows`); a body whose key rows lie
  elsewhere (the sizing steps 袖付 and 衽下がり at 150 cm, 繰越 at a bust of
  90) has its weights fitted to its lines as they measure in those rows, and
  its blend moved to its own rows before the dimensions are corrected.
- **Solver.** IRLS on the L1 terms, Gauss-Newton on the linearised lengths with
  the analytic Jacobian, projected onto the bounds; everything that does not
  depend on the body is precomputed once (:class:`Fitter`).

Lengths in cm.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.spatial import cKDTree

from .errors import FitError
from .io import load_library, round_floats, write_bytes, write_json, write_ply
from .mesh.gltf import glb_bytes
from .mesh.measure import EDGE_SET_SCALE, dimensions
from .mesh.rows import depth_derivative, dims_row_shift, move_rows, skirt_faces, template_rows
from .mesh.topology import vertex_components
from .tailoring.sizing import MEASUREMENTS, body_dimensions


@dataclass(frozen=True)
class FitSettings:
    """Options of :class:`Fitter`.

    The stage ``fit_body`` takes them from config.yaml ``fit:``
    (:func:`settings_from_config`); the others keep these defaults. What the
    defaults give is in docs/results.md: every dimension of the 6 config bodies
    met to 0.0 %, and 3.76 / 8.44 mm leave-one-out, 2.07 / 6.09 mm fresh-body
    vertex error (mean / p95). The reasons behind the method are in
    docs/method/fit.md.

    Parameters
    ----------
    lambdas : tuple of (str, float)
        (dimension, weight) pairs: the weight lambda of each dimension's
        relative residual in the L1 objective (config.yaml ``fit: lambda:``, a
        mapping). A name that is not a dimension of the library is refused.
    default_lambda : float
        The weight of every dimension ``lambdas`` does not name.
    bounds : tuple of float
        (low, high) of every blend weight.
    prior_weight : float
        Weight of the prior: the squared distance of the weights from the
        regression's, measured as mean squared vertex motion (cm^2), not as
        weight change. The dimensions leave the shape between the measured
        lines free; the prior fills it in from the library's shapes.
    ridge : float
        Ridge of each part's linear regression of the library's shapes on its
        driving measurements (standardised units; the intercept is free).
    iterations : int
        Largest number of IRLS iterations.
    tolerance : float
        Stop when an iteration lowers the objective by less than this share of it.
    l1_epsilon : float
        Smoothing of ``|r|`` (relative residual) in the IRLS weights,
        ``lambda / sqrt(r^2 + eps^2)``.
    max_step : float
        Largest change of any weight in one iteration.
    blend_screening : float
        Screening ``s`` of the parts' blend, ``(L + s I) m = s * membership`` on
        the mesh graph: larger is a narrower band at the seams.
    link_distance : float
        cm: when the skirt shares no seam with the other parts, its vertices
        within this distance of the parts cut from the same pieces are linked
        to their nearest vertex there, so that both blend alike at the fold.
    correction_epsilon : float
        ``eps`` of the final correction's smoothness, ``K = L^T L + eps I`` on
        the mesh graph.
    correction_iterations : int
        Gauss-Newton steps of the final correction.
    dimension_correction : bool
        False: stop after the weights (an ablation; the dimensions are then the
        blend's). The correction makes the dimensions exact and hardly moves the
        shape: without it, 3.76 / 8.44 mm leave-one-out, 2.06 / 6.09 fresh.
    extrapolation_limit : float
        How far a body measurement may lie outside the library's scanned range,
        as a share of the range's upper end, and still be fitted (flagged as
        extrapolation); further out it is refused.
    """

    lambdas: tuple = ()
    default_lambda: float = 0.5
    bounds: tuple = (-1.0, 2.0)
    prior_weight: float = 1.0
    ridge: float = 1e-3
    iterations: int = 40
    tolerance: float = 1e-4
    l1_epsilon: float = 1e-6
    max_step: float = 0.5
    blend_screening: float = 0.05
    link_distance: float = 3.0
    correction_epsilon: float = 1e-3
    correction_iterations: int = 3
    dimension_correction: bool = True
    extrapolation_limit: float = 0.05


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


class Fitter:
    """Fits bodies on one library; everything that does not depend on the body
    is computed once, here.

    Below, ``n`` is the library's vertex count, ``K`` its number of parts, ``T``
    of targets, ``d`` of 3D dimensions and ``p`` of body measurements
    (``body_fields``).

    Parameters
    ----------
    library : dict
        The arrays of library.npz (:func:`kimono_pipeline.io.load_library`), cm.
    part_measurements : dict
        Part name -> the body measurements that drive it (config.yaml
        ``parts.<name>.measurements``); every part of the library needs one.
    settings : FitSettings, optional
        Default: ``FitSettings()``.
    sizing : dict, optional
        ``bolt_width`` and ``formulas`` for
        :func:`kimono_pipeline.tailoring.sizing.tailoring_dimensions`.

    Attributes
    ----------
    base : (n, 3) float
        The library's base shape, cm.
    D : (T, n, 3) float
        The targets' offsets from the base, cm.
    part_names, target_names, dim_names, body_fields : list of str
        The library's parts, targets, dimensions and body measurements, in the
        order of the arrays below and of the weights.
    M : (n, K) float
        Each vertex's share of each part (:func:`part_blend`).
    measure_bias : (d,) float
        How the library measures: its shapes' dimensions over the sizing of
        their manifest bodies (in the template's rows), averaged over the
        shapes. The weights aim at the target times this; the final correction
        then meets the target itself.
    body_range : tuple of (p,) float
        The smallest and the largest value of each body measurement in the
        library, cm.

    Raises
    ------
    FitError
        A library without targets, or a ``lambdas`` name that is no dimension of
        the library.
    """

    def __init__(
        self,
        library: dict,
        part_measurements: dict,
        settings: FitSettings | None = None,
        sizing: dict | None = None,
    ):
        s = self.settings = settings or FitSettings()
        self.sizing = dict(sizing or {})
        lib = self.library = library
        self.base = np.asarray(lib["base_V"], dtype=np.float64)
        self.D = np.asarray(lib["target_offsets"], dtype=np.float64)  # (T, n, 3)
        self.F = lib["F"]
        self.part_names = [str(p) for p in lib["part_names"]]
        self.target_names = [str(t) for t in lib["target_names"]]
        T, K = len(self.D), len(self.part_names)
        if T == 0:
            raise FitError("library.npz: field 'target_names': the library has no target to blend")
        self.T, self.K = T, K
        fp = lib["face_part"]
        # the skirt shares no vertex with the body it hangs under: link it to the
        # parts cut from the same pieces, so that both move together at the fold
        piece = np.asarray(lib["piece"])
        skirt = int(fp[np.flatnonzero((self.F == np.argmin(self.base[:, 1])).any(axis=1))[0]])
        seamed = {k for key in lib if key.startswith("seam__") for k in key.split("__")[1:]}
        links = None
        if self.part_names[skirt] not in seamed:
            same = [k for k in range(K) if k != skirt and np.isin(piece[fp == k], piece[fp == skirt]).any()]
            links = skirt_links(self.base, fp, self.F, skirt, same, s.link_distance)
        self.links = np.zeros((0, 2), dtype=np.int64) if links is None else links
        self.M = part_blend(self.base, self.F, fp, K, screening=s.blend_screening, links=links)  # (n, K)

        # dimensions: every 3D edge set of the library
        self.dim_names = [str(d) for d in lib["dimension_names"]]
        edges, rows, scale = [], [], []
        for i, d in enumerate(self.dim_names):
            e = lib[f"edges__{d}"]
            edges.append(e)
            rows.append(np.full(len(e), i))
            scale.append(np.full(len(e), EDGE_SET_SCALE.get(d, 1.0)))
        E = np.concatenate(edges)
        self.S = sp.csr_matrix((np.concatenate(scale), (np.concatenate(rows), np.arange(len(E)))))
        a, b = E[:, 0], E[:, 1]
        self.x0 = self.base[a] - self.base[b]  # (e, 3)
        # G[e, k*T + t] = M[a,k] D_t[a] - M[b,k] D_t[b]: edge vectors are linear in W
        Ga = self.M[a][:, :, None, None] * self.D[:, a].transpose(1, 0, 2)[:, None]  # (e, K, T, 3)
        Gb = self.M[b][:, :, None, None] * self.D[:, b].transpose(1, 0, 2)[:, None]
        self.G = np.ascontiguousarray((Ga - Gb).reshape(len(E), K * T, 3).transpose(0, 2, 1))  # (e, 3, KT)
        lam = dict(s.lambdas)
        unknown = sorted(set(lam) - set(self.dim_names))
        if unknown:
            raise FitError(f"fit.lambda: {unknown} are not dimensions of the library ({self.dim_names})")
        self.lam = np.array([lam.get(d, s.default_lambda) for d in self.dim_names])

        # shape metric: mean squared vertex motion of a weight change
        B = (self.M[:, :, None, None] * self.D.transpose(1, 0, 2)[:, None]).reshape(len(self.base), K * T, 3)
        Q = np.einsum("vic,vjc->ij", B, B) / len(self.base)
        self.Q = Q + 1e-3 * np.mean(np.diag(Q)) * np.eye(K * T)

        # how the library measures: the corresponded scans' dimensions against
        # the sizing of their manifest bodies (the scanner closes slit ends, so
        # some lines come out short in every scan alike). The weights are fitted in
        # that measure; the final correction then meets the true dimensions.
        fields = [str(f) for f in lib["body_fields"]]
        self._init_rows()
        tailored = [
            self.tailoring(dict(zip(fields, row, strict=True)))
            for row in np.asarray(lib["body_measurements"], dtype=np.float64)
        ]
        # the library's shapes lie in the template's rows: so do their sizes' lines
        sized = np.array([[d[k] for k in self.dim_names] for d in tailored])
        sized *= np.array([self._row_ratio(self._row_shift(d)) for d in tailored])
        self.measure_bias = (np.asarray(lib["dimensions"]) / sized).mean(axis=0)  # (d,)
        self._init_correction(E)

        # regression prior per part on its driving measurements
        P = np.asarray(lib["body_measurements"], dtype=np.float64)  # (T + 1, 5), base first
        self.body_fields = fields
        self.body_range = (P.min(axis=0), P.max(axis=0))
        self._prior = []
        for name in self.part_names:
            use = [fields.index(m) for m in part_measurements[name]]
            mu, sd = P[:, use].mean(axis=0), P[:, use].std(axis=0)
            sd = np.where(sd > 0, sd, 1.0)
            X = np.column_stack([np.ones(len(P)), (P[:, use] - mu) / sd])
            H = np.linalg.solve(X.T @ X + s.ridge * np.diag([0.0] + [1.0] * len(use)), X.T)  # (c, T + 1)
            self._prior.append((use, mu, sd, H))

    def _init_rows(self) -> None:
        """The template's rows (:func:`kimono_pipeline.mesh.rows.template_rows`), when
        the library says which template it was built on (``template_dims_json``):
        its shapes lie in the template's rows, and a body whose key rows lie
        elsewhere gets its rows moved there after the blend."""
        self.rows = None
        if "template_dims_json" not in self.library:
            return

        lib = self.library
        tdims = json.loads(str(lib["template_dims_json"]))
        skirt = skirt_faces(self.base, self.F)
        self.rows = template_rows(self.F, lib["uv_corners"], lib["piece"], lib["piece_names"], tdims, skirt)
        self.row_D = depth_derivative(self.F, lib["uv_corners"], self.rows)
        self._row_edges = {d: lib[f"edges__{d}"] for d in self.dim_names}

        self._row_base_dims = dimensions(self.base, self._row_edges)
        self._row_D_base = self.row_D @ self.base  # the base's derivative along the depth

    def _row_shift(self, target: dict) -> np.ndarray | None:
        """(n,) cm: each vertex's move along its depth from the template's rows to
        those of tailoring dimensions ``target``; None when there is none."""
        if self.rows is None:
            return None

        return dims_row_shift(self.rows, target, to_template=False)

    def _to_rows(self, X: np.ndarray, shift: np.ndarray | None) -> np.ndarray:

        return X if shift is None else move_rows(X, self.row_D, shift)

    def _row_ratio(self, shift: np.ndarray | None) -> np.ndarray:
        """(d,) each dimension's line measured in the template's rows over the
        same line in the rows of ``shift``, on the base shape."""
        if shift is None:
            return np.ones(len(self.dim_names))

        a = self._row_base_dims
        b = dimensions(self.base + shift[:, None] * self._row_D_base, self._row_edges)  # move_rows(base)
        return np.array([a[d] / b[d] for d in self.dim_names])

    def tailoring(self, body: dict) -> dict:
        """Tailoring dimensions of a body, with this fitter's sizing options.

        Parameters
        ----------
        body : dict
            Body measurements, cm, by name (:data:`kimono_pipeline.tailoring.sizing.MEASUREMENTS`).

        Returns
        -------
        dict
            Dimension name -> cm (:func:`kimono_pipeline.tailoring.sizing.body_dimensions`).

        Raises
        ------
        SizingError
            A body the formulas or the bolt cannot serve.
        """

        return body_dimensions(body, **self.sizing)

    def _init_correction(self, E: np.ndarray) -> None:
        """Green's functions of ``K = L^T L + eps I`` at the edge-set vertices."""
        n = len(self.base)
        F = np.asarray(self.F, dtype=np.int64)
        he = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
        A = sp.coo_matrix((np.ones(len(he)), (he[:, 0], he[:, 1])), shape=(n, n)).tocsr()
        A = ((A + A.T) > 0).astype(np.float64)
        L = sp.diags(np.asarray(A.sum(axis=1)).ravel()) - A
        K = (L.T @ L + self.settings.correction_epsilon * sp.eye(n)).tocsr()
        self.U = np.unique(E)  # edge-set vertices
        # K couples no two pieces of cloth, so its inverse is block-diagonal like
        # it: Z (n, u), the response of every vertex to a push at U, is solved and
        # kept piece by piece (vertices of the piece, its columns of U, Z^T of
        # both, row-major), half of the whole Z on the template and half the work

        comp = vertex_components(F, n)
        self.ZUU = np.zeros((len(self.U), len(self.U)))
        self._Z_blocks = []
        for c in np.unique(comp[self.U]):
            rows, cols = np.flatnonzero(comp == c), np.flatnonzero(comp[self.U] == c)
            at = np.searchsorted(rows, self.U[cols])  # the columns' vertices among the rows
            rhs = np.zeros((len(rows), len(cols)))
            rhs[at, np.arange(len(cols))] = 1.0
            Zc = spla.splu(K[rows][:, rows].tocsc()).solve(rhs)
            self.ZUU[np.ix_(cols, cols)] = Zc[at]
            self._Z_blocks.append((rows, cols, np.ascontiguousarray(Zc.T)))
        self.slot = np.searchsorted(self.U, E)  # (e, 2) edge ends as columns of Z
        e = np.arange(len(E))
        self.Pab = sp.csr_matrix(
            (
                np.r_[np.ones(len(E)), -np.ones(len(E))],
                (np.r_[e, e], np.r_[self.slot[:, 0], self.slot[:, 1]]),
            ),
            shape=(len(E), len(self.U)),
        )
        # what the Gauss-Newton steps need, in edge space: C = P_ab Z_UU P_ab^T,
        # how an edge vector answers a push along another
        sa, sb = self.slot[:, 0], self.slot[:, 1]
        Za, Zb = self.ZUU[sa], self.ZUU[sb]
        self._C = Za[:, sa] - Za[:, sb] - Zb[:, sa] + Zb[:, sb]  # (e, e)
        self._PabT = self.Pab.T.tocsr()  # (u, e)

    def correct(self, X: np.ndarray, target: np.ndarray) -> np.ndarray:
        """The smoothest change of a mesh that gives every dimension its target length.

        Gauss-Newton on the lengths; each step is ``dX = K^-1 J^T mu`` with
        ``J K^-1 J^T mu = -r`` (the minimum of ``dX^T K dX`` that meets them,
        ``K = L^T L + eps I``). The lengths depend on the edge-set vertices only,
        so the steps are taken there and spread to the whole mesh once, at the
        end.

        Parameters
        ----------
        X : (n, 3) float
            The mesh, cm.
        target : (d,) float
            Each dimension's length, cm, in ``dim_names`` order.

        Returns
        -------
        (n, 3) float
            The corrected mesh, cm.
        """
        XU = X[self.U]
        x = XU[self.slot[:, 0]] - XU[self.slot[:, 1]]  # (e, 3) edge vectors
        C, S = self._C, self.S
        push = np.zeros_like(x)  # the pushes J^T mu, summed, in edge space
        for _ in range(self.settings.correction_iterations):
            length = np.linalg.norm(x, axis=1)
            u = x / length[:, None]
            r = S @ length - target
            # J_c = S diag(u_c) (P_a - P_b), the Jacobian of the lengths per coordinate:
            # sum_c J_c Z_UU J_c^T = S (C o u u^T) S^T
            M = (S @ (S @ (C * (u @ u.T))).T).T
            # 裄 = 肩幅 + 袖幅 on the same edges: the rows are dependent but consistent
            mu = np.linalg.solve(M + 1e-9 * np.trace(M) / len(M) * np.eye(len(M)), -r)
            y = u * (S.T @ mu)[:, None]  # (e, 3): the step's push, P_ab^T y at the vertices U
            x = x + C @ y
            push += y
        push = self._PabT @ push  # (u, 3) at the vertices U
        dX = np.zeros((len(X), 3))
        for rows, cols, ZT in self._Z_blocks:  # Z @ push, piece by piece
            dX[rows] = (push[cols].T @ ZT).T
        return X + dX

    # ------------------------------------------------------------------ pieces
    def prior_weights(self, body: np.ndarray) -> np.ndarray:
        """The weights each part's regression on its driving measurements gives a body.

        Parameters
        ----------
        body : (p,) float
            Body measurements, cm, in ``body_fields`` order.

        Returns
        -------
        (K, T) float
            Weight of each target per part.
        """
        W0 = np.empty((self.K, self.T))
        for k, (use, mu, sd, H) in enumerate(self._prior):
            h = np.concatenate([[1.0], (body[use] - mu) / sd]) @ H  # weights of all shapes, base first
            W0[k] = h[1:]
        return W0

    def measure(self, W: np.ndarray):
        """The dimensions of the blended mesh and their derivatives.

        Parameters
        ----------
        W : (K, T) float
            Blend weights.

        Returns
        -------
        d : (d,) float
            The dimensions, cm, in ``dim_names`` order, as the blend measures in
            the template's rows.
        J : (d, K * T) float
            Their Jacobian with respect to ``W.ravel()``, cm.
        """
        x = self.x0 + self.G @ W.ravel()
        length = np.linalg.norm(x, axis=1)
        u = x / length[:, None]
        d = self.S @ length
        J = self.S @ (u[:, None, :] @ self.G)[:, 0]
        return d, J

    def shape(self, W: np.ndarray) -> np.ndarray:
        """The blended mesh.

        Parameters
        ----------
        W : (K, T) float
            Blend weights.

        Returns
        -------
        (n, 3) float
            Vertices, cm: the base plus each vertex's part blend of the weighted
            target offsets (in the template's rows).
        """
        # sum_k M[:, k] (sum_t W[k, t] D_t): one product with the offsets, then the parts' blend
        P = (W @ self.D.reshape(self.T, -1)).reshape(self.K, -1, 3)  # (K, n, 3)
        return self.base + (self.M.T[:, :, None] * P).sum(axis=0)

    def check_body(self, body: np.ndarray) -> list:
        """The measurements of a body that lie outside the library's scanned range.

        Parameters
        ----------
        body : (p,) float
            Body measurements, cm, in ``body_fields`` order.

        Returns
        -------
        list of dict
            One per measurement outside the range (empty inside it):
            ``measurement`` (name), ``value`` (cm) and ``range`` ([low, high], cm).

        Raises
        ------
        FitError
            A measurement beyond the range by more than
            :attr:`FitSettings.extrapolation_limit` of the range's upper end.
        """
        lo, hi = self.body_range
        out = []
        for i, f in enumerate(self.body_fields):
            beyond = max(lo[i] - body[i], body[i] - hi[i], 0.0)
            if beyond > 0:
                if beyond > self.settings.extrapolation_limit * hi[i] + 1e-9:  # the limit itself is in
                    raise FitError(
                        f"body measurement {f}={body[i]:g} cm is outside the library's scanned range "
                        f"[{lo[i]:g}, {hi[i]:g}] cm by more than "
                        f"{100 * self.settings.extrapolation_limit:g} %: add a scan of such a size"
                    )
                out.append({"measurement": f, "value": float(body[i]), "range": [float(lo[i]), float(hi[i])]})
        return out

    # -------------------------------------------------------------------- fit
    def fit_weights(self, body: np.ndarray, target: np.ndarray):
        """The blend weights that meet the dimensions, near the prior's.

        IRLS on the weighted L1 of the relative residuals plus the prior, with
        steps of at most :attr:`FitSettings.max_step`, clipped to the bounds.

        Parameters
        ----------
        body : (p,) float
            Body measurements, cm, in ``body_fields`` order (for the prior).
        target : (d,) float
            The dimensions to meet, cm, in ``dim_names`` order.

        Returns
        -------
        W : (K, T) float
            The weights with the lowest objective reached.
        W0 : (K, T) float
            The prior's weights (:meth:`prior_weights`).
        iterations : int
            Iterations used.
        """
        s = self.settings
        W0 = self.prior_weights(body)
        lo, hi = s.bounds
        W = np.clip(W0, lo, hi)
        w0 = W0.ravel()
        A_prior = 2.0 * s.prior_weight * self.Q
        best, best_objective, used = W, np.inf, 0
        for used in range(1, s.iterations + 1):  # noqa: B007 (the count is returned)
            d, J = self.measure(W)
            r = (d - target) / target
            dw = W.ravel() - w0
            objective = float(self.lam @ np.abs(r) + s.prior_weight * dw @ self.Q @ dw)
            if objective < best_objective:
                gain = best_objective - objective
                best, best_objective = W, objective
                if gain < s.tolerance * objective:
                    break
            else:  # IRLS stalled
                break
            Jr = J / target[:, None]
            omega = self.lam / np.sqrt(r * r + s.l1_epsilon**2)  # IRLS weights of the L1 terms
            A = Jr.T @ (omega[:, None] * Jr) + A_prior
            g = Jr.T @ (omega * r) + A_prior @ dw
            step = -np.linalg.solve(A, g)
            big = np.abs(step).max()
            if big > s.max_step:
                step *= s.max_step / big
            W = np.clip(W.ravel() + step, lo, hi).reshape(W.shape)
        return best, W0, used

    def fit(self, body: dict, target: dict) -> dict:
        """Fit one body.

        Parameters
        ----------
        body : dict
            Body measurements (cm) by ``body_fields`` name; all of them.
        target : dict
            Tailoring dimensions (cm) by name; every dimension of ``dim_names``
            must be there, and those of the key rows when the library has the
            template's rows.

        Returns
        -------
        dict
            ``V`` (n, 3) float, cm, the fitted kimono in its own rows;
            ``weights`` and ``prior_weights`` (K, T) float; ``dimensions``,
            name -> cm measured on ``V``; ``extrapolation``, the list of
            :meth:`check_body`; ``iterations``, int.

        Raises
        ------
        FitError
            A measurement missing from ``body``, or one too far outside the
            library's range (:meth:`check_body`).
        RowsError
            ``target`` lacks a dimension the key rows need (a library with the
            template's rows).
        """
        missing = [f for f in self.body_fields if f not in body]
        if missing:
            raise FitError(f"body: measurement(s) {missing} missing; expected {self.body_fields}")
        p = np.array([float(body[f]) for f in self.body_fields])
        flagged = self.check_body(p)
        t = np.array([float(target[d]) for d in self.dim_names])
        # the blend is in the template's rows: the weights meet the lines there,
        # then the rows go where this body's key rows are
        shift = self._row_shift(target)
        W, W0, iters = self.fit_weights(p, t * self._row_ratio(shift) * self.measure_bias)
        V = self._to_rows(self.shape(W), shift)
        if self.settings.dimension_correction:
            V = self.correct(V, t)

        achieved = dimensions(V, {d: self.library[f"edges__{d}"] for d in self.dim_names})
        return {
            "V": V,
            "weights": W,
            "prior_weights": W0,
            "dimensions": achieved,
            "extrapolation": flagged,
            "iterations": iters,
        }


def fit_body(fitter: Fitter, body: dict) -> tuple[dict, dict]:
    """Size one body, then fit it (:meth:`Fitter.fit`).

    A body without ``yuki`` gets the sizing's 裄 as its measurement.

    Parameters
    ----------
    fitter : Fitter
    body : dict
        Body measurements, cm, by name.

    Returns
    -------
    result : dict
        :meth:`Fitter.fit`'s.
    target : dict
        The body's tailoring dimensions, name -> cm.

    Raises
    ------
    SizingError
        A body the formulas or the bolt cannot serve.
    FitError
        As :meth:`Fitter.fit`.
    """
    target = fitter.tailoring(body)
    return fitter.fit({**body, "yuki": body.get("yuki") or target["yuki"]}, target), target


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


def fit_table(target: dict, achieved: dict, base: dict) -> dict:
    """The published table's columns per dimension.

    Parameters
    ----------
    target, achieved, base : dict
        Dimension name -> cm: the body's tailoring dimensions, the fitted mesh's,
        the base mesh's. Every dimension of ``achieved`` must be in the others.

    Returns
    -------
    dict
        Dimension -> ``target_cm``, ``achieved_cm``, ``rel_error`` and
        ``base_rel_error`` (relative to the target).
    """
    out = {}
    for d in achieved:
        out[d] = {
            "target_cm": float(target[d]),
            "achieved_cm": float(achieved[d]),
            "rel_error": float((achieved[d] - target[d]) / target[d]),
            "base_rel_error": float((base[d] - target[d]) / target[d]),
        }
    return out


def settings_from_config(cfg: dict) -> FitSettings:
    """The fit's settings from config.yaml ``fit:``.

    Parameters
    ----------
    cfg : dict
        Field -> value of :class:`FitSettings`; ``lambda`` is the mapping
        dimension -> weight (``lambdas``), ``bounds`` a list.

    Returns
    -------
    FitSettings
    """
    kw = dict(cfg)
    if "lambda" in kw:
        kw["lambdas"] = tuple(sorted(kw.pop("lambda").items()))
    if "bounds" in kw:
        kw["bounds"] = tuple(kw["bounds"])
    return FitSettings(**kw)


def run(library_npz, body: dict, out_dir, *, parts: dict, fit: dict, sizing: dict | None = None) -> dict:
    """Stage ``fit_body``: library + body measurements -> kimono.ply, kimono.glb, fit.json.

    Parameters
    ----------
    library_npz : path
        library.npz (:func:`kimono_pipeline.library.build.run`).
    body : dict
        Body measurements, cm, by name; unknown keys and None values are not fitted.
    out_dir : path
        Gets kimono.ply (cm, the template's vertex order), kimono.glb (m) and
        fit.json.
    parts : dict
        config.yaml ``parts:`` (each part's ``measurements``).
    fit : dict
        config.yaml ``fit:`` (:func:`settings_from_config`).
    sizing : dict, optional
        config.yaml ``sizing:``; its ``bolt_width`` and ``formulas`` are used.

    Returns
    -------
    dict
        fit.json's content: ``unit``, ``body``, ``extrapolation`` (bool) and
        ``extrapolated_measurements``, ``dimensions`` (:func:`fit_table`),
        ``rel_error_mean``/``_max`` and ``base_rel_error_mean``/``_max``,
        ``weights`` and ``prior_weights`` (part -> target -> weight),
        ``iterations``, ``seam_gap_unblended_cm_max`` (:func:`seam_gaps`, by
        ``"a|b"``), ``crease`` (:func:`seam_crease`); plus ``fit_ms`` and
        ``setup_ms``, which fit.json leaves out.

    Raises
    ------
    FitError
        An unreadable library, or a body it cannot fit.
    SizingError
        A body the formulas or the bolt cannot serve.
    """

    t0 = time.perf_counter()
    lib = load_library(library_npz)
    sizing = {k: v for k, v in dict(sizing or {}).items() if k in ("bolt_width", "formulas")}
    sizing["formulas"] = dict(sizing.get("formulas", {}))
    measures = {k: body[k] for k in MEASUREMENTS if body.get(k) is not None}
    fitter = Fitter(
        lib, {p: parts[p]["measurements"] for p in parts}, settings_from_config(fit), sizing=sizing
    )
    t1 = time.perf_counter()
    res, target = fit_body(fitter, measures)
    t2 = time.perf_counter()
    base_dims = dict(zip(fitter.dim_names, lib["dimensions"][0].tolist(), strict=True))
    names = fitter.part_names
    seams = {
        (names.index(k.split("__")[1]), names.index(k.split("__")[2])): lib[k]
        for k in lib
        if k.startswith("seam__")
    }
    # the mesh as written (float32 PLY, rounded): its seams are what a user gets
    V_out = np.round(res["V"], 5).astype(np.float32).astype(np.float64)
    table = fit_table(target, res["dimensions"], base_dims)
    rel = np.array([abs(v["rel_error"]) for v in table.values()])
    base_rel = np.array([abs(v["base_rel_error"]) for v in table.values()])
    fig = {
        "unit": "cm",
        "body": body,
        "extrapolation": bool(res["extrapolation"]),
        "extrapolated_measurements": res["extrapolation"],
        "dimensions": table,
        "rel_error_mean": float(rel.mean()),
        "rel_error_max": float(rel.max()),
        "base_rel_error_mean": float(base_rel.mean()),
        "base_rel_error_max": float(base_rel.max()),
        "weights": {
            p: dict(zip(fitter.target_names, res["weights"][k].tolist(), strict=True))
            for k, p in enumerate(fitter.part_names)
        },
        "prior_weights": {
            p: dict(zip(fitter.target_names, res["prior_weights"][k].tolist(), strict=True))
            for k, p in enumerate(fitter.part_names)
        },
        "iterations": res["iterations"],
        # the joined mesh has one vertex per seam point (the parts share them); this
        # is how far apart the parts would put them had each kept its own weights
        "seam_gap_unblended_cm_max": {
            f"{names[a]}|{names[b]}": g
            for (a, b), g in seam_gaps(
                [fitter.base + np.einsum("t,tvc->vc", w, fitter.D) for w in res["weights"]], seams
            ).items()
        },
        "crease": seam_crease(res["V"], lib["F"], lib["face_part"], fitter.base),
        "fit_ms": 1000 * (t2 - t1),
        "setup_ms": 1000 * (t1 - t0),
    }
    out = Path(out_dir)
    V = V_out
    glb = glb_bytes(
        V, lib["F"], lib["uv_corners"], name="kimono", extras={"unit": "m", "uv_unit": "m of bolt"}
    )
    write_ply(out / "kimono.ply", V, lib["F"], comment="fitted kimono: template vertex order; units: cm")
    write_bytes(out / "kimono.glb", glb)
    timing = {k: fig.pop(k) for k in ("fit_ms", "setup_ms")}
    write_json(out / "fit.json", round_floats(fig, 6))
    fig.update(timing)
    return fig
