"""The bare dress form of a set-up, scanned on its own, removed from a kimono's scan.

A set-up may come with a scan of its dress form without the kimono (meta.yaml's
``dress_form:`` names its directory). What of the form shows in the kimono's scan (the
neck above the collar, the hands beyond the cuffs, the stand below the hem) lies on
that form scan once it is registered: it is removed without colours or shape rules.

Registration: both scans are turned upright (the kimono's by its ``up`` or its shape,
the form's by its meta.yaml's ``up``, else +Y) and put in cm; the form's top (the neck's
cap, the highest point of both) is put on the kimono scan's; then, for each of
``yaw_hypotheses`` start yaws about the vertical through it, point-to-point ICP of the
form onto the kimono scan (``max_corr``, then ``fine_corr``). The best share of form
points that find a kimono-scan point within ``fine_corr`` wins; the hands, far from the
axis, tell the yaw. Units: cm inside; the masks index the kimono scan's vertices.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..errors import ManifestError
from .files import UNIT_TO_CM, detect_unit
from .register import detect_up, up_rotation, yaw_rotation


@dataclass(frozen=True)
class FormSettings:
    """Dress-form removal settings (lengths in cm).

    Parameters
    ----------
    distance : float
        Kimono-scan vertices within this of the registered form scan's vertices go.
    yaw_hypotheses : int
    max_corr, fine_corr : float
        Correspondence distances of the coarse and the final ICP.
    coarse_voxel, fine_voxel : float
        Voxel sizes the scans are sampled with for the start yaws' ICP and the
        final one.
    min_fitness, max_rmse : float
        Least share of the form's points on the kimono scan (within ``fine_corr``)
        and largest RMS distance of those, cm, for the form to count as registered;
        else the scan is refused. On base_9AR its own form: 0.48 and 0.17 cm (the
        kimono hides the torso and most of the stand); the form of tall_9AT's or
        petite_7AP's set-up (its hands elsewhere): 0.33 / 0.32 and 0.39 / 0.28.
    """

    distance: float = 0.5
    yaw_hypotheses: int = 12
    max_corr: float = 3.0
    fine_corr: float = 0.5
    coarse_voxel: float = 1.0
    fine_voxel: float = 0.3
    min_fitness: float = 0.42
    max_rmse: float = 0.25


def register_form(P: np.ndarray, Q: np.ndarray, settings: FormSettings | None = None) -> dict:
    """The rigid transform putting the form scan ``Q`` onto the kimono scan ``P``.

    Parameters
    ----------
    P : (n, 3) float
        The kimono scan, upright, cm.
    Q : (k, 3) float
        The form scan, upright, cm.
    settings : FormSettings, optional

    Returns
    -------
    dict
        ``R`` (3, 3), ``t`` (3,) (``Q @ R.T + t`` lies on ``P``), ``fitness`` (share
        of form points within ``fine_corr`` of the kimono scan), ``rmse_cm`` (theirs),
        ``yaw_deg``, ``hypotheses_fitness`` (per start yaw, coarse: the share within
        twice ``coarse_voxel``).
    """
    import open3d as o3d  # noqa: PLC0415 (heavy)

    s = settings or FormSettings()
    reg = o3d.pipelines.registration

    def cloud(X, voxel):
        return o3d.geometry.PointCloud(o3d.utility.Vector3dVector(X)).voxel_down_sample(voxel)

    tgt_c, src_c = cloud(P, s.coarse_voxel), cloud(Q, s.coarse_voxel)
    top_p = P[P[:, 1] >= np.percentile(P[:, 1], 99.9)].mean(axis=0)
    top_q = Q[Q[:, 1] >= np.percentile(Q[:, 1], 99.9)].mean(axis=0)
    p2p = reg.TransformationEstimationPointToPoint()
    crit = reg.ICPConvergenceCriteria(max_iteration=40)
    best = None
    hyps = []
    for k in range(s.yaw_hypotheses):
        R = yaw_rotation(2 * np.pi * k / s.yaw_hypotheses)
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = top_p - R @ top_q
        r = reg.registration_icp(src_c, tgt_c, s.max_corr, T, p2p, crit)
        r = reg.registration_icp(src_c, tgt_c, 2.0 * s.coarse_voxel, r.transformation, p2p, crit)
        hyps.append(round(float(r.fitness), 4))
        key = (round(r.fitness, 4), -r.inlier_rmse, -k)
        if best is None or key > best[0]:
            best = (key, r)
    tgt, src = cloud(P, s.fine_voxel), cloud(Q, s.fine_voxel)
    r = reg.registration_icp(src, tgt, s.fine_corr, best[1].transformation, p2p, crit)
    # rounded: open3d's parallel sums differ in the last bits from run to run
    T = np.round(np.array(r.transformation), 9)
    return {
        "R": T[:3, :3],
        "t": T[:3, 3],
        "fitness": round(float(r.fitness), 6),
        "rmse_cm": round(float(r.inlier_rmse), 6),
        "yaw_deg": round(float(np.degrees(np.arctan2(T[0, 2], T[0, 0]))), 6),
        "hypotheses_fitness": hyps,
    }


def form_mask(
    V: np.ndarray,
    unit: str | None,
    up: str | None,
    form_V: np.ndarray,
    form_unit: str | None,
    form_up: str | None,
    *,
    alive: np.ndarray | None = None,
    settings: FormSettings | None = None,
    where: str = "dress_form",
) -> tuple[np.ndarray, dict]:
    """The kimono-scan vertices that lie on the registered form scan.

    Parameters
    ----------
    V : (n, 3) float
        The kimono scan, its file's unit and frame.
    unit, up : str or None
        Its meta.yaml's ``units`` and ``up`` (None: told from the size and shape).
    form_V : (k, 3) float
        The form scan, its file's unit and frame.
    form_unit, form_up : str or None
        The form's meta.yaml's ``units`` (None: told from the size) and ``up``
        (None: +Y).
    alive : (n,) bool, optional
        The vertices still in the scan (the registration uses only these).
    settings : FormSettings, optional
    where : str
        Names the form in errors.

    Returns
    -------
    removed : (n,) bool
    info : dict
        ``fitness``, ``rmse_cm``, ``yaw_deg`` of the registration and
        ``vertices_removed``.

    Raises
    ------
    ManifestError
        When the form scan does not register onto the kimono scan (``fitness``
        below ``min_fitness`` or ``rmse_cm`` above ``max_rmse``), naming ``where``.
    """
    s = settings or FormSettings()
    alive = np.ones(len(V), bool) if alive is None else alive
    scale = UNIT_TO_CM[unit or detect_unit(V[alive])]
    up = up or detect_up(V[alive])["up"]
    P = np.asarray(V, float) @ up_rotation(up).T * scale
    Q = (
        np.asarray(form_V, float)
        @ up_rotation(form_up or "+y").T
        * UNIT_TO_CM[form_unit or detect_unit(form_V)]
    )
    r = register_form(P[alive], Q, s)
    if r["fitness"] < s.min_fitness or r["rmse_cm"] > s.max_rmse:
        raise ManifestError(
            f"{where}: the dress form's scan does not register onto the kimono's: {r['fitness']:.2f} of "
            f"its points lie on it (need >= {s.min_fitness:g}), {r['rmse_cm']:.2f} cm apart (need <= "
            f"{s.max_rmse:g}); is it this set-up's form, with its up:?"
        )
    d, _ = cKDTree(Q @ r["R"].T + r["t"]).query(P, distance_upper_bound=s.distance)
    removed = alive & np.isfinite(d)
    info = {k: r[k] for k in ("fitness", "rmse_cm", "yaw_deg", "hypotheses_fitness")}
    info["vertices_removed"] = int(removed.sum())
    return removed, info
