"""Bolt textures at physical scale: colour as a function of bolt UV (cm).

The scanner samples :func:`bolt_color` to colour scan vertices; the images for
the texture-correction stage render the same patterns to PNG.
"""

from __future__ import annotations

import numpy as np

#: Repeat of the check used for measuring, cm.
CHECK_CM = 4.0
#: Radius of one seigaiha (青海波) wave, cm.
SEIGAIHA_CM = 3.0
#: Side of the triangles of the asanoha (麻の葉) lattice, cm.
ASANOHA_CM = 3.0
#: Half-width of the asanoha lines, cm.
ASANOHA_LINE_CM = 0.1

PATTERNS = ("check", "yagasuri", "asanoha", "seigaiha")

#: One exact repeat of each pattern, (weft, warp) cm: an image of it, tiled,
#: is the whole bolt (asanoha's lattice repeats over a side x twice its height).
TILE_CM = {
    "check": (2 * CHECK_CM, 2 * CHECK_CM),
    "yagasuri": (12.0, 8.0),
    "asanoha": (ASANOHA_CM, ASANOHA_CM * np.sqrt(3)),
    "seigaiha": (2 * SEIGAIHA_CM, SEIGAIHA_CM),
}


def bolt_color(uv: np.ndarray, pattern: str = "yagasuri") -> np.ndarray:
    """RGB in [0, 1] ((n, 3) float) of the bolt at ``uv`` ((n, 2) float, cm).

    ``"check"``: a two-colour check of :data:`CHECK_CM` cm squares.
    ``"yagasuri"``: arrow-feather stripes, 6 cm wide columns, 8 cm repeat,
    alternating direction, on a cream ground (a traditional repeat).
    ``"asanoha"``: hemp-leaf stars on a :data:`ASANOHA_CM` triangle lattice.
    ``"seigaiha"``: waves of :data:`SEIGAIHA_CM` cm radius.
    """
    uv = np.asarray(uv, dtype=float)
    u, v = uv[:, 0], uv[:, 1]
    if pattern == "check":
        odd = (np.floor(u / CHECK_CM) + np.floor(v / CHECK_CM)) % 2
        return np.where(odd[:, None] > 0, [0.15, 0.2, 0.45], [0.92, 0.9, 0.82])
    if pattern == "yagasuri":
        col = np.floor(u / 6.0)
        x = (u / 6.0) - col  # 0..1 across the column
        sign = np.where(col % 2 == 0, 1.0, -1.0)
        phase = (v / 8.0 + sign * 0.5 * np.abs(x - 0.5)) % 1.0
        feather = phase < 0.5
        base = np.array([0.93, 0.89, 0.80])
        ink = np.array([0.45, 0.12, 0.25])
        out = np.where(feather[:, None], ink, base)
        edge = np.abs(x - 0.5) > 0.46  # thin column lines
        return np.where(edge[:, None], [0.2, 0.1, 0.15], out)
    if pattern == "asanoha":
        return _asanoha(u, v)
    if pattern == "seigaiha":
        return _seigaiha(u, v)
    raise ValueError(f"pattern must be one of {list(PATTERNS)}, got {pattern!r}")


def _asanoha(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Hemp-leaf stars: a triangle lattice plus, in every triangle, the three
    segments from its corners to its centre (white lines on indigo)."""
    a = ASANOHA_CM
    h = a * np.sqrt(3) / 2
    # lattice coordinates in the basis (a, 0), (a / 2, h): every rhombus holds two triangles
    t = v / h
    t -= np.floor(t)
    f = u / a - 0.5 * (v / h)
    f -= np.floor(f)
    upper = f + t > 1  # the second triangle of the rhombus
    # corners of the containing triangle in (f, t) rhombus coordinates
    c0 = np.where(upper[:, None], [[1.0, 1.0]], [[0.0, 0.0]])
    c1 = np.array([[1.0, 0.0]]).repeat(len(u), 0)
    c2 = np.array([[0.0, 1.0]]).repeat(len(u), 0)

    def to_cm(p):  # rhombus (f, t) -> cm offsets from the rhombus origin
        return np.stack([a * (p[:, 0] + 0.5 * p[:, 1]), h * p[:, 1]], axis=1)

    P = to_cm(np.stack([f, t], axis=1))
    C = [to_cm(c) for c in (c0, c1, c2)]
    centre = (C[0] + C[1] + C[2]) / 3

    def seg_dist(P, A, B):
        d = B - A
        s = np.clip(np.einsum("ij,ij->i", P - A, d) / np.einsum("ij,ij->i", d, d), 0.0, 1.0)
        return np.linalg.norm(P - (A + s[:, None] * d), axis=1)

    dist = np.min(
        np.stack(
            [seg_dist(P, C[0], C[1]), seg_dist(P, C[1], C[2]), seg_dist(P, C[2], C[0])]
            + [seg_dist(P, c, centre) for c in C],
            axis=1,
        ),
        axis=1,
    )
    ground = np.array([0.12, 0.2, 0.42])
    line = np.array([0.93, 0.91, 0.86])
    return np.where((dist < ASANOHA_LINE_CM)[:, None], line, ground)


def _seigaiha(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Blue-ocean waves: rows of circles with concentric rings, each row half a
    radius above the last and offset by a radius; a lower row is drawn over the
    rows above it, so every circle shows as a fan above its neighbours."""
    r = SEIGAIHA_CM
    ring = np.zeros(len(u))
    found = np.zeros(len(u), dtype=bool)
    lowest = np.floor((v - r) / (r / 2))
    for k in range(6):  # rows whose circles can reach the point, lowest first
        row = lowest + k
        cv = row * (r / 2)
        shift = (row % 2) * r
        cu = np.round((u - shift) / (2 * r)) * 2 * r + shift
        d = np.hypot(u - cu, v - cv)
        take = ~found & (d < r)
        ring[take] = np.floor(d[take] / (r / 5))
        found |= take
    ink = np.array([0.1, 0.25, 0.45])
    ground = np.array([0.9, 0.93, 0.95])
    return np.where((ring % 2 == 1)[:, None], ink, ground)


def bolt_image(pattern: str, *, width_cm: float, length_cm: float, px_per_cm: float) -> np.ndarray:
    """(h, w, 3) uint8 image of ``width_cm`` x ``length_cm`` of the bolt, u across, v up.

    Row 0 is the top of the image, at ``v = length_cm`` (images run top-down,
    the bolt's v runs up), so UV in bolt cm / (width, length) maps onto it as
    glTF and OBJ texture coordinates expect (v = 0 at the bottom).
    """
    w, h = int(round(width_cm * px_per_cm)), int(round(length_cm * px_per_cm))
    u = (np.arange(w) + 0.5) / px_per_cm
    v = length_cm - (np.arange(h) + 0.5) / px_per_cm
    U, Vv = np.meshgrid(u, v)
    rgb = bolt_color(np.column_stack([U.ravel(), Vv.ravel()]), pattern)
    return np.round(255 * rgb).astype(np.uint8).reshape(h, w, 3)


def png_bytes(image: np.ndarray, *, px_per_cm: float | None = None) -> bytes:
    """A PNG of an (h, w, 3) uint8 image; ``px_per_cm`` goes into its pHYs chunk
    (pixels per metre), so viewers know the physical scale."""
    import struct  # noqa: PLC0415
    import zlib  # noqa: PLC0415

    img = np.ascontiguousarray(image, dtype=np.uint8)
    h, w, _ = img.shape

    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)

    raw = b"".join(b"\0" + img[y].tobytes() for y in range(h))
    out = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
    if px_per_cm:
        ppm = int(round(px_per_cm * 100))
        out += chunk(b"pHYs", struct.pack(">IIB", ppm, ppm, 1))
    return out + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")


# --------------------------------------------------------------------------- UV correction
#: Weights of the published energies: 3D distance (E_d), rotation in UV (E_r),
#: movement with the neighbours (E_n) (method.md, step 3).
W_DISTANCE, W_ROTATION, W_NEIGHBOUR = 2.8, 1.0, 0.5
#: Weight of the anchor lines that put each chart where the body's cutting layout cuts it.
W_ANCHOR = 1e3
#: Weight of the ohashori link: across the fold edge the bolt jumps by mitake - kitake.
W_FOLD = 10.0
#: A chart the correction moves by more than this (mean, cm) on the template itself is pinned.
PIN_CM = 0.5
#: A chart's vertices this close to its smallest weft (cm) lie on its seam along the selvedge.
SELVEDGE_TOL_CM = 1e-3
METHODS = ("global", "local")


class TextureError(ValueError):
    """A texture correction that cannot be done (names what is missing)."""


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
    uv_corners : (m, 3, 2) float
        Base bolt UV, cm.
    piece : (m,) int
        Bolt piece per face (index into ``piece_names``).
    piece_names : sequence of str
    base_dims : dict
        Tailoring dimensions the base UV was laid out for (the template's).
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
        from .bolt import cutting_layout  # noqa: PLC0415
        from .gltf import split_by_uv  # noqa: PLC0415
        from .measure import vertex_components  # noqa: PLC0415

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
        # the same weft in every size and holds the chart's weft. Holding one
        # vertex of the anchor line instead left the upper bodice 0.6 cm off
        # across the bolt on tall bodies: that line starts at the neck slit,
        # which moves with 衿肩あき.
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
        import scipy.sparse as sp  # noqa: PLC0415
        import scipy.sparse.linalg as spla  # noqa: PLC0415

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
        """(k, 2) bolt UV of every split vertex, each chart moved as the body's
        cutting layout moves its anchor line (cm)."""
        from .bolt import cutting_layout  # noqa: PLC0415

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
        """(m, 3, 2) corrected bolt UV (cm) for the fitted vertices ``V`` ((n, 3) cm): one sparse solve."""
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
        """(m, 3, 2) UV by the published local propagation.

        1. The vertices of every dimension's edge set move away from (or toward)
           the set's centre in proportion to their 3D distance change from it.
        2. Outward, layer by layer, every vertex next to placed ones takes the UV
           that minimises ``w_d E_d + w_r E_r + w_n E_n`` over its edges to them.
        Each chart is then translated onto its anchor line of the body's layout.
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
                # a chart that no edge set reaches: seed it at its anchor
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
    """Hem vertices and (upper fold edge, skirt vertex under it) pairs of the template."""
    from scipy.spatial import cKDTree  # noqa: PLC0415

    from .correspond import template_openings  # noqa: PLC0415
    from .parts import face_layers  # noqa: PLC0415

    ops = template_openings(template["V"], template["F"], template["face_part"], template["part_names"])
    hem = np.unique(np.asarray(ops["hem"]))
    fold = np.unique(np.asarray(ops["fold"]))
    skirt = np.unique(template["F"][face_layers(template["V"], template["F"])])
    _, j = cKDTree(template["V"][skirt]).query(template["V"][fold])
    return hem, np.column_stack([fold, skirt[j]])


def corrector_for(library: dict, template: dict) -> UVCorrector:
    """The :class:`UVCorrector` of a library (its base UV) and the template it was built on."""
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
    """(m, 3, 2) UV of ``method`` (one of :data:`METHODS`) for fitted vertices ``V`` of a library."""
    if method == "global":
        return corrector.correct_global(V, dims)
    edge_sets = {str(d): library[f"edges__{d}"] for d in library["dimension_names"]}
    return corrector.correct_local(V, dims, edge_sets, library["base_V"])


def ohashori_jump(uv_corners, F, piece, probes: dict) -> float:
    """The UV jump (cm) at the ohashori edge on the centre back of the left back panel."""
    from .bolt import PART_ID  # noqa: PLC0415
    from .measure import uv_dimensions  # noqa: PLC0415

    return uv_dimensions(uv_corners, F, piece, probes, PART_ID["migoro_L"], 0.0)["ohashori"]


def run(
    fitted_ply,
    library_npz,
    template_dir,
    body: dict,
    out_dir,
    *,
    texture: dict,
    sizing: dict | None = None,
    parts: dict | None = None,
    fit: dict | None = None,
):
    """Stage ``correct_texture``: a fitted kimono -> corrected bolt UV, textured OBJ+MTL+PNG and glb.

    Writes ``kimono.obj``, ``kimono.mtl``, ``bolt.png`` (the bolt at
    ``texture.px_per_cm``), ``kimono.glb``, ``kimono.ply`` (the vertices written,
    cm), ``uv_corners.npy`` ((m, 3, 2) float, bolt cm, the template's face order)
    and ``metrics.json`` (both methods' figures; ``texture.method`` picks the
    one written). With ``texture.cloth.enabled`` the fitted mesh and that UV are
    then relaxed toward cloth (:mod:`kimono_pipeline.cloth`), every tailoring
    dimension held by the fit's correction (config ``parts`` and ``fit``
    build it), and the relaxed mesh and UV are written (``metrics.json``
    ``cloth``).
    """
    import time  # noqa: PLC0415
    from pathlib import Path  # noqa: PLC0415

    from .fit import load_library  # noqa: PLC0415
    from .gltf import glb_bytes  # noqa: PLC0415
    from .io import (  # noqa: PLC0415
        load_template,
        round_floats,
        write_bytes,
        write_json,
        write_npy,
        write_obj,
        write_ply,
        write_text,
    )
    from .manifest import load_ply  # noqa: PLC0415
    from .measure import grain_report  # noqa: PLC0415
    from .sizing import tailoring_dimensions  # noqa: PLC0415

    method, pattern = texture["method"], texture["pattern"]
    if method not in METHODS:
        raise TextureError(f"texture.method: expected one of {list(METHODS)}, got {method!r}")
    if pattern not in PATTERNS:
        raise TextureError(f"texture.pattern: expected one of {list(PATTERNS)}, got {pattern!r}")
    cloth = dict(texture.get("cloth") or {})
    if cloth.get("enabled") and (parts is None or fit is None):
        raise TextureError(
            "texture.cloth.enabled: the relaxation holds the dimensions with the fit's correction;"
            " pass the config's parts and fit"
        )
    lib = load_library(library_npz)
    t = load_template(template_dir)
    _, V, F = load_ply(fitted_ply, TextureError)
    if not np.array_equal(F, lib["F"]):
        raise TextureError(f"{fitted_ply}: not the library's faces ({len(lib['F'])} in its order)")
    sizing = {k: v for k, v in dict(sizing or {}).items() if k in ("bolt_width", "formulas")}
    keys = ("height", "bust", "waist", "hip", "yuki", "neck")
    dims = tailoring_dimensions(**{k: body[k] for k in keys if body.get(k) is not None}, **sizing)
    corrector = corrector_for(lib, t)
    results = {}
    for name in METHODS:
        t0 = time.perf_counter()
        uv = correct(corrector, name, V, dims, lib)
        results[name] = (uv, 1000 * (time.perf_counter() - t0))
    probes = t["info"]["uv_probes"]
    before = grain_report(V, F, lib["uv_corners"])
    before["ohashori_jump_cm"] = ohashori_jump(lib["uv_corners"], F, lib["piece"], probes)
    fig = {
        "unit": "cm",
        "method": method,
        "pattern": pattern,
        "ohashori_target_cm": float(dims["mitake"] - dims["kitake"]),
        "before": before,
    }
    timing = {}
    for name, (uv, ms) in results.items():
        rep = grain_report(V, F, uv)
        rep["ohashori_jump_cm"] = ohashori_jump(uv, F, lib["piece"], probes)
        fig[name] = rep
        timing[name] = ms
    uv = results[method][0]
    fig["written"] = method
    if cloth.get("enabled"):
        from .cloth import SETTINGS as CLOTH_SETTINGS  # noqa: PLC0415
        from .cloth import ClothRelaxer  # noqa: PLC0415
        from .fit import Fitter, settings_from_config  # noqa: PLC0415
        from .measure import dimensions  # noqa: PLC0415

        fitter = Fitter(
            lib, {p: parts[p]["measurements"] for p in parts}, settings_from_config(fit), sizing=sizing
        )
        target = np.array([dims[d] for d in fitter.dim_names])
        relaxer = ClothRelaxer(
            corrector,
            lib["base_V"],
            **{k: cloth[k] for k in CLOTH_SETTINGS},
        )
        t0 = time.perf_counter()
        X, uv = relaxer.relax(V, uv, dims, hold=lambda Y: fitter.correct(Y, target))
        timing["cloth"] = 1000 * (time.perf_counter() - t0)
        # the mesh as written (float32 PLY, rounded), as the fit writes its own
        X = np.round(X, 5).astype(np.float32).astype(np.float64)
        rep = grain_report(X, F, uv)
        rep["ohashori_jump_cm"] = ohashori_jump(uv, F, lib["piece"], probes)
        moved = np.linalg.norm(X - V, axis=1)
        rep["moved_mean_cm"], rep["moved_max_cm"] = float(moved.mean()), float(moved.max())
        got = dimensions(X, {d: lib[f"edges__{d}"] for d in fitter.dim_names})
        rep["dimension_rel_error_max"] = float(max(abs(got[d] / dims[d] - 1) for d in fitter.dim_names))
        rep["from"] = method
        fig["cloth"] = rep
        fig["written"] = "cloth"
        V = X
    # one repeat of the bolt's print at physical scale; tiled, it is the whole bolt
    width, length = TILE_CM[pattern]
    px = float(texture["px_per_cm"])
    png = png_bytes(bolt_image(pattern, width_cm=width, length_cm=length, px_per_cm=px), px_per_cm=px)
    fig["texture_tile_cm"] = [float(width), float(length)]
    out = Path(out_dir)
    tex = np.stack([uv[..., 0] / width, uv[..., 1] / length], axis=-1)
    write_bytes(out / "bolt.png", png)
    write_text(
        out / "kimono.mtl",
        f"# one repeat of the {pattern} bolt, {width:g} x {length:g} cm at {px:g} px/cm; tile it\n"
        "newmtl cloth\nKd 1 1 1\nmap_Kd bolt.png\n",
    )
    write_obj(
        out / "kimono.obj",
        V,
        F,
        tex,
        np.asarray(lib["face_part"]),
        [str(p) for p in lib["part_names"]],
        comment=f"kimono ({fig['written']}), corrected bolt UV (vt = bolt cm / texture size); units: cm",
        material=("kimono.mtl", "cloth"),
    )
    glb = glb_bytes(
        V,
        F,
        uv,
        name="kimono",
        texture_png=png,
        texture_cm=(width, length),
        extras={"unit": "m", "texture_tile_cm": [float(width), float(length)], "pattern": pattern},
    )
    write_bytes(out / "kimono.glb", glb)
    write_ply(
        out / "kimono.ply",
        V,
        F,
        comment=f"kimono as written ({fig['written']}): template vertex order; units: cm",
    )
    write_npy(out / "uv_corners.npy", np.round(uv, 6))
    write_json(out / "metrics.json", round_floats(fig, 6))
    fig["ms"] = timing
    return fig
