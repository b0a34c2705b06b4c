"""The virtual tailor: the visible outer surface of a women's kimono as worn.

Frame (docs/design.md): +Y up, origin on the floor below the mannequin's axis, +Z
toward the wearer's front, +X the wearer's left; centimetres. Worn left over
right: the wearer's left front (上前 uwamae) covers the right (下前 shitamae).

How the surface is built
------------------------
Every piece of cloth is laid out in a flat *worn* coordinate pair
``(sigma, t)``: ``t`` is the worn arc length up the centre-back line from the
hem (so 着丈 is exact), ``sigma`` the arc length along a horizontal row of the
garment. Each row is a 3D curve parametrised by arc length whose length is the
sum of the visible cloth widths on that row, so widths measured on the mesh are
the tailoring widths. The bolt UV of a face corner is a rigid motion of
``(sigma, t)`` per part (plus a gentle shear of the fronts: the wrap), so the
surface is close to isometric to the cloth.

Sheets: the skirt below the おはしょり edge (hem to the fold edge, continuing a
little under it), the upper body (fold edge to the shoulder fold 肩山, open
at the sides above the 身八つ口 and cut by the neck), and two sleeves hung from
slightly lowered arms. The UV of the upper body's lowest row and the skirt at
the same height differ by the length the fold takes up (身丈 - 着丈).

The shoulder flaps (between the 身八つ口 bottom and the fold) cannot be exactly
isometric to straight bolt rows: they are first interpolated between the fold,
the torso and the armhole edges, then relaxed by ARAP toward the faces' bolt
UV (:mod:`kimono_pipeline.mesh.arap`) with the fold, the torso row, the armhole and
身八つ口 edges, the centre back and the collar seam kept. Where the centre back
cannot reach the torso within the flap's length, the back neckline is pulled
down at the nape (衣紋), as a kimono is worn.

Every vertex comes from one structured grid and a fixed grid *spec*
(counts per row interval and per column segment), so a kimono of any body built
with the template's spec has the template's topology: vertex ``i`` of any body
is the ground-truth correspondence of template vertex ``i``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import GarmentError
from ..mesh.arap import arap
from ..tailoring.bolt import PART_ID, Layout, cutting_layout
from ..tailoring.constants import SA_HALF_STRIP, SA_HEM, SA_SENUI, SA_SLEEVE_BOTTOM, SA_SODETSUKE

#: Target edge length of the template, cm.
DEFAULT_EDGE = 1.5
#: Height of the hem above the floor, cm (formal: hem just clears the floor).
HEM_HEIGHT = 1.5
#: Fine samples per row curve used for arc-length parametrisation.
_FINE = 1201

HOLE = -1


@dataclass(frozen=True)
class Pose:
    """Mannequin pose and cloth drape parameters (angles in degrees, lengths cm)."""

    arm_angle: float = 10.0  # arm below horizontal
    shoulder_slope: float = 10.0
    neck_plateau: float = 7.0  # half-width of the flat top of the fold at the neck
    arm_gap: float = 4.4  # half-thickness of the sleeve near the armhole
    cuff_gap: float = 3.2  # half-thickness of the sleeve at the cuff
    ohashori_step: float = 0.45  # how far the fold edge stands out, cm
    skirt_inset: float = 0.35  # how far the skirt tucks in under the fold
    max_shear: float = 9.0  # largest shear of the fronts (the wrap), degrees
    emon_dip: float = 0.0  # least pull-down of the back neckline (衣紋), cm


@dataclass
class Kimono:
    """A generated kimono surface.

    Attributes
    ----------
    V : (n, 3) float
        Vertices, cm, template frame.
    F : (m, 3) int
        Triangles, outward normals (counter-clockwise seen from outside).
    uv : (m, 3, 2) float
        Bolt UV of every face corner, cm.
    face_part : (m,) int
        Part label per face (index into :data:`kimono_pipeline.tailoring.bolt.PART_NAMES`).
    vertex_param : (n, 3) float
        (grid id, row fraction, column fraction): the normalised part coordinates.
    edge_sets : dict
        Dimension name -> (k, 2) int vertex-index edges whose lengths sum to it.
    info : dict
        Heights and points of the garment and mannequin (cm).
    """

    V: np.ndarray
    F: np.ndarray
    uv: np.ndarray
    face_part: np.ndarray
    vertex_param: np.ndarray
    edge_sets: dict
    info: dict
    layout: Layout
    dims: dict
    spec: dict = field(repr=False, default_factory=dict)


# --------------------------------------------------------------------------- rows
#: Depth / width of the cloth's horizontal section (a padded dress form is a
#: near-elliptic cylinder; AIST 97-98 hip depth / breadth of young women ~0.72).
SECTION_ASPECT = 0.72
#: Section exponent at the hem (ellipse) and at the 身八つ口 bottom (rounded box).
SECTION_P_HIP = 2.0
SECTION_P_CHEST = 3.0


class _Section:
    """Superellipse ``|x/a|^p + |z/(k a)|^p = 1`` (k = :data:`SECTION_ASPECT`) by arc length.

    ``p = 2`` is an ellipse (the hips); larger ``p`` is a rounded box, a flat
    back and front (a kimono hangs flat from the shoulders). Arc position ``q``
    runs from the back centre toward the wearer's left (+x), round the front and
    back along the right side; ``a`` is the half-width.
    """

    def __init__(self, exponents=None, n: int = 8001):
        exponents = np.linspace(2.0, 4.0, 21) if exponents is None else exponents
        th = np.linspace(-np.pi / 2, 1.5 * np.pi, n)
        c, s = np.cos(th), np.sin(th)
        self.p = np.asarray(exponents)
        self.xy, self.s = [], []
        for p in self.p:
            xy = np.stack(
                [np.sign(c) * np.abs(c) ** (2 / p), SECTION_ASPECT * np.sign(s) * np.abs(s) ** (2 / p)], 1
            )
            self.xy.append(xy)
            self.s.append(np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))]))
        self.perimeter = np.array([s_[-1] for s_ in self.s])

    def points(self, q, girth, p=2.0):
        """(..., 2) (x, z) at arc positions ``q`` on sections of the given girth."""
        q, girth, p = np.broadcast_arrays(
            np.asarray(q, float), np.asarray(girth, float), np.asarray(p, float)
        )
        out = np.empty(q.shape + (2,))
        idx = np.clip(np.rint((p - self.p[0]) / (self.p[1] - self.p[0])).astype(int), 0, len(self.p) - 1)
        for k in np.unique(idx):
            m = idx == k
            a = girth[m] / self.perimeter[k]
            qq = np.mod(q[m] / a, self.perimeter[k])
            out[m, 0] = np.interp(qq, self.s[k], self.xy[k][:, 0]) * a
            out[m, 1] = np.interp(qq, self.s[k], self.xy[k][:, 1]) * a
        return out


_SECTION = _Section()


def _hermite(P0, T0, P1, T1, m, tau):
    """Cubic Hermite points (cols, len(tau), 3) with tangent magnitude ``m`` (cols,)."""
    t = tau[None, :, None]
    h00 = 2 * t**3 - 3 * t**2 + 1
    h10 = t**3 - 2 * t**2 + t
    h01 = -2 * t**3 + 3 * t**2
    h11 = t**3 - t**2
    m = np.asarray(m, float)[:, None, None]
    return h00 * P0[:, None] + h10 * m * T0[:, None] + h01 * P1[:, None] + h11 * m * T1[:, None]


def _polyline_length(P):
    return np.linalg.norm(np.diff(P, axis=-2), axis=-1).sum(-1)


def _resample(P, s_new):
    """Points at arc lengths ``s_new`` (k,) along each polyline of P (n, m, 3) -> (n, k, 3)."""
    seg = np.linalg.norm(np.diff(P, axis=1), axis=-1)
    s = np.concatenate([np.zeros((len(P), 1)), np.cumsum(seg, 1)], 1)
    out = np.empty((len(P), len(s_new), 3))
    for i in range(len(P)):
        for k in range(3):
            out[i, :, k] = np.interp(s_new, s[i], P[i, :, k])
    return out, s[:, -1]


#: How much the flap leaves the fold horizontally (1) or straight toward the torso (0).
TOP_TANGENT_MIX = 0.6
#: Row fraction from each side over which the flap blends into the armhole edge.
SIDE_BLEND = 0.45
#: Row fractions from each side over which the shoulder-blade bulge fades in.
BULGE_SIDE = (0.04, 0.16)


class _RoofHalf:
    """Front or back flap between the 身八つ口 bottom and the shoulder fold.

    Every column hangs from the fold (leaving it horizontally, toward the back or
    the front) to the torso section below (arriving vertically) as a cubic whose
    length is the worn height of the flap, so the centre-back line stays
    arc-length exact; near the sides the columns are blended into the armhole
    and 身八つ口 edges. Rows are then re-spaced by arc length.
    """

    def __init__(self, top, bottom, side_L, side_R, length, sign, n_s=361):
        K = len(top)
        toward = bottom - top
        toward /= np.linalg.norm(toward, axis=1, keepdims=True)
        T0 = np.tile([0.0, 0.0, sign], (K, 1)) * TOP_TANGENT_MIX + toward * (1 - TOP_TANGENT_MIX)
        T0 /= np.linalg.norm(T0, axis=1, keepdims=True)
        T1 = np.tile([0.0, -1.0, 0.0], (K, 1))
        tau = np.linspace(0.0, 1.0, 301)
        # the cubic is linear in the tangent magnitude m: H = H_a + m H_b
        H_a = _hermite(top, 0 * T0, bottom, 0 * T1, np.zeros(K), tau)
        H_b = _hermite(0 * top, T0, 0 * bottom, T1, np.ones(K), tau)
        chord = np.linalg.norm(bottom - top, axis=1)
        if sign < 0 and chord[K // 2] >= 0.995 * length:
            raise GarmentError(
                f"the back flap ({length:.1f} cm) cannot reach the torso "
                f"({chord[K // 2]:.1f} cm away) along the centre back"
            )
        # columns are as long as the flap where they can be, slightly longer where
        # the torso is further away (the cloth eases over the shoulder blades)
        col_len = np.maximum(length, 1.01 * chord)
        lo = np.zeros(K)
        hi = np.full(K, 4.0 * col_len.max())
        for _ in range(45):
            mid = 0.5 * (lo + hi)
            long_ = _polyline_length(H_a + mid[:, None, None] * H_b) > col_len
            hi = np.where(long_, mid, hi)
            lo = np.where(long_, lo, mid)
        H = H_a + (0.5 * (lo + hi))[:, None, None] * H_b
        # resample every column at the same *fractions* of its length
        frac = np.linspace(0.0, 1.0, n_s)
        cols = np.empty((K, n_s, 3))
        for k in range(K):
            cols[k], _ = _resample(H[k : k + 1], frac * col_len[k])
        s = frac * length
        u = np.linspace(0.0, 1.0, K)
        x = np.clip(u / SIDE_BLEND, 0.0, 1.0)
        wR = 1.0 - x * x * (3.0 - 2.0 * x)  # smooth: the rows leave the edge tangentially
        wL = wR[::-1]
        dR = side_R[None, :, :] - cols[0][None]
        dL = side_L[None, :, :] - cols[-1][None]
        cols = cols + wR[:, None, None] * dR + wL[:, None, None] * dL
        self.s = s
        self.sign = sign
        self.rows = np.transpose(cols, (1, 0, 2))  # (n_s, K, 3), rows at worn drop s

    def at(self, sig, L, drop, core=0.0):
        """Points ``sig`` (rows, k) cm along half-rows of cloth width ``L`` (rows,).

        Each row is the interpolated flap row bulged outward over the shoulder
        blades (zero at the centre and the sides) until its length is the
        cloth's; points are then placed at their exact arc length.
        """
        sig = np.asarray(sig, float)
        drop = np.asarray(drop, float)
        out = np.empty(sig.shape + (3,))
        u = np.linspace(0.0, 1.0, self.rows.shape[1])
        # no bulge at the centre back, nor near the sides where the flap turns round
        side = np.clip((np.minimum(u, 1.0 - u) - BULGE_SIDE[0]) / (BULGE_SIDE[1] - BULGE_SIDE[0]), 0, 1)
        prof = np.sin(2.0 * np.pi * u) ** 2 * side * side * (3.0 - 2.0 * side)
        for i in range(sig.shape[0]):
            j = np.interp(drop[i], self.s, np.arange(len(self.s)))
            j0 = int(np.clip(np.floor(j), 0, len(self.s) - 2))
            w = j - j0
            row = (1 - w) * self.rows[j0] + w * self.rows[j0 + 1]
            # bulge along the flap's normal (outward: up over the shoulder, back or front)
            tu = np.gradient(row, axis=0)
            ts = self.rows[j0 + 1] - self.rows[j0]
            nrm = np.cross(tu, ts)
            nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-12)
            nrm *= np.where(nrm @ np.array([0.0, 0.5, self.sign]) < 0, -1.0, 1.0)[:, None]
            bul = prof[:, None] * nrm
            lo, hi = 0.0, 40.0
            if drop[i] <= 0.0 or _polyline_length(row) >= L[i]:
                hi = 0.0  # the fold itself, or too long already: no bulge, scale below
            for _ in range(50 if hi > 0 else 0):
                mid = 0.5 * (lo + hi)
                if _polyline_length(row + mid * bul) > L[i]:
                    hi = mid
                else:
                    lo = mid
            row = row + 0.5 * (lo + hi) * bul
            seg = np.linalg.norm(np.diff(row, axis=0), axis=1)
            cs = np.concatenate([[0.0], np.cumsum(seg)])
            # exact arc length from the centre across the neck (the collar seam), the
            # rest scaled so the row ends on its side points
            half, half3d = 0.5 * L[i], 0.5 * cs[-1]
            inner = min(core, 0.45 * L[i])
            r = sig[i] - half
            q = half3d + np.where(
                np.abs(r) <= inner,
                r,
                np.sign(r) * (inner + (np.abs(r) - inner) * (half3d - inner) / (half - inner)),
            )
            for k in range(3):
                out[i, :, k] = np.interp(q, cs, row[:, k])
        return out


# ----------------------------------------------------------------------- geometry
class _Geometry:
    """All derived lengths, key rows and width functions of one body (cm)."""

    def __init__(self, dims: dict, pose: Pose, layout: Layout):
        self.d = dims
        self.pose = pose
        self.layout = layout
        g = dims
        self.W = layout.bolt_width
        self.kitake = g["kitake"]
        self.kk = g["kurikoshi"]
        self.t_nk = g["kitake"]
        self.t_fold = g["kitake"] + g["kurikoshi"]
        self.mk = g["mitake"] + g["kurikoshi"]  # strip length fold -> hem
        self.c = g["erihaba"] / 2.0  # visible collar width (folded in half)
        self.e = g["erikata_aki"]
        self.drop = g["ushirohaba"] - g["maehaba"]  # okumi seam offset from the back seam line
        self.t_oh = 0.66 * g["kitake"]
        self.t_sb = self.t_fold - g["sodetsuke"] - g["miyatsuguchi"]
        self.t_ab = self.t_fold - g["sodetsuke"]
        self.t_ks = self.t_fold - g["okumisagari"]
        self.v_ks = self.mk - g["okumisagari"]  # kensaki along the strip from the hem
        if not self.t_oh + 3.0 < self.t_sb:
            raise GarmentError("the ohashori edge must lie below the 身八つ口")
        # drift of the fronts (the wrap): the 上前 moves right, the 下前 left, by D(t)
        h_oh = self.h(self.t_oh)
        skirt_half = 0.5 * (g["okumihaba"] + self.w_f(self.t_oh))
        # the drift grows from 0 at the armhole bottom; its shear stays within the
        # cloth's give (tan 9 deg), the rest of the extra girth stands out at the fold
        self.D_oh = min(
            h_oh - skirt_half - np.pi * pose.ohashori_step,
            np.tan(np.radians(pose.max_shear)) * (self.t_ab - self.t_oh),
        )
        if self.D_oh < 0:
            raise GarmentError("the upper fronts are narrower than the skirt")

    # widths -----------------------------------------------------------------
    def w_b(self, t):
        g = self.d
        t = np.asarray(t, float)
        up = g["ushirohaba"] + (g["katahaba"] - g["ushirohaba"]) * (t - self.t_sb) / (self.t_fold - self.t_sb)
        return np.where(t <= self.t_sb, g["ushirohaba"], up)

    def w_f(self, t):
        g = self.d
        t = np.asarray(t, float)
        low = g["maehaba"] + (g["dakihaba"] - g["maehaba"]) * t / self.t_sb
        top = g["katahaba"] - self.drop
        up = g["dakihaba"] + (top - g["dakihaba"]) * (t - self.t_sb) / (self.t_fold - self.t_sb)
        return np.where(t <= self.t_sb, low, up)

    def h(self, t):
        return self.drop + self.w_f(t)

    def D(self, t):
        t = np.asarray(t, float)
        return self.D_oh * np.clip((self.t_ab - t) / (self.t_ab - self.t_oh), 0.0, None)

    def L_b(self, t):
        return 2.0 * self.w_b(t)

    def L_f(self, t):
        return 2.0 * (self.h(t) - self.D(t))

    def L_f_skirt(self, t):
        return self.w_ok(np.asarray(t, float)) + self.w_f(t)

    def w_ok(self, v):
        """Okumi width at ``v`` cm up the strip from the hem."""
        g = self.d
        v = np.asarray(v, float)
        ts = g["tsumashita"]
        below = g["okumihaba"] + (g["aizumahaba"] - g["okumihaba"]) * v / ts
        above = g["aizumahaba"] * (self.v_ks - v) / (self.v_ks - ts)
        return np.where(v <= ts, below, np.clip(above, 0.0, None))

    def v_up(self, t):
        return self.mk - (self.t_fold - np.asarray(t, float))

    # front columns of the upper body ----------------------------------------
    def sig_os(self, t):
        return 0.5 * self.L_f(t) + self.drop - self.D(t)

    def E(self, t):
        """The 上前's front edge (collar fold) in the upper body."""
        t = np.asarray(t, float)
        low = self.sig_os(t) - self.w_ok(self.v_up(t))
        u_neck = self.drop + (self.e - self.drop) * (t - self.t_ks) / (self.t_fold - self.t_ks)
        high = 0.5 * self.L_f(t) + u_neck - self.D(t)
        return np.where(t <= self.t_ks, low, high)

    def band_width(self, t):
        """Horizontal width of the front collar band: c across, c at the fold."""
        t = np.asarray(t, float)
        blend = np.clip((self.t_fold - t) / 3.0, 0.0, 1.0)
        return self.c * np.sqrt(1.0 + blend * _slope(self, t) ** 2)

    def collar_along_front(self, t):
        """Arc length along the front edge from the back centre to row ``t``."""
        t = np.atleast_1d(np.asarray(t, float))
        ts = np.linspace(self.t_oh, self.t_fold, 4001)
        Es = self.E(ts)
        seg = np.hypot(np.diff(Es), np.diff(ts))
        from_top = np.concatenate([np.cumsum(seg[::-1])[::-1], [0.0]])
        return self.e + self.kk + np.interp(t, ts, from_top)


def _bisect(f, lo, hi, iters=80):
    flo = f(lo)
    fhi = f(hi)
    if np.sign(flo) == np.sign(fhi):
        raise GarmentError("no crossing of the fronts found in the upper body")
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        fm = f(mid)
        if np.sign(fm) == np.sign(flo):
            lo, flo = mid, fm
        else:
            hi = mid
    return 0.5 * (lo + hi)


# ----------------------------------------------------------------------- key rows
def _key_rows(G: _Geometry) -> dict:
    """Worn heights (t, cm) where the layout of the upper body changes."""
    c = G.c

    def E_minus(frac):
        return lambda t: float(G.E(t) - (0.5 * G.L_f(t) - frac * G.band_width(t)))

    t_xc = _bisect(E_minus(0.0), G.t_oh, G.t_fold)  # the two front edges cross
    t_xc2 = _bisect(E_minus(0.5), G.t_oh, G.t_fold)  # 下前 collar fully hidden below
    rows = {
        "oh": G.t_oh,
        "sb": G.t_sb,
        "ks": G.t_ks,
        "xc2": t_xc2,
        "xc": t_xc,
        "ab": G.t_ab,
        "cb": G.t_nk - c,
        "nk": G.t_nk,
        "fold": G.t_fold,
    }
    return rows


def _check_order(rows: dict, order) -> None:
    vals = [rows[k] for k in order]
    if (
        order[0] != "oh"
        or order[-1] != "fold"
        or not all(b - a > 0.05 for a, b in zip(vals, vals[1:], strict=False))
    ):
        pretty = ", ".join(f"{k}={rows[k]:.2f}" for k in order)
        raise GarmentError(f"the key rows of this body are not in the template's order: {pretty}")


# ------------------------------------------------------------------------- spec
def make_spec(dims: dict, *, edge: float = DEFAULT_EDGE, pose: Pose | None = None) -> dict:
    """Grid counts (the template topology) from the base body's dimensions."""
    pose = pose or Pose()
    layout = cutting_layout(dims)
    G = _Geometry(dims, pose, layout)
    rows = _key_rows(G)
    order = tuple(sorted(rows, key=rows.get))
    _check_order(rows, order)

    def n(length):
        return max(1, int(round(length / edge)))

    spec = {"edge": edge, "pose": pose.__dict__.copy(), "row_order": list(order)}
    spec["skirt_rows"] = [n(G.t_oh), 2]  # hem -> fold edge, fold edge -> top of overlap
    spec["upper_rows"] = [n(rows[b] - rows[a]) for a, b in zip(order, order[1:], strict=False)]
    spec["upper_rows"] = [max(k, 2) if i == 0 else k for i, k in enumerate(spec["upper_rows"])]
    g = dims
    spec["skirt_back_cols"] = [n(g["ushirohaba"])] * 2
    spec["skirt_front_cols"] = [n(g["okumihaba"]), n(g["maehaba"])]
    c = G.c
    tt = np.linspace(G.t_oh, G.t_fold, 400)
    fw = np.diff(_front_columns(G, tt), axis=0).max(axis=1)
    side = n(max(g["katahaba"] - G.e - c, fw[0], fw[4]))
    band = n(max(c, fw[1], fw[3]))
    spec["upper_back_cols"] = [side, band, n(G.e), n(G.e), band, side]
    spec["upper_front_cols"] = [side, band, n(2 * G.e), max(1, band // 2), band, side]
    spec["sleeve_a"] = n(g["sodehaba"])
    st = g["sodetake"]
    spec["sleeve_b"] = [
        n(g["sodeguchi"] - g["sodetsuke"]),
        n(st - g["sode_marumi"] - g["sodeguchi"]),
        max(2, n(g["sode_marumi"])),
    ]
    return spec


def _front_columns(G: _Geometry, t: np.ndarray) -> np.ndarray:
    """Column curves of the upper front half-row, (6, len(t)), sigma from the right side.

    Segments: 下前 body panel | 下前 collar | neck V (hole) | 上前 collar | 上前 body
    panel. The 上前's okumi is covered by its collar everywhere above the fold edge.
    """
    Lf = G.L_f(t)
    E = G.E(t)
    V_R = Lf - E
    ch = G.band_width(t)
    k1 = np.minimum(V_R - ch, E)
    k2 = np.minimum(V_R, E)
    k4 = E + ch
    k_os = np.clip(G.sig_os(t), E, k4)  # the okumi seam, under the collar
    return np.stack([np.zeros_like(t), k1, k2, E, k_os, k4, Lf])


def _slope(G: _Geometry, t):
    """dE/dt, smoothed over +-1 cm so the band width varies continuously."""
    t = np.asarray(t, float)
    return (G.E(t + 1.0) - G.E(t - 1.0)) / 2.0


# ------------------------------------------------------------------------ sleeve
class _Sleeve:
    """Left sleeve (mirror x for the right): flat bag hung from the arm at S."""

    def __init__(self, G: _Geometry, S: np.ndarray):
        g = G.d
        p = G.pose
        th = np.radians(p.arm_angle)
        self.A = np.array([np.cos(th), -np.sin(th), 0.0])
        self.Dn = np.array([-np.sin(th), -np.cos(th), 0.0])
        self.S = S
        self.st = g["sodetake"]
        self.a_max = g["sodehaba"]
        self.sg = g["sodeguchi"]
        self.r = g["sode_marumi"]
        self.G0 = p.arm_gap
        self.G1 = p.cuff_gap

    def gap(self, a, b):
        """Half-separation of the two layers at (a, |b|)."""
        x = np.clip(np.abs(b) / self.st, 0.0, 1.0)
        prof = 6.75 * x * (1.0 - x) ** 2
        Ga = self.G0 + (self.G1 - self.G0) * np.clip(a / self.a_max, 0.0, 1.0)
        ramp = np.clip((a - (self.a_max - 12.0)) / 12.0, 0.0, 1.0)
        ramp = ramp * ramp * (3 - 2 * ramp)
        hb = np.clip((np.abs(b) - (self.sg - 9.0)) / 9.0, 0.0, 1.0)
        hb = hb * hb * (3 - 2 * hb)
        return Ga * prof * (1.0 - ramp * hb)

    def depth(self, a, b):
        """Distance along the depth direction so that ``b`` is arc length.

        ``(n,)`` arrays in, integrated per distinct ``a`` on a fine ``|b|`` grid.
        """
        a, bb = np.broadcast_arrays(np.asarray(a, float), np.abs(np.asarray(b, float)))
        fine = np.linspace(0.0, self.st, 4001)
        ua, inv = np.unique(a.ravel(), return_inverse=True)
        gg = self.gap(ua[:, None], fine[None, :])
        dg = np.gradient(gg, fine, axis=1)
        integrand = np.sqrt(np.clip(1.0 - dg * dg, 0.0, None))
        cum = np.concatenate(
            [
                np.zeros((len(ua), 1)),
                np.cumsum(0.5 * (integrand[:, 1:] + integrand[:, :-1]) * np.diff(fine), axis=1),
            ],
            axis=1,
        )
        out = np.empty(a.size)
        flat_b = bb.ravel()
        for k in range(len(ua)):
            m = inv == k
            out[m] = np.interp(flat_b[m], fine, cum[k])
        return out.reshape(a.shape)

    def point(self, a, b):
        a = np.asarray(a, float)
        b = np.asarray(b, float)
        dep = self.depth(a, b)
        z = np.sign(b) * self.gap(a, b)
        return (
            self.S
            + a[..., None] * self.A
            + dep[..., None] * self.Dn
            + z[..., None] * np.array([0.0, 0.0, 1.0])
        )


# ------------------------------------------------------------------------ build
def _fold_polyline(G: _Geometry, dip: float | None = None):
    """Shoulder fold (肩山), left half: knots (x, y relative to the neck) and S.

    Inside the neck slit (|x| < 衿肩あき, no cloth) the construction line dips by
    ``pose.emon_dip`` so the back neckline sits low on the nape, as a kimono is
    worn with the collar pulled back (衣紋を抜く); the dip keeps 衿肩あき as the
    arc length from the centre to the neck point.
    """
    g = G.d
    p = G.pose
    e = G.e
    dip = min(p.emon_dip if dip is None else dip, 0.9 * e)
    x1 = np.sqrt(e * e - dip * dip)
    xn = max(p.neck_plateau, x1 + 0.5)
    slope = np.radians(p.shoulder_slope)
    x_sp = 0.114 * g["mitake"]  # acromial half-breadth ~ 0.114 H (AIST 97-98)
    seg_len = (x_sp - xn) / np.cos(slope)
    rest = g["katahaba"] - e - (xn - x1) - seg_len
    if rest <= 1.0:
        raise GarmentError(f"katahaba={g['katahaba']:.1f} cm is shorter than the shoulder")
    th = np.radians(p.arm_angle)
    P_sp = np.array([x_sp, -(x_sp - xn) * np.tan(slope)])
    S2 = P_sp + rest * np.array([np.cos(th), -np.sin(th)])
    xs = np.array([0.0, x1, xn, P_sp[0], S2[0]])
    ys = np.array([-dip, 0.0, 0.0, P_sp[1], S2[1]])
    return xs, ys, S2


def _corner_remap(a, b, a_max, st, r):
    """Pull the outer columns in along the rounded corner (袖丸み) near the bottom."""
    a, bb = np.broadcast_arrays(np.asarray(a, float), np.abs(np.asarray(b, float)))
    y = np.clip(bb - (st - r), 0.0, r)
    edge = a_max - r + np.sqrt(np.clip(r * r - y * y, 0.0, None))
    a0 = a_max - 2.0 * r
    return np.where(a <= a0, a, a0 + (a - a0) * (edge - a0) / (a_max - a0))


def build_kimono(dims: dict, *, spec: dict | None = None, pose: Pose | None = None) -> Kimono:
    """Generate the worn kimono for tailoring dimensions ``dims``.

    Parameters
    ----------
    dims : dict
        From :func:`kimono_pipeline.tailoring.sizing.tailoring_dimensions`.
    spec : dict, optional
        Grid counts from :func:`make_spec` (and ``_weld`` from the template);
        pass the template's spec so the result has the template's topology.
    pose : Pose, optional
        Default: the spec's pose.

    Returns
    -------
    Kimono
    """
    if spec is None:
        spec = make_spec(dims, pose=pose)
    pose = Pose(**spec["pose"]) if pose is None else pose
    layout = cutting_layout(dims)
    G = _Geometry(dims, pose, layout)
    keys = _key_rows(G)
    _ROW_ORDER = tuple(spec["row_order"])
    _check_order(keys, _ROW_ORDER)
    g = dims

    # ---- worn rows of the upper body (t ascending) --------------------------
    t_up = [np.array([keys["oh"]])]
    band = [np.array([0])]
    pairs = list(zip(_ROW_ORDER, _ROW_ORDER[1:], strict=False))
    for i, ((a, b), k) in enumerate(zip(pairs, spec["upper_rows"], strict=True)):
        t_up.append(np.linspace(keys[a], keys[b], k + 1)[1:])
        band.append(np.full(k, i))
    t_up = np.concatenate(t_up)
    interval_band = np.concatenate(band)[1:]
    row_of = {"oh": 0}
    acc = 0
    for (_, b), k in zip(pairs, spec["upper_rows"], strict=True):
        acc += k
        row_of[b] = acc

    # ---- torso sections and the side seam at the 身八つ口 bottom -------------
    t_sb = keys["sb"]
    girth_sb = float(G.L_b(t_sb) + G.L_f(t_sb))

    def p_of(t):
        f = np.clip((np.asarray(t, float) - keys["oh"]) / (t_sb - keys["oh"]), 0.0, 1.0)
        return SECTION_P_HIP + (SECTION_P_CHEST - SECTION_P_HIP) * f

    seam = _SECTION.points(0.5 * G.L_b(t_sb), girth_sb, p_of(t_sb))  # left side seam (x, z)
    x_s, z_s = float(seam[0]), float(seam[1])

    miya = g["miyatsuguchi"]
    Lcol = G.t_fold - t_sb
    z_bc = float(_SECTION.points(0.0, girth_sb, p_of(t_sb))[1])  # centre back of the torso
    # the collar is pulled back (衣紋) as far as the centre back needs to reach
    # the torso within the flap's length: at least pose.emon_dip
    for dip in np.arange(pose.emon_dip, 0.9 * G.e, 0.25):
        xs, ys, S2 = _fold_polyline(G, dip)
        S_rel = np.array([S2[0], S2[1], z_s])
        sleeve = _Sleeve(G, S_rel)
        A_ab = sleeve.point(np.array(0.0), np.array(g["sodetsuke"]))
        dxz2 = (A_ab[0] - x_s) ** 2 + (A_ab[2] - z_s) ** 2
        if dxz2 >= miya**2:
            raise GarmentError("the 身八つ口 cannot reach the torso from the armhole")
        y_sb = float(A_ab[1] - np.sqrt(miya**2 - dxz2))
        if np.hypot(ys[0] - y_sb, z_s - z_bc) < CHORD_LIMIT * Lcol:
            break
    else:
        raise GarmentError("the back flap cannot reach the torso even with the collar pulled back")
    shift = np.array([0.0, HEM_HEIGHT - (y_sb - t_sb), 0.0])

    def y_of(t):  # torso rows are horizontal, the centre back vertical
        return y_sb - (t_sb - np.asarray(t, float))

    def torso(q, t, girth):
        xz = _SECTION.points(q, girth, p_of(np.broadcast_to(t, np.shape(q))))
        y = np.broadcast_to(y_of(t), xz.shape[:-1])
        return np.stack([xz[..., 0], y, xz[..., 1]], -1)

    # ---- the roof: fold, armholes, 身八つ口 ---------------------------------
    K = 961
    fold_x = np.linspace(-S2[0], S2[0], 4001)
    fold_y = np.interp(np.abs(fold_x), xs, ys)
    fold_P = np.stack([fold_x, fold_y, np.full_like(fold_x, z_s)], 1)
    fold_len = _polyline_length(fold_P)
    (top,), _ = _resample(fold_P[None], np.linspace(0.0, fold_len, K))
    s_col = np.linspace(0.0, Lcol, 361)

    def side_curve(sign_z, drops=None):
        """Left armhole + 身八つ口 edge at ``drops`` below the fold (front layer: +1)."""
        drops = s_col if drops is None else np.asarray(drops, float)
        out = np.empty((len(drops), 3))
        arm = drops <= g["sodetsuke"]
        out[arm] = sleeve.point(np.zeros(arm.sum()), sign_z * drops[arm])
        A = sleeve.point(np.array(0.0), np.array(sign_z * g["sodetsuke"]))
        P_sb = np.array([x_s, y_sb, z_s])
        f = (drops[~arm] - g["sodetsuke"]) / miya
        out[~arm] = A + (P_sb - A) * f[:, None]
        return out

    roofs = {}
    for half, sign in (("back", -1.0), ("front", +1.0)):
        L_half = float(G.L_b(t_sb) if half == "back" else G.L_f(t_sb))
        sig = np.linspace(0.0, L_half, K)
        q = sig - 0.5 * G.L_b(t_sb) if half == "back" else girth_sb - 0.5 * G.L_b(t_sb) - sig
        bottom = torso(q, np.full(K, t_sb), girth_sb)
        sL = side_curve(sign)
        sR = sL * np.array([-1.0, 1.0, 1.0])
        roofs[half] = _RoofHalf(top, bottom, sL, sR, Lcol, sign)

    def upper_pos(half, sig, t):
        """Upper body: sig (rows, k) along the half-row, t (rows,) worn heights."""
        out = np.empty(sig.shape + (3,))
        Lh = G.L_b(t) if half == "back" else G.L_f(t)
        girth = G.L_b(t) + G.L_f(t)
        low = t < t_sb - 1e-9
        if low.any():
            if half == "back":
                q = sig[low] - 0.5 * G.L_b(t[low])[:, None]
            else:
                q = (girth[low] - 0.5 * G.L_b(t[low]))[:, None] - sig[low]
            out[low] = torso(q, t[low][:, None], girth[low][:, None])
        hi = ~low
        if hi.any():
            drops = G.t_fold - t[hi]
            out[hi] = roofs[half].at(sig[hi], Lh[hi], drops, core=G.e + G.c + 1.0)
            # the row ends exactly on the armhole / 身八つ口 (shared with the sleeve)
            edge = side_curve(-1.0 if half == "back" else 1.0, drops)
            out[hi, -1] = edge
            out[hi, 0] = edge * np.array([-1.0, 1.0, 1.0])
        return out + shift

    def skirt_pos(half, sig, t):
        girth = G.L_b(t) + G.L_f_skirt(t)
        if half == "back":
            q = sig - 0.5 * G.L_b(t)[:, None]
        else:
            q = (girth - 0.5 * G.L_b(t))[:, None] - sig
        P = torso(q, t[:, None], girth[:, None])
        # tuck the top of the skirt in under the fold edge (hidden there)
        inset = pose.skirt_inset * np.clip((t - (keys["oh"] - 2.0)) / 2.0, 0.0, 1.0)
        rad = np.maximum(np.hypot(P[..., 0], P[..., 2]), 1e-9)
        scale = 1.0 - inset[:, None] / rad
        P[..., 0] *= scale
        P[..., 2] *= scale
        return P + shift

    n_sk, n_ov = spec["skirt_rows"]
    t_sk = np.concatenate(
        [np.linspace(0.0, keys["oh"], n_sk + 1), np.linspace(keys["oh"], keys["oh"] + 1.6, n_ov + 1)[1:]]
    )

    # ---- grids -------------------------------------------------------------
    mb = _MeshBuilder()
    L_bsk = G.L_b(t_sk)
    mR, mL, oL = PART_ID["migoro_R"], PART_ID["migoro_L"], PART_ID["okumi_L"]
    eri, tom = PART_ID["eri"], PART_ID["tomoeri"]
    n_int = len(t_sk) - 1
    mb.add_grid(
        "skirt_back",
        lambda sg, t: skirt_pos("back", sg, t),
        t_sk,
        np.stack([0 * t_sk, 0.5 * L_bsk, L_bsk]),
        spec["skirt_back_cols"],
        np.tile([mR, mL], (n_int, 1)),
        -1,
    )
    wok = G.w_ok(t_sk)
    mb.add_grid(
        "skirt_front",
        lambda sg, t: skirt_pos("front", sg, t),
        t_sk,
        np.stack([0 * t_sk, wok, G.L_f_skirt(t_sk)]),
        spec["skirt_front_cols"],
        np.tile([oL, mL], (n_int, 1)),
        +1,
    )

    Lb = G.L_b(t_up)
    sc = 0.5 * Lb
    cols_ub = np.stack([0 * t_up, sc - G.e - G.c, sc - G.e, sc, sc + G.e, sc + G.e + G.c, Lb])
    i_cb, i_nk = (_ROW_ORDER.index(k) for k in ("cb", "nk"))
    lab_ub, lab_uf = [], []
    # the 共衿 covers the collar from the back centre for 共衿丈; it ends on the row
    # nearest to that length along the front edge
    along_mid = G.collar_along_front(0.5 * (t_up[1:] + t_up[:-1]))
    for bnd, along in zip(interval_band, along_mid, strict=True):
        if bnd < i_cb:
            lab_ub.append([mR, mR, mR, mL, mL, mL])
        elif bnd < i_nk:
            lab_ub.append([mR, tom, tom, tom, tom, mL])
        else:
            lab_ub.append([mR, tom, HOLE, HOLE, tom, mL])
        col = tom if along <= g["tomoeri_take"] else eri
        lab_uf.append([mR, col, HOLE, col, col, mL])
    mb.add_grid(
        "upper_back",
        lambda sg, t: upper_pos("back", sg, t),
        t_up,
        cols_ub,
        spec["upper_back_cols"],
        np.array(lab_ub),
        -1,
    )
    mb.add_grid(
        "upper_front",
        lambda sg, t: upper_pos("front", sg, t),
        t_up,
        _front_columns(G, t_up),
        spec["upper_front_cols"],
        np.array(lab_uf),
        +1,
    )

    # sleeves: the b samples near the armhole are the body's rows
    b_att = np.sort(G.t_fold - t_up[t_up >= keys["ab"] - 1e-9])
    st, r = g["sodetake"], g["sode_marumi"]
    nb = spec["sleeve_b"]
    b_pos = np.concatenate(
        [
            b_att,
            np.linspace(g["sodetsuke"], g["sodeguchi"], nb[0] + 1)[1:],
            np.linspace(g["sodeguchi"], st - r, nb[1] + 1)[1:],
            st - r + r * np.sin(np.linspace(0.0, np.pi / 2, nb[2] + 1)[1:]),
        ]
    )
    b_all = np.concatenate([-b_pos[::-1], b_pos[1:]])
    a_lin = np.linspace(0.0, g["sodehaba"], spec["sleeve_a"] + 1)
    A_grid = _corner_remap(a_lin[None, :], b_all[:, None], g["sodehaba"], st, r)
    B_grid = np.broadcast_to(b_all[:, None], A_grid.shape)
    P_sl = sleeve.point(A_grid, B_grid) + shift
    for name, sx in (("sode_L", 1.0), ("sode_R", -1.0)):
        P = P_sl.copy()
        P[..., 0] *= sx
        mb.add_sleeve(name, P, A_grid, B_grid, sx)

    V, F, corners, face_part, vparam, weld, keep = mb.finish(spec.get("_weld"))
    spec_out = dict(spec)
    spec_out["_weld"] = weld
    uv = _face_uv(G, mb, corners, face_part, layout)
    V = _relax_roof(V, F, uv, mb, weld, spec, row_of)

    # ---- measurement edge sets ---------------------------------------------
    gsb, gsf, gub, guf = (mb.grids[k] for k in ("skirt_back", "skirt_front", "upper_back", "upper_front"))
    cb = spec["upper_back_cols"]
    j_c = cb[0] + cb[1] + cb[2]
    j_e = j_c + cb[3]
    j_sk_c = spec["skirt_back_cols"][0]
    j_os = spec["skirt_front_cols"][0]
    cf = spec["upper_front_cols"]
    j_os_up = sum(cf[:4])
    sl = mb.grids["sode_L"]
    i_b0 = len(b_pos) - 1
    i_sg = i_b0 + len(b_att) - 1 + nb[0]
    i_st = sl["ids"].shape[0] - 1
    i_sdk = i_b0 + len(b_att) - 1
    j_mid = spec["sleeve_a"] // 2
    lines = {
        "kitake": [(gub, "col", j_c, 0, row_of["nk"]), (gsb, "col", j_sk_c, 0, n_sk)],
        "katahaba": [
            (gub, "row", row_of["nk"], j_c, j_e),
            (gub, "row", row_of["fold"], j_e, gub["ids"].shape[1] - 1),
        ],
        "sodehaba": [(sl, "row", i_b0, 0, sl["ids"].shape[1] - 1)],
        "sodetake": [(sl, "col", j_mid, i_b0, i_st)],
        "sodetsuke": [(sl, "col", 0, i_b0, i_sdk)],
        "sodeguchi": [(sl, "col", sl["ids"].shape[1] - 1, i_b0, i_sg)],
        "miyatsuguchi": [(guf, "col", guf["ids"].shape[1] - 1, row_of["sb"], row_of["ab"])],
        "maehaba": [(gsf, "row", 0, j_os, gsf["ids"].shape[1] - 1)],
        "ushirohaba": [(gsb, "row", 0, j_sk_c, gsb["ids"].shape[1] - 1)],
        "okumihaba": [(gsf, "row", 0, 0, j_os)],
        "dakihaba": [(guf, "row", row_of["sb"], j_os_up, guf["ids"].shape[1] - 1)],
        "erikata_aki": [(gub, "row", row_of["nk"], j_c, j_e)],
        "kurikoshi": [(gub, "col", j_e, row_of["nk"], row_of["fold"])],
        "erihaba": [(gub, "col", j_c, row_of["cb"], row_of["nk"])],
    }
    lines["yuki"] = lines["katahaba"] + lines["sodehaba"]
    edge_sets = {k: _line_edges(v, weld, keep) for k, v in lines.items()}
    # UV probes for 身丈 and おはしょり: (vertex, part) pairs on the centre back
    probes = {
        "collar_band_bottom": int(_welded(gub["ids"][row_of["cb"], j_c], weld)),
        "fold_edge_upper": int(_welded(gub["ids"][0, j_c], weld)),
        "fold_edge_skirt": int(_welded(gsb["ids"][n_sk, j_sk_c], weld)),
        "hem": int(_welded(gsb["ids"][0, j_sk_c], weld)),
    }
    info = {
        "unit": "cm",
        "key_rows_t": {k: float(v) for k, v in keys.items()},
        "y_hem": HEM_HEIGHT,
        "y_top": float(shift[1]),
        "side_seam_xz": [x_s, z_s],
        "emon_dip": float(-ys[0]),
        "sodehaba": float(g["sodehaba"]),
        "shoulder_S": (S_rel + shift).tolist(),
        "arm_dir": sleeve.A.tolist(),
        "sleeve_depth_dir": sleeve.Dn.tolist(),
        "fold_edge_y": float(keys["oh"] + HEM_HEIGHT),
        "uv_probes": probes,
    }
    return Kimono(V, F, uv, face_part, vparam, edge_sets, info, layout, dims, spec_out)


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
