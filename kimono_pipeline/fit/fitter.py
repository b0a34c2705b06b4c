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

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..errors import FitError
from ..mesh.measure import EDGE_SET_SCALE, dimensions
from ..mesh.rows import depth_derivative, dims_row_shift, move_rows, skirt_faces, template_rows
from ..mesh.topology import vertex_components
from ..tailoring.sizing import body_dimensions
from .blend import part_blend, skirt_links
from .settings import FitSettings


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
