"""Register a scan into the template frame and unit (a similarity; scale = unit only).

Uses only what a real scan offers (docs/design.md, "Frames and comparisons"): the
upright axis (the scanner tilts by a few degrees at most), the hem (worn just
above the floor, so at the same height for every size), the back's left-right
symmetry, and the garment's shape. It expects a cleaned scan (``clean_scan``: no
stand below the hem). Yaw is unknown: several yaw hypotheses are each refined by
rigid point-to-plane ICP against points sampled on the base template; the best
fitness (then RMSE) wins and a robust (Tukey) ICP refines it. ICP slides a kimono
of another size to overlap the base template, so the height is then set by the
hem line (the open bottom boundary, weighted by length) and x by the mirror
symmetry of the back: features of the whole garment that a disc under the stand,
a stray object or a missing sleeve bottom barely move, unlike extreme points.
The figures are measured on that final pose. The scale is the unit conversion and
is never fitted, because a kimono of another size must keep its size.

Units: the result maps scan coordinates (the unit of meta.yaml) to template
centimetres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..config import scan_mesh_path
from ..errors import RegistrationError
from ..io import load_template, round_floats, write_json, write_ply
from ..mesh.topology import vertex_components
from .files import UNIT_TO_CM, detect_unit, load_scan


@dataclass(frozen=True)
class RegisterSettings:
    """Registration settings (config.yaml ``register:``).

    Parameters
    ----------
    voxel : float
        Voxel size the scan is downsampled with for ICP, cm.
    yaw_hypotheses : int
        Start yaws, evenly spaced over the full turn.
    max_corr, fine_corr : float
        Correspondence distance of the coarse and of the final ICP, cm.
    tukey_k : float
        Scale of the Tukey loss of the robust refinement, cm.
    min_fitness : float
        Least fraction of scan samples with a template point within
        ``fine_corr`` for a plausible registration.
    max_rmse : float
        Largest inlier RMSE for a plausible registration, cm.
    hem_band : float
        Height above the lowest boundary in which boundary edges count as
        the hem line, cm (the hem is level within 1 cm on the shipped scans;
        the cuffs and the 身八つ口 lie 50 cm higher).
    mirror_radius : float
        A mirrored point of the back with no scan point within this distance
        is ignored by the symmetry estimate, cm (a hole, a missing sleeve).
    max_tilt_deg : float
        Largest angle between the scan's up axis (meta.yaml's ``up``, or the one
        :func:`detect_up` finds) and the registered kimono's: a kimono on a stand
        hangs plumb, so a larger tilt is a scan registered on its side or upside
        down.
    min_up_ratio : float
        Least width ratio of :func:`detect_up` for its axis to count as found.
    min_up_margin : float
        Least factor between the found axis's ratio and the next axis's.
    """

    voxel: float = 1.5  # cm, ICP sampling
    yaw_hypotheses: int = 12
    max_corr: float = 6.0  # cm, coarse ICP
    fine_corr: float = 2.0  # cm, final ICP
    tukey_k: float = 1.0  # cm
    hem_band: float = 8.0  # cm
    mirror_radius: float = 2.0  # cm
    min_fitness: float = 0.6
    max_rmse: float = 1.2  # cm
    max_tilt_deg: float = 20.0
    min_up_ratio: float = 1.8
    min_up_margin: float = 1.5


#: The axes meta.yaml's ``up`` may name, as unit vectors of the file's frame.
UP_AXES = {
    "+x": (1.0, 0.0, 0.0), "-x": (-1.0, 0.0, 0.0),
    "+y": (0.0, 1.0, 0.0), "-y": (0.0, -1.0, 0.0),
    "+z": (0.0, 0.0, 1.0), "-z": (0.0, 0.0, -1.0),
}  # fmt: skip


def up_rotation(up: str) -> np.ndarray:
    """The rotation taking a file's ``up`` axis to +Y (the template's up).

    Parameters
    ----------
    up : str
        One of :data:`UP_AXES`.

    Returns
    -------
    (3, 3) float
        A proper rotation (determinant 1), by 90 degrees about the axis
        ``up x Y`` (180 degrees about +X for ``-y``; the identity for ``+y``).
    """
    u = np.array(UP_AXES[up])
    y = np.array([0.0, 1.0, 0.0])
    if u @ y > 0.5:
        return np.eye(3)
    if u @ y < -0.5:
        return np.diag([1.0, -1.0, -1.0])
    k = np.cross(u, y)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + K + K @ K  # Rodrigues at 90 degrees


def _spread(Q: np.ndarray) -> float:
    """The 1-99 % extent of 2D points along their main axis (0 for too few)."""
    if len(Q) < 10:
        return 0.0
    Q = Q - Q.mean(axis=0)
    p = Q @ np.linalg.svd(Q, full_matrices=False)[2][0]
    lo, hi = np.percentile(p, [1.0, 99.0])
    return float(hi - lo)


def detect_up(V: np.ndarray) -> dict:
    """The up axis of a scanned kimono on a stand, from its shape alone.

    Sliced along its true up axis, a kimono is widest across the sleeves, in
    the upper part (60-90 % of its height), and narrower in the skirt (10-40 %):
    the width ratio is about 3-4 on the shipped scans, with or without the dress
    form. Along a wrong axis or sign the ratio is about 1 or below (a sleeve
    against the other sleeve, the front against the back, the skirt against the
    sleeves).

    Parameters
    ----------
    V : (n, 3) float
        The scan's vertices (any unit).

    Returns
    -------
    dict
        ``up`` (the best of ``+x -x +y -y +z -z``), ``ratio`` (its width ratio),
        ``next`` and ``next_ratio`` (the runner-up), and ``ratios`` per axis.
    """
    V = np.asarray(V, float)
    ratios = {}
    for k, name in enumerate("xyz"):
        h = V[:, k]
        lo, hi = np.percentile(h, [0.5, 99.5])
        t = (h - lo) / max(hi - lo, 1e-12)
        plane = V[:, [j for j in range(3) if j != k]]
        for sign, tt in (("+", t), ("-", 1.0 - t)):
            top = _spread(plane[(tt > 0.6) & (tt < 0.9)])
            bottom = _spread(plane[(tt > 0.1) & (tt < 0.4)])
            ratios[sign + name] = top / bottom if bottom > 0 else 0.0
    ranked = sorted(ratios, key=lambda a: (-ratios[a], a))
    return {
        "up": ranked[0],
        "ratio": ratios[ranked[0]],
        "next": ranked[1],
        "next_ratio": ratios[ranked[1]],
        "ratios": ratios,
    }


def hem_height(X: np.ndarray, F: np.ndarray, band: float, *, pieces: np.ndarray | None = None) -> float:
    """The height of a kimono's hem line: the length-weighted median height of its
    lowest boundary edges.

    Parameters
    ----------
    X : (n, 3) float
        Vertices, upright (+Y up), cm.
    F : (m, 3) int
        Triangles.
    band : float
        Boundary edges whose midpoints lie within this of the lowest one's count, cm.
    pieces : (n,) bool, optional
        The vertices of the garment's pieces: only faces of these count (a
        turntable's rim, a separate piece, is a boundary too).

    Returns
    -------
    float
        The height, cm; NaN for a mesh without boundary.

    Weighted by length, a dense scan's hem counts as much as a coarse one's, and a
    hole near the hem (a short loop) moves it little.
    """
    if pieces is not None:
        F = F[pieces[F].all(axis=1)]
    E = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    E, counts = np.unique(E, axis=0, return_counts=True)
    B = E[counts == 1]
    if not len(B):
        return float("nan")
    h = X[B, 1].mean(axis=1)
    w = np.linalg.norm(X[B[:, 0]] - X[B[:, 1]], axis=1)
    m = h <= h.min() + band
    h, w = h[m], w[m]
    order = np.argsort(h, kind="stable")
    cw = np.cumsum(w[order])
    return float(h[order][np.searchsorted(cw, 0.5 * cw[-1])])


def garment_pieces(X: np.ndarray, F: np.ndarray, template_points: np.ndarray, distance: float) -> np.ndarray:
    """The vertices of the connected pieces that lie on the template: those of which
    at least half the vertices have a template point within ``distance``.

    A scan of a kimono falls into a few pieces (the ohashori fold parts the skirt from
    the upper body); a turntable or a box left in lies mostly off the template.

    Parameters
    ----------
    X : (n, 3) float
        Vertices, rigidly aligned with the template, cm.
    F : (m, 3) int
    template_points : (k, 3) float
        Points on the template, cm.
    distance : float
        cm.

    Returns
    -------
    (n,) bool
    """

    comp = vertex_components(F, len(X))
    d, _ = cKDTree(template_points).query(X, distance_upper_bound=distance)
    share = np.bincount(comp, weights=np.isfinite(d)) / np.bincount(comp)
    return share[comp] >= 0.5


def mirror_offset(X: np.ndarray, N: np.ndarray, radius: float, iterations: int = 10) -> float:
    """The x of the plane the back of a kimono is mirror-symmetric about.

    The back (z below the median; +Z is the wearer's front) has one symmetry plane
    x = c, the centre-back seam; the fronts overlap left over right and are left
    out. Each iteration mirrors the back about x = c and moves c by half the
    point-to-plane least-squares x-offset of the mirrored points to their nearest
    back points (those within ``radius``): along the flat back panel a nearest
    point slides freely, so only the offsets along the normals (sleeves' ends,
    side seams, the curve of the back) say where the plane is.

    Parameters
    ----------
    X : (n, 3) float
        Points after a rigid alignment with the template (x = 0 its axis), cm.
    N : (n, 3) float
        Their unit normals.
    radius : float
        Mirrored points with no point within this are ignored, cm.
    iterations : int

    Returns
    -------
    float
        c, cm.
    """

    back = X[:, 2] < np.median(X[:, 2])
    B, NB = X[back], N[back]
    tree = cKDTree(B)
    c = 0.0
    for _ in range(iterations):
        Mi = B.copy()
        Mi[:, 0] = 2.0 * c - B[:, 0]
        d, j = tree.query(Mi, distance_upper_bound=radius)
        ok = np.isfinite(d)
        n = NB[j[ok]]
        den = float(np.sum(n[:, 0] ** 2))
        if den < 1e-9:
            break
        # min over delta of sum (n . (m + delta e_x - q))^2; mirrored points move 2x the plane
        delta = -float(np.sum(n[:, 0] * np.einsum("ij,ij->i", n, Mi[ok] - B[j[ok]]))) / den
        c += 0.5 * delta
        if abs(delta) < 1e-4:
            break
    return c


def yaw_rotation(a: float) -> np.ndarray:
    """(3, 3) float: the rotation by ``a`` radians about +Y (the up axis)."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def register(
    V: np.ndarray,
    F: np.ndarray,
    unit: str | None,
    template_V: np.ndarray,
    template_F: np.ndarray,
    *,
    up: str | None = None,
    settings: RegisterSettings | None = None,
) -> dict:
    """Similarity taking scan ``V`` ((n, 3), file unit) into the template frame (cm).

    Parameters
    ----------
    V : (n, 3) float
        The cleaned scan's vertices, in the file's unit.
    F : (m, 3) int
        Its triangles (the hem line is its lowest boundary).
    unit : str or None
        ``"mm"``, ``"cm"`` or ``"m"`` from meta.yaml; None: told from the size
        (:func:`~kimono_pipeline.scan.files.detect_unit`).
    template_V : (k, 3) float
        The base template's vertices, cm.
    template_F : (l, 3) int
        Its triangles.
    up : str, optional
        The file's up axis (meta.yaml's ``up``: ``"+x"`` ... ``"-z"``); None: the
        one :func:`detect_up` finds.
    settings : RegisterSettings, optional

    Returns
    -------
    dict
        ``matrix`` (4, 4) float, homogeneous scan coordinates (file unit) ->
        template cm; ``scale`` (cm per file unit); ``unit`` and ``unit_source``
        (``"meta.yaml"`` or ``"detected from the size"``); ``fitness`` and
        ``inlier_rmse_cm`` on the final pose (the share of the scan's samples
        with a template sample within ``fine_corr``, and their RMS distance);
        ``shift_cm`` (the (x, y) moves after ICP, by the back's symmetry and
        the hem line, which is set to the template's); ``yaw_deg`` and ``tilt_deg`` (of
        the scan's up axis), degrees; ``hypotheses``: per start yaw
        ``{"yaw0_deg", "fitness", "rmse"}``; ``up``, ``up_source``
        (``"meta.yaml"`` or ``"detected from the shape"``) and ``up_shape``
        (:func:`detect_up`'s axis and ratios).

    Raises
    ------
    RegistrationError
        Low fitness or high RMSE after the best hypothesis, a tilt beyond
        ``max_tilt_deg`` (naming the up axis used), an up axis that the shape
        cannot tell (without ``up``) or that contradicts ``up``, or a unit that
        is not mm, cm or m (or cannot be told from the size).
    """
    import open3d as o3d  # noqa: PLC0415 (heavy)

    s = settings or RegisterSettings()
    source_unit = "meta.yaml" if unit else "detected from the size"
    unit = unit or detect_unit(V)
    if unit not in UNIT_TO_CM:
        raise RegistrationError(f"unit {unit!r} is not mm, cm or m")
    scale = UNIT_TO_CM[unit]
    shape = detect_up(V)
    told = shape["ratio"] >= s.min_up_ratio and shape["ratio"] >= s.min_up_margin * shape["next_ratio"]
    said = f"{shape['up']} (width ratio {shape['ratio']:.2f}, next {shape['next']} {shape['next_ratio']:.2f})"
    if up and told and up != shape["up"]:
        raise RegistrationError(
            f"meta.yaml's up: {up} disagrees with the scan's shape, whose up axis is {said}; "
            "correct up: in meta.yaml"
        )
    if not up and not told:
        raise RegistrationError(
            f"the scan's up axis cannot be told from its shape (best {said}; need a width ratio "
            f">= {s.min_up_ratio:g} and {s.min_up_margin:g} x the next); set up: in meta.yaml "
            "(+x -x +y -y +z -z)"
        )
    up_source = "meta.yaml" if up else "detected from the shape"
    up = up or shape["up"]
    R_up = up_rotation(up)
    P = np.asarray(V, float) @ R_up.T * scale if up != "+y" else np.asarray(V, float) * scale
    # prior: up is the scan's +Y (tilt <= a few degrees); the hem is the lowest point
    floor = np.percentile(P[:, 1], 0.2)
    centre = np.array([np.median(P[:, 0]), floor, np.median(P[:, 2])])
    T0 = np.eye(4)
    T0[:3, 3] = -centre
    # deterministic target samples: the template's vertices and face centroids
    tpts = np.concatenate([template_V, template_V[template_F].mean(axis=1)])
    tgt = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(tpts))
    tgt.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=3.0, max_nn=30))
    src = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(P)).voxel_down_sample(s.voxel)
    src.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=3.0, max_nn=30))
    t_centre = np.array([0.0, 0.0, 0.0])  # template: axis at x = z = 0, floor at y = 0
    reg = o3d.pipelines.registration
    p2l = reg.TransformationEstimationPointToPlane()
    crit = reg.ICPConvergenceCriteria(max_iteration=40)
    best = None
    hyps = []
    for k in range(s.yaw_hypotheses):
        T = np.eye(4)
        T[:3, :3] = yaw_rotation(2 * np.pi * k / s.yaw_hypotheses)
        T[:3, 3] = t_centre
        init = T @ T0
        r = reg.registration_icp(src, tgt, s.max_corr, init, p2l, crit)
        r = reg.registration_icp(src, tgt, s.fine_corr, r.transformation, p2l, crit)
        hyps.append({"yaw0_deg": 360.0 * k / s.yaw_hypotheses, "fitness": r.fitness, "rmse": r.inlier_rmse})
        key = (round(r.fitness, 3), -r.inlier_rmse)
        if best is None or key > best[0]:
            best = (key, r)
    r = best[1]
    robust = reg.TransformationEstimationPointToPlane(reg.TukeyLoss(k=s.tukey_k))
    r = reg.registration_icp(src, tgt, s.fine_corr, r.transformation, robust, crit)
    hint = f" with the scan's up axis {up} ({up_source})"
    if r.fitness < s.min_fitness or r.inlier_rmse > s.max_rmse:
        raise RegistrationError(
            f"registration is implausible: fitness {r.fitness:.3f} (need >= {s.min_fitness}), "
            f"inlier RMSE {r.inlier_rmse:.2f} cm (need <= {s.max_rmse})"
            + (hint if up_source != "meta.yaml" else "")
        )
    T = np.array(r.transformation)
    # the voxel samples: equally dense for every scan
    S = np.asarray(src.points) @ T[:3, :3].T + T[:3, 3]
    dx = -mirror_offset(S, np.asarray(src.normals) @ T[:3, :3].T, s.mirror_radius)
    Q = P @ T[:3, :3].T + T[:3, 3]
    dy = hem_height(template_V, template_F, s.hem_band) - hem_height(
        Q, F, s.hem_band, pieces=garment_pieces(Q, F, tpts, s.max_corr)
    )
    if not np.isfinite(dy):
        raise RegistrationError("the scan has no open boundary, so no hem line to set its height by")
    T[0, 3] += dx
    T[1, 3] += dy
    final = reg.evaluate_registration(src, tgt, s.fine_corr, T)
    if final.fitness < s.min_fitness or final.inlier_rmse > s.max_rmse:
        raise RegistrationError(
            f"registration is implausible on the pose set by the hem and the symmetry (moved "
            f"x {dx:+.1f} cm, y {dy:+.1f} cm from ICP's): fitness {final.fitness:.3f} "
            f"(need >= {s.min_fitness}), inlier RMSE {final.inlier_rmse:.2f} cm (need <= {s.max_rmse})"
        )
    M = T @ np.diag([scale, scale, scale, 1.0])
    R = M[:3, :3] / scale
    t_up = R.T @ np.array([0.0, 1.0, 0.0])  # the template's up in the up-turned scan's coordinates
    tilt = float(np.degrees(np.arccos(np.clip(t_up[1] / np.linalg.norm(t_up), -1, 1))))
    if tilt > s.max_tilt_deg:
        raise RegistrationError(
            f"registration is implausible: tilt {tilt:.1f} deg (need <= {s.max_tilt_deg:g})" + hint
        )
    if up != "+y":
        R4 = np.eye(4)
        R4[:3, :3] = R_up
        M = M @ R4
        R = M[:3, :3] / scale
    return {
        "matrix": M,
        "scale": scale,
        "unit": unit,
        "unit_source": source_unit,
        "fitness": float(final.fitness),
        "inlier_rmse_cm": float(final.inlier_rmse),
        "shift_cm": [dx, dy],
        "yaw_deg": float(np.degrees(np.arctan2(R[0, 2], R[0, 0]))),
        "tilt_deg": tilt,
        "up": up,
        "up_source": up_source,
        "up_shape": {k: shape[k] for k in ("up", "ratio", "next", "next_ratio")},
        "hypotheses": hyps,
    }


def run(scan_dir, template_dir, out_ply, out_json, *, ply=None, **settings) -> dict:
    """Stage ``register_scan``: scan (file unit, any pose) -> template frame, cm.

    ``ply`` replaces ``scan_dir/scan.ply`` (the workflow passes the cleaned scan;
    the unit still comes from ``scan_dir/meta.yaml``).

    Parameters
    ----------
    scan_dir : str or path-like
    template_dir : str or path-like
        Holds the base template's ``template.npz``.
    out_ply, out_json : str or path-like
        Written: the registered scan (cm, template frame) and the figures.
    ply : str or path-like, optional
    **settings
        Fields of :class:`RegisterSettings`.

    Returns
    -------
    dict
        The figures of :func:`register` without ``matrix``, plus
        ``matrix_scan_to_template`` (4 x 4 nested list, rounded to 9 decimals)
        and ``unit_out`` (``"cm"``).

    Raises
    ------
    RegistrationError
        As :func:`register`, naming the scan file.
    ManifestError
        For a scan directory that :func:`~kimono_pipeline.scan.files.load_scan` refuses.
    InputError
        For a missing or incomplete template.
    """

    V, F, colors, meta = load_scan(scan_dir, ply)
    t = load_template(template_dir)
    TV, TF = t["V"], t["F"]
    try:
        r = register(
            V, F, meta.get("units"), TV, TF, up=meta.get("up"), settings=RegisterSettings(**settings)
        )
    except RegistrationError as exc:
        cleaned = f" (cleaned: {ply})" if ply is not None else ""
        raise RegistrationError(f"{scan_mesh_path(scan_dir, meta)}{cleaned}: {exc}") from None
    # rounded: open3d's parallel sums differ in the last bits from run to run
    M = np.round(r["matrix"], 9)
    Vt = V @ M[:3, :3].T + M[:3, 3]
    figures = {k: v for k, v in r.items() if k != "matrix"}
    figures["matrix_scan_to_template"] = M.tolist()
    figures["unit_out"] = "cm"
    write_ply(out_ply, Vt, F, colors, comment="registered scan; units: cm, template frame")
    write_json(out_json, round_floats(figures))
    return figures
