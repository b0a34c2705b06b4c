"""The virtual tailor's mesh: the structured grid welded into one surface, the
shoulder flaps relaxed toward their bolt UV, and each face corner's bolt UV."""

from __future__ import annotations

import numpy as np

from ..errors import GarmentError
from ..mesh.arap import arap
from ..tailoring.bolt import PART_ID, Layout
from ..tailoring.constants import SA_HALF_STRIP, SA_HEM, SA_SENUI, SA_SLEEVE_BOTTOM, SA_SODETSUKE
from ._shape import HOLE, _Geometry, _slope


def _welded(idx, weld):
    return weld[idx]


#: Local-global iterations that relax the shoulder flaps toward their cloth layout.
ROOF_ARAP_ITERS = 80
#: The back neckline is pulled down until the centre back reaches the torso
#: within this fraction of the flap's length.
CHORD_LIMIT = 0.993
#: Columns kept at each side of the flaps beside the 身八つ口 during relaxation.
ROOF_SLIT_KEEP = 1


def _relax_roof(V, F, uv, mb, weld, spec, row_of):
    """Relax the shoulder flaps (above the 身八つ口 bottom) toward isometry with the
    cloth (ARAP against the faces' bolt UV). Kept: the fold, the torso row, the
    armhole and 身八つ口 edges and the centre back (着丈 stays exact)."""

    free = np.zeros(len(V), bool)
    for name in ("upper_back", "upper_front"):
        ids = mb.grids[name]["ids"]
        # the row under the fold keeps the flaps apart where they meet
        inner = ids[row_of["sb"] + 1 : row_of["fold"] - 1, 1:-1]
        w = weld[inner.ravel()]
        free[w[w >= 0]] = True
        # beside the 身八つ口 the front and back flaps are close: keep their edges
        slit = ids[row_of["sb"] : row_of["ab"] + 1]
        w = weld[np.concatenate([slit[:, :ROOF_SLIT_KEEP], slit[:, -ROOF_SLIT_KEEP:]], 1).ravel()]
        free[w[w >= 0]] = False
        if name == "upper_back":
            # kept: the centre back up to the collar seam (着丈) and the collar seam
            # from the centre to the neck point (the start of 肩幅 and 裄)
            cb = spec["upper_back_cols"]
            j_c = cb[0] + cb[1] + cb[2]
            j_e = j_c + cb[3]
            keep = [ids[row_of["sb"] : row_of["nk"] + 1, j_c], ids[row_of["nk"], j_c - cb[2] : j_e + 1]]
            w = weld[np.concatenate(keep)]
            free[w[w >= 0]] = False
    use = free[F].any(axis=1)
    touched = np.unique(F[use])
    sub = np.full(len(V), -1)
    sub[touched] = np.arange(len(touched))
    X = arap(V[touched], sub[F[use]], uv[use], ~free[touched], iters=ROOF_ARAP_ITERS)
    V = V.copy()
    V[touched] = X
    return V


def _line_edges(lines, weld, keep):
    edges = []
    for grid, kind, fixed, a, b in lines:
        ids = grid["ids"]
        seq = ids[fixed, a : b + 1] if kind == "row" else ids[a : b + 1, fixed]
        w = weld[seq]
        e = np.stack([w[:-1], w[1:]], 1)
        edges.append(e[e[:, 0] != e[:, 1]])
    return np.concatenate(edges).astype(np.int64)


# ------------------------------------------------------------------ mesh builder
class _MeshBuilder:
    """Structured grids -> one welded triangle mesh with per-corner grid coordinates."""

    def __init__(self):
        self.V, self.F, self.corner, self.fpart, self.vparam = [], [], [], [], []
        self.grids = {}
        self.n = 0

    def _new(self, name, shape):
        gid = len(self.grids)
        ids = self.n + np.arange(shape[0] * shape[1]).reshape(shape)
        self.grids[name] = {"gid": gid, "ids": ids, "name": name}
        self.n += shape[0] * shape[1]
        nr, nc = shape
        self.vparam.append(
            np.stack(
                [
                    np.full(nr * nc, float(gid)),
                    np.repeat(np.linspace(0, 1, nr), nc),
                    np.tile(np.linspace(0, 1, nc), nr),
                ],
                1,
            )
        )
        return gid, ids

    def _faces(self, gid, ids, cell_part, flip, c1, c2, seg):
        nr, nc = ids.shape
        ii, jj = np.meshgrid(np.arange(nr - 1), np.arange(nc - 1), indexing="ij")

        def corners(a):
            return np.stack([a[ii, jj], a[ii, jj + 1], a[ii + 1, jj + 1], a[ii + 1, jj]], -1)

        quads, qc1, qc2 = corners(ids), corners(c1), corners(c2)
        keep = cell_part != HOLE
        order = np.array([[0, 1, 2], [0, 2, 3]])
        if flip:
            order = order[:, ::-1]
        for o in order:
            tri = quads[..., o][keep]
            self.F.append(tri)
            self.corner.append(
                np.stack(
                    [
                        np.full(tri.shape, float(gid)),
                        qc1[..., o][keep],
                        qc2[..., o][keep],
                        np.repeat(seg[keep][:, None], 3, 1).astype(float),
                    ],
                    -1,
                )
            )
            self.fpart.append(cell_part[keep])

    def add_grid(self, name, pos, t, cols, ncols, labels, outward):
        parts, segs = [], []
        for s, k in enumerate(ncols):
            f = np.linspace(0.0, 1.0, k + 1)[(1 if s else 0) :]
            parts.append(cols[s][:, None] + (cols[s + 1] - cols[s])[:, None] * f[None, :])
            segs.append(np.full(len(f), s))
        sig = np.concatenate(parts, axis=1)
        seg_of_col = np.concatenate(segs)
        P = pos(sig, t)
        gid, ids = self._new(name, sig.shape)
        self.V.append(P.reshape(-1, 3))
        T = np.broadcast_to(t[:, None], sig.shape).copy()
        cell_seg = np.broadcast_to(seg_of_col[1:][None, :], (sig.shape[0] - 1, sig.shape[1] - 1))
        cell_part = np.take_along_axis(labels, cell_seg, axis=1)
        self._faces(gid, ids, cell_part, outward < 0, sig, T, cell_seg)
        self.grids[name].update(sig=sig, t=T)

    def add_sleeve(self, name, P, A, B, sx):
        gid, ids = self._new(name, A.shape)
        self.V.append(P.reshape(-1, 3))
        cell = np.full((A.shape[0] - 1, A.shape[1] - 1), PART_ID[name])
        self._faces(gid, ids, cell, sx > 0, A, np.asarray(B, float), np.zeros(cell.shape, int))
        self.grids[name].update(A=A, B=B)

    def finish(self, weld=None):
        V = np.concatenate(self.V)
        vparam = np.concatenate(self.vparam)
        F = np.concatenate(self.F)
        corner = np.concatenate(self.corner)
        fpart = np.concatenate(self.fpart)
        if weld is None:
            _, first, inv = np.unique(np.round(V, 6), axis=0, return_index=True, return_inverse=True)
            rep = first[inv.ravel()]
            Fw = rep[F]
            ok = (Fw[:, 0] != Fw[:, 1]) & (Fw[:, 1] != Fw[:, 2]) & (Fw[:, 0] != Fw[:, 2])
            used = np.unique(Fw[ok])
            new = np.full(len(V), -1)
            new[used] = np.arange(len(used))
            weld = new[rep]
        weld = np.asarray(weld, dtype=np.int64)
        keep = np.full(weld.max() + 1, -1)
        valid = weld >= 0
        keep[weld[valid][::-1]] = np.nonzero(valid)[0][::-1]
        spread = np.linalg.norm(V[valid] - V[keep[weld[valid]]], axis=1).max()
        if spread > 1e-4:
            raise GarmentError(f"the template's weld does not hold on this body ({spread:.2e} cm)")
        Fw = weld[F]
        ok = (Fw[:, 0] != Fw[:, 1]) & (Fw[:, 1] != Fw[:, 2]) & (Fw[:, 0] != Fw[:, 2])
        ok &= (Fw >= 0).all(1)
        return V[keep], Fw[ok], corner[ok], fpart[ok], vparam[keep], weld, keep


# ---------------------------------------------------------------------------- UV
def _face_uv(G: _Geometry, mb: _MeshBuilder, corner, face_part, layout: Layout):
    """Bolt UV (cm) of every face corner, from its grid coordinates and its part."""
    g = G.d
    gid = corner[..., 0].astype(int)
    c1, c2, seg = corner[..., 1], corner[..., 2], corner[..., 3]
    names = {v["gid"]: k for k, v in mb.grids.items()}
    part = np.broadcast_to(face_part[:, None], gid.shape)
    u = np.zeros(gid.shape)
    v = np.zeros(gid.shape)
    half = G.W / 2.0
    mk = G.mk
    for k, name in names.items():
        m = gid[:, 0] == k  # whole faces: every corner of a face is in one grid
        if not m.any():
            continue
        if name.startswith("sode"):
            a, b = c1[m], c2[m]
            u[m] = SA_SODETSUKE + a
            v[m] = SA_SLEEVE_BOTTOM + g["sodetake"] + (-b if name == "sode_L" else b)
            continue
        sig, t, p, sg = c1[m], c2[m], part[m], seg[m]
        uu = np.zeros(sig.shape)
        vv = np.zeros(sig.shape)
        if name == "skirt_back":
            sc = 0.5 * G.L_b(t)
            L = p == PART_ID["migoro_L"]
            uu = np.where(L, SA_SENUI + sig - sc, SA_SENUI + sc - sig)
            vv = np.where(L, SA_HEM + 2 * mk - t, SA_HEM + t)
        elif name == "skirt_front":
            sos = G.w_ok(t)
            ok = p == PART_ID["okumi_L"]
            uu = np.where(ok, half - SA_HALF_STRIP + sig - sos, SA_SENUI + G.drop + sig - sos)
            vv = SA_HEM + t
        elif name == "upper_back":
            sc = 0.5 * G.L_b(t)
            L = p == PART_ID["migoro_L"]
            Rr = p == PART_ID["migoro_R"]
            uu = np.where(L, SA_SENUI + sig - sc, SA_SENUI + sc - sig)
            vv = np.where(L, SA_HEM + mk + (G.t_fold - t), SA_HEM + mk - (G.t_fold - t))
            col = ~(L | Rr)
            ds = sig - sc
            # a face beside the neck slit is in the collar's vertical part as a whole
            horiz = np.broadcast_to(t.mean(axis=-1, keepdims=True) <= G.t_nk + 1e-9, t.shape)
            along = np.where(horiz, ds, np.sign(ds) * (G.e + (t - G.t_nk)))
            across = np.where(horiz, G.t_nk - t, np.abs(ds) - G.e)
            uu = np.where(col, SA_HALF_STRIP + G.c - across, uu)
            vv = np.where(col, along, vv)
        elif name == "upper_front":
            Lf = G.L_f(t)
            sc = 0.5 * Lf
            D = G.D(t)
            L = p == PART_ID["migoro_L"]
            Rr = p == PART_ID["migoro_R"]
            uu = np.where(L, SA_SENUI + sig - sc + D, SA_SENUI + sc - sig + D)
            vv = np.where(L, SA_HEM + mk - (G.t_fold - t), SA_HEM + mk + (G.t_fold - t))
            col = ~(L | Rr)
            mirror = sg == 1  # the 下前's collar band
            s2 = np.where(mirror, Lf - sig, sig)
            E = G.E(t)
            sl = _slope(G, t)
            nrm = np.sqrt(1.0 + sl * sl)
            along = G.collar_along_front(t) - (s2 - E) * sl / nrm
            across = (s2 - E) / nrm
            along = np.where(mirror, -along, along)
            uu = np.where(col, SA_HALF_STRIP + G.c - across, uu)
            vv = np.where(col, along, vv)
        u[m], v[m] = uu, vv
    # collar pieces: v measured from the back centre -> the piece's own centre
    for name in ("eri", "tomoeri"):
        m = part == PART_ID[name]
        v[m] = v[m] + layout.rects[name].length / 2.0
    out = np.stack([u, v], -1)
    for name, r in layout.rects.items():
        m = part == PART_ID[name]
        out[m] += np.array([r.u0, r.v0])
    return out
