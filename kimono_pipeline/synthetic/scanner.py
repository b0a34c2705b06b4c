"""The virtual scanner: a generated kimono on its mannequin -> a raw scan.

What it imitates (docs/method/synthetic.md, docs/research/correspondence_spike.md): range images
from 16 viewpoints (8 around, 4 high, 4 low) with ~1 mm depth noise and
grazing-angle dropout, normals per view, screened Poisson (depth 8) trimmed by
density and by distance to the samples, vertex colours from the bolt texture,
a few floating fragments, millimetres and a random rigid pose. Only the cloth's
outer face returns light (the inner face of open single-layer cloth is not
reconstructed). Ground truth goes to ``truth/``; no pipeline stage reads it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from ..mesh.topology import vertex_normals
from ..tailoring.constants import MM_PER_CM
from ..texture.prints import bolt_color
from .mannequin import TURNTABLE_COLOR, build_mannequin, turntable


@dataclass(frozen=True)
class ScannerSettings:
    """Scanner settings (lengths in cm unless the name says mm).

    Parameters
    ----------
    width_px, height_px : int
        Size of each range image.
    fov_deg : float
        Field of view of each view, degrees.
    distance : float
        Distance of the eight views around the garment from its centre, cm
        (the high and low views stand at 0.8 and 0.85 of it).
    noise_mm : float
        Standard deviation of the depth noise along each ray, mm.
    grazing_cos : float
        Returns whose |cos| of the angle between ray and surface normal is at
        most this are dropped.
    voxel : float
        Voxel size of the merged samples' down-sampling, cm.
    poisson_depth : int
        Octree depth of the screened Poisson reconstruction.
    density_quantile : float
        Reconstructed vertices below this quantile of the Poisson density are removed.
    trim_distance : float
        Reconstructed vertices farther than this from every sample are removed, cm.
    fragments : int
        Floating fragments (small noisy patches near the garment) added.
    max_tilt_deg : float
        Largest tilt of the random scan pose, degrees (its yaw is uniform).
    max_offset_mm : float
        Largest offset of the random scan pose along x and z, mm (a quarter
        of it along y).
    target_vertices : int
        A reconstruction of more than twice this many triangles is decimated
        to twice this many.
    pattern : str
        The bolt print that colours the garment
        (:data:`~kimono_pipeline.texture.prints.PATTERNS`).
    rings : (int, int, int)
        Views around the garment at its mid height, high above it looking down,
        and low looking up (a handheld scan misses the low ring: no sleeve
        undersides).
    holes : int
        Regions of the garment that return nothing (dark or shiny cloth, a
        hand in the way): the returns within ``hole_radius`` of that many
        random garment points are dropped.
    hole_radius : float
        cm.
    turntable : bool
        The dress form's stand stands on a turntable disc, scanned with it
        (:func:`~kimono_pipeline.synthetic.mannequin.turntable`).
    """

    width_px: int = 480
    height_px: int = 640
    fov_deg: float = 42.0
    distance: float = 270.0
    noise_mm: float = 1.0
    grazing_cos: float = 0.12
    voxel: float = 0.3
    poisson_depth: int = 8
    density_quantile: float = 0.02
    trim_distance: float = 0.5
    fragments: int = 4
    max_tilt_deg: float = 5.0
    max_offset_mm: float = 600.0
    target_vertices: int = 62000
    pattern: str = "yagasuri"
    rings: tuple = (8, 4, 4)
    holes: int = 0
    hole_radius: float = 10.0
    turntable: bool = False


def _views(center: np.ndarray, s: ScannerSettings):
    around, high, low = s.rings
    eyes = []
    for k in range(around):
        a = 2 * np.pi * k / around
        eyes.append(center + [s.distance * np.sin(a), 0.0, s.distance * np.cos(a)])
    for k in range(high):
        a = 2 * np.pi * (k + 0.5) / high
        eyes.append(center + [0.8 * s.distance * np.sin(a), 110.0, 0.8 * s.distance * np.cos(a)])
    for k in range(low):
        a = 2 * np.pi * k / low + np.pi / 4
        eyes.append(np.array([0.85 * s.distance * np.sin(a), 15.0, 0.85 * s.distance * np.cos(a)]))
    return eyes


def _random_pose(rng: np.random.Generator, s: ScannerSettings):
    yaw = rng.uniform(0, 2 * np.pi)
    tilt = np.radians(rng.uniform(0, s.max_tilt_deg))
    axis_a = rng.uniform(0, 2 * np.pi)
    axis = np.array([np.cos(axis_a), 0.0, np.sin(axis_a)])

    def rot(axis, ang):
        axis = axis / np.linalg.norm(axis)
        K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        return np.eye(3) + np.sin(ang) * K + (1 - np.cos(ang)) * K @ K

    R = rot(axis, tilt) @ rot(np.array([0.0, 1.0, 0.0]), yaw)
    t = rng.uniform(-s.max_offset_mm, s.max_offset_mm, 3) * [1.0, 0.25, 1.0]
    return R, t


def _sample_colors(V: np.ndarray, F: np.ndarray, samples, k: int = 8) -> np.ndarray:
    """(n, 3) float colours of the reconstructed vertices ``V``: each takes the
    colour of its nearest range sample (``samples``, an open3d point cloud with
    normals and colours) facing its way, as a scanner projects its images onto
    the mesh. The Poisson reconstruction's own vertex colours lie about half a
    depth-8 cell off the geometry, so a colour cut between cloth and dress form
    would fall that far off the cloth's edge (docs/decisions.md)."""

    P = np.asarray(samples.points)
    Np = np.asarray(samples.normals)
    Cp = np.asarray(samples.colors)
    Nv = vertex_normals(V, F)
    _, j = cKDTree(P).query(V, k=k)
    facing = np.einsum("ikd,id->ik", Np[j], Nv) > 0.0
    first = np.where(facing.any(axis=1), facing.argmax(axis=1), 0)  # nearest facing, else nearest
    return Cp[j[np.arange(len(V)), first]]


def scan(kimono, body: dict, *, seed: int, settings: ScannerSettings | None = None, garment: bool = True):
    """Simulate a scan of a generated kimono on its dress form (or of the bare form).

    Parameters
    ----------
    kimono : kimono_pipeline.synthetic.garment.Kimono
        The garment (cm, template frame); its ``uv`` colours it.
    body : dict
        The body's measurements, cm (``neck`` sizes the dress form's neck).
    seed : int
        Seeds the depth noise, the fragments and the pose, each its own stream.
    settings : ScannerSettings, optional
        Default: ``ScannerSettings()``.
    garment : bool
        False: the dress form alone, as the kimono's set-up places it (its neck,
        hands and stand; the kimono neither seen nor in the way).

    Returns
    -------
    dict
        ``V`` (n, 3) float, mm, scan frame; ``F`` (m, 3) int; ``colors`` (n, 3)
        uint8; ``pose`` (dict: ``from``, ``to``, ``scale``, ``rotation`` (3, 3),
        ``translation_mm`` (3,), ``matrix`` (4, 4), template cm -> scan mm);
        ``stats`` (dict: ``points``, ``vertices``, ``faces``, ``fragments``,
        ``settings``).

    Raises
    ------
    GarmentError
        When the dress form's neck finds no place clear of the collar.
    """
    import open3d as o3d  # noqa: PLC0415 (heavy)

    s = settings or ScannerSettings()
    with_garment = bool(garment)  # the name is the rays' garment mask below
    # one stream per use: the pose and the fragments do not depend on what the
    # rays hit, and each ray's noise not on the others' (a change to the
    # garment or the dress form changes the scan only where it shows)
    rng_noise, rng_fragments, rng_pose, rng_holes = np.random.default_rng(seed).spawn(4)
    parts = build_mannequin(body, kimono.info, kimono.V)
    if s.turntable:
        Vt, Ft = turntable()
        parts.append((trimesh.Trimesh(Vt, Ft, process=False), TURNTABLE_COLOR))
    hole_centres = kimono.V[rng_holes.integers(len(kimono.V), size=s.holes)]
    Vs = [kimono.V.astype(np.float32)]
    Fs = [kimono.F.astype(np.uint32)]
    scene = o3d.t.geometry.RaycastingScene()
    ids = [scene.add_triangles(o3d.core.Tensor(Vs[0]), o3d.core.Tensor(Fs[0])) if with_garment else -1]
    for mesh, _ in parts:
        ids.append(
            scene.add_triangles(
                o3d.core.Tensor(mesh.vertices.astype(np.float32)),
                o3d.core.Tensor(mesh.faces.astype(np.uint32)),
            )
        )
    part_color = {ids[i + 1]: np.array(c) for i, (_, c) in enumerate(parts)}
    center = np.array([0.0, 0.55 * kimono.info["y_top"], 0.0])
    pcds = []
    n_hits = 0
    for eye in _views(center, s):
        rays = o3d.t.geometry.RaycastingScene.create_rays_pinhole(
            fov_deg=s.fov_deg,
            center=o3d.core.Tensor(center.astype(np.float32)),
            eye=o3d.core.Tensor(np.asarray(eye, np.float32)),
            up=o3d.core.Tensor(np.array([0, 1, 0], np.float32)),
            width_px=s.width_px,
            height_px=s.height_px,
        )
        ans = scene.cast_rays(rays)
        t = ans["t_hit"].numpy().ravel()
        gid = ans["geometry_ids"].numpy().ravel()
        prim = ans["primitive_ids"].numpy().ravel()
        bary = ans["primitive_uvs"].numpy().reshape(-1, 2)
        nrm = ans["primitive_normals"].numpy().reshape(-1, 3)
        r = rays.numpy().reshape(-1, 6)
        hit = np.isfinite(t)
        d = r[:, 3:] / np.linalg.norm(r[:, 3:], axis=1, keepdims=True)
        cosang = np.einsum("ij,ij->i", nrm, d)
        garment = gid == ids[0]
        keep = hit & (np.abs(cosang) > s.grazing_cos) & ~(garment & (cosang > 0))
        if s.holes:
            X = r[:, :3] + r[:, 3:] * np.where(hit, t, 0.0)[:, None]
            near, _ = cKDTree(hole_centres).query(X, distance_upper_bound=s.hole_radius)
            keep &= ~(garment & np.isfinite(near))
        P = r[keep, :3] + r[keep, 3:] * t[keep, None]
        noise = rng_noise.normal(0.0, s.noise_mm / MM_PER_CM, (len(keep), 1))
        P = P + d[keep] * noise[keep]
        col = np.empty((keep.sum(), 3))
        gk = garment[keep]
        if gk.any():
            f = prim[keep][gk]
            w1, w2 = bary[keep][gk, 0], bary[keep][gk, 1]
            uvc = kimono.uv[f]
            uv = (1 - w1 - w2)[:, None] * uvc[:, 0] + w1[:, None] * uvc[:, 1] + w2[:, None] * uvc[:, 2]
            col[gk] = bolt_color(uv, s.pattern)
        for g_id, c in part_color.items():
            m = gid[keep] == g_id
            col[m] = c
        pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(P))
        pc.colors = o3d.utility.Vector3dVector(np.clip(col, 0, 1))
        pc.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=1.2, max_nn=30))
        pc.orient_normals_towards_camera_location(np.asarray(eye, float))
        pcds.append(pc)
        n_hits += int(keep.sum())
    merged = pcds[0]
    for pc in pcds[1:]:
        merged += pc
    down = merged.voxel_down_sample(s.voxel)
    mesh, dens = o3d.geometry.TriangleMesh.create_from_point_cloud_poisson(
        down, depth=s.poisson_depth, n_threads=1
    )
    dens = np.asarray(dens)
    mesh.remove_vertices_by_mask(dens < np.quantile(dens, s.density_quantile))
    tree = o3d.geometry.KDTreeFlann(down)
    Vm = np.asarray(mesh.vertices)
    far = np.array([tree.search_knn_vector_3d(p, 1)[2][0] for p in Vm]) > s.trim_distance**2
    mesh.remove_vertices_by_mask(far)
    tri_clusters, n_tri, _ = mesh.cluster_connected_triangles()
    tri_clusters = np.asarray(tri_clusters)
    n_tri = np.asarray(n_tri)
    mesh.remove_triangles_by_mask(n_tri[tri_clusters] < 500)
    mesh.remove_unreferenced_vertices()
    if len(mesh.triangles) > 2 * s.target_vertices:
        mesh = mesh.simplify_quadric_decimation(2 * s.target_vertices)
        mesh.remove_unreferenced_vertices()
    V = np.asarray(mesh.vertices)
    F = np.asarray(mesh.triangles)
    C = _sample_colors(V, F, down)
    # floating fragments: small noisy patches near the garment (dust, stray returns)
    fr_V, fr_F, fr_C = [], [], []
    base = len(V)
    for _ in range(s.fragments if with_garment else 0):
        c0 = kimono.V[rng_fragments.integers(len(kimono.V))] + rng_fragments.normal(0, 1, 3) * [15, 10, 15]
        g = np.stack(np.meshgrid(np.arange(4), np.arange(4), indexing="ij"), -1).reshape(-1, 2)
        e1, e2 = np.linalg.qr(rng_fragments.normal(size=(3, 2)))[0].T
        pts = c0 + 0.6 * (g[:, :1] * e1 + g[:, 1:] * e2) + rng_fragments.normal(0, 0.05, (16, 3))
        quads = np.array(
            [[i * 4 + j, i * 4 + j + 1, (i + 1) * 4 + j + 1] for i in range(3) for j in range(3)]
            + [[i * 4 + j, (i + 1) * 4 + j + 1, (i + 1) * 4 + j] for i in range(3) for j in range(3)]
        )
        fr_V.append(pts)
        fr_F.append(quads + base)
        fr_C.append(np.tile(rng_fragments.uniform(0.2, 0.8, 3), (16, 1)))
        base += 16
    V = np.concatenate([V] + fr_V)
    F = np.concatenate([F] + fr_F)
    C = np.concatenate([C] + fr_C)
    R, t = _random_pose(rng_pose, s)
    Vmm = (V * MM_PER_CM) @ R.T + t
    M = np.eye(4)
    M[:3, :3] = R * MM_PER_CM
    M[:3, 3] = t
    pose = {
        "from": "template frame, cm",
        "to": "scan frame, mm",
        "scale": MM_PER_CM,
        "rotation": R.tolist(),
        "translation_mm": t.tolist(),
        "matrix": M.tolist(),
    }
    stats = {
        "points": n_hits,
        "vertices": int(len(V)),
        "faces": int(len(F)),
        "fragments": s.fragments,
        "settings": asdict(s),
    }
    return {"V": Vmm, "F": F, "colors": np.round(C * 255).astype(np.uint8), "pose": pose, "stats": stats}
