"""Measurements on meshes: edge-set dimensions, UV->3D distortion, mesh checks.

All lengths in cm. A dimension is the sum of the lengths of a fixed set of mesh
edges (docs/published_method.md, step 2); ``erihaba`` is measured on the folded collar, so its
edge set is counted twice.
"""

from __future__ import annotations

import numpy as np

from ..tailoring.bolt import PART_ID

#: Dimensions whose edge set measures half the dimension (the collar is worn folded).
EDGE_SET_SCALE = {"erihaba": 2.0}


def edge_set_length(V: np.ndarray, edges: np.ndarray) -> float:
    """Sum of the 3D lengths of ``edges`` on vertices ``V``.

    Parameters
    ----------
    V : (n, 3) float
        Vertices, cm.
    edges : (k, 2) int
        Vertex pairs.

    Returns
    -------
    float
        Length, cm.
    """
    edges = np.asarray(edges, dtype=np.int64)
    return float(np.linalg.norm(V[edges[:, 0]] - V[edges[:, 1]], axis=1).sum())


def dimensions(V: np.ndarray, edge_sets: dict) -> dict:
    """Every dimension of ``edge_sets`` measured on ``V``, cm.

    Parameters
    ----------
    V : (n, 3) float
        Vertices, cm.
    edge_sets : dict
        ``{dimension name: (k, 2) int edges}``.

    Returns
    -------
    dict
        ``{dimension name: cm}``; the edge set of a dimension in
        :data:`EDGE_SET_SCALE` counts that many times.
    """
    return {name: EDGE_SET_SCALE.get(name, 1.0) * edge_set_length(V, e) for name, e in edge_sets.items()}


def uv_dimensions(
    uv: np.ndarray,
    F: np.ndarray,
    face_part: np.ndarray,
    probes: dict,
    part_left_back: int,
    collar_overlap: float,
) -> dict:
    """身丈 and おはしょり from the bolt UV of the left back panel at the centre back.

    ``probes`` names the vertices at the bottom of the collar band, the fold
    edge (upper and skirt side) and the hem; the UV of each is read from a
    left-back face corner. 身丈 is the panel's UV extent from the hem to the
    collar band plus ``collar_overlap`` (cm, the 3D length of the centre back
    hidden under the collar, from the erihaba edge set).

    Parameters
    ----------
    uv : (m, 3, 2) float
        Bolt UV of every face corner, cm.
    F : (m, 3) int
    face_part : (m,) int ndarray
        Bolt piece of every face.
    probes : dict
        ``{"collar_band_bottom", "fold_edge_upper", "fold_edge_skirt", "hem":
        vertex index}`` (the template's ``info["uv_probes"]``).
    part_left_back : int
        The left back panel's label in ``face_part``.
    collar_overlap : float
        cm, added to 身丈.

    Returns
    -------
    dict
        ``{"mitake": cm, "ohashori": cm}``: 身丈 (the UV extent, bolt cm, plus
        ``collar_overlap``) and おはしょり (the bolt length between the two sides
        of the fold edge, bolt cm).

    Raises
    ------
    ValueError
        When a probe vertex is on no face of ``part_left_back``.
    """

    def v_of(vertex):
        faces, corner = np.nonzero(F == vertex)
        ok = face_part[faces] == part_left_back
        if not ok.any():
            raise ValueError(f"vertex {vertex} is on no left-back face")
        return float(uv[faces[ok][0], corner[ok][0], 1])

    top = v_of(probes["collar_band_bottom"])
    fe_up = v_of(probes["fold_edge_upper"])
    fe_sk = v_of(probes["fold_edge_skirt"])
    hem = v_of(probes["hem"])
    return {"mitake": abs(hem - top) + collar_overlap, "ohashori": abs(fe_sk - fe_up)}


def uv_edge_set_length(
    F: np.ndarray, uv: np.ndarray, face_part: np.ndarray, edges: np.ndarray, part: int
) -> float:
    """Sum of the bolt-UV lengths of ``edges`` read on faces of ``part`` (cm).

    Used for 繰越: the collar is worn pulled back (衣紋), so no 3D length of the
    worn surface equals it; the cloth beside the neck slit still carries it.

    Parameters
    ----------
    F : (m, 3) int
    uv : (m, 3, 2) float
        Bolt UV of every face corner, cm.
    face_part : (m,) int ndarray
        Bolt piece of every face.
    edges : (k, 2) int
        Vertex pairs.
    part : int
        The piece whose faces the UV is read on (the first face holding each edge).

    Returns
    -------
    float
        Length, bolt cm.

    Raises
    ------
    ValueError
        When an edge is on no face of ``part``.
    """
    total = 0.0
    F = np.asarray(F)
    for a, b in np.asarray(edges):
        faces = np.nonzero(((F == a).any(1)) & ((F == b).any(1)) & (face_part == part))[0]
        if len(faces) == 0:
            raise ValueError(f"edge ({a}, {b}) is on no face of part {part}")
        f = faces[0]
        ia = int(np.nonzero(F[f] == a)[0][0])
        ib = int(np.nonzero(F[f] == b)[0][0])
        total += float(np.linalg.norm(uv[f, ia] - uv[f, ib]))
    return total


def uv_singular_values(V: np.ndarray, F: np.ndarray, uv: np.ndarray):
    """Per-triangle singular values of the UV->3D map and the signed UV area.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    uv : (m, 3, 2) float
        Face-corner UV (same unit as V).

    Returns
    -------
    s : (m, 2) float
        Larger and smaller singular value per triangle (1 = no stretch).
    uv_area : (m,) float
        Signed UV area (negative: the UV triangle is flipped against the
        surface orientation), UV unit squared.
    area : (m,) float
        3D area, unit of ``V`` squared.
    """
    J, uv_area, area = _uv_to_3d(np.asarray(V, float), np.asarray(F), np.asarray(uv, float))
    return np.linalg.svd(J, compute_uv=False), uv_area, area


def _uv_to_3d(V, F, uv):
    """Per triangle the 2x2 Jacobian of the UV -> surface map (local orthonormal
    frame), the signed UV area and the 3D area."""
    P = V[F]
    e1 = P[:, 1] - P[:, 0]
    e2 = P[:, 2] - P[:, 0]
    n = np.cross(e1, e2)
    area2 = np.linalg.norm(n, axis=1)
    x = e1 / np.linalg.norm(e1, axis=1, keepdims=True)
    y = np.cross(n / area2[:, None], x)
    M3 = np.stack(
        [
            np.stack([np.einsum("ij,ij->i", e1, x), np.zeros(len(F))], 1),
            np.stack([np.einsum("ij,ij->i", e2, x), np.einsum("ij,ij->i", e2, y)], 1),
        ],
        2,
    )
    d1 = uv[:, 1] - uv[:, 0]
    d2 = uv[:, 2] - uv[:, 0]
    uv_area = 0.5 * (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
    return M3 @ np.linalg.inv(np.stack([d1, d2], 2)), uv_area, 0.5 * area2


def grain_stretch(V: np.ndarray, F: np.ndarray, uv: np.ndarray):
    """Warp/weft stretch and shear of the bolt UV -> 3D map, per triangle.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    uv : (m, 3, 2) float
        Bolt UV per face corner (same unit as ``V``): u the weft, v the warp.

    Returns
    -------
    s_weft, s_warp : (m,) float
        3D length of one unit of the bolt's weft (u) and warp (v): 1 = the cloth
        shows at its true size.
    shear_deg : (m,) float
        90 degrees minus the angle between the weft and the warp on the surface.
    uv_area, area : (m,) float
        Signed UV area (<= 0: flipped) and 3D area.
    """
    J, uv_area, area = _uv_to_3d(np.asarray(V, float), np.asarray(F), np.asarray(uv, float))
    cu, cv = J[:, :, 0], J[:, :, 1]
    su, sv = np.linalg.norm(cu, axis=1), np.linalg.norm(cv, axis=1)
    cos = np.einsum("ij,ij->i", cu, cv) / (su * sv)
    shear = 90.0 - np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    return su, sv, shear, uv_area, area


def _area_percentile(x, area, q):
    order = np.argsort(x)
    cum = np.cumsum(area[order]) / area.sum()
    return float(x[order][min(np.searchsorted(cum, q / 100.0), len(x) - 1)])


def grain_report(V, F, uv) -> dict:
    """Area-weighted figures of :func:`grain_stretch` over a mesh.

    Parameters
    ----------
    V : (n, 3) float
        Vertices, cm.
    F : (m, 3) int
    uv : (m, 3, 2) float
        Bolt UV per face corner, cm.

    Returns
    -------
    dict
        ``stretch_dev_p95`` and ``stretch_dev_max``: area-weighted 95th
        percentile and maximum of the larger of ``|s_weft - 1|`` and
        ``|s_warp - 1|``; ``weft_stretch_mean`` and ``warp_stretch_mean``:
        area-weighted means of ``s_weft`` and ``s_warp``; ``shear_deg_p95``:
        area-weighted 95th percentile of ``|shear_deg|``, degrees (all float);
        ``flipped``: int, triangles with UV area <= 0.
    """
    su, sv, shear, uv_area, area = grain_stretch(V, F, uv)
    dev = np.maximum(np.abs(su - 1.0), np.abs(sv - 1.0))
    return {
        "stretch_dev_p95": _area_percentile(dev, area, 95),
        "stretch_dev_max": float(dev.max()),
        "weft_stretch_mean": float((su * area).sum() / area.sum()),
        "warp_stretch_mean": float((sv * area).sum() / area.sum()),
        "shear_deg_p95": _area_percentile(np.abs(shear), area, 95),
        "flipped": int((uv_area <= 0).sum()),
    }


def stretch_report(V, F, uv, lo=0.9, hi=1.1) -> dict:
    """Area fraction with both singular values in ``[lo, hi]``, flips, percentiles.

    Parameters
    ----------
    V : (n, 3) float
        Vertices, cm.
    F : (m, 3) int
    uv : (m, 3, 2) float
        UV per face corner, cm.
    lo, hi : float
        Accepted range of the singular values (:func:`uv_singular_values`).

    Returns
    -------
    dict
        ``area_fraction_in_range`` (float, 0..1), ``flipped`` (int, triangles
        with UV area <= 0), ``stretch_dev_p95`` and ``stretch_dev_max`` (float,
        area-weighted 95th percentile and maximum of the larger ``|s - 1|``).
    """
    s, uv_area, area = uv_singular_values(V, F, uv)
    ok = (s[:, 0] <= hi) & (s[:, 1] >= lo)
    dev = np.abs(s - 1.0).max(axis=1)
    p95 = _area_percentile(dev, area, 95)
    return {
        "area_fraction_in_range": float(area[ok].sum() / area.sum()),
        "flipped": int((uv_area <= 0).sum()),
        "stretch_dev_p95": p95,
        "stretch_dev_max": float(dev.max()),
    }


def manifold_report(F: np.ndarray, n_vertices: int) -> dict:
    """Edge manifoldness, vertex manifoldness (one fan per vertex) and orientation.

    Parameters
    ----------
    F : (m, 3) int
    n_vertices : int

    Returns
    -------
    dict
        Counts (int): ``non_manifold_edges`` (on more than two faces),
        ``misoriented_edges`` (directed edges used more than once: neighbouring
        faces of opposite orientation), ``boundary_edges``,
        ``vertices_with_odd_boundary`` and ``vertices_with_many_boundary_edges``
        (boundary edges other than 0 or 2 at a vertex), ``unused_vertices``.
    """
    F = np.asarray(F, dtype=np.int64)
    he = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    key = np.sort(he, axis=1)
    _, inv, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    inv = inv.ravel()
    non_manifold_edges = int((counts > 2).sum())
    # consistent orientation: an interior edge is used once in each direction
    _, dcounts = np.unique(he, axis=0, return_counts=True)
    misoriented = int((dcounts > 1).sum())
    boundary = key[counts[inv] == 1]
    # a vertex is manifold when its boundary edges number 0 or 2
    bcount = np.bincount(boundary.ravel(), minlength=n_vertices)
    used = np.zeros(n_vertices, bool)
    used[F.ravel()] = True
    return {
        "non_manifold_edges": non_manifold_edges,
        "misoriented_edges": misoriented,
        "boundary_edges": int(len(boundary)),
        "vertices_with_odd_boundary": int(((bcount % 2) == 1).sum()),
        "vertices_with_many_boundary_edges": int((bcount > 2).sum()),
        "unused_vertices": int((~used).sum()),
    }


def self_intersections(V: np.ndarray, F: np.ndarray) -> int:
    """Number of faces that intersect a non-adjacent face (MeshLab's exact test).

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int

    Returns
    -------
    int
    """
    import pymeshlab  # noqa: PLC0415 (heavy; only the checks need it)

    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=np.asarray(V, np.float64), face_matrix=np.asarray(F, np.int32)))
    ms.compute_selection_by_self_intersections_per_face()
    return int(ms.current_mesh().selected_face_number())


#: Dimensions measured in bolt UV along their edge set, on faces of the named part.
UV_EDGE_SETS = {"kurikoshi": "tomoeri"}


def kimono_dimensions(V, F, uv, face_part, edge_sets: dict, probes: dict) -> dict:
    """Every dimension of a kimono mesh with the template's edge sets, cm.

    3D edge-set lengths for most; 身丈 and おはしょり from the left back panel's
    UV (:func:`uv_dimensions`); 繰越 from the collar's UV (:data:`UV_EDGE_SETS`).

    Parameters
    ----------
    V : (n, 3) float
        Vertices, cm.
    F : (m, 3) int
    uv : (m, 3, 2) float
        Bolt UV of every face corner, cm.
    face_part : (m,) int ndarray
        Bolt piece of every face (:data:`~kimono_pipeline.tailoring.bolt.PART_ID`).
    edge_sets : dict
        ``{dimension name: (k, 2) int edges}``, including ``kurikoshi`` and ``erihaba``.
    probes : dict
        The UV probe vertices of :func:`uv_dimensions`.

    Returns
    -------
    dict
        ``{dimension name: cm}`` for every edge set, plus ``mitake`` and ``ohashori``.

    Raises
    ------
    ValueError
        When a probe or a 繰越 edge is not on the piece it is read on.
    """

    m = dimensions(V, {k: e for k, e in edge_sets.items() if k not in UV_EDGE_SETS})
    for name, part in UV_EDGE_SETS.items():
        m[name] = uv_edge_set_length(F, uv, face_part, edge_sets[name], PART_ID[part])
    m.update(uv_dimensions(uv, F, face_part, probes, PART_ID["migoro_L"], m["erihaba"] / 2))
    return m
