"""UV correction: the bolt UV a fitted kimono implies, chart by chart, with the
published energies; each chart placed where the body's cutting layout cuts it.

Units: cm, for the 3D vertices and the bolt UV (u across the bolt, the weft; v
along it, the warp)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.spatial import cKDTree

from ..correspond.openings import template_openings
from ..library.parts import face_layers
from ..mesh.gltf import split_by_uv
from ..mesh.measure import uv_dimensions
from ..mesh.topology import vertex_components
from ..tailoring.bolt import PART_ID, cutting_layout

# --------------------------------------------------------------------------- UV correction
#: Weights of the published energies: 3D distance (E_d), rotation in UV (E_r),
#: movement with the neighbours (E_n) (docs/published_method.md, step 3).
W_DISTANCE, W_ROTATION, W_NEIGHBOUR = 2.8, 1.0, 0.5
#: Weight of the anchor lines that put each chart where the body's cutting layout cuts it.
W_ANCHOR = 1e3
#: Weight of the ohashori link: across the fold edge the bolt jumps by mitake - kitake.
W_FOLD = 10.0
#: A chart the correction moves by more than this (mean, cm) on the template itself is pinned.
PIN_CM = 0.5
#: A chart's vertices this close to its smallest weft (cm) lie on its seam along the selvedge.
SELVEDGE_TOL_CM = 1e-3
#: The UV correction methods: one sparse solve of the published energies, or the
#: published local propagation (:func:`correct`).
METHODS = ("global", "local")


def _split_edges(Fs: np.ndarray) -> np.ndarray:
    E = np.concatenate([Fs[:, [0, 1]], Fs[:, [1, 2]], Fs[:, [2, 0]]])
    return np.unique(np.sort(E, axis=1), axis=0)


class UVCorrector:
    """Precompute-once UV correction for one library (base mesh and bolt UV).

    Blending moves vertices, not UVs, so the bolt pattern stretches with the
    mesh. The correction gives every chart (a connected piece of cloth in UV)
    the UVs that the fitted 3D shape implies, edge by edge, with the published
    energies: E_d (UV length = 3D length), E_r (no rotation against the bolt
    grain) and E_n (a vertex moves with its neighbours). Each chart is placed on
    the bolt by its anchor line, as the body's cutting layout cuts it: the
    shoulder fold of the body panels and sleeves, the hem of the skirt and 衽,
    the back centre of the collars. The skirt and the upper body are separate
    charts, so the UV jump at the ohashori edge follows the new fold length.

    Parameters
    ----------
    F : (m, 3) int
        The library's faces.
    uv_corners : (m, 3, 2) float
        Base bolt UV per face corner, cm.
    piece : (m,) int
        Bolt piece per face (index into ``piece_names``).
    piece_names : sequence of str
        The pieces' names, those of the cutting layout's rectangles
        (:data:`kimono_pipeline.tailoring.bolt.PART_NAMES`).
    base_dims : dict
        Tailoring dimensions (cm) the base UV was laid out for (the template's),
        with ``ohashori``.
    hem_vertices : (h,) int
        Template vertices on the hem.
    fold_pairs : (p, 2) int, optional
        Template vertices on the upper body's fold edge, each with the skirt
        vertex under it: across each pair the bolt's warp jumps by the body's
        おはしょり (the cloth folded out of sight).
    V_template : (n, 3) float, optional
        The template's own vertices, whose UV is exact: a chart that the
        correction does not reproduce from them within :data:`PIN_CM` (the
        collar band folded round the neck is not one flat development) is moved
        with its layout as a whole instead of being re-developed.

    Attributes
    ----------
    vertex : (k,) int
        Template vertex of every split vertex (one per vertex and chart,
        :func:`kimono_pipeline.mesh.gltf.split_by_uv`).
    uvv : (k, 2) float
        Base bolt UV of every split vertex, cm.
    Fs : (m, 3) int
        The faces on the split vertices.
    chart : (k,) int
        Chart of every split vertex.
    anchors : list of (ndarray, str, str)
        Per chart: the split vertices of its anchor line, its piece, and where
        the line lies on the piece's rectangle (``"middle"``, ``"start"``,
        ``"end"`` or ``"scaled"``).
    pinned : (c,) bool
        Per chart: moved whole with its layout (see ``V_template``).
    fold : (q, 2) int
        The ohashori links: pairs of split vertices across the fold edge, on
        the same piece, from ``fold_pairs``.
    wu, wv : (k,) float
        Weights that hold each split vertex's u and v on its target in the
        body's layout (0 where free).

    Raises
    ------
    LayoutError
        When ``base_dims`` do not fit on the bolt.
    """

    def __init__(
        self,
        F,
        uv_corners,
        piece,
        piece_names,
        base_dims: dict,
        hem_vertices,
        fold_pairs=None,
        V_template=None,
    ):

        self.F = np.asarray(F, dtype=np.int64)
        self.uv0 = np.asarray(uv_corners, dtype=np.float64)
        self.piece_names = [str(p) for p in piece_names]
        self.vertex, self.uvv, self.Fs = split_by_uv(self.F, self.uv0)
        k = len(self.vertex)
        self.chart = vertex_components(self.Fs, k)
        face_chart = self.chart[self.Fs[:, 0]]
        self.base_layout = cutting_layout(base_dims)
        # anchors per chart: (split vertices, piece, where on its bolt rectangle)
        hem = np.isin(self.vertex, np.asarray(hem_vertices))
        self.anchors = []
        for c in range(int(self.chart.max()) + 1):
            name = self.piece_names[int(np.asarray(piece)[np.argmax(face_chart == c)])]
            r = self.base_layout.rects[name]
            mine = np.flatnonzero(self.chart == c)
            mid = r.v0 + r.length / 2
            on_mid = mine[np.abs(self.uvv[mine, 1] - mid) < 1e-3]
            on_hem = mine[hem[mine]]
            if len(on_mid) >= 2:
                self.anchors.append((on_mid, name, "middle"))
            elif len(on_hem) >= 2:
                near_start = np.mean(self.uvv[on_hem, 1]) - r.v0 < r.length / 2
                self.anchors.append((on_hem, name, "start" if near_start else "end"))
            else:  # a small visible piece of a long strip (the collar's front): by its place along it
                self.anchors.append((mine[[np.argmin(np.abs(self.uvv[mine, 1] - mid))]], name, "scaled"))
        # edge targets: x_ij = uv_i - uv_j; w_d (x.d - l)^2 + w_r (x.n)^2 + w_n |x - d0|^2
        E = _split_edges(self.Fs)
        self.E = E
        d0 = self.uvv[E[:, 0]] - self.uvv[E[:, 1]]
        length0 = np.linalg.norm(d0, axis=1)
        self.d0, self.dhat = d0, d0 / length0[:, None]
        nhat = np.column_stack([-self.dhat[:, 1], self.dhat[:, 0]])
        # per edge the 2x2 weight H = w_d dd^T + w_r nn^T + w_n I
        H = (
            W_DISTANCE * np.einsum("ei,ej->eij", self.dhat, self.dhat)
            + W_ROTATION * np.einsum("ei,ej->eij", nhat, nhat)
            + W_NEIGHBOUR * np.eye(2)[None]
        )
        self.H = H
        # normal matrix of sum_e (x_e - t_e)^T H_e (x_e - t_e) + anchors, unknowns [u..., v...]
        i, j = E[:, 0], E[:, 1]
        rows, cols, vals = [], [], []
        for a in range(2):
            for b in range(2):
                h = H[:, a, b]
                for p, q, s in ((i, i, 1.0), (j, j, 1.0), (i, j, -1.0), (j, i, -1.0)):
                    rows.append(a * k + p)
                    cols.append(b * k + q)
                    vals.append(s * h)
        self.pinned = np.zeros(len(self.anchors), dtype=bool)
        # every piece is cut with one seam a fixed allowance in from the bolt's
        # edge (背縫い, 衽付け, 袖付け; bolt.cutting_layout), so that seam lies at
        # the same weft in every size and holds the chart's weft
        self.selvedge = []
        for c in range(len(self.anchors)):
            mine = np.flatnonzero(self.chart == c)
            u = self.uvv[mine, 0]
            self.selvedge.append(mine[u < u.min() + SELVEDGE_TOL_CM])
        # the ohashori links: W_FOLD (v_p - v_q - sign * jump)^2 between split copies
        self.fold = np.zeros((0, 2), dtype=np.int64)
        self.fold_sign = np.zeros(0)
        if fold_pairs is not None and len(fold_pairs):
            pairs = []
            copies = {}
            for sv, tv in enumerate(self.vertex):
                copies.setdefault(int(tv), []).append(sv)
            for tp, tq in np.asarray(fold_pairs):
                for p in copies.get(int(tp), []):
                    for q in copies.get(int(tq), []):
                        same_piece = (
                            self.piece_names[self._chart_piece(p, piece)]
                            == self.piece_names[self._chart_piece(q, piece)]
                        )
                        jump = abs(self.uvv[p, 1] - self.uvv[q, 1])
                        if same_piece and abs(jump - base_dims["ohashori"]) < 1.0:
                            pairs.append((p, q))
            if pairs:
                self.fold = np.array(pairs, dtype=np.int64)
                self.fold_sign = np.sign(self.uvv[self.fold[:, 0], 1] - self.uvv[self.fold[:, 1], 1])
                p_, q_ = self.fold[:, 0], self.fold[:, 1]
                for r_, c_, s_ in ((p_, p_, 1.0), (q_, q_, 1.0), (p_, q_, -1.0), (q_, p_, -1.0)):
                    rows.append(k + r_)
                    cols.append(k + c_)
                    vals.append(np.full(len(p_), s_ * W_FOLD))
        self._edge_rows = (rows, cols, vals)
        self._factor()
        if V_template is not None:
            err = np.linalg.norm(self.correct_global(V_template, base_dims) - self.uv0, axis=2).mean(axis=1)
            face_chart = self.chart[self.Fs[:, 0]]
            for c in range(len(self.anchors)):
                self.pinned[c] = err[face_chart == c].mean() > PIN_CM
            if self.pinned.any():
                self._factor()

    def _factor(self) -> None:
        """Weights of the anchors and the factorisation of the normal matrix."""

        k = len(self.vertex)
        wu, wv = np.zeros(k), np.zeros(k)
        for c, (idx, _, _) in enumerate(self.anchors):
            if self.pinned[c]:
                mine = self.chart == c
                wu[mine] = wv[mine] = W_ANCHOR
            else:
                wv[idx] = W_ANCHOR
                wu[self.selvedge[c]] = W_ANCHOR
        self.wu, self.wv = wu, wv
        rows, cols, vals = (list(x) for x in self._edge_rows)
        d = np.arange(k)
        rows += [d, k + d]
        cols += [d, k + d]
        vals += [wu, wv]
        A = sp.csc_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(2 * k, 2 * k)
        )
        self._lu = spla.splu(A)

    def _chart_piece(self, split_vertex: int, piece) -> int:
        return int(np.asarray(piece)[np.argmax((self.Fs == split_vertex).any(axis=1))])

    def anchor_targets(self, dims: dict) -> np.ndarray:
        """The bolt UV of every split vertex, each chart moved as the body's cutting layout moves it.

        Parameters
        ----------
        dims : dict
            The body's tailoring dimensions (cm).

        Returns
        -------
        (k, 2) float
            The base UV with each chart's warp (v) moved with its anchor line
            (a ``"scaled"`` chart also scaled along its piece), cm.

        Raises
        ------
        LayoutError
            When ``dims`` do not fit on the bolt.
        """

        lay = cutting_layout(dims)
        out = self.uvv.copy()
        for c, (_, name, where) in enumerate(self.anchors):
            r0, r1 = self.base_layout.rects[name], lay.rects[name]
            mine = self.chart == c
            if where == "middle":
                out[mine, 1] += (r1.v0 + r1.length / 2) - (r0.v0 + r0.length / 2)
            elif where == "start":
                out[mine, 1] += r1.v0 - r0.v0
            elif where == "end":
                out[mine, 1] += (r1.v0 + r1.length) - (r0.v0 + r0.length)
            else:
                m0, m1 = r0.v0 + r0.length / 2, r1.v0 + r1.length / 2
                out[mine, 1] = m1 + (out[mine, 1] - m0) * (r1.length / r0.length)
        return out

    def _edge_lengths(self, V: np.ndarray) -> np.ndarray:
        X = np.asarray(V, dtype=np.float64)
        return np.linalg.norm(X[self.vertex[self.E[:, 0]]] - X[self.vertex[self.E[:, 1]]], axis=1)

    def correct_global(self, V: np.ndarray, dims: dict) -> np.ndarray:
        """Corrected bolt UV for fitted vertices: one solve of the factorised published energies.

        Parameters
        ----------
        V : (n, 3) float
            Fitted vertices, cm.
        dims : dict
            The body's tailoring dimensions (cm), with ``ohashori`` (the warp's
            jump across the fold edge).

        Returns
        -------
        (m, 3, 2) float
            Corrected bolt UV per face corner, cm.

        Raises
        ------
        LayoutError
            When ``dims`` do not fit on the bolt.
        """
        k = len(self.vertex)
        # the gradient of w_d (x.d - l)^2 + w_r (x.n)^2 + w_n |x - d0|^2 is 2 (H x - h),
        # h = w_d l d + w_n d0: the 3D length along the base grain, pulled to the base edge
        Ht = W_DISTANCE * self.dhat * self._edge_lengths(V)[:, None] + W_NEIGHBOUR * self.d0
        b = np.zeros((2, k))
        for a in range(2):
            np.add.at(b[a], self.E[:, 0], Ht[:, a])
            np.add.at(b[a], self.E[:, 1], -Ht[:, a])
        tgt = self.anchor_targets(dims)
        b[0] += self.wu * tgt[:, 0]
        b[1] += self.wv * tgt[:, 1]
        jump = W_FOLD * self.fold_sign * dims["ohashori"]
        np.add.at(b[1], self.fold[:, 0], jump)
        np.add.at(b[1], self.fold[:, 1], -jump)
        x = self._lu.solve(b.ravel())
        uv = np.column_stack([x[:k], x[k:]])
        return uv[self.Fs]

    def correct_local(self, V: np.ndarray, dims: dict, edge_sets: dict, V_base: np.ndarray) -> np.ndarray:
        """Corrected bolt UV for fitted vertices by the published local propagation.

        1. On every dimension's edge set (in each chart it crosses), each
           vertex's UV offset from the set's centre vertex is scaled by the
           ratio of its 3D distance to that vertex on ``V`` and on ``V_base``.
        2. Outward, layer by layer, every vertex next to placed ones takes the UV
           that minimises ``w_d E_d + w_r E_r + w_n E_n`` over its edges to them.

        Each chart is then translated onto its anchor line of the body's layout.

        Parameters
        ----------
        V : (n, 3) float
            Fitted vertices, cm.
        dims : dict
            The body's tailoring dimensions (cm).
        edge_sets : dict
            Dimension name -> (e, 2) int template-vertex edges of its measuring line.
        V_base : (n, 3) float
            The library's base shape, cm, whose UV is the base UV.

        Returns
        -------
        (m, 3, 2) float
            Corrected bolt UV per face corner, cm.

        Raises
        ------
        LayoutError
            When ``dims`` do not fit on the bolt.
        """
        k = len(self.vertex)
        X = np.asarray(V, dtype=np.float64)
        B = np.asarray(V_base, dtype=np.float64)
        uv = self.uvv.copy()
        placed = np.zeros(k, dtype=bool)
        for e in edge_sets.values():
            tv = np.unique(np.asarray(e))
            sv = np.flatnonzero(np.isin(self.vertex, tv))
            for c in np.unique(self.chart[sv]):  # per chart: the set's copy in that chart
                s = sv[self.chart[sv] == c]
                centre = s[np.argmin(np.linalg.norm(B[self.vertex[s]] - B[self.vertex[s]].mean(0), axis=1))]
                r0 = np.linalg.norm(B[self.vertex[s]] - B[self.vertex[centre]], axis=1)
                r1 = np.linalg.norm(X[self.vertex[s]] - X[self.vertex[centre]], axis=1)
                scale = np.where(r0 > 1e-9, r1 / np.maximum(r0, 1e-9), 1.0)
                move = ~placed[s]
                uv[s[move]] = self.uvv[centre] + (self.uvv[s[move]] - self.uvv[centre]) * scale[move, None]
                placed[s] = True
        length = self._edge_lengths(X)
        E = self.E
        while not placed.all():
            # edges from placed to unplaced vertices, both directions
            fwd = placed[E[:, 0]] & ~placed[E[:, 1]]
            bwd = placed[E[:, 1]] & ~placed[E[:, 0]]
            if not (fwd.any() or bwd.any()):
                # a chart that no edge set reaches: seed it with one vertex's base UV
                rest = np.flatnonzero(~placed)
                first = rest[0]
                placed[first] = True
                continue
            # for an unplaced vertex p and placed q: uv_p - uv_q ~ t with t = l d (E_d, E_r), d0 (E_n)
            p = np.concatenate([E[fwd, 1], E[bwd, 0]])
            q = np.concatenate([E[fwd, 0], E[bwd, 1]])
            sign = np.concatenate([-np.ones(fwd.sum()), np.ones(bwd.sum())])[:, None]  # x = uv_i - uv_j
            ed = np.concatenate([np.flatnonzero(fwd), np.flatnonzero(bwd)])
            t = sign * (self.dhat[ed] * length[ed, None])
            t0 = sign * self.d0[ed]
            Hs = self.H[ed]
            rhs = np.einsum("eij,ej->ei", Hs, uv[q] + t) + W_NEIGHBOUR * (t0 - t)
            Asum = np.zeros((k, 2, 2))
            bsum = np.zeros((k, 2))
            np.add.at(Asum, p, Hs)
            np.add.at(bsum, p, rhs)
            new = np.unique(p)
            uv[new] = np.linalg.solve(Asum[new], bsum[new][..., None])[..., 0]
            placed[new] = True
        # place every chart on its anchor line (a translation per chart)
        tgt = self.anchor_targets(dims)
        for c in range(len(self.anchors)):
            mine = self.chart == c
            for a, w in ((0, self.wu), (1, self.wv)):
                sel = mine & (w > 0)
                uv[mine, a] += (tgt[sel, a] - uv[sel, a]).mean()
        return uv[self.Fs]


def template_features(template: dict):
    """The template's hem vertices and its ohashori fold pairs.

    Parameters
    ----------
    template : dict
        The template's arrays (:func:`kimono_pipeline.io.load_template`): ``V``
        (n, 3) float cm, ``F`` (m, 3) int, ``face_part`` (m,) int, ``part_names``.

    Returns
    -------
    hem : (h,) int
        Template vertices on the hem.
    pairs : (p, 2) int
        Each vertex of the upper body's fold edge with the nearest skirt vertex.

    Raises
    ------
    CorrespondError
        When the template's openings cannot be named (no neckline, or not three
        body loops).
    """

    ops = template_openings(template["V"], template["F"], template["face_part"], template["part_names"])
    hem = np.unique(np.asarray(ops["hem"]))
    fold = np.unique(np.asarray(ops["fold"]))
    skirt = np.unique(template["F"][face_layers(template["V"], template["F"])])
    _, j = cKDTree(template["V"][skirt]).query(template["V"][fold])
    return hem, np.column_stack([fold, skirt[j]])


def corrector_for(library: dict, template: dict) -> UVCorrector:
    """The :class:`UVCorrector` of a library (its base UV) and the template it was built on.

    Parameters
    ----------
    library : dict
        The arrays of library.npz (:func:`kimono_pipeline.io.load_library`):
        ``F``, ``uv_corners``, ``piece`` and ``piece_names`` are read.
    template : dict
        The template (:func:`kimono_pipeline.io.load_template`): its hem, fold
        pairs, ``dims`` and vertices.

    Returns
    -------
    UVCorrector

    Raises
    ------
    CorrespondError
        When the template's openings cannot be named.
    LayoutError
        When the template's dimensions do not fit on the bolt.
    """
    hem, pairs = template_features(template)
    return UVCorrector(
        library["F"],
        library["uv_corners"],
        library["piece"],
        library["piece_names"],
        template["dims"],
        hem,
        fold_pairs=pairs,
        V_template=template["V"],
    )


def correct(corrector: UVCorrector, method: str, V, dims: dict, library: dict) -> np.ndarray:
    """Corrected bolt UV of one method for fitted vertices of a library.

    Parameters
    ----------
    corrector : UVCorrector
        The library's (:func:`corrector_for`).
    method : str
        ``"global"`` (:meth:`UVCorrector.correct_global`); anything else runs
        the local propagation (:meth:`UVCorrector.correct_local`). Callers check
        it against :data:`METHODS`.
    V : (n, 3) float
        Fitted vertices, cm.
    dims : dict
        The body's tailoring dimensions (cm).
    library : dict
        The arrays of library.npz; the local method reads ``dimension_names``,
        every ``edges__<dimension>`` and ``base_V``.

    Returns
    -------
    (m, 3, 2) float
        Corrected bolt UV per face corner, cm.

    Raises
    ------
    LayoutError
        When ``dims`` do not fit on the bolt.
    """
    if method == "global":
        return corrector.correct_global(V, dims)
    edge_sets = {str(d): library[f"edges__{d}"] for d in library["dimension_names"]}
    return corrector.correct_local(V, dims, edge_sets, library["base_V"])


def ohashori_jump(uv_corners, F, piece, probes: dict) -> float:
    """The warp's jump across the ohashori edge, on the centre back of the left back panel.

    Parameters
    ----------
    uv_corners : (m, 3, 2) float
        Bolt UV per face corner, cm.
    F : (m, 3) int
    piece : (m,) int
        Bolt piece per face (index into
        :data:`kimono_pipeline.tailoring.bolt.PART_NAMES`).
    probes : dict
        The template's ``info["uv_probes"]``: vertex ids at the collar band's
        bottom, on both sides of the fold edge and at the hem.

    Returns
    -------
    float
        The jump, cm (the body's target is mitake - kitake).

    Raises
    ------
    ValueError
        When a probe vertex is on no face of the left back panel.
    """

    return uv_dimensions(uv_corners, F, piece, probes, PART_ID["migoro_L"], 0.0)["ohashori"]
