"""Put a registered scan into vertex correspondence with the base template.

The template (its topology, cm, template frame) is deformed onto the scan so
that each template vertex lands where it belongs on the garment. Closest points
alone let the surface slide (docs/research/correspondence_spike.md: 22-28 mm with
any closest-point method), so the garment's own openings anchor it:

1. **Openings.** The template's boundary loops are named by the parts they
   border (hem, ohashori fold edge, neckline, the two cuffs, the two openings
   under the arms: 身八つ口 + 振り). The scan's boundary is smoothed and each
   segment labelled with the nearest opening, or none (a hole). A scan loop may
   so serve several openings (a hole that reached the fold edge) and an opening
   may be seen only in part (a narrow gap the reconstruction closed).
2. **Affine start**: the template is fitted by an affine to the labelled
   boundary (closest points, relabelled twice as it gets closer).
3. **ASAP fit** of the scan surface. The rest shape is the template with a
   stretch along and across the bolt per part (a kimono of another size is
   made of the same rectangles, longer or wider): for the sleeves, the okumi,
   the skirt and the widths of the collar and the upper body, the ratio of the
   scan's tailoring dimensions (the sizing of the body it was tailored for) to
   the template's (:data:`SIZED_STRETCH`); for the rest, or without a body,
   measured on the current fit. Along the upper body and the sleeves, the
   rows the tailoring puts at a known depth below the fold
   (:func:`key_row_depths`) share that length out between them;
   the ASAP term's per-face scale beyond it is clamped (by default to none:
   an ARAP term), and along the openings, whose hemmed edges do not stretch,
   there is none; the cuffs and the openings
   under the arms, the same length in every size, keep the template's edge
   lengths. Matches are
   point-to-plane, rejected when far, when the normals disagree or when they
   fall on the scan's border; a scan -> template pull moves template edges out
   to where the scan continues. The opening loops are soft landmarks (closest
   point on their labelled scan boundary, moved out along the scan by the
   margin a scanned open edge falls short of the cloth's; they pull along the
   surface only, since a scanned edge curls in), except where the opening is
   narrower than the scanner resolves and at the back of the neckline, where
   the scan's edge is not the collar's. The sleeves' bottom folds
   and their sewn edges below the cuffs, which the scan loses, are pushed out
   to the scan's extreme beneath them (never in); their top folds are held at
   the scan's ridge. With the scan's dimensions,
   the centre back's 着丈 line is held at its length in the stiffest levels
   (the back slides along itself otherwise). Stiffness goes from stiff to soft; each
   level's system is solved by conjugate gradients preconditioned by a
   factorisation made once per level.

What this reaches against the generator's truth is printed by
``benchmarks/correspond_report.py``.

Units: cm, template frame, throughout (the input is ``register_scan``'s output).
"""

from __future__ import annotations

import logging
import time

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import LinearOperator, cg, splu
from scipy.spatial import cKDTree

from ..errors import CorrespondError
from ..mesh.arap import _cot_weights
from ..mesh.rows import key_row_depths
from ..mesh.topology import edge_slots, vertex_normals
from .lines import GarmentLines
from .openings import (
    closest_on_segments,
    label_segments,
    loop_gaps,
    loop_length,
    opening_segments,
    scan_boundary_segments,
    template_openings,
)
from .settings import HELD_LINES, OPENINGS, CorrespondSettings
from .stretch import RestShape

log = logging.getLogger(__name__)


class Corresponder(GarmentLines, RestShape):
    """The base template, set up once, to be put into correspondence with scans.

    Everything that depends on the template alone is computed here (cotangent
    weights, incidence matrices, openings, stretch groups, folds, held edges);
    :meth:`fit` then deforms it onto one scan.

    Parameters
    ----------
    V : (n, 3) float
        Base template vertices, cm, template frame.
    F : (m, 3) int
        Its faces.
    face_part : (m,) int
        Bolt piece of every face (index into ``part_names``).
    part_names : sequence of str
        The pieces' names (``sode_L``, ``migoro_R``, ``tomoeri``, ...): they
        name the openings and the stretch groups.
    uv : (m, 3, 2) float, optional
        The template's bolt UV per face corner, cm: the pieces' stretch groups,
        key rows and folds. Without it the rest shape is the affine start's
        shape and the folds have no rows.
    settings : CorrespondSettings, optional
        Default: ``CorrespondSettings()``.
    template_dims : dict, optional
        The template's tailoring dimensions, name -> cm: needed for the sized
        stretch, the key rows, the widths, the centre back and the held lines.
    centre_back : (k, 2) int, optional
        The template's 着丈 edge set (``edges_kitake``): with the scan's
        dimensions, it holds the centre back's length.
    edge_sets : dict, optional
        The template's measurement edge sets, dimension -> (k, 2) int: with
        the scan's dimensions, they find the lines of
        :attr:`CorrespondSettings.held_dimensions`.

    Attributes
    ----------
    s : CorrespondSettings
        The settings.
    openings : dict
        Opening name -> (k,) int, the template's loop vertices in order
        (:func:`~kimono_pipeline.correspond.openings.template_openings`).
    group_name : list of str
        With ``uv``: the stretch groups' names, ``part``, ``part/skirt`` (the
        hem's component) or ``part/band`` (the ohashori band).

    Raises
    ------
    CorrespondError
        ``held_dimensions`` not of :data:`HELD_LINES`, a template whose boundary
        loops are not a kimono's openings, or a ``centre_back`` that is not two
        chains.
    """

    def __init__(
        self,
        V,
        F,
        face_part,
        part_names,
        uv=None,
        *,
        settings: CorrespondSettings | None = None,
        template_dims: dict | None = None,
        centre_back=None,
        edge_sets=None,
    ):

        self.V = np.asarray(V, float)
        self.F = np.asarray(F, np.int64)
        self.s = settings or CorrespondSettings()
        self.template_dims = template_dims
        self.edge_sets = dict(edge_sets or {})
        unknown = [k for k in self.s.held_dimensions if k not in HELD_LINES]
        if unknown:
            raise CorrespondError(f"held_dimensions: {unknown} (expected some of {sorted(HELD_LINES)})")
        self.openings = template_openings(self.V, self.F, face_part, part_names)
        n, F_ = len(self.V), self.F
        self.w = _cot_weights(self.V[F_])  # (m, 3): weight k is of the edge opposite corner k
        ei = np.concatenate([F_[:, (k + 1) % 3] for k in range(3)])
        ej = np.concatenate([F_[:, (k + 2) % 3] for k in range(3)])
        ew = self.w.T.ravel()
        self.L = sp.coo_matrix(
            (
                np.concatenate([ew, ew, -ew, -ew]),
                (
                    np.concatenate([ei, ej, ei, ej]),
                    np.concatenate([ei, ej, ej, ei]),
                ),
            ),
            shape=(n, n),
        ).tocsc()
        # signed edge-slot incidence: b = D @ (per-slot vectors)
        m = len(F_)
        rows = np.concatenate([ei, ej])
        cols = np.concatenate([np.arange(3 * m), np.arange(3 * m)])
        vals = np.concatenate([np.ones(3 * m), -np.ones(3 * m)])
        self.D = sp.csr_matrix((vals, (rows, cols)), shape=(n, 3 * m))
        # vertices on the openings used as landmarks
        self.on_opening = np.zeros(n, bool)
        for name in OPENINGS:
            if name in self.openings:
                self.on_opening[self.openings[name]] = True
        self._init_stretch_groups(uv, face_part, part_names)
        hemmed = self.on_opening[F_].any(axis=1)
        self.scale_lo = np.where(hemmed, self.s.opening_scale_range[0], self.s.scale_range[0])
        self.scale_hi = np.where(hemmed, self.s.opening_scale_range[1], self.s.scale_range[1])
        self._init_sleeve_fold(uv, face_part, part_names)
        self._init_centre_back(centre_back)
        self._init_hems(face_part, part_names)
        # vertex <- face incidence for area-weighted vertex normals
        self.VF = sp.csr_matrix((np.ones(3 * m), (F_.T.ravel(), np.tile(np.arange(m), 3))), shape=(n, m))

    def vertex_normals(self, X: np.ndarray) -> np.ndarray:
        """Area-weighted unit vertex normals of the template's faces on other positions.

        Parameters
        ----------
        X : (n, 3) float
            Positions of the template's vertices, cm.

        Returns
        -------
        (n, 3) float
        """
        return vertex_normals(X, self.F, self.VF)

    def _solve_blocks(self, ws, StWS, A, rhs, X0, lu):
        """Solve (ws L + blockdiag(A) + StWS) X = rhs (per-vertex 3x3 blocks ``A``)
        by conjugate gradients, preconditioned by the level's factorised
        isotropic matrix ``lu``."""

        n = len(X0)
        K = (ws * self.L + StWS).tocsr()

        def matvec(x):
            Y = x.reshape(n, 3)
            return (K @ Y + np.einsum("ijk,ik->ij", A, Y)).ravel()

        def precond(x):
            return lu.solve(x.reshape(n, 3)).ravel()

        op = LinearOperator((3 * n, 3 * n), matvec=matvec, dtype=float)
        pre = LinearOperator((3 * n, 3 * n), matvec=precond, dtype=float)
        x, _ = cg(op, rhs.ravel(), x0=X0.ravel(), rtol=self.s.cg_rtol, maxiter=self.s.cg_maxiter, M=pre)
        return x.reshape(n, 3)

    def _coverage_pull(self, X, P, N, reject, step=1):
        """Scan -> template matches: each scan point pulls the template at its
        closest point (split over the face's vertices by barycentric weight).
        This is what moves a template edge out to where the scan continues
        (a sleeve's bottom fold, whose normal no scan point beside it shares).

        Returns the mean pull per vertex ((n, 3)) and its confidence in [0, 1].
        """
        import open3d as o3d  # noqa: PLC0415

        scene = o3d.t.geometry.RaycastingScene()
        scene.add_triangles(o3d.core.Tensor(X.astype(np.float32)), o3d.core.Tensor(self.F.astype(np.uint32)))
        ans = scene.compute_closest_points(o3d.core.Tensor(P.astype(np.float32)))
        C = ans["points"].numpy().astype(float)
        f = ans["primitive_ids"].numpy().astype(np.int64)
        uv = ans["primitive_uvs"].numpy().astype(float)
        Nf = np.nan_to_num(ans["primitive_normals"].numpy().astype(float))
        d = P - C
        ok = (np.linalg.norm(d, axis=1) <= reject) & (np.einsum("ij,ij->i", N, Nf) > self.s.normal_dot)
        bary = np.c_[1.0 - uv.sum(1), uv]  # open3d: uv are the weights of corners 1 and 2
        n = len(X)
        w = np.zeros(n)
        acc = np.zeros((n, 3))
        for k in range(3):
            vk = self.F[f[ok], k]
            bk = bary[ok, k]
            w += np.bincount(vk, bk, n)
            for a in range(3):
                acc[:, a] += np.bincount(vk, bk * d[ok, a], n)
        rev = acc / np.maximum(w, 1e-12)[:, None]
        return rev, np.minimum(w * step / self.s.coverage_points, 1.0)

    def _asap_rhs(self, X: np.ndarray, dp: np.ndarray, dp2: np.ndarray) -> np.ndarray:
        dx = edge_slots(X, self.F)
        S = np.einsum("mk,mki,mkj->mij", self.w, dx, dp)
        # a triangle's covariance has rank 2: the normals fix the third axis
        # (and make the polar iteration applicable)
        nx = np.cross(dx[:, 0], dx[:, 1])
        nr = np.cross(dp[:, 0], dp[:, 1])
        nx /= np.maximum(np.linalg.norm(nx, axis=1, keepdims=True), 1e-12)
        nr /= np.maximum(np.linalg.norm(nr, axis=1, keepdims=True), 1e-12)
        size = np.sqrt(np.einsum("mij,mij->m", S, S) / 2.0)
        S = S + size[:, None, None] * np.einsum("mi,mj->mij", nx, nr)
        R = _rotations(S)
        Rdp = np.einsum("mij,mkj->mki", R, dp)
        scale = np.clip(np.einsum("mk,mki,mki->m", self.w, dx, Rdp) / dp2, self.scale_lo, self.scale_hi)
        e = (self.w * scale[:, None])[..., None] * Rdp  # (m, 3, 3)
        return self.D @ e.transpose(1, 0, 2).reshape(-1, 3)

    def fit(self, V: np.ndarray, F: np.ndarray, *, dims: dict | None = None) -> tuple[np.ndarray, dict]:
        """Deform the template onto one scan.

        Parameters
        ----------
        V : (k, 3) float
            The registered scan's vertices, cm, template frame
            (``register_scan``'s output).
        F : (f, 3) int
            The scan's faces.
        dims : dict, optional
            The tailoring dimensions (name -> cm) of the body the scanned kimono
            was tailored for. They give the stretch of the pieces
            :data:`SIZED_STRETCH` names, the key rows, the widths, the centre
            back's length and the held lines; without them every stretch is
            measured on the fit and those rows are off.

        Returns
        -------
        X : (n, 3) float
            The template's vertices on the scan, cm, in the template's order.
        figures : dict
            ``openings``: per opening found, ``scan_boundary_cm``,
            ``template_loop_cm`` and ``landmark_residual_cm_mean``;
            ``openings_used`` (list of str); ``openings_missing`` (the fold, when the
            scan has no boundary along it: its gap closed); ``sized_stretch``: stretch group ->
            [u, v] (None: measured on the fit); ``key_rows_cm``
            (:func:`~kimono_pipeline.mesh.rows.key_row_depths`, or None);
            ``landmarks`` (int); ``held_lines_cm``: held dimension -> ``target``
            and ``fitted`` length, cm, both sides summed; ``scan_to_template_cm``
            (each scan vertex's distance to the fitted template) and ``coverage``
            (the share of template vertices within 1 cm of the scan); ``surface_distance_cm``
            (``mean``, ``p95``, ``max`` from the template's vertices to the
            scan); ``edge_stretch`` (``p5``, ``median``, ``p95`` of each edge's
            length over the template's).

        Raises
        ------
        CorrespondError
            A scan without boundary, one on which the hem or the neckline (when
            they are landmarks) or every opening is missing, or
            ``dims`` without a dimension the sized stretch or the widths need.
        RowsError
            ``dims`` without a dimension the key rows need.
        """
        import open3d as o3d  # noqa: PLC0415 (heavy)

        s = self.s
        V = np.asarray(V, float)
        F = np.asarray(F, np.int64)
        sized = self.stretch_of_dims(dims if s.sized_stretch else None)
        rows, hem_factor = self.key_row_stretch(dims)
        # the widths are the sizing's too: off with it (a tailor who strayed from the formulas)
        across = self.width_stretch(dims if s.sized_stretch else None)
        hem_len = self.hem_len * np.where(self.hem_held == "", hem_factor, self.held_factor(dims))
        # start: the template stretched to the scan's height above the floor
        # (both hems are worn just above it; the girths differ far less)
        floor = self.V[:, 1].min()
        X = self.V.copy()
        X[:, 1] = floor + (X[:, 1] - floor) * (V[:, 1].max() - floor) / (self.V[:, 1].max() - floor)
        scan_P, scan_N = V, vertex_normals(V, F)
        seg_a0, seg_b0 = scan_boundary_segments(
            V, F, min_length=s.min_hole_length, sigma=s.loop_smoothing, normals=scan_N
        )
        seg_a1, seg_b1 = scan_boundary_segments(
            V, F, min_length=s.min_hole_length, sigma=s.loop_smoothing, margin=1.0, normals=scan_N
        )
        seg_a = seg_a0 + s.boundary_margin * (seg_a1 - seg_a0)
        seg_b = seg_b0 + s.boundary_margin * (seg_b1 - seg_b0)
        wanted = [n for n in s.landmark_openings if n in self.openings]
        A_all = np.c_[self.V, np.ones(len(self.V))]
        # label the scan boundary by the nearest opening, fit an affine to the
        # labelled boundary, relabel: first the body's openings (the sleeves
        # differ most between sizes), then all
        body = [n for n in wanted if n in ("hem", "fold", "neck")]
        for labelled, dist in zip((body, wanted, wanted), s.label_distance, strict=True):
            # label indexes `labelled`; the openings found are those with enough segments
            label = label_segments(X, self.openings, [*labelled, "skirt_top"], seg_a, seg_b, dist)
            segs = {n: (seg_a[label == i], seg_b[label == i]) for i, n in enumerate(labelled)}
            names = [n for n in labelled if len(segs[n][0]) >= s.min_opening_segments]
            if not names:
                raise CorrespondError(
                    f"no scan boundary lies along any of the openings {labelled} "
                    "(a kimono has hem, fold and neckline)"
                )
            idx = np.concatenate([self.openings[n] for n in names])
            for _ in range(s.affine_iterations):
                q = np.concatenate([closest_on_segments(X[self.openings[n]], *segs[n]) for n in names])
                ok = np.linalg.norm(q - X[idx], axis=1) <= dist
                M, *_ = np.linalg.lstsq(A_all[idx[ok]], q[ok], rcond=None)
                X = A_all @ M
        segs = opening_segments(
            seg_a0,
            seg_b0,
            seg_a1,
            seg_b1,
            label,
            labelled,
            margin=s.boundary_margin,
            margins=s.opening_margins,
        )
        for need in ("hem", "neck"):
            if need in wanted and need not in names:
                raise CorrespondError(
                    f"no scan boundary lies along the {need} opening (a kimono has hem, fold and neckline)"
                )
        # the ohashori fold's gap closes in a coarse, noisy reconstruction (a phone's
        # 3 mm): its line then follows the fit, and the figures say so
        missing = [n for n in ("fold",) if n in wanted and n not in names]
        if missing:
            log.warning(
                "correspond: no scan boundary along the %s opening; placed by the fit", ",".join(missing)
            )
        # where an opening narrows below what the scanner resolves (the ends of
        # a cuff slit, the top of the underarm gap), the scan is closed: those
        # template loop vertices have no boundary to go to
        parts = [self.openings[n][loop_gaps(X[self.openings[n]]) >= s.merge_gap] for n in names]
        if "neck" in names:
            k = names.index("neck")
            z = self.V[self.openings["neck"], 2]
            parts[k] = parts[k][self.V[parts[k], 2] >= z.min() + s.neck_back_reach]
        lm_idx = np.concatenate(parts)

        def landmarks(X, reject, N=None):
            """Targets of the landmark rows: the closest point on the opening's
            scan boundary, its offset along the normals ``N`` ((n, 3), the fit's)
            weighted by ``landmark_normal``; a vertex with none within
            ``reject`` stays where it is."""
            out = []
            for i, n in zip(parts, names, strict=True):
                q = closest_on_segments(X[i], *segs[n])
                far = np.linalg.norm(q - X[i], axis=1) > reject
                q[far] = X[i][far]
                if N is not None:
                    off = np.einsum("ij,ij->i", q - X[i], N[i])
                    q -= (1.0 - s.landmark_normal) * off[:, None] * N[i]
                out.append(q)
            return np.concatenate(out)

        scene = o3d.t.geometry.RaycastingScene()
        scene.add_triangles(o3d.core.Tensor(V.astype(np.float32)), o3d.core.Tensor(F.astype(np.uint32)))
        # every k-th scan vertex for the scan -> template pull (about one per
        # template vertex area is enough; ordered, so deterministic)
        step = max(1, len(scan_P) // (s.coverage_samples_per_vertex * len(self.V)))
        cov_P, cov_N = scan_P[::step], scan_N[::step]
        border_face = _border_faces(F, len(V))
        n = len(X)
        S = sp.csr_matrix((np.ones(len(lm_idx)), (np.arange(len(lm_idx)), lm_idx)), shape=(len(lm_idx), n))
        StWS = s.landmark_weight * (S.T @ S).tocsc() + s.hem_weight * self.Lh
        eye = sp.identity(n, format="csc")
        rest = None if self.uv is not None else self._rest(X)  # without UV: the affine start's shape
        log.info("correspond: openings %s found; %d landmarks", ",".join(names), len(lm_idx))
        t0 = time.perf_counter()
        wf = np.where(self.fold_kind == 1, s.ridge_weight, s.fold_weight)
        on_fold = wf > 0
        wf = wf[on_fold]
        nf = len(wf)
        Sf = sp.csr_matrix((wf, (np.arange(nf), self.fold_idx[on_fold])), shape=(nf, n))  # rows x weight
        cb_keys = ("kitake", "sodetsuke", "miyatsuguchi", "kurikoshi")
        cb_on = (
            s.centre_back_weight > 0
            and len(self.cb_upper) > 1
            and all(k in (dims or {}) and k in (self.template_dims or {}) for k in cb_keys)
        )
        StWS_cb = None
        if cb_on:
            # the bottom vertex is on the fold (a landmark already); the collar
            # band at the top goes with the neckline above it: no row there
            cb_rows = np.flatnonzero(~self.cb_band)[1:]
            cb_idx = self.cb_upper[cb_rows]
            k = len(cb_idx)
            S1 = sp.csr_matrix((np.ones(k), (np.arange(k), cb_idx)), shape=(k, n))
            Sc = s.centre_back_weight * S1
            StWS_cb = s.centre_back_weight * (S1.T @ S1).tocsc()
            cb_start = float(np.linalg.norm(np.diff(X[self.cb_upper], axis=0), axis=1).sum())
        StWS_lm = StWS
        if nf:
            scan_tree = cKDTree(V)
        for level, (ws, reject) in enumerate(zip(s.stiffness, s.reject, strict=True)):
            fold_on = nf > 0 and level >= len(s.stiffness) - s.fold_levels
            StWS = StWS_lm + (Sf.T @ sp.diags(1.0 / wf) @ Sf).tocsc() if fold_on else StWS_lm
            cb_level = cb_on and level < s.centre_back_levels
            if cb_level:
                StWS = StWS + StWS_cb
            # preconditioner of the level: the same system with the data blocks
            # replaced by the identity
            lu = splu((ws * self.L + eye + StWS).tocsc())
            for _ in range(s.iterations):
                ans = scene.compute_closest_points(o3d.core.Tensor(X.astype(np.float32)))
                C = ans["points"].numpy().astype(float)
                Nsc = ans["primitive_normals"].numpy().astype(float)
                bad = ~np.isfinite(Nsc).all(axis=1)  # degenerate scan triangles
                Nsc[bad] = 0.0
                # a closest point on the scan's border (a hole, an opening) says
                # only that the scan stops there (Amberg et al. 2007)
                on_border = border_face[np.minimum(ans["primitive_ids"].numpy(), len(F) - 1)] | bad
                Nt = self.vertex_normals(X)
                ok = np.linalg.norm(C - X, axis=1) <= reject
                ok &= (np.einsum("ij,ij->i", Nt, Nsc) > s.normal_dot) & ~on_border
                # each match pulls along the scan normal (and a little
                # tangentially), so a sleeve can slide to where its openings say
                nn = np.einsum("ij,ik->ijk", Nsc, Nsc)
                A = ok[:, None, None] * (nn + s.tangential * (np.eye(3) - nn))
                b = np.einsum("ijk,ik->ij", A, C)
                if s.coverage > 0:
                    rev, conf = self._coverage_pull(X, cov_P, cov_N, reject, step)
                    g = s.coverage * conf
                    A = A + g[:, None, None] * np.eye(3)
                    b = b + g[:, None] * (X + rev)
                A = A + s.damping * np.eye(3)
                b = b + s.damping * X
                if self.uv is not None:
                    rest = self._part_rest(X, sized, rows, across)
                rhs = ws * self._asap_rhs(X, *rest) + b + s.landmark_weight * (S.T @ landmarks(X, reject, Nt))
                rhs = rhs + s.hem_weight * self._hem_rhs(X, hem_len)
                if fold_on:
                    rhs = rhs + Sf.T @ self._fold_targets(X, scan_tree, V, s.fold_reach)[on_fold]
                if cb_level:
                    rhs = rhs + Sc.T @ self._centre_back_targets(X, dims, scene, cb_start)[cb_rows]
                X = self._solve_blocks(ws, StWS, A, rhs, X, lu)
            log.info(
                "correspond: stiffness level %d/%d (%g) done, %d iterations, %.1f s",
                level + 1, len(s.stiffness), ws, s.iterations, time.perf_counter() - t0,
            )  # fmt: skip
        ans = scene.compute_closest_points(o3d.core.Tensor(X.astype(np.float32)))
        dist = np.linalg.norm(ans["points"].numpy() - X, axis=1)
        # the other way: how well the fitted template explains the scan (a hole in
        # the scan does not count here, a surface that is no part of this garment does)
        fitted = o3d.t.geometry.RaycastingScene()
        fitted.add_triangles(o3d.core.Tensor(X.astype(np.float32)), o3d.core.Tensor(self.F.astype(np.uint32)))
        back = fitted.compute_closest_points(o3d.core.Tensor(V.astype(np.float32)))
        dist_back = np.linalg.norm(back["points"].numpy() - V, axis=1)
        final = landmarks(X, s.label_distance[-1])
        res = np.linalg.norm(X[lm_idx] - final, axis=1)
        off = np.cumsum([0] + [len(p) for p in parts])
        figures = {
            "openings": {
                n: {
                    "scan_boundary_cm": float(np.linalg.norm(segs[n][1] - segs[n][0], axis=1).sum()),
                    "template_loop_cm": loop_length(self.V[self.openings[n]]),
                    "landmark_residual_cm_mean": float(res[off[i] : off[i + 1]].mean()),
                }
                for i, n in enumerate(names)
            },
            "openings_used": names,
            "openings_missing": missing,
            # u, v; None: measured on the fit
            "sized_stretch": {
                self.group_name[g]: [None if np.isnan(r) else float(r) for r in sized[g]]
                for g in np.flatnonzero(~np.isnan(sized).all(axis=1))
            },
            # cm below each piece's fold, per piece family; None: not used
            "key_rows_cm": None if self._key_row_knots(dims) is None else key_row_depths(dims),
            "landmarks": int(len(lm_idx)),
            # each held line, both sides: the length the sizing gives it and the fit's
            "held_lines_cm": self._held_lengths(X, hem_len),
            "surface_distance_cm": _stats(dist),
            "scan_to_template_cm": _stats(dist_back),
            # the share of the template's vertices on the scan (within 1 cm): what it saw
            "coverage": float((dist <= 1.0).mean()),
            "edge_stretch": _edge_stretch(self.V, X, self.F),
        }
        return X, figures

    def _held_lengths(self, X: np.ndarray, hem_len: np.ndarray) -> dict:
        """Per held line (``hem_held``): its target length (``hem_len``, cm,
        summed over its edges) and the length of those edges on ``X``."""
        i, j = self.hem_ij
        got = np.linalg.norm(X[i] - X[j], axis=1)
        return {
            str(name): {"target": float(hem_len[on].sum()), "fitted": float(got[on].sum())}
            for name in np.unique(self.hem_held[self.hem_held != ""])
            for on in [self.hem_held == name]
        }


def _rotations(S: np.ndarray, iterations: int = 6) -> np.ndarray:
    """Closest rotation to each of ``S`` ((m, 3, 3)): the polar factor by scaled
    Newton iterations (Higham 1986), which agree with a batched SVD to 1e-14 on
    near-rotations in less time. Matrices with det <= 0 (a reflection) get the
    SVD with the sign fixed."""
    Y = np.array(S, dtype=float)
    det = np.einsum("mi,mi->m", Y[:, :, 0], np.cross(Y[:, :, 1], Y[:, :, 2]))
    good = det > 1e-12 * np.einsum("mij,mij->m", Y, Y) ** 1.5
    Yg = Y[good]
    for _ in range(iterations):
        c0, c1, c2 = Yg[:, :, 0], Yg[:, :, 1], Yg[:, :, 2]
        cof = np.stack([np.cross(c1, c2), np.cross(c2, c0), np.cross(c0, c1)], axis=2)
        d = np.einsum("mi,mi->m", c0, cof[:, :, 0])
        inv_t = cof / d[:, None, None]  # Y^-T
        g = np.sqrt(np.sqrt(np.einsum("mij,mij->m", inv_t, inv_t) / np.einsum("mij,mij->m", Yg, Yg)))
        Yg = 0.5 * (g[:, None, None] * Yg + inv_t / g[:, None, None])
    R = np.empty_like(Y)
    R[good] = Yg
    if (~good).any():
        U, _, Vt = np.linalg.svd(Y[~good])
        U[:, :, 2] *= np.linalg.det(U @ Vt)[:, None]  # no reflections
        R[~good] = U @ Vt
    return R


def _border_faces(F: np.ndarray, n: int) -> np.ndarray:
    """(m,) bool: faces with a vertex on a boundary edge."""
    E = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    key = E[:, 0] * n + E[:, 1]
    _, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
    border_v = np.zeros(n, bool)
    border_v[E[cnt[inv.ravel()] == 1].ravel()] = True
    return border_v[F].any(axis=1)


def _stats(x: np.ndarray) -> dict:
    return {"mean": float(x.mean()), "p95": float(np.percentile(x, 95)), "max": float(x.max())}


def _edge_stretch(V0: np.ndarray, X: np.ndarray, F: np.ndarray) -> dict:
    """Length ratio of every template edge, corresponded / template."""
    E = np.unique(np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1), axis=0)
    r = np.linalg.norm(X[E[:, 0]] - X[E[:, 1]], axis=1) / np.linalg.norm(V0[E[:, 0]] - V0[E[:, 1]], axis=1)
    p5, med, p95 = np.percentile(r, [5, 50, 95])
    return {"p5": float(p5), "median": float(med), "p95": float(p95)}
