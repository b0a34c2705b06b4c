"""Put a registered scan into vertex correspondence with the base template.

The template (its topology, cm, template frame) is deformed onto the scan so
that each template vertex lands where it belongs on the garment. Closest points
alone let the surface slide (research/correspondence_spike.md: 22-28 mm with
any closest-point method), so the garment's own openings anchor it:

1. **Openings.** The template's boundary loops are named by the parts they
   border (hem, ohashori fold edge, neckline, the two cuffs, the two openings
   under the arms: 身八つ口 + 振り). The scan's boundary loops are matched to
   them by shape (an assignment on the RMS distance between the loops, after a
   size normalisation from the scan's extent), so small holes and fragments are
   never mistaken for an opening.
2. **Landmarks.** Each matched pair is projected on the template loop's plane,
   replaced by its convex hull (a scan loop is ragged; the hull is not) and
   parametrised by arc length from a point fixed by a geometric rule (the back
   centre, or the top); every template loop vertex gets the scan point at its
   own normalised arc length.
3. **Affine start** from the landmarks (removes most of the size difference).
4. **ASAP fit** (as-similar-as-possible: ARAP with a clamped per-face scale, on
   the template's rest shape) of closest points on the scan with the landmarks
   as soft constraints, a stiffness schedule from stiff to soft, a
   normal-compatibility test and far-match rejection. Rejected matches pull a
   vertex to where it is, so each level's matrix is constant and factorised once.

Units: cm, template frame, throughout (the input is ``register_scan``'s output).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

#: The openings used as landmarks (named by :func:`template_openings`).
OPENINGS = ("hem", "fold", "neck", "cuff_L", "cuff_R", "underarm_L", "underarm_R")

#: Directions (template frame) whose extreme point on an opening is a corner
#: landmark: the V of the neckline, the two ends of each cuff opening and of
#: each underarm opening (the armpit, the bottom of 身八つ口 / 振り).
OPENING_CORNERS = {
    "neck": [(0.0, -1.0, 0.0)],
    "cuff_L": [(0.0, 1.0, 0.0), (0.0, -1.0, 0.0)],
    "cuff_R": [(0.0, 1.0, 0.0), (0.0, -1.0, 0.0)],
    "underarm_L": [(0.0, 1.0, 0.0), (0.0, -1.0, 0.0)],
    "underarm_R": [(0.0, 1.0, 0.0), (0.0, -1.0, 0.0)],
}


class CorrespondError(ValueError):
    """The scan cannot be put into correspondence (e.g. an opening is missing)."""


@dataclass(frozen=True)
class CorrespondSettings:
    """Fit settings (lengths in cm)."""

    stiffness: tuple = (100.0, 30.0, 10.0, 3.0, 1.0)  # ASAP weight per level
    iterations: int = 8  # per level
    reject: tuple = (3.0, 2.5, 2.0, 1.5, 1.0)  # far-match distance per level
    normal_dot: float = 0.5  # template and scan normals must agree this much
    tangential: float = 0.2  # fraction of the tangential closest-point offset kept
    landmark_weight: float = 10.0
    corner_weight: float = 100.0
    landmark_openings: tuple = ("hem", "fold", "neck", "cuff_L", "cuff_R")
    affine_rest: bool = True
    scale_range: tuple = (0.85, 1.2)  # per-face scale the ASAP term allows
    loop_smoothing: float = 1.0  # cm, Gaussian along a scan loop
    affine_iterations: int = 10
    min_hole_length: float = 5.0  # cm: shorter scan boundary loops are ignored
    #: cm, per labelling round (body openings; all; all again): scan boundary
    #: farther than this from every opening is a hole
    label_distance: tuple = (3.0, 8.0, 3.0)
    min_opening_segments: int = 10  # fewer labelled scan segments: the opening is not seen


# ----------------------------------------------------------------------------- loops


def boundary_loops(F: np.ndarray) -> list[np.ndarray]:
    """Ordered vertex indices of every boundary loop of ``F`` ((m, 3) int)."""
    import igl  # noqa: PLC0415

    return [np.asarray(L, dtype=np.int64) for L in igl.boundary_loop_all(np.asarray(F, dtype=np.int64))]


def loop_length(P: np.ndarray) -> float:
    """Length of the closed polyline ``P`` ((k, 3))."""
    return float(np.linalg.norm(P - np.roll(P, -1, axis=0), axis=1).sum())


def template_openings(V: np.ndarray, F: np.ndarray, face_part: np.ndarray, part_names) -> dict:
    """Name the template's boundary loops by the parts they border.

    Returns ``{name: (k,) int}`` for the names of :data:`OPENINGS` plus
    ``skirt_top`` (hidden under the ohashori fold, so never a landmark).
    """
    names = list(part_names)
    vpart = [set() for _ in range(len(V))]
    for k in range(3):
        for v, p in zip(F[:, k], face_part, strict=True):
            vpart[v].add(names[p])
    comp = _vertex_components(F, len(V))
    out = {}
    body = []
    for L in boundary_loops(F):
        parts = set().union(*(vpart[v] for v in L))
        side = "L" if V[L, 0].mean() > 0 else "R"
        if parts <= {f"sode_{side}"}:
            if loop_length(V[L]) > 10.0:  # the rounded corner leaves no real opening
                out[f"cuff_{side}"] = L
        elif f"sode_{side}" in parts:
            out[f"underarm_{side}"] = L
        elif "tomoeri" in parts:
            out["neck"] = L
        else:
            body.append(L)
    if "neck" not in out or len(body) != 3:
        raise CorrespondError("template: expected a neckline and three body loops (hem, fold, skirt top)")
    body.sort(key=lambda L: V[L, 1].mean())
    out["hem"] = body[0]
    neck_comp = comp[out["neck"][0]]
    upper = [L for L in body[1:] if comp[L[0]] == neck_comp]
    lower = [L for L in body[1:] if comp[L[0]] != neck_comp]
    if len(upper) != 1 or len(lower) != 1:
        raise CorrespondError("template: the fold edge must be on the upper body, the skirt top on the skirt")
    out["fold"], out["skirt_top"] = upper[0], lower[0]
    return out


def _vertex_components(F: np.ndarray, n: int) -> np.ndarray:
    from scipy.sparse.csgraph import connected_components  # noqa: PLC0415

    i = np.concatenate([F[:, 0], F[:, 1], F[:, 2]])
    j = np.concatenate([F[:, 1], F[:, 2], F[:, 0]])
    return connected_components(sp.coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n)), directed=False)[1]


def smooth_loop(P: np.ndarray, sigma: float = 1.0) -> np.ndarray:
    """Closed polyline ``P`` ((k, 3)) smoothed along its arc length (Gaussian,
    ``sigma`` cm): a scan's boundary zig-zags by a few mm where it was trimmed."""
    seg = np.linalg.norm(P - np.roll(P, -1, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)[:-1]])
    total = seg.sum()
    d = np.abs(s[:, None] - s[None])
    d = np.minimum(d, total - d)
    W = np.exp(-0.5 * (d / sigma) ** 2) * seg[None]
    return (W @ P) / W.sum(axis=1, keepdims=True)


def scan_boundary_segments(V: np.ndarray, F: np.ndarray, *, min_length: float, sigma: float):
    """Segments ``(a, b)`` ((s, 3) each) of the scan's boundary loops at least
    ``min_length`` long, each loop smoothed (:func:`smooth_loop`)."""
    A, B = [], []
    for L in boundary_loops(F):
        P = V[L]
        if loop_length(P) >= min_length:
            P = smooth_loop(P, sigma)
            A.append(P)
            B.append(np.roll(P, -1, axis=0))
    if not A:
        raise CorrespondError("the scan has no boundary: a kimono has open hem, cuffs and neckline")
    return np.concatenate(A), np.concatenate(B)


def label_segments(X, openings: dict, names, seg_a, seg_b, max_distance: float) -> np.ndarray:
    """Opening index (into ``names``) of every scan boundary segment: the
    opening whose template loop (at positions ``X``) is nearest, or -1 beyond
    ``max_distance``. One scan loop may so serve several openings (a hole
    that reached the fold edge) and an opening may be only partly seen."""
    from scipy.spatial import cKDTree  # noqa: PLC0415

    pts = np.concatenate([X[openings[n]] for n in names])
    lab = np.concatenate([np.full(len(openings[n]), i) for i, n in enumerate(names)])
    d, j = cKDTree(pts).query(0.5 * (seg_a + seg_b))
    out = lab[j]
    out[d > max_distance] = -1
    return out


def closest_on_segments(Q: np.ndarray, A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Closest point ((q, 3)) to each of ``Q`` on the segments ``A[i]``-``B[i]``."""
    e = B - A
    ee = np.maximum(np.einsum("ij,ij->i", e, e), 1e-12)
    w = np.clip(np.einsum("qkj,kj->qk", Q[:, None] - A[None], e) / ee, 0.0, 1.0)
    C = A[None] + w[..., None] * e[None]
    j = np.argmin(np.einsum("qkj,qkj->qk", Q[:, None] - C, Q[:, None] - C), axis=1)
    return C[np.arange(len(Q)), j]


# ----------------------------------------------------------------------------- fit


def _face_normals(X: np.ndarray, F: np.ndarray) -> np.ndarray:
    return np.cross(X[F[:, 1]] - X[F[:, 0]], X[F[:, 2]] - X[F[:, 0]])


class Corresponder:
    """Precomputed template for :func:`correspond` (cot weights, incidence).

    Parameters
    ----------
    V : (n, 3) float
        Base template, cm.
    F : (m, 3) int
    face_part : (m,) int
    part_names : sequence of str
    """

    def __init__(self, V, F, face_part, part_names, *, settings: CorrespondSettings | None = None):
        from .arap import _cot_weights  # noqa: PLC0415

        self.V = np.asarray(V, float)
        self.F = np.asarray(F, np.int64)
        self.s = settings or CorrespondSettings()
        self.openings = template_openings(self.V, self.F, face_part, part_names)
        n, F_ = len(self.V), self.F
        self.w = _cot_weights(self.V[F_])  # (m, 3): weight k is of the edge opposite corner k
        self.ei = np.concatenate([F_[:, (k + 1) % 3] for k in range(3)])
        self.ej = np.concatenate([F_[:, (k + 2) % 3] for k in range(3)])
        ew = self.w.T.ravel()
        self.L = sp.coo_matrix(
            (
                np.concatenate([ew, ew, -ew, -ew]),
                (
                    np.concatenate([self.ei, self.ej, self.ei, self.ej]),
                    np.concatenate([self.ei, self.ej, self.ej, self.ei]),
                ),
            ),
            shape=(n, n),
        ).tocsc()
        # signed edge-slot incidence: b = D @ (per-slot vectors)
        m = len(F_)
        rows = np.concatenate([self.ei, self.ej])
        cols = np.concatenate([np.arange(3 * m), np.arange(3 * m)])
        vals = np.concatenate([np.ones(3 * m), -np.ones(3 * m)])
        self.D = sp.csr_matrix((vals, (rows, cols)), shape=(n, 3 * m))
        # vertex <- face incidence for area-weighted vertex normals
        self.VF = sp.csr_matrix((np.ones(3 * m), (F_.T.ravel(), np.tile(np.arange(m), 3))), shape=(n, m))

    def _rest(self, X: np.ndarray):
        """Rest shape of the ASAP term: edge vectors (m, 3 slots, 3) and their weighted norm."""
        F = self.F
        dp = np.stack([X[F[:, (k + 1) % 3]] - X[F[:, (k + 2) % 3]] for k in range(3)], 1)
        return dp, np.einsum("mk,mki,mki->m", self.w, dp, dp)

    def vertex_normals(self, X: np.ndarray) -> np.ndarray:
        N = self.VF @ _face_normals(X, self.F)
        return N / np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-12)

    def _asap_rhs(self, X: np.ndarray, dp: np.ndarray, dp2: np.ndarray) -> np.ndarray:
        F, lo, hi = self.F, *self.s.scale_range
        dx = np.stack([X[F[:, (k + 1) % 3]] - X[F[:, (k + 2) % 3]] for k in range(3)], 1)
        S = np.einsum("mk,mki,mkj->mij", self.w, dx, dp)
        U, _, Vt = np.linalg.svd(S)
        det = np.linalg.det(U @ Vt)
        U[:, :, 2] *= det[:, None]  # no reflections
        R = U @ Vt
        Rdp = np.einsum("mij,mkj->mki", R, dp)
        scale = np.clip(np.einsum("mk,mki,mki->m", self.w, dx, Rdp) / dp2, lo, hi)
        e = (self.w * scale[:, None])[..., None] * Rdp  # (m, 3, 3)
        return self.D @ e.transpose(1, 0, 2).reshape(-1, 3)

    def fit(self, V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, dict]:
        """Deform the template onto scan (``V`` (k, 3) cm, ``F``); returns (X (n, 3), figures)."""
        import open3d as o3d  # noqa: PLC0415 (heavy)

        s = self.s
        V = np.asarray(V, float)
        F = np.asarray(F, np.int64)
        # start: the template stretched to the scan's height above the floor
        # (both hems are worn just above it; the girths differ far less)
        floor = self.V[:, 1].min()
        X = self.V.copy()
        X[:, 1] = floor + (X[:, 1] - floor) * (V[:, 1].max() - floor) / (self.V[:, 1].max() - floor)
        seg_a, seg_b = scan_boundary_segments(V, F, min_length=s.min_hole_length, sigma=s.loop_smoothing)
        wanted = [n for n in s.landmark_openings if n in self.openings]
        A_all = np.c_[self.V, np.ones(len(self.V))]
        # label the scan boundary by the nearest opening, fit an affine to the
        # labelled boundary, relabel: first the body's openings (the sleeves
        # differ most between sizes), then all
        body = [n for n in wanted if n in ("hem", "fold", "neck")]
        for names, dist in zip((body, wanted, wanted), s.label_distance, strict=True):
            label = label_segments(X, self.openings, [*names, "skirt_top"], seg_a, seg_b, dist)
            segs = {n: (seg_a[label == i], seg_b[label == i]) for i, n in enumerate(names)}
            names = [n for n in names if len(segs[n][0]) >= s.min_opening_segments]
            idx = np.concatenate([self.openings[n] for n in names])
            for _ in range(s.affine_iterations):
                q = np.concatenate([closest_on_segments(X[self.openings[n]], *segs[n]) for n in names])
                ok = np.linalg.norm(q - X[idx], axis=1) <= dist
                M, *_ = np.linalg.lstsq(A_all[idx[ok]], q[ok], rcond=None)
                X = A_all @ M
        for need in ("hem", "fold", "neck"):
            if need in wanted and need not in names:
                raise CorrespondError(
                    f"no scan boundary lies along the {need} opening (a kimono has hem, fold and neckline)"
                )
        parts = [self.openings[n] for n in names]
        # the ends of slit-like openings and the V of the neckline: points that
        # stop the surface sliding along a loop
        c_idx, c_pos = [], []
        for n in names:
            P = segs[n][0]
            for d in OPENING_CORNERS.get(n, ()):
                c_idx.append(self.openings[n][np.argmax(self.V[self.openings[n]] @ d)])
                c_pos.append(P[np.argmax(P @ d)])
        c_idx = np.array(c_idx, dtype=np.int64)
        c_pos = np.array(c_pos).reshape(-1, 3)
        lm_idx = np.concatenate([*parts, c_idx])
        lm_w = np.r_[
            np.full(len(lm_idx) - len(c_idx), s.landmark_weight), np.full(len(c_idx), s.corner_weight)
        ]

        def landmarks(X, reject):
            """Targets of the landmark rows; a loop vertex with no scan boundary
            within ``reject`` is pulled to where it is."""
            out = []
            for i, n in zip(parts, names, strict=True):
                q = closest_on_segments(X[i], *segs[n])
                far = np.linalg.norm(q - X[i], axis=1) > reject
                q[far] = X[i][far]
                out.append(q)
            return np.concatenate([*out, c_pos])

        # sizes differ anisotropically (taller is not wider): the ASAP term keeps
        # the affine start's stretch and only penalises what is beyond
        rest = self._rest(X if s.affine_rest else self.V)
        scene = o3d.t.geometry.RaycastingScene()
        scene.add_triangles(o3d.core.Tensor(V.astype(np.float32)), o3d.core.Tensor(F.astype(np.uint32)))
        n = len(X)
        S = sp.csr_matrix((np.ones(len(lm_idx)), (np.arange(len(lm_idx)), lm_idx)), shape=(len(lm_idx), n))
        StWS = (S.T @ sp.diags(lm_w) @ S).tocsc()
        eye = sp.identity(n, format="csc")
        for ws, reject in zip(s.stiffness, s.reject, strict=True):
            lu = splu((ws * self.L + eye + StWS).tocsc())
            for _ in range(s.iterations):
                ans = scene.compute_closest_points(o3d.core.Tensor(X.astype(np.float32)))
                C = ans["points"].numpy().astype(float)
                Nsc = ans["primitive_normals"].numpy().astype(float)
                Nt = self.vertex_normals(X)
                d = C - X
                dist = np.linalg.norm(d, axis=1)
                ok = (dist <= reject) & (np.einsum("ij,ij->i", Nt, Nsc) > s.normal_dot)
                dn = np.einsum("ij,ij->i", d, Nsc)[:, None] * Nsc
                target = X + dn + s.tangential * (d - dn)
                target[~ok] = X[~ok]
                rhs = ws * self._asap_rhs(X, *rest) + target + S.T @ (lm_w[:, None] * landmarks(X, reject))
                X = lu.solve(rhs)
        ans = scene.compute_closest_points(o3d.core.Tensor(X.astype(np.float32)))
        dist = np.linalg.norm(ans["points"].numpy() - X, axis=1)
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
            "landmarks": int(len(lm_idx)),
            "surface_distance_cm": _stats(dist),
            "edge_stretch": _edge_stretch(self.V, X, self.F),
        }
        return X, figures


def _stats(x: np.ndarray) -> dict:
    return {"mean": float(x.mean()), "p95": float(np.percentile(x, 95)), "max": float(x.max())}


def _edge_stretch(V0: np.ndarray, X: np.ndarray, F: np.ndarray) -> dict:
    """Length ratio of every template edge, corresponded / template."""
    E = np.unique(np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1), axis=0)
    r = np.linalg.norm(X[E[:, 0]] - X[E[:, 1]], axis=1) / np.linalg.norm(V0[E[:, 0]] - V0[E[:, 1]], axis=1)
    p5, med, p95 = np.percentile(r, [5, 50, 95])
    return {"p5": float(p5), "median": float(med), "p95": float(p95)}


def correspond(template_V, template_F, face_part, part_names, V, F, *, settings=None):
    """One call: the template's vertices ((n, 3), cm) on scan ``V``, ``F`` and the figures."""
    return Corresponder(template_V, template_F, face_part, part_names, settings=settings).fit(V, F)


def run(registered_ply, template_dir, out_ply, out_json, **settings) -> dict:
    """Stage ``correspond_scan``: registered scan (cm, template frame) -> the
    template's vertices on it (PLY in the template's vertex order, cm) + figures JSON.

    Raises :class:`CorrespondError` naming the file when an opening is missing
    or the fit stays far from the scan; nothing is written then.
    """
    from pathlib import Path  # noqa: PLC0415

    from .io import round_floats, write_json, write_ply  # noqa: PLC0415
    from .manifest import load_ply  # noqa: PLC0415

    _, V, F = load_ply(registered_ply, CorrespondError)
    with np.load(Path(template_dir) / "template.npz") as t:
        TV, TF, fp, names = t["V"], t["F"], t["face_part"], [str(p) for p in t["part_names"]]
    max_mean = settings.pop("max_surface_distance", 0.5)
    try:
        X, fig = correspond(TV, TF, fp, names, V, F, settings=CorrespondSettings(**settings))
    except CorrespondError as exc:
        raise CorrespondError(f"{registered_ply}: {exc}") from None
    if fig["surface_distance_cm"]["mean"] > max_mean:
        raise CorrespondError(
            f"{registered_ply}: the fitted template stays {fig['surface_distance_cm']['mean']:.2f} cm "
            f"from the scan on average (at most {max_mean} cm): not this garment"
        )
    fig["unit"] = "cm"
    fig["vertices"] = int(len(X))
    # float32 on disk, like every PLY here; rounded so that reruns are byte-identical
    write_ply(out_ply, np.round(X, 5), TF, comment="corresponded: template topology on the scan; units: cm")
    write_json(out_json, round_floats(fig, 6))
    return fig
