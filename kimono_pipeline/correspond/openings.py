"""The garment's openings: the template's boundary loops named by the parts
they border, and the scan's boundary cut into labelled segments."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..errors import CorrespondError
from ..mesh.topology import boundary_loops, vertex_components, vertex_normals


def loop_length(P: np.ndarray) -> float:
    """Length of a closed polyline.

    Parameters
    ----------
    P : (k, 3) float
        Its vertices in order, cm; the last joins the first.

    Returns
    -------
    float
        cm.
    """
    return float(np.linalg.norm(P - np.roll(P, -1, axis=0), axis=1).sum())


def template_openings(V: np.ndarray, F: np.ndarray, face_part: np.ndarray, part_names) -> dict:
    """Name the template's boundary loops by the parts they border.

    A loop on one sleeve only is its cuff (when longer than 10 cm: the rounded
    corner leaves no real opening), one on a sleeve and the body its underarm
    opening, the one on the ``tomoeri`` the neckline; of the three body loops
    the lowest is the hem, the one on the neckline's component the fold's edge,
    the other the skirt's top.

    Parameters
    ----------
    V : (n, 3) float
        Template vertices, cm, template frame (``sode_L`` on the +x side).
    F : (m, 3) int
        Faces.
    face_part : (m,) int
        Bolt piece of every face (index into ``part_names``).
    part_names : sequence of str
        The pieces' names (``sode_L``, ``sode_R``, ``tomoeri``, ...).

    Returns
    -------
    dict
        Name -> (k,) int, the loop's vertices in order, for the names of
        :data:`~kimono_pipeline.correspond.settings.OPENINGS` plus ``skirt_top``
        (hidden under the ohashori fold, so never a landmark).

    Raises
    ------
    CorrespondError
        A template without a neckline and three body loops, or whose fold edge
        and skirt top are not on the upper body and the skirt.
    """
    names = list(part_names)
    vpart = [set() for _ in range(len(V))]
    for k in range(3):
        for v, p in zip(F[:, k], face_part, strict=True):
            vpart[v].add(names[p])
    comp = vertex_components(F, len(V))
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


def smooth_loop(P: np.ndarray, sigma: float = 1.0) -> np.ndarray:
    """A closed polyline smoothed along its arc length.

    A scan's boundary zig-zags by a few mm where it was trimmed.

    Parameters
    ----------
    P : (k, 3) float
        The loop's vertices in order, cm.
    sigma : float
        cm: the Gaussian's sigma along the arc length.

    Returns
    -------
    (k, 3) float
        The smoothed vertices, cm.
    """
    seg = np.linalg.norm(P - np.roll(P, -1, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)[:-1]])
    total = seg.sum()
    d = np.abs(s[:, None] - s[None])
    d = np.minimum(d, total - d)
    W = np.exp(-0.5 * (d / sigma) ** 2) * seg[None]
    return (W @ P) / W.sum(axis=1, keepdims=True)


def loop_gaps(P: np.ndarray, *, window: float = 1.0, step: float = 0.1) -> np.ndarray:
    """Width of an opening at each vertex of its closed loop.

    The distance to the nearest point of the loop that runs the other way
    (tangents more than 120 deg apart), beyond ``window`` of arc length. On a
    slit it is the distance between its two edges; on a circle of radius r,
    sqrt(3) r.

    Parameters
    ----------
    P : (k, 3) float
        The loop's vertices in order, cm.
    window : float
        cm of arc length either side of a vertex that are not its other side.
    step : float
        cm: the loop is resampled at this arc-length step to find the nearest
        point.

    Returns
    -------
    (k,) float
        cm; inf where no point of the loop runs the other way.
    """
    Q = np.r_[P, P[:1]]
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(Q, axis=0), axis=1))]
    u = np.arange(0.0, s[-1], step)
    R = np.stack([np.interp(u, s, Q[:, a]) for a in range(3)], axis=1)

    def tangents(Y):
        t = np.roll(Y, -1, axis=0) - np.roll(Y, 1, axis=0)
        return t / np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-12)

    D = np.linalg.norm(P[:, None] - R[None], axis=2)
    arc = np.abs(s[:-1, None] - u[None])
    arc = np.minimum(arc, s[-1] - arc)
    D[(arc < window) | (tangents(P) @ tangents(R).T > -0.5)] = np.inf
    return D.min(axis=1)


def scan_boundary_segments(
    V: np.ndarray, F: np.ndarray, *, min_length: float, sigma: float, margin: float = 0.0, normals=None
):
    """The scan's boundary as segments, each loop smoothed and moved outward.

    Parameters
    ----------
    V : (k, 3) float
        Scan vertices, cm.
    F : (f, 3) int
        Scan faces.
    min_length : float
        cm: shorter boundary loops are left out.
    sigma : float
        cm: the loops' smoothing along their arc length (:func:`smooth_loop`).
    margin : float
        cm each loop is moved outward: across the loop, in the scan's tangent
        plane, away from the scanned surface.
    normals : (k, 3) float, optional
        The scan's unit vertex normals, when the caller has them (computed
        otherwise).

    Returns
    -------
    a, b : (s, 3) float
        Start and end of every segment, cm, loop after loop.

    Raises
    ------
    CorrespondError
        The scan has no boundary loop at least ``min_length`` long.
    """
    A, B = [], []
    if margin:
        N = vertex_normals(V, F) if normals is None else normals
        face_of = np.zeros(len(V), dtype=np.int64)
        face_of[F.ravel()] = np.repeat(np.arange(len(F)), 3)  # one face at each vertex
        inward = V[F].mean(axis=1)[face_of] - V  # (n, 3): into the surface at a boundary vertex
    for L in boundary_loops(F):
        P = V[L]
        if loop_length(P) >= min_length:
            P = smooth_loop(P, sigma)
            if margin:
                out = np.cross(np.roll(P, -1, axis=0) - np.roll(P, 1, axis=0), N[L])
                out /= np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-12)
                # the loop's direction fixes the side; the whole loop votes on it
                if np.einsum("ij,ij->", out, inward[L]) > 0:
                    out = -out
                P = P + margin * out
            A.append(P)
            B.append(np.roll(P, -1, axis=0))
    if not A:
        raise CorrespondError("the scan has no boundary: a kimono has open hem, cuffs and neckline")
    return np.concatenate(A), np.concatenate(B)


def label_segments(X, openings: dict, names, seg_a, seg_b, max_distance: float) -> np.ndarray:
    """Label every scan boundary segment with the nearest template opening.

    One scan loop may so serve several openings (a hole that reached the fold
    edge) and an opening may be only partly seen.

    Parameters
    ----------
    X : (n, 3) float
        The template's vertices where they are now, cm.
    openings : dict
        Opening name -> (k,) int loop vertices (:func:`template_openings`).
    names : sequence of str
        The openings to label with (keys of ``openings``).
    seg_a, seg_b : (s, 3) float
        The segments' ends, cm (:func:`scan_boundary_segments`).
    max_distance : float
        cm: a segment whose midpoint is farther than this from every loop
        vertex gets -1.

    Returns
    -------
    (s,) int
        Index into ``names`` of each segment's opening, or -1 (a hole).
    """

    pts = np.concatenate([X[openings[n]] for n in names])
    lab = np.concatenate([np.full(len(openings[n]), i) for i, n in enumerate(names)])
    d, j = cKDTree(pts).query(0.5 * (seg_a + seg_b))
    out = lab[j]
    out[d > max_distance] = -1
    return out


def opening_segments(A0, B0, A1, B1, label, names, *, margin: float, margins=()) -> dict:
    """Each opening's scan boundary segments, moved out by the opening's margin.

    Parameters
    ----------
    A0, B0 : (s, 3) float
        The segments' ends where the scan's boundary is, cm.
    A1, B1 : (s, 3) float
        The same moved 1 cm out (:func:`scan_boundary_segments` ``margin=1``).
    label : (s,) int
        Index into ``names`` of each segment's opening (others: none;
        :func:`label_segments`).
    names : sequence of str
        The openings.
    margin : float
        cm out for the openings ``margins`` does not name.
    margins : tuple of (str, float) or dict, optional
        (opening, cm) pairs: the openings' own margins.

    Returns
    -------
    dict
        Opening name -> ``(a, b)``, (s_i, 3) float each, cm.
    """
    own = dict(margins)
    out = {}
    for i, n in enumerate(names):
        on = np.asarray(label) == i
        m = own.get(n, margin)
        out[n] = (A0[on] + m * (A1[on] - A0[on]), B0[on] + m * (B1[on] - B0[on]))
    return out


def closest_on_segments(Q: np.ndarray, A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """The closest point to each query point on a set of segments.

    Parameters
    ----------
    Q : (q, 3) float
        Query points.
    A, B : (s, 3) float
        The segments' ends, ``A[i]``-``B[i]``.

    Returns
    -------
    (q, 3) float
        The closest point on any segment, in the units of the input.
    """
    e = B - A
    ee = np.maximum(np.einsum("ij,ij->i", e, e), 1e-12)
    w = np.clip(np.einsum("qkj,kj->qk", Q[:, None] - A[None], e) / ee, 0.0, 1.0)
    C = A[None] + w[..., None] * e[None]
    j = np.argmin(np.einsum("qkj,qkj->qk", Q[:, None] - C, Q[:, None] - C), axis=1)
    return C[np.arange(len(Q)), j]
