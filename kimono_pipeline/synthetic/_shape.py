"""The virtual tailor's worn geometry: the body section, the roof of the shoulders
and the sleeves as 3D curves per row, parametrised by worn arc length
(:mod:`~kimono_pipeline.synthetic.garment` builds the mesh on them)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import GarmentError
from ..tailoring.bolt import Layout

#: Part label of a grid cell that is no cloth (the mesh builder drops it).
HOLE = -1


@dataclass(frozen=True)
class Pose:
    """Mannequin pose and cloth drape parameters (angles in degrees, lengths cm).

    Parameters
    ----------
    arm_angle : float
        The arms' angle below horizontal, degrees (the sleeves hang from them).
    shoulder_slope : float
        The shoulder line's angle below horizontal, from the end of the neck
        plateau to the shoulder point, degrees.
    neck_plateau : float
        Half-width of the flat top of the shoulder fold at the neck, cm.
    arm_gap, cuff_gap : float
        Largest half-separation of the sleeve's two layers at the armhole and
        at the cuff, cm.
    ohashori_step : float
        How far the ohashori fold edge stands out, cm.
    skirt_inset : float
        How far the top of the skirt tucks in under the fold edge, cm.
    max_shear : float
        Largest shear of the fronts (the wrap), degrees.
    emon_dip : float
        Least pull-down of the back neckline (衣紋), cm.
    """

    arm_angle: float = 10.0
    shoulder_slope: float = 10.0
    neck_plateau: float = 7.0
    arm_gap: float = 4.4
    cuff_gap: float = 3.2
    ohashori_step: float = 0.45
    skirt_inset: float = 0.35
    max_shear: float = 9.0
    emon_dip: float = 0.0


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
