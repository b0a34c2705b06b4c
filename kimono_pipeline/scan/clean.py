"""Clean a raw scan: duplicates, the mannequin's visible parts, fragments, small holes.

The dress form's parts (neck stub, hands, stand) are known colours of the
scanning set-up (config.yaml ``clean.mannequin_colors``), not per-scan truth:
vertices close to them are removed, then every component smaller than a
fraction of the largest (fragments, mannequin remains). Only holes with fewer
boundary edges than the garment's smallest real opening are closed, so the
hem, cuffs and neckline stay open. Units: those of the scan (meta.yaml).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..io import write_json, write_ply
from ..mesh.topology import vertex_components
from .files import load_scan


@dataclass(frozen=True)
class CleanSettings:
    """Cleaning settings (config.yaml ``clean:``); colours are RGB in [0, 1].

    Parameters
    ----------
    mannequin_colors : list of (3,) float
        Colours of the dress form's visible parts (neck stub, hands, stand).
    color_tolerance : float
        A vertex whose colour lies within this RGB distance of one of them is
        the mannequin's and is removed.
    min_component_fraction : float
        Components with fewer faces than this fraction of the largest
        component's are removed.
    max_hole_edges : int
        Largest hole closed, in boundary edges: smaller than any garment opening
        at ~0.5 cm edges, so hem, cuffs and neckline stay open.
    """

    mannequin_colors: list = field(default_factory=lambda: [[0.86, 0.76, 0.66], [0.18, 0.18, 0.2]])
    color_tolerance: float = 0.06
    min_component_fraction: float = 0.02  # of the largest component's faces
    max_hole_edges: int = 30  # smaller than any garment opening at ~0.5 cm edges


def clean(V: np.ndarray, F: np.ndarray, colors: np.ndarray | None, *, settings: CleanSettings | None = None):
    """Cleaned ``(V, F, colors)`` and a dict of what was removed.

    Parameters
    ----------
    V : (n, 3) float
        Vertices, in the scan's unit.
    F : (m, 3) int
    colors : (n, 3) uint8 or None
        Vertex colours; without them no vertex is removed by colour.
    settings : CleanSettings, optional
        Defaults to ``CleanSettings()``.

    Returns
    -------
    V : (n', 3) float
        Vertices, in the scan's unit.
    F : (m', 3) int
    colors : (n', 3) uint8 or None
    fig : dict
        Counts (int): ``vertices_in``, ``faces_in``,
        ``mannequin_vertices_removed``, ``components_in``,
        ``components_removed``, ``faces_in_removed_components``,
        ``holes_closed``, ``non_manifold_edges``, ``boundary_loops``,
        ``vertices_out``, ``faces_out``, ``components_out``; and
        ``two_manifold`` (bool).
    """
    import pymeshlab  # noqa: PLC0415 (heavy)

    s = settings or CleanSettings()
    fig = {"vertices_in": int(len(V)), "faces_in": int(len(F))}
    keep = np.ones(len(V), bool)
    if colors is not None:
        c = np.asarray(colors, float) / 255.0
        d = np.min([np.linalg.norm(c - np.asarray(m, float), axis=1) for m in s.mannequin_colors], axis=0)
        keep = d > s.color_tolerance
    fig["mannequin_vertices_removed"] = int((~keep).sum())
    Fk = F[keep[F].all(axis=1)]
    ms = pymeshlab.MeshSet()
    vc = {}  # pymeshlab takes no None for a missing colour matrix
    if colors is not None:
        vc["v_color_matrix"] = np.c_[np.asarray(colors, float) / 255.0, np.ones(len(V))]
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=np.asarray(V, float), face_matrix=Fk.astype(np.int32), **vc))
    ms.meshing_remove_unreferenced_vertices()
    ms.meshing_remove_duplicate_vertices()
    ms.meshing_remove_duplicate_faces()
    ms.meshing_remove_null_faces()
    # components: keep those of at least a fraction of the largest
    m = ms.current_mesh()
    Vm, Fm = m.vertex_matrix(), m.face_matrix()
    labels = _face_components(Fm, len(Vm))
    sizes = np.bincount(labels)
    big = sizes >= s.min_component_fraction * sizes.max()
    fig["components_in"] = int(len(sizes))
    fig["components_removed"] = int((~big).sum())
    fig["faces_in_removed_components"] = int(sizes[~big].sum())
    keep_f = big[labels]
    colors_m = m.vertex_color_matrix()[:, :3] if colors is not None else None
    ms = pymeshlab.MeshSet()
    vc = {} if colors_m is None else {"v_color_matrix": np.c_[colors_m, np.ones(len(Vm))]}
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=Vm, face_matrix=Fm[keep_f], **vc))
    ms.meshing_remove_unreferenced_vertices()
    ms.meshing_repair_non_manifold_edges(method="Remove Faces")
    ms.meshing_repair_non_manifold_vertices()
    ms.meshing_remove_unreferenced_vertices()
    holes = ms.meshing_close_holes(maxholesize=s.max_hole_edges, selfintersection=False)
    fig["holes_closed"] = int((holes or {}).get("closed_holes", 0))
    # repairs can leave slivers: drop them again
    ms.meshing_remove_connected_component_by_face_number(
        mincomponentsize=int(s.min_component_fraction * max(sizes.max(), 1))
    )
    ms.meshing_remove_unreferenced_vertices()
    topo = ms.get_topological_measures()
    fig["two_manifold"] = bool(topo["is_mesh_two_manifold"])
    fig["non_manifold_edges"] = int(topo["non_two_manifold_edges"])
    fig["boundary_loops"] = int(topo["number_holes"])
    m = ms.current_mesh()
    Vo, Fo = m.vertex_matrix(), m.face_matrix()
    Co = None
    if colors is not None:
        Co = np.round(np.clip(m.vertex_color_matrix()[:, :3], 0, 1) * 255).astype(np.uint8)
    fig["vertices_out"] = int(len(Vo))
    fig["faces_out"] = int(len(Fo))
    fig["components_out"] = int(len(np.bincount(_face_components(Fo, len(Vo)))))
    return Vo, Fo, Co, fig


def _face_components(F: np.ndarray, n: int) -> np.ndarray:
    """Connected-component label of every face (faces sharing a vertex are connected)."""

    return vertex_components(F, n)[F[:, 0]]


def run(scan_dir, out_ply, out_json, **settings) -> dict:
    """Stage ``clean_scan``: scan directory -> cleaned PLY (scan unit) + figures JSON.

    Without vertex colours no mannequin part is removed by colour (the figure
    ``mannequin_vertices_removed`` is then 0).

    Parameters
    ----------
    scan_dir : str or path-like
        Holds ``scan.ply`` and ``meta.yaml``.
    out_ply, out_json : str or path-like
        Written: the cleaned mesh and the figures.
    **settings
        Fields of :class:`CleanSettings`.

    Returns
    -------
    dict
        The figures of :func:`clean` and ``unit`` (meta.yaml's ``units``, or
        ``"unknown"``).

    Raises
    ------
    ManifestError
        For a scan directory that :func:`~kimono_pipeline.scan.files.load_scan` refuses.
    """

    V, F, colors, meta = load_scan(scan_dir)
    Vo, Fo, Co, fig = clean(V, F, colors, settings=CleanSettings(**settings))
    fig["unit"] = meta.get("units", "unknown")
    write_ply(out_ply, Vo, Fo, Co, comment=f"cleaned scan; units: {fig['unit']}")
    write_json(out_json, fig)
    return fig
