"""Clean a raw scan: duplicates, the mannequin's visible parts, fragments, small holes.

The dress form's parts (neck stub, hands, stand) may have known colours of the
scanning set-up (config.yaml ``clean.mannequin_colors``), not per-scan truth:
vertices close to them are removed. Then, with or without colours, the shape
steps (:mod:`.form`) remove far objects, floor planes, all below the hem, the
neck above the collar and the hands beyond the cuffs. Then every component smaller than a
fraction of the largest (fragments, mannequin remains). Only holes with fewer
boundary edges than the garment's smallest real opening are closed, so the
hem, cuffs and neckline stay open. Units: those of the scan (meta.yaml).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ManifestError
from ..io import write_json, write_ply
from ..mesh.topology import vertex_components
from .dress_form import FormSettings, form_mask
from .files import load_scan
from .form import shape_steps

log = logging.getLogger(__name__)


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

    The shape steps (:mod:`~kimono_pipeline.scan.form`; lengths in cm, measured on
    base_9AR, petite_7AP and tall_9AT without colours, with a turntable and a box:
    ``benchmarks/clean_shape_report.py``):

    far_distance : float
        A component farther than this from the garment's components is removed,
        whatever its size: the dress form's parts lie within 1.5 cm of the
        garment (the stand's base 0.7 cm under the hem), the box 1.1 m off.
    min_up_ratio, min_up_margin : float
        As :class:`~kimono_pipeline.scan.register.RegisterSettings`: without
        meta.yaml's ``up`` and a clear shape, the shape steps after ``far`` are skipped.
    max_wall_tilt_deg : float
        Largest correction of the up axis by the skirt's wall normals (the
        scanner tilts up to 5 degrees; found within 0.02 degrees of the true tilt).
    floor_bin, floor_min_area, floor_distance, max_floor_planes
        A floor is a height bin of ``floor_bin`` in the bottom tenth holding at
        least ``floor_min_area`` cm^2 of level faces (a turntable: 3 200 + 3 200
        cm^2 in two bins, 4 900 + 750 on the photogrammetry profile's; the 13
        shipped scans and the other profiles' garments and stands: 0 in every
        bin); vertices within ``floor_distance`` of its plane or below go; at most
        ``max_floor_planes`` planes.
    hem_wall_distance, hem_sectors, hem_bin, hem_coverage
        The hem is the lowest ``hem_bin`` bin where the skirt's wall (within
        ``hem_wall_distance`` of the section above) covers ``hem_coverage`` of
        ``hem_sectors`` sectors around the axis: 35-36 of 36 on the garment's
        lowest row, 4-19 on the stand base's rim that pokes out under the skirt.
    stand_margin : float
        All lower than this below the hem goes (the stand's base reaches 0.3 cm
        under the hem; the cloth's lowest row is the hem).
    neck_slab : (float, float)
        Depth below the top of the slab the neck's circle is fitted to (the neck
        stands 15-17 cm above the collar, its top cap 4.8-6.4 cm).
    neck_radius : (float, float)
        Radii a neck may have (5.1-5.3 cm on the shipped scans).
    neck_fit_share : float
        Least share of the slab within ``neck_margin`` of the circle (0.99+ on a neck).
    neck_margin : float
        Vertices within this of the neck's cylinder and lower cap go (the neck's
        points lie within 0.1 cm of it; the collar's nearest 0.7 cm off, except
        where a collar with little 衣紋 lies on the nape).
    neck_collar_gap : float
        A point this far outside the neck's circle is the collar's.
    hand_fit_tol, hand_bump, hand_margin : float
        The sleeve's outer edge is a line fitted to the outermost point per
        1 cm of height (bins within ``hand_fit_tol`` of Siegel's repeated-median
        line); where the outermost point sticks out more than ``hand_bump`` (the
        hands: 10-12 cm; the edge's own wiggles at most 1.3 cm), and the bins
        beside, all beyond the line by ``hand_margin`` goes.
    form_distance, form_min_fitness, form_max_rmse : float
        With a scan of the bare dress form (meta.yaml's ``dress_form:``), the
        vertices within ``form_distance`` of it once registered go, before the shape
        steps; :class:`~kimono_pipeline.scan.dress_form.FormSettings`'s
        ``distance``, ``min_fitness`` and ``max_rmse`` (on base_9AR without colours,
        0.5 cm removes 3 806 of its 3 880 form-coloured vertices and none of the
        garment's; 0.8 cm 46 of the garment's).
    """

    mannequin_colors: list = field(default_factory=lambda: [[0.86, 0.76, 0.66], [0.18, 0.18, 0.2]])
    color_tolerance: float = 0.06
    min_component_fraction: float = 0.02  # of the largest component's faces
    max_hole_edges: int = 30  # smaller than any garment opening at ~0.5 cm edges
    far_distance: float = 10.0
    min_up_ratio: float = 1.8
    min_up_margin: float = 1.5
    max_wall_tilt_deg: float = 10.0
    floor_bin: float = 0.5
    floor_min_area: float = 500.0  # cm^2
    floor_distance: float = 0.5
    max_floor_planes: int = 2
    hem_wall_distance: float = 1.0
    hem_sectors: int = 36
    hem_bin: float = 0.25
    hem_coverage: float = 0.75
    stand_margin: float = 0.3
    neck_slab: tuple = (7.0, 12.0)
    neck_radius: tuple = (3.0, 9.0)
    neck_fit_share: float = 0.9
    neck_margin: float = 0.4
    neck_collar_gap: float = 1.0
    hand_fit_tol: float = 1.5
    hand_bump: float = 2.5
    hand_margin: float = 0.5
    form_distance: float = 0.5
    form_min_fitness: float = 0.42
    form_max_rmse: float = 0.25


def clean(
    V: np.ndarray,
    F: np.ndarray,
    colors: np.ndarray | None,
    *,
    settings: CleanSettings | None = None,
    unit: str | None = None,
    up: str | None = None,
    form: dict | None = None,
):
    """Cleaned ``(V, F, colors)`` and a dict of what was removed.

    Parameters
    ----------
    V : (n, 3) float
        Vertices, in the scan's unit.
    F : (m, 3) int
    colors : (n, 3) uint8 or None
        Vertex colours; without them no vertex is removed by colour (the shape
        steps of :mod:`~kimono_pipeline.scan.form` still run).
    settings : CleanSettings, optional
        Defaults to ``CleanSettings()``.
    unit, up : str, optional
        meta.yaml's ``units`` and ``up``; without them the unit is told from the
        size and the up axis from the shape.
    form : dict, optional
        A scan of the set-up's bare dress form: ``V`` (k, 3), ``unit``, ``up`` (its
        meta.yaml's, or None) and ``where`` (its directory, for errors).

    Returns
    -------
    V : (n', 3) float
        Vertices, in the scan's unit.
    F : (m', 3) int
    colors : (n', 3) uint8 or None
    fig : dict
        Counts (int): ``vertices_in``, ``faces_in``,
        ``mannequin_vertices_removed`` (by colour), ``form_vertices_removed`` (on the
        form scan; with ``form``, ``dress_form``: its registration), ``far_vertices_removed``,
        ``floor_vertices_removed``, ``stand_vertices_removed``,
        ``neck_vertices_removed``, ``hands_vertices_removed`` (by shape),
        ``components_in``,
        ``components_removed``, ``faces_in_removed_components``,
        ``holes_closed``, ``non_manifold_edges``, ``boundary_loops``,
        ``vertices_out``, ``faces_out``, ``components_out``;
        ``two_manifold`` (bool); ``shape``: the frame the shape steps used and
        what each found (:func:`~kimono_pipeline.scan.form.shape_steps`).
    """
    import pymeshlab  # noqa: PLC0415 (heavy)

    s = settings or CleanSettings()
    fig = {"vertices_in": int(len(V)), "faces_in": int(len(F))}
    keep = np.ones(len(V), bool)
    if form is not None:  # first: the form's parts are what it registers on
        fs = FormSettings(distance=s.form_distance, min_fitness=s.form_min_fitness, max_rmse=s.form_max_rmse)
        gone, finfo = form_mask(
            np.asarray(V, float), unit, up, form["V"], form["unit"], form["up"],
            settings=fs, where=form["where"],
        )  # fmt: skip
        keep &= ~gone
        fig["form_vertices_removed"] = int(gone.sum())
        fig["dress_form"] = {"scan": form["where"], **finfo}
    if colors is not None:
        c = np.asarray(colors, float) / 255.0
        d = np.min([np.linalg.norm(c - np.asarray(m, float), axis=1) for m in s.mannequin_colors], axis=0)
        fig["mannequin_vertices_removed"] = int((keep & (d <= s.color_tolerance)).sum())
        keep &= d > s.color_tolerance
    else:
        fig["mannequin_vertices_removed"] = 0
    masks, info = shape_steps(np.asarray(V, float), np.asarray(F), keep, unit, up, s)
    for step, m in masks.items():
        fig[f"{step}_vertices_removed"] = int(m.sum())
        keep &= ~m
    fig["shape"] = info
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
    ``mannequin_vertices_removed`` is then 0); the shape steps remove the dress
    form, floor and far objects with or without them.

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
    form = None
    if meta.get("dress_form"):
        form_dir = Path(scan_dir) / meta["dress_form"]
        if not (form_dir / "meta.yaml").is_file():
            raise ManifestError(
                f"{Path(scan_dir) / 'meta.yaml'}: field 'dress_form': {form_dir} is not a scan directory "
                "(expected its meta.yaml and mesh)"
            )
        Vf, _, _, mf = load_scan(form_dir)
        form = {"V": Vf, "unit": mf.get("units"), "up": mf.get("up"), "where": str(form_dir)}
    Vo, Fo, Co, fig = clean(
        V, F, colors, settings=CleanSettings(**settings), unit=meta.get("units"), up=meta.get("up"), form=form
    )
    fig["unit"] = meta.get("units", "unknown")
    write_ply(out_ply, Vo, Fo, Co, comment=f"cleaned scan; units: {fig['unit']}")
    write_json(out_json, fig)
    return fig
