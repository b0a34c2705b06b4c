"""The garment's lines that :class:`~kimono_pipeline.correspond.solver.Corresponder`
holds or pushes to their scanned places: the pieces' stretch groups, the key rows, the
hems and the held lines (lengths the tailoring gives), the sleeves' folds and the centre
back. A part of ``Corresponder`` (a base class of it): its methods use the template
arrays ``Corresponder.__init__`` sets up.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from ..errors import CorrespondError
from ..mesh.rows import KEY_ROW_PIECES, template_rows
from ..mesh.topology import _face_normals, edge_chains, edge_slots, vertex_components
from ..tailoring.bolt import cutting_layout
from .settings import HELD_LINES


class GarmentLines:
    """The garment's lines of :class:`~kimono_pipeline.correspond.solver.Corresponder`:
    set up once per template, their targets found once per fit iteration.

    A base class of ``Corresponder``, not used alone: it has no constructor of
    its own, and its methods read the arrays ``Corresponder.__init__`` sets
    (``V``, ``F``, ``s``, ``openings``, ``on_opening``, ``template_dims``,
    ``edge_sets``).
    """

    def _init_stretch_groups(self, uv, face_part, part_names) -> None:
        """Cloth parts of another size are the same rectangles, longer or wider:
        one stretch along the bolt's width (u) and one along its length (v) per
        part and component (skirt, upper body), the body's parts split at the
        ohashori band's top, describe a size change."""
        self.uv = None
        if uv is None:
            return
        F = self.F
        self.uv = np.asarray(uv, float)
        self.duv = edge_slots(self.uv.reshape(-1, 2), np.arange(3 * len(F)).reshape(-1, 3))
        self.duv_inv = np.linalg.inv(self.duv[:, 1:].transpose(0, 2, 1))  # (m, 2, 2)
        self.J0 = self._jacobian(self.V)  # (m, 3, 2): template UV -> 3D
        self.J0n = np.linalg.norm(self.J0, axis=1)  # (m, 2)
        vcomp = vertex_components(F, len(self.V))
        comp = vcomp[F[:, 0]]
        key = np.asarray(face_part) * (comp.max() + 1) + comp
        # the ohashori's outer layer changes its height between sizes far more
        # than the bodice above it: faces below ohashori_band_top form groups of
        # their own. Not in the sleeves: the scan loses their bottom, and a lower
        # sleeve with a stretch of its own would follow the fit there
        sleeves = [i for i, n in enumerate(part_names) if str(n).startswith("sode")]
        sleeve = np.isin(np.asarray(face_part), sleeves)
        band = (self.V[F].mean(axis=1)[:, 1] < self.s.ohashori_band_top) & ~sleeve
        _, first, self.group = np.unique(key * 2 + band, return_index=True, return_inverse=True)
        self.group = self.group.ravel()
        names = [str(n) for n in part_names]
        skirt = comp == vcomp[self.openings["hem"][0]]
        #: "part", "part/skirt" (the hem's component) or "part/band" (the ohashori band)
        self.group_name = [
            names[face_part[f]] + ("/skirt" if skirt[f] else "/band" if band[f] else "") for f in first
        ]
        self.area = 0.5 * np.linalg.norm(_face_normals(self.V, F), axis=1)
        self.group_area = np.bincount(self.group, self.area)
        self._init_key_rows(face_part, names)

    def _init_key_rows(self, face_part, part_names) -> None:
        """Depth below the fold (cm along the bolt) and piece family (index
        into :data:`~kimono_pipeline.mesh.rows.KEY_ROW_PIECES`, -1: none) of the
        faces (``row_depth``, ``row_family``, (m,)) and vertices
        (``vertex_depth``, ``vertex_family``, (n,)) of the upper body and the
        sleeves (:func:`~kimono_pipeline.mesh.rows.template_rows`)."""
        self.row_depth = np.full(len(self.F), np.nan)
        self.vertex_depth = np.full(len(self.V), np.nan)
        self.row_family = np.full(len(self.F), -1)
        self.vertex_family = np.full(len(self.V), -1)
        if self.template_dims is None:
            return
        skirt = np.char.endswith(np.asarray(self.group_name)[self.group], "/skirt")
        r = template_rows(self.F, self.uv, face_part, part_names, self.template_dims, skirt)
        self.row_depth, self.row_family = r["face_depth"], r["face_family"]
        self.vertex_depth, self.vertex_family = r["vertex_depth"], r["vertex_family"]
        self.key_depth = r["key_depth"]
        # the body panels' faces behind: of each piece's two halves along the
        # bolt, either side of its fold (the middle of its rectangle in the
        # template's cutting layout), the one with the lower mean z (the
        # template faces +z); the upper faces' distance across the bolt from
        # the centre back seam, the piece's lowest u (the same straight edge is
        # the okumi seam in front); the skirt faces' height above the hem
        # along the bolt (a hem at each end of the rectangle)
        self.upper_back = np.zeros(len(self.F), bool)
        self.skirt_back = np.zeros(len(self.F), bool)
        self.cloth_u = np.full(len(self.F), np.nan)
        self.skirt_height = np.full(len(self.F), np.nan)
        upper = self.row_family == list(KEY_ROW_PIECES).index("migoro")
        rects = cutting_layout(self.template_dims).rects
        zc = self.V[self.F].mean(axis=1)[:, 2]
        v = self.uv[:, :, 1].mean(axis=1)
        names = [str(n) for n in part_names]
        for p in (names.index(n) for n in KEY_ROW_PIECES["migoro"] if n in names):
            piece = np.asarray(face_part) == p
            r_p = rects[names[p]]
            lo, hi = v - r_p.v0, r_p.v0 + r_p.length - v  # along the bolt from either end
            halves = [piece & (lo < hi), piece & (lo > hi)]
            back = min(halves, key=lambda h: zc[h].mean() if h.any() else np.inf)
            self.upper_back |= back & upper
            self.skirt_back |= back & skirt
            m = piece & upper
            u = self.uv[m, :, 0]
            self.cloth_u[m] = u.mean(axis=1) - u.min()
            m = piece & skirt
            self.skirt_height[m] = np.minimum(lo, hi)[m]

    def _init_hems(self, face_part, part_names) -> None:
        """The edges along :attr:`CorrespondSettings.hem_openings`, the collar
        band's centre back (:attr:`CorrespondSettings.hold_collar_band`) and
        the seams of :attr:`CorrespondSettings.held_dimensions`: ``Dh`` ((n, k)
        signed incidence), ``Lh = Dh Dh^T``, ``hem_len`` ((k,) template
        lengths, cm) and ``hem_held`` ((k,) the held dimension's name, or "")."""
        loops = [self.openings[n] for n in self.s.hem_openings if n in self.openings]
        i = np.concatenate(loops) if loops else np.zeros(0, np.int64)
        j = np.concatenate([np.roll(L, -1) for L in loops]) if loops else i
        if self.s.hold_collar_band and len(self.cb_upper) > 1 and "erihaba" in (self.template_dims or {}):
            top = self.cb_upper[self.cb_band]
            i, j = np.r_[i, top[:-1]], np.r_[j, top[1:]]
        held = [""] * len(i)
        for name in self.s.held_dimensions if self.s.sized_stretch else ():
            ij = self._held_edges(name, face_part, part_names)
            if ij is not None:
                i, j = np.r_[i, ij[:, 0]], np.r_[j, ij[:, 1]]
                held += [name] * len(ij)
        k, n = len(i), len(self.V)
        cols = np.r_[np.arange(k), np.arange(k)]
        self.Dh = sp.csr_matrix((np.r_[np.ones(k), -np.ones(k)], (np.r_[i, j], cols)), shape=(n, k))
        self.Lh = (self.Dh @ self.Dh.T).tocsc()
        self.hem_ij = (i, j)
        self.hem_len = np.linalg.norm(self.V[i] - self.V[j], axis=1)
        self.hem_held = np.array(held, dtype=object)

    def held_factor(self, dims: dict | None) -> np.ndarray:
        """The factor on each held edge's template length that gives its line the
        length the scan's sizing gives it.

        Parameters
        ----------
        dims : dict or None
            The scan's tailoring dimensions, name -> cm.

        Returns
        -------
        (k,) float
            Per held-length edge (``hem_len``): the ratio of its line's length
            (:data:`HELD_LINES`) in ``dims`` to the template's, on the edges of
            :attr:`CorrespondSettings.held_dimensions`; 1 on the others, and
            everywhere without ``dims`` or the template's dimensions.
        """
        out = np.ones(len(self.hem_len))
        td = self.template_dims or {}
        for name in np.unique(self.hem_held[self.hem_held != ""]):
            length = HELD_LINES[name][0]
            try:
                out[self.hem_held == name] = length(dims) / length(td)
            except (KeyError, TypeError):  # no dimensions: the template's length
                pass
        return out

    def _held_edges(self, name, face_part, part_names) -> np.ndarray | None:
        """(k, 2) int: the template edges whose length dimension ``name``
        gives (:data:`HELD_LINES`), on both sides of the garment, or None where
        the template lacks what finds them.

        ``sodetsuke``: the armhole seams, the edges a sleeve's faces share with
        the body's (twice 袖付 each, down the front and the back). The others:
        the template's edge set of the dimension, less those of the dimensions
        it is measured on from, and their mirror images in the centre plane."""
        if name == "sodetsuke":
            names = [str(p) for p in part_names]
            fp = np.asarray(face_part)
            sleeve = np.isin(fp, [k for k, p in enumerate(names) if p.startswith("sode")])
            body = np.isin(fp, [k for k, p in enumerate(names) if p.startswith("migoro")])
            if not sleeve.any() or not body.any():
                return None
            n = len(self.V)
            E = np.sort(np.concatenate([self.F[:, [0, 1]], self.F[:, [1, 2]], self.F[:, [2, 0]]]), axis=1)
            key = E[:, 0] * n + E[:, 1]
            shared = np.intersect1d(key[np.tile(sleeve, 3)], key[np.tile(body, 3)])
            return np.c_[shared // n, shared % n]
        _, less = HELD_LINES[name]
        if any(k not in self.edge_sets for k in (name, *less)):
            return None
        E = np.sort(np.asarray(self.edge_sets[name], np.int64), axis=1)
        for k in less:
            E = E[~(E[:, None, :] == np.sort(self.edge_sets[k], axis=1)[None]).all(axis=2).any(axis=1)]

        d, mirror = cKDTree(self.V).query(self.V[E] * [-1.0, 1.0, 1.0])
        E = np.r_[E, mirror[(d < 1e-4).all(axis=1)]]
        return np.unique(np.sort(E, axis=1), axis=0)

    def _hem_rhs(self, X: np.ndarray, length: np.ndarray) -> np.ndarray:
        """Right-hand side of the hem rows: each edge at ``length`` ((k,) cm),
        in its current direction."""
        d = X[self.hem_ij[0]] - X[self.hem_ij[1]]
        d *= (length / np.maximum(np.linalg.norm(d, axis=1), 1e-12))[:, None]
        return self.Dh @ d

    def _init_sleeve_fold(self, uv, face_part, part_names) -> None:
        """The sleeve's folds: a sleeve piece runs along the bolt from the
        bottom fold over the top fold and back down, so its two bolt ends (min
        and max v) meet on the same vertices, and the top fold is the middle of
        its bolt length. ``fold_idx`` are those vertices (not on an opening),
        ``fold_kind`` 0 for the bottom, 1 for the top, 2 for the sewn edge
        below the cuff (the piece's cuff-side column, with
        :attr:`CorrespondSettings.sleeve_seam_fold`); ``fold_in`` (k, 2) the
        vertices ``fold_inset`` (bottom) or ``ridge_inset`` (top) cm along the
        bolt from each, front and back (same u), or ``fold_inset`` cm across it
        on the front and the back sheet (the sewn edge), whose midpoint lies
        inside the sleeve."""
        self.fold_idx = np.zeros(0, np.int64)
        self.fold_in = np.zeros((0, 2), np.int64)
        self.fold_kind = np.zeros(0, np.int64)
        if uv is None:
            return

        names = list(part_names)
        idx, inn, kind = [], [], []
        for p, name in enumerate(names):
            if not name.startswith("sode_"):
                continue
            fm = np.asarray(face_part) == p
            vv = self.F[fm].ravel()
            U = np.asarray(uv, float)[fm].reshape(-1, 2)
            lo, hi = U[:, 1].min(), U[:, 1].max()
            tol = 1e-6 * max(hi - lo, 1.0)
            both = np.intersect1d(vv[U[:, 1] <= lo + tol], vv[U[:, 1] >= hi - tol])
            both = both[~self.on_opening[both]]
            if not len(both):
                continue
            tree = cKDTree(U)
            u_of = {v: U[vv == v][0, 0] for v in both}
            for v in both:
                _, a = tree.query([u_of[v], lo + self.s.fold_inset])
                _, b = tree.query([u_of[v], hi - self.s.fold_inset])
                idx.append(v)
                inn.append((vv[a], vv[b]))
                kind.append(0)
            mid = 0.5 * (lo + hi)
            if self.s.sleeve_seam_fold:
                # the cuff-side column below the cuff (袖口下), front sheet's
                # bolt position: its two sheets meet there as at the bottom fold
                umax = U[:, 0].max()
                edge = np.unique(vv[(U[:, 0] >= umax - tol) & (U[:, 1] < mid - tol)])
                edge = edge[~self.on_opening[edge] & ~np.isin(edge, both)]
                for v in edge:
                    vf = U[(vv == v) & (U[:, 1] < mid), 1][0]
                    _, a = tree.query([umax - self.s.fold_inset, vf])
                    _, b = tree.query([umax - self.s.fold_inset, lo + hi - vf])
                    idx.append(v)
                    inn.append((vv[a], vv[b]))
                    kind.append(2)
            # the top fold (袖山) runs along the middle of the piece's bolt length
            top = np.unique(vv[np.abs(U[:, 1] - mid) <= tol])
            for v in top[~self.on_opening[top]]:
                u = U[vv == v][0, 0]
                _, a = tree.query([u, mid - self.s.ridge_inset])
                _, b = tree.query([u, mid + self.s.ridge_inset])
                idx.append(v)
                inn.append((vv[a], vv[b]))
                kind.append(1)
        if idx:
            self.fold_idx = np.asarray(idx, np.int64)
            self.fold_in = np.asarray(inn, np.int64)
            self.fold_kind = np.asarray(kind, np.int64)

    def _init_centre_back(self, edges) -> None:
        """The 着丈 line ``edges`` ((k, 2) int, two chains: the skirt's and the
        upper body's): ``cb_upper`` the upper chain's vertices from the fold
        up, ``cb_lower`` the skirt's from the hem up (empty without edges),
        ``cb_band`` which of ``cb_upper`` lie in the collar band (erihaba / 2
        from the top)."""
        self.cb_upper = self.cb_lower = np.zeros(0, np.int64)
        self.cb_band = np.zeros(0, bool)
        if edges is None or not len(edges):
            return
        chains = edge_chains(np.asarray(edges, np.int64))
        if len(chains) != 2:
            raise CorrespondError(f"centre_back: expected the 着丈 line in two chains, got {len(chains)}")
        chains = [c if self.V[c[0], 1] < self.V[c[-1], 1] else c[::-1] for c in chains]
        lower, upper = sorted(chains, key=lambda c: self.V[c, 1].max())
        self.cb_lower, self.cb_upper = lower, upper
        seg = np.linalg.norm(np.diff(self.V[upper], axis=0), axis=1)
        self.cb_from_top = np.concatenate([np.cumsum(seg[::-1])[::-1], [0.0]])
        self.cb_band = self.cb_from_top < 0.5 * (self.template_dims or {}).get("erihaba", 0.0) + 1e-6
        # the skirt's top, under the fold: no scan point sees it
        hidden = self.V[lower, 1] > self.V[upper[0], 1] - self.s.centre_back_hidden
        self.cb_seen = int(np.argmax(hidden)) - 1 if hidden.any() else len(lower) - 1
        self.cb_tail = float(np.linalg.norm(np.diff(self.V[lower[self.cb_seen :]], axis=0), axis=1).sum())

    def _centre_back_targets(self, X: np.ndarray, dims: dict, scene, start: float) -> np.ndarray:
        """Where the upper centre-back vertices go (the 着丈 line above the fold).

        The whole line, hem to collar, is 着丈 long. Its skirt part is measured
        on the fit (the hem and the fold are landmarks), except the last
        ``centre_back_hidden`` cm under the fold, which keeps the template's
        length sized by 着丈. Of the rest, the part from the 身八つ口's bottom
        level to the collar (袖付 + 身八つ口 - 繰越 long) is sized by those
        dimensions, between the key rows (:attr:`CorrespondSettings.key_rows`),
        and the part below it takes the remainder. Each vertex keeps
        its template arc length within its part; the targets are put on the
        current line (continued along its top tangent where it must grow),
        then onto the scan. The upper chain's length stays within
        ``centre_back_reach`` x 着丈 of ``start`` (cm).
        """
        import open3d as o3d  # noqa: PLC0415

        td = self.template_dims
        ratio = dims["kitake"] / td["kitake"]
        lower = np.linalg.norm(np.diff(X[self.cb_lower[: self.cb_seen + 1]], axis=0), axis=1).sum()
        lower += self.cb_tail * ratio
        reach = self.s.centre_back_reach * dims["kitake"]
        total = np.clip(dims["kitake"] - lower, start - reach, start + reach)  # the upper chain's length
        top = dims["sodetsuke"] + dims["miyatsuguchi"] - dims["kurikoshi"]
        top_t = td["sodetsuke"] + td["miyatsuguchi"] - td["kurikoshi"]
        a = self.cb_from_top  # template arc length from the collar down, (k,)
        a_t = self.cb_from_top[0]
        far = (a_t - top_t) if a_t > top_t else 1.0
        knots = self._key_row_knots(dims)
        if knots is None:
            sized = a * top / top_t
        else:  # depth below the shoulder fold, template -> scan, less the 繰越
            sized = np.interp(td["kurikoshi"] + a, *knots[0]) - dims["kurikoshi"]
        want_from_top = np.where(a <= top_t, sized, top + (a - top_t) * (total - top) / far)
        want = total - want_from_top
        P = X[self.cb_upper]
        seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        Q = np.stack([np.interp(want, s, P[:, k]) for k in range(3)], 1)
        beyond = want > s[-1]
        if beyond.any():
            tangent = (P[-1] - P[-2]) / seg[-1]
            Q[beyond] = P[-1] + (want[beyond] - s[-1])[:, None] * tangent
        ans = scene.compute_closest_points(o3d.core.Tensor(Q.astype(np.float32)))
        return ans["points"].numpy().astype(float)

    def _fold_targets(self, X: np.ndarray, tree, P_scan: np.ndarray, reach: float) -> np.ndarray:
        """Where each fold vertex should go. The scanner leaves the fold itself
        out (the sleeve's bottom is a hole in the scan), but the fold lies at
        least as far out as every scan point of the sleeve: each vertex is
        moved along the fold's outward direction (from the midpoint of its two
        inset vertices, inside the sleeve, through the vertex) to the scan's
        extreme in that direction among the scan points within ``reach`` cm,
        or stays where it is when it is already beyond it. The top fold is
        scanned, but rounded off: its vertices go to the scan's extreme plus
        ``ridge_offset``, in or out."""
        M = 0.5 * (X[self.fold_in[:, 0]] + X[self.fold_in[:, 1]])
        P = X[self.fold_idx]
        d = P - M
        d /= np.maximum(np.linalg.norm(d, axis=1), 1e-12)[:, None]
        # the scan loses the fold where its two sheets, ``sep`` apart up the
        # bolt, round off: ``fold_round`` * sep / 2 beyond the scan's extreme
        sep = np.linalg.norm(X[self.fold_in[:, 0]] - X[self.fold_in[:, 1]], axis=1)
        ext = np.zeros(len(P))
        for i, nb in enumerate(tree.query_ball_point(P, reach)):
            if nb:
                far = float(((P_scan[nb] - P[i]) @ d[i]).max())
                if self.fold_kind[i] == 1:  # the scanned top fold: the scan's ridge, ridge_offset short
                    ext[i] = far + self.s.ridge_offset
                else:
                    rnd = self.s.fold_round if self.fold_kind[i] == 0 else self.s.seam_round
                    ext[i] = max(0.0, far + 0.5 * rnd * sep[i])
        return P + ext[:, None] * d
