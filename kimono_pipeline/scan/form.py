"""The dress form and the set-up found by shape: what ``clean`` removes without colours.

A kimono on a dress form, scanned, shows besides the garment: the form's neck above
the collar, its hands beyond the cuffs, its stand below the hem, the floor or a
turntable under it, and whatever else stood in the room. Each is told here from the
geometry of a kimono on a stand, in the scan's own frame turned upright (cm, +Y up):

- **far**: connected components whose nearest vertex lies farther than
  ``far_distance`` from the main component (the one with the most faces),
  whatever their size;
- **floor**: planes perpendicular to up at the bottom (a spike of the height
  histogram, refined by a least-squares plane), and all below them;
- **stand**: all below the hem (the lowest height of the skirt's wall);
- **neck**: a vertical cylinder fitted above the collar, with its lower cap;
- **hands**: all beyond the sleeves' outer edges (a line fitted along each edge).

The up axis is meta.yaml's ``up`` or :func:`~kimono_pipeline.scan.register.detect_up`'s,
refined by the skirt's wall (its normals are horizontal). Every threshold is a
:class:`~kimono_pipeline.scan.clean.CleanSettings` field. No truth is read.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..mesh.topology import vertex_components, vertex_normals
from .files import UNIT_TO_CM, detect_unit
from .register import detect_up, up_rotation


def _rotation_to_y(u: np.ndarray) -> np.ndarray:
    """The smallest rotation taking unit vector ``u`` to +Y."""
    y = np.array([0.0, 1.0, 0.0])
    k = np.cross(u, y)
    s, c = np.linalg.norm(k), float(u @ y)
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    k = k / s
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + s * K + (1 - c) * K @ K


def far_components(V: np.ndarray, F: np.ndarray, alive: np.ndarray, distance: float) -> np.ndarray:
    """Vertices of components (of the faces among ``alive`` vertices) far from the main one.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    alive : (n,) bool
        The vertices still kept.
    distance : float
        In ``V``'s unit: a component whose nearest vertex is farther than this
        from the main component (the most faces) is far.

    Returns
    -------
    (n,) bool
        The far components' vertices.
    """
    Fa = F[alive[F].all(axis=1)]
    out = np.zeros(len(V), bool)
    if len(Fa) == 0:
        return out
    lab = vertex_components(Fa, len(V))
    faces = np.bincount(lab[Fa[:, 0]], minlength=lab.max() + 1)
    on = np.zeros(len(V), bool)
    on[Fa.ravel()] = True
    near = on & (lab == int(np.argmax(faces)))
    # single linkage: a component near a kept one is kept (a scan's garment may come in pieces)
    while True:
        others = on & ~near
        if not others.any():
            return out
        d, _ = cKDTree(V[near]).query(V[others], distance_upper_bound=distance)
        joined = np.unique(lab[others][np.isfinite(d)])
        if len(joined) == 0:
            break
        near |= on & np.isin(lab, joined)
    out[on & ~near] = True
    return out


def upright(V: np.ndarray, F: np.ndarray, alive: np.ndarray, unit: str | None, up: str | None, s) -> dict:
    """The scan turned upright, in cm: unit, up axis and the skirt's tilt.

    Returns
    -------
    dict
        ``P`` (n, 3) cm, +Y up; ``unit`` and ``up`` with their sources;
        ``tilt_deg`` (the skirt-wall refinement); ``told`` (False when the
        up axis was neither given nor clear from the shape: ``P`` is then None).
    """
    Va = V[alive]
    unit_source = "meta.yaml" if unit else "detected from the size"
    unit = unit or detect_unit(Va)
    scale = UNIT_TO_CM[unit]
    shape = detect_up(Va)
    out = {"unit": unit, "unit_source": unit_source, "up_shape_ratio": shape["ratio"]}
    if not up:
        told = shape["ratio"] >= s.min_up_ratio and shape["ratio"] >= s.min_up_margin * shape["next_ratio"]
        if not told:
            return {**out, "told": False, "up": None, "P": None}
    out["up_source"] = "meta.yaml" if up else "detected from the shape"
    up = up or shape["up"]
    P = np.asarray(V, float) @ up_rotation(up).T * scale
    # refine: the skirt's wall hangs plumb, so its normals are horizontal; up is the
    # direction they least vary along (the smallest eigenvector of their scatter)
    h = P[alive, 1]
    lo, hi = np.percentile(h, [0.5, 99.5])
    band = alive & (P[:, 1] > lo + 0.1 * (hi - lo)) & (P[:, 1] < lo + 0.4 * (hi - lo))
    Fa = F[alive[F].all(axis=1)]
    N = vertex_normals(P, Fa)[band]
    N = N[np.isfinite(N).all(axis=1) & (np.linalg.norm(N, axis=1) > 0.5)]
    tilt = 0.0
    if len(N) >= 100:
        w, E = np.linalg.eigh(N.T @ N)
        u = E[:, 0] * np.sign(E[1, 0] or 1.0)
        tilt = float(np.degrees(np.arccos(np.clip(u[1], -1, 1))))
        if tilt <= s.max_wall_tilt_deg:
            P = P @ _rotation_to_y(u).T
        else:
            tilt = 0.0
    return {**out, "told": True, "up": up, "tilt_deg": tilt, "P": P}


def floor_planes(P: np.ndarray, F: np.ndarray, alive: np.ndarray, s) -> tuple[np.ndarray, list]:
    """Floor or turntable planes at the bottom, and all below them.

    A plane perpendicular to up is a height bin of ``floor_bin`` in the bottom
    tenth that holds at least ``floor_min_area`` of level faces (normals within
    18 degrees of up). Measured by area, not by vertex counts, it does not depend
    on how densely or in what rows the scanner meshed the skirt. The level faces'
    vertices within 1 cm of the bin give a least-squares plane; the points within
    ``floor_distance`` of it, and all below it, are removed. Repeated up to
    ``max_floor_planes`` times.

    Returns
    -------
    removed : (n,) bool
    planes : list of dict
        ``height_cm``, ``tilt_deg``, ``area_cm2`` (of the level faces in its bin)
        and ``vertices`` (removed) per plane found.
    """
    removed = np.zeros(len(P), bool)
    planes = []
    for _ in range(s.max_floor_planes):
        a = alive & ~removed
        h = P[a, 1]
        Fa = F[a[F].all(axis=1)]
        if len(h) < 100 or not len(Fa):
            break
        lo, hi = np.percentile(h, [0.5, 99.5])
        n = np.cross(P[Fa[:, 1]] - P[Fa[:, 0]], P[Fa[:, 2]] - P[Fa[:, 0]])
        area = 0.5 * np.linalg.norm(n, axis=1)
        level = np.abs(n[:, 1]) > 0.95 * np.maximum(2.0 * area, 1e-12)
        fh = P[Fa].mean(axis=1)[:, 1]
        edges = np.arange(h.min(), lo + 0.1 * (hi - lo) + s.floor_bin, s.floor_bin)
        if len(edges) < 2:
            break
        A, _ = np.histogram(fh[level], edges, weights=area[level])
        k = int(np.argmax(A))
        if A[k] < s.floor_min_area:
            break
        mid = 0.5 * (edges[k] + edges[k + 1])
        on = np.unique(Fa[level & (np.abs(fh - mid) < 1.0)])
        c = P[on].mean(axis=0)
        nrm = np.linalg.svd(P[on] - c, full_matrices=False)[2][2]
        nrm = nrm * np.sign(nrm[1] or 1.0)
        tilt = float(np.degrees(np.arccos(np.clip(nrm[1], -1, 1))))
        if tilt > s.max_wall_tilt_deg:
            break
        idx = np.flatnonzero(a)
        hit = idx[(P[idx] - c) @ nrm < s.floor_distance]
        removed[hit] = True
        planes.append(
            {"height_cm": float(c[1]), "tilt_deg": tilt, "area_cm2": float(A[k]), "vertices": int(len(hit))}
        )
    return removed, planes


def below_hem(P: np.ndarray, N: np.ndarray, alive: np.ndarray, s) -> tuple[np.ndarray, float | None]:
    """The stand (and anything else) below the hem.

    The skirt's wall: the points whose horizontal position lies within
    ``hem_wall_distance`` of the skirt's section at 10-15 % of the height and
    whose normal is within 60 degrees of horizontal. Around the skirt's axis it
    covers every one of ``hem_sectors`` angular sectors; the top rim of the
    stand's base, near the wall too, shows only where it pokes out from under
    the skirt. The hem is the lowest point of the lowest ``hem_bin`` height bin
    whose wall points cover ``hem_coverage`` of the sectors; all below
    ``hem - stand_margin`` goes.

    Returns
    -------
    removed : (n,) bool
    hem : float or None
        cm, upright frame (None: no wall found).
    """
    removed = np.zeros(len(P), bool)
    h = P[:, 1]
    lo, hi = np.percentile(h[alive], [0.5, 99.5])
    ref = alive & (h > lo + 0.10 * (hi - lo)) & (h < lo + 0.15 * (hi - lo))
    low = alive & (h <= lo + 0.15 * (hi - lo))
    if ref.sum() < 50:
        return removed, None
    d, _ = cKDTree(P[ref][:, [0, 2]]).query(P[low][:, [0, 2]])
    W = P[low][(d < s.hem_wall_distance) & (np.abs(N[low, 1]) < 0.87)]
    if len(W) < 50:
        return removed, None
    c = P[ref][:, [0, 2]].mean(axis=0)
    sector = (
        np.floor((np.arctan2(W[:, 2] - c[1], W[:, 0] - c[0]) + np.pi) / (2 * np.pi) * s.hem_sectors).astype(
            int
        )
        % s.hem_sectors
    )
    b = np.floor((W[:, 1] - W[:, 1].min()) / s.hem_bin).astype(int)
    occ = np.zeros((b.max() + 1, s.hem_sectors), bool)
    occ[b, sector] = True
    full = np.flatnonzero(occ.sum(axis=1) >= s.hem_coverage * s.hem_sectors)
    if len(full) == 0:
        return removed, None
    hem = float(W[b == full[0], 1].min())
    removed = alive & (h < hem - s.stand_margin)
    return removed, hem


def neck(P: np.ndarray, alive: np.ndarray, s) -> tuple[np.ndarray, dict | None]:
    """The dress form's neck: a vertical cylinder above the collar, with its lower cap.

    A circle fitted (least squares) to the points ``neck_slab`` below the top
    is the neck if its radius lies in ``neck_radius`` and ``neck_fit_share`` of
    the slab's points lie within ``neck_margin`` of it. The collar's top is the
    highest point more than ``neck_collar_gap`` outside the circle (within 3
    radii of the axis); the cylinder's lower end, from the points inside it
    below the collar, as a sphere's centre. Removed: all above the collar
    within 3 radii of the axis, and all within ``neck_margin`` of the cylinder
    and its cap.

    Returns
    -------
    removed : (n,) bool
    found : dict or None
        ``radius_cm``, ``axis_xz``, ``collar_top_cm``, ``base_cm``.
    """
    removed = np.zeros(len(P), bool)
    idx = np.flatnonzero(alive)
    Q = P[idx]
    top = float(np.quantile(Q[:, 1], 0.9999))
    slab = (Q[:, 1] > top - s.neck_slab[1]) & (Q[:, 1] < top - s.neck_slab[0])
    if slab.sum() < 50:
        return removed, None
    x, z = Q[slab, 0], Q[slab, 2]
    A = np.c_[2 * x, 2 * z, np.ones_like(x)]
    (a, b, c), *_ = np.linalg.lstsq(A, x**2 + z**2, rcond=None)
    r = float(np.sqrt(max(c + a * a + b * b, 0.0)))
    d = np.hypot(Q[:, 0] - a, Q[:, 2] - b)
    share = float((np.abs(d[slab] - r) < s.neck_margin).mean())
    if not (s.neck_radius[0] <= r <= s.neck_radius[1]) or share < s.neck_fit_share:
        return removed, None
    outside = (d > r + s.neck_collar_gap) & (d < 3 * r)
    if not outside.any():
        return removed, None
    collar = float(np.sort(Q[outside, 1])[-min(5, outside.sum())])
    inner = (d < r - 0.5) & (Q[:, 1] < collar)
    base = collar
    if inner.sum() >= 10:
        base = float(np.median(Q[inner, 1] + np.sqrt(r * r - d[inner] ** 2)))
    dy = np.maximum(base - Q[:, 1], 0.0)
    hit = ((Q[:, 1] > collar) & (d < 3 * r)) | (np.hypot(d, dy) < r + s.neck_margin)
    removed[idx[hit]] = True
    return removed, {
        "radius_cm": r,
        "axis_xz": [float(a), float(b)],
        "collar_top_cm": collar,
        "base_cm": base,
    }


def hands(P: np.ndarray, alive: np.ndarray, s) -> tuple[np.ndarray, list]:
    """The dress form's hands: all beyond the sleeves' outer edges.

    The left-right axis is the main axis of the horizontal positions at 60-90 %
    of the height (the sleeves). On each side, over the outer 40 % of the span,
    the outermost point of every 1 cm height bin traces the sleeve's outer edge;
    a line fitted to those (least squares, bins more than ``hand_fit_tol`` off
    dropped, three times) is the edge, and all more than ``hand_margin`` beyond
    it goes.

    Returns
    -------
    removed : (n,) bool
    edges : list of dict
        Per side: ``side``, ``edge_cm`` (the line's offset along the axis at the
        sleeve's middle height), ``slope``, ``vertices``.
    """
    removed = np.zeros(len(P), bool)
    idx = np.flatnonzero(alive)
    Q = P[idx]
    h = Q[:, 1]
    lo, hi = np.percentile(h, [0.5, 99.5])
    band = (h > lo + 0.6 * (hi - lo)) & (h < lo + 0.9 * (hi - lo))
    if band.sum() < 100:
        return removed, []
    XZ = Q[:, [0, 2]]
    c = XZ[band].mean(axis=0)
    axis = np.linalg.svd(XZ[band] - c, full_matrices=False)[2][0]
    axis = axis * np.sign(axis[np.argmax(np.abs(axis))])
    u_all = (XZ - c) @ axis
    ulo, uhi = np.percentile(u_all[band], [1.0, 99.0])
    mid_u = 0.5 * (ulo + uhi)
    out = []
    for sign in (1.0, -1.0):
        u = sign * (u_all - mid_u)
        half = 0.5 * (uhi - ulo)
        outer = (u > 0.6 * half) & (h > lo + 0.3 * (hi - lo))
        if outer.sum() < 50:
            continue
        b = np.floor(h[outer]).astype(int)
        b0 = b.min()
        e = np.full(b.max() - b0 + 1, -np.inf)
        np.maximum.at(e, b - b0, u[outer])
        hb = np.arange(len(e)) + b0 + 0.5
        ok = np.isfinite(e)
        if ok.sum() < 10:
            continue
        # Siegel's repeated median (robust to the hand, the sleeve's rounded corner and
        # its top edge: up to half the bins), then least squares on the bins near it
        x, y = hb[ok], e[ok]
        with np.errstate(divide="ignore", invalid="ignore"):
            slopes = (y[None, :] - y[:, None]) / (x[None, :] - x[:, None])
        np.fill_diagonal(slopes, np.nan)
        slope = float(np.median(np.nanmedian(slopes, axis=1)))
        coef = np.array([slope, float(np.median(y - slope * x))])
        fit = ok & (np.abs(e - np.polyval(coef, hb)) < s.hand_fit_tol)
        if fit.sum() >= 10:
            coef = np.polyfit(hb[fit], e[fit], 1)
        # only where the edge sticks out (the hand), with the bins beside
        bump = ok & (e - np.polyval(coef, hb) > s.hand_bump)
        bump = bump | np.r_[bump[1:], False] | np.r_[False, bump[:-1]]
        beyond = np.zeros(len(Q), bool)
        beyond[outer] = bump[b - b0] & (u[outer] > np.polyval(coef, h[outer]) + s.hand_margin)
        removed[idx[beyond]] = True
        out.append(
            {
                "side": "+" if sign > 0 else "-",
                "edge_cm": float(np.polyval(coef, np.median(hb[fit]) if fit.any() else hb.mean())),
                "slope": float(coef[0]),
                "vertices": int(beyond.sum()),
            }
        )
    return removed, out


def shape_steps(V: np.ndarray, F: np.ndarray, alive: np.ndarray, unit, up, s) -> tuple[dict, dict]:
    """Every shape step on a scan, in order: far, floor, stand, neck, hands.

    Parameters
    ----------
    V : (n, 3) float
        The scan's vertices, file unit.
    F : (m, 3) int
    alive : (n,) bool
        The vertices the earlier steps kept.
    unit, up : str or None
        meta.yaml's ``units`` and ``up``.
    s : CleanSettings

    Returns
    -------
    masks : dict
        ``{step: (n,) bool}`` of the vertices each step removes (disjoint, in order).
    info : dict
        The frame (``unit``, ``up``, their sources, ``tilt_deg``) and what each
        step found (``floor_planes``, ``hem_cm``, ``neck``, ``sleeve_edges``).
    """
    alive = alive.copy()
    masks = {}
    scale_guess = UNIT_TO_CM[unit or detect_unit(V[alive])]
    masks["far"] = far_components(V, F, alive, s.far_distance / scale_guess)
    alive &= ~masks["far"]
    fr = upright(V, F, alive, unit, up, s)
    info = {k: v for k, v in fr.items() if k != "P"}
    if not fr["told"]:
        info["skipped"] = "the up axis is neither in meta.yaml nor clear from the shape"
        return masks, info
    P = fr["P"]
    masks["floor"], info["floor_planes"] = floor_planes(P, F, alive, s)
    alive &= ~masks["floor"]
    N = vertex_normals(P, F[alive[F].all(axis=1)])
    masks["stand"], info["hem_cm"] = below_hem(P, N, alive, s)
    alive &= ~masks["stand"]
    masks["neck"], info["neck"] = neck(P, alive, s)
    alive &= ~masks["neck"]
    masks["hands"], info["sleeve_edges"] = hands(P, alive, s)
    return masks, info
