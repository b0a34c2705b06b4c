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
from ..tailoring.bolt import PART_ID, Layout, cutting_layout
from ._mesher import CHORD_LIMIT, _face_uv, _line_edges, _MeshBuilder, _relax_roof, _welded
from ._shape import (
    _SECTION,
    HOLE,
    SECTION_P_CHEST,
    SECTION_P_HIP,
    Pose,
    _check_order,
    _corner_remap,
    _fold_polyline,
    _front_columns,
    _Geometry,
    _key_rows,
    _polyline_length,
    _resample,
    _RoofHalf,
    _Sleeve,
)

#: Target edge length of the template, cm.
DEFAULT_EDGE = 1.5
#: Height of the hem above the floor, cm (formal: hem just clears the floor).
HEM_HEIGHT = 1.5
#: Fine samples per row curve used for arc-length parametrisation.
_FINE = 1201


@dataclass
class Kimono:
    """A generated kimono surface (what :func:`build_kimono` returns).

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
        ``unit``, heights (``key_rows_t``, ``y_hem``, ``y_top``,
        ``fold_edge_y``), points and directions the dress form is placed by
        (``side_seam_xz``, ``shoulder_S``, ``arm_dir``, ``sleeve_depth_dir``),
        ``emon_dip`` and ``sodehaba`` (cm), and ``uv_probes`` (vertex ids for
        :func:`kimono_pipeline.texture.uv.ohashori_jump`).
    layout : kimono_pipeline.tailoring.bolt.Layout
        The cutting layout of ``dims``.
    dims : dict
        The tailoring dimensions it was built for, cm.
    spec : dict
        The grid spec it was built with, plus ``_weld`` (the weld map that gives
        any body built with this spec the same topology).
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


# ------------------------------------------------------------------------- spec
def make_spec(dims: dict, *, edge: float = DEFAULT_EDGE, pose: Pose | None = None) -> dict:
    """Grid counts (the template topology) from the base body's dimensions.

    Parameters
    ----------
    dims : dict
        Tailoring dimensions, cm (the base body's, for the template).
    edge : float
        Target edge length, cm.
    pose : Pose, optional
        Default: ``Pose()``.

    Returns
    -------
    dict
        ``edge``, ``pose`` (its fields), ``row_order`` (the key rows of the
        upper body, bottom up), and the counts of rows (``skirt_rows``,
        ``upper_rows``, per row interval) and columns (``skirt_back_cols``,
        ``skirt_front_cols``, ``upper_back_cols``, ``upper_front_cols``, per
        column segment; ``sleeve_a`` across the sleeve, ``sleeve_b`` down it).

    Raises
    ------
    GarmentError
        For dimensions whose garment cannot be laid out (key rows out of order,
        the ohashori edge above the 身八つ口, ...).
    LayoutError
        When the pieces do not fit on the bolt.
    """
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

    Raises
    ------
    GarmentError
        For a body whose garment cannot be built with ``spec`` (key rows in
        another order than the template's, a flap that cannot reach the torso,
        a weld that does not hold, ...).
    LayoutError
        When the pieces do not fit on the bolt.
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
