"""The target-shape library: every corresponded scan as offsets from the base.

Two stages:

- ``measure_scan`` (one job per scan): the corresponded mesh is checked (the
  template's vertex count and faces, finite, close to its scan) and measured
  along every edge set; a scan whose large dimensions are far from what the
  sizing formulas give for its manifest body is rejected. A rejected scan fails
  its own job, so the library job never starts and the previous library stays
  as it was.
- ``build_library``: library.npz (the master), library.glb (one named morph
  target per target) and dimensions.csv.

All lengths in cm (the glb is in metres, glTF's unit).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from ..config import NUMERIC
from ..correspond.openings import template_openings
from ..errors import LibraryError
from ..io import load_ply, load_template, round_floats, write_bytes, write_json, write_npz, write_text
from ..mesh.gltf import glb_bytes
from ..mesh.measure import UV_EDGE_SETS, dimensions
from ..mesh.rows import depth_derivative, skirt_faces, template_rows, to_template_rows
from ..tailoring.sizing import body_dimensions, tailoring_dimensions
from .edge_sets import load_edge_sets

#: Body measurements stored per shape, in this order (the manifest's columns).
BODY_FIELDS = NUMERIC


def sha256(path) -> str:
    """SHA-256 of a file's bytes.

    Parameters
    ----------
    path : path
        The file.

    Returns
    -------
    str
        The digest, 64 hex digits.
    """
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def load_corresponded(ply, template_F: np.ndarray, *, scan: str) -> np.ndarray:
    """The vertices of a corresponded scan, checked against the template's topology.

    Parameters
    ----------
    ply : path
        The corresponded PLY (``correspond_scan``'s output), cm.
    template_F : (m, 3) int
        The template's faces.
    scan : str
        The scan's id, for messages.

    Returns
    -------
    (n, 3) float
        Vertices, cm, in the template's order.

    Raises
    ------
    LibraryError
        An unreadable PLY, or one without the template's vertex count and
        faces in its order.
    """

    _, V, F = load_ply(ply, LibraryError)
    if (
        len(V) != int(template_F.max()) + 1
        or F.shape != template_F.shape
        or not np.array_equal(F, template_F)
    ):
        raise LibraryError(
            f"{ply} (scan {scan}): expected the template's {int(template_F.max()) + 1} vertices and "
            f"{len(template_F)} faces in its order, got {len(V)} vertices and {len(F)} faces"
        )
    return np.asarray(V, dtype=np.float64)


def measure_3d(V: np.ndarray, edges: dict) -> dict:
    """Every 3D-measured dimension of a mesh.

    繰越 and the other UV-measured dimensions are left out: a corresponded scan
    carries the template's UV.

    Parameters
    ----------
    V : (n, 3) float
        Vertices, cm, in the template's order.
    edges : dict
        Dimension -> (k, 2) int edge set (:func:`~kimono_pipeline.library.edge_sets.load_edge_sets`'s
        ``edges``).

    Returns
    -------
    dict
        Dimension -> cm, sorted by name.
    """
    return dimensions(V, {k: e for k, e in sorted(edges.items()) if k not in UV_EDGE_SETS})


def check_scan(measured: dict, body: dict, figures: dict, *, accept: dict, scan: str, ply) -> dict:
    """Accept or reject one corresponded scan.

    A scan filed under the wrong row, or a fit that slid, fails here.

    Parameters
    ----------
    measured : dict
        The scan's dimensions, name -> cm (:func:`measure_3d`).
    body : dict
        Its manifest row: the body measurements (cm) of :data:`BODY_FIELDS`.
    figures : dict
        ``correspond_scan``'s figures (``surface_distance_cm``).
    accept : dict
        ``max_surface_distance`` (cm, mean), ``max_dimension_deviation``
        (relative) and ``dimensions``, the names checked against the sizing
        formulas applied to the body.
    scan : str
        The scan's id, for messages.
    ply : path
        The corresponded PLY, for messages.

    Returns
    -------
    dict
        Per checked dimension: ``measured_cm``, ``sizing_cm`` and ``deviation``
        (relative to the sizing).

    Raises
    ------
    LibraryError
        The mean surface distance or a checked dimension's deviation is beyond
        its limit.
    """

    # the scan's distance from the fit: a hole in the scan (an occlusion) does not count
    surface = figures["scan_to_template_cm"]["mean"]
    if surface > accept["max_surface_distance"]:
        raise LibraryError(
            f"{ply} (scan {scan}): rejected: the scan lies {surface:.3f} cm from the corresponded "
            f"template on average (at most {accept['max_surface_distance']} cm)"
        )
    expected = tailoring_dimensions(**{k: body[k] for k in BODY_FIELDS})
    out = {}
    for name in accept["dimensions"]:
        dev = (measured[name] - expected[name]) / expected[name]
        out[name] = {"measured_cm": measured[name], "sizing_cm": float(expected[name]), "deviation": dev}
        if abs(dev) > accept["max_dimension_deviation"]:
            raise LibraryError(
                f"{ply} (scan {scan}): rejected: {name} measures {measured[name]:.1f} cm, the sizing of its "
                f"manifest body ({', '.join(f'{k} {body[k]:g}' for k in BODY_FIELDS)}) gives "
                f"{expected[name]:.1f} cm ({100 * dev:+.1f} %, at most "
                f"{100 * accept['max_dimension_deviation']:g} %)"
            )
    return out


def run_measure(
    scan: str, row: dict, corresponded_ply, correspond_json, template_dir, edge_sets_npz, out_json, *, accept
):
    """Stage ``measure_scan``: one corresponded scan -> its dimensions JSON.

    Parameters
    ----------
    scan : str
        The scan's id.
    row : dict
        Its manifest row (``role`` and the body measurements, cm).
    corresponded_ply, correspond_json : path
        ``correspond_scan``'s PLY and figures.
    template_dir : path
        The directory of template.npz.
    edge_sets_npz : path
        ``build_edge_sets``' npz.
    out_json : path
        Gets the figures.
    accept : dict
        The limits of :func:`check_scan`.

    Returns
    -------
    dict
        The figures written: ``scan``, ``role``, ``unit``, ``body``,
        ``dimensions`` (name -> cm), ``checked_against_sizing``
        (:func:`check_scan`), ``surface_distance_cm_mean`` and
        ``corresponded_sha256``.

    Raises
    ------
    LibraryError
        An unreadable or mismatched PLY, or a scan :func:`check_scan` rejects.
    """

    t = load_template(template_dir)
    V = load_corresponded(corresponded_ply, t["F"], scan=scan)
    with open(correspond_json, encoding="utf-8") as f:
        figures = json.load(f)
    measured = measure_3d(V, load_edge_sets(edge_sets_npz)["edges"])
    checked = check_scan(measured, row, figures, accept=accept, scan=scan, ply=corresponded_ply)
    fig = {
        "scan": scan,
        "role": row["role"],
        "unit": "cm",
        "body": {k: row[k] for k in BODY_FIELDS},
        "dimensions": measured,
        "checked_against_sizing": checked,
        "surface_distance_cm_mean": figures["surface_distance_cm"]["mean"],
        "corresponded_sha256": sha256(corresponded_ply),
    }
    write_json(out_json, round_floats(fig, 6))
    return fig


def garment_frame_anchors(template: dict) -> tuple[np.ndarray, np.ndarray]:
    """The template vertices that fix the garment's own frame.

    Parameters
    ----------
    template : dict
        :func:`kimono_pipeline.io.load_template`'s arrays.

    Returns
    -------
    hem : (h,) int
        The hem loop's vertices.
    seam : (s,) int
        The back seam's: the vertices the two body pieces (``migoro_*``) share;
        empty unless there are two.
    """

    V, F, fp = template["V"], np.asarray(template["F"]), np.asarray(template["face_part"])
    names = [str(p) for p in template["part_names"]]
    hem = template_openings(V, F, fp, names)["hem"]
    body = [np.unique(F[fp == i]) for i, n in enumerate(names) if n.startswith("migoro")]
    seam = np.intersect1d(*body) if len(body) == 2 else np.zeros(0, np.int64)
    return hem, seam


def to_garment_frame(X: np.ndarray, template: dict, anchors=None) -> tuple[np.ndarray, np.ndarray]:
    """A corresponded scan moved into the garment's own frame.

    The registration fits a scan of another size onto the template, so it
    leaves each scan a few millimetres off the frame the kimono stands in;
    the library would take that offset for shape. The garment's own frame:
    the hem at the template's height (the mannequin stands on the floor) and
    the back seam on the template's centre plane (left and right are cut
    alike). Over the shipped targets, each scan's frame lies 1.66 mm from its
    true frame relative to the base's as registered and 1.57 mm in the garment
    frame (mean over the vertices; docs/results.md). The rest is rotation and
    depth, which these anchors do not fix.

    Parameters
    ----------
    X : (n, 3) float
        The scan's vertices, cm, in the template's order.
    template : dict
        :func:`kimono_pipeline.io.load_template`'s arrays.
    anchors : tuple, optional
        :func:`garment_frame_anchors` of ``template``, when the caller has them.

    Returns
    -------
    X : (n, 3) float
        The moved vertices, cm.
    shift : (3,) float
        The translation applied, cm (y and, with a back seam, x).
    """
    hem, seam = anchors if anchors is not None else garment_frame_anchors(template)
    V = template["V"]
    shift = np.zeros(3)
    shift[1] = V[hem, 1].mean() - X[hem, 1].mean()
    if len(seam):
        shift[0] = V[seam, 0].mean() - X[seam, 0].mean()
    return X + shift, shift


def build_library(
    base: np.ndarray, targets: list, template: dict, parts: dict, edge_sets: dict, *, dims: dict | None = None
) -> dict:
    """The library's arrays.

    Parameters
    ----------
    base : (n, 3) float
        The corresponded base scan, cm (it and the targets are moved into the
        garment frame, :func:`to_garment_frame`).
    targets : list of (name, (n, 3) float)
        The corresponded target scans, in manifest order.
    template : dict
        :func:`kimono_pipeline.io.load_template`.
    parts : dict
        ``face_part`` (m,) int, ``part_names``, ``seams`` {(a, b): (k,) int}.
    edge_sets : dict
        :func:`kimono_pipeline.library.edge_sets.load_edge_sets`.
    dims : dict, optional
        Scan name (``"base"`` for the base) -> the tailoring dimensions (cm)
        of the body it was tailored for. Each shape is first moved to the
        template's rows (:func:`kimono_pipeline.mesh.rows.to_template_rows`): its
        correspondence put the rows of the upper body and the sleeves where
        its own key rows are, and shapes of sizes whose key rows differ (袖付
        and 衽下がり step at 150 cm, 繰越 at a bust of 90) then blend row by row.

    Returns
    -------
    dict
        The members of library.npz but those :func:`run` adds, with ``T``
        targets, ``d`` dimensions, cm: ``unit``; ``base_V`` (n, 3); ``F``,
        ``uv_corners``, ``piece`` and ``piece_names`` (the template's);
        ``face_part`` and ``part_names`` (the parts'); ``target_names`` (T,);
        ``target_offsets`` (T, n, 3), each target less the base;
        ``dimension_names`` (d,) and ``dimensions`` (T + 1, d), base first;
        ``frame_shift`` (T + 1, 3), :func:`to_garment_frame`'s shifts;
        ``row_shift_max`` (T + 1,), the largest vertex move to the template's
        rows (zeros without ``dims``); with ``dims``, ``template_dims_json``;
        ``seam__<a>__<b>``, ``edges__<dimension>`` and
        ``part_edges__<part>__<dimension>``.
    """
    shift = np.zeros(1 + len(targets))
    if dims is not None:
        F, uv = template["F"], template["uv_corners"]
        skirt = skirt_faces(template["V"], F)
        rows = template_rows(F, uv, template["face_part"], template["part_names"], template["dims"], skirt)
        D = depth_derivative(F, uv, rows)
        moved_rows = [to_template_rows(V, rows, D, dims[n]) for n, V in [("base", base), *targets]]
        before = [base] + [V for _, V in targets]
        shift = [np.linalg.norm(a - b, axis=1).max() for a, b in zip(moved_rows, before, strict=True)]
        shift = np.array(shift)
        base, targets = moved_rows[0], [(n, V) for (n, _), V in zip(targets, moved_rows[1:], strict=True)]
    anchors = garment_frame_anchors(template)
    base, base_shift = to_garment_frame(base, template, anchors)
    moved = [(n, *to_garment_frame(V, template, anchors)) for n, V in targets]
    targets = [(n, V) for n, V, _ in moved]
    names = [n for n, _ in targets]
    offsets = np.stack([V - base for _, V in targets]) if targets else np.zeros((0,) + base.shape)
    shapes = [base] + [V for _, V in targets]
    dim_names = sorted(measure_3d(base, edge_sets["edges"]))
    table = np.array([[measure_3d(V, edge_sets["edges"])[d] for d in dim_names] for V in shapes])
    arrays = {
        "unit": np.array("cm"),
        "base_V": base,
        "F": template["F"],
        "uv_corners": template["uv_corners"],
        "piece": template["face_part"],
        "piece_names": np.array(template["part_names"]),
        "face_part": parts["face_part"],
        "part_names": np.array(parts["part_names"]),
        "target_names": np.array(names, dtype=str),
        "target_offsets": offsets,
        "dimension_names": np.array(dim_names),
        "dimensions": table,
        # cm, base first: how far each corresponded scan was moved into the garment frame
        "frame_shift": np.stack([base_shift] + [d for _, _, d in moved]),
        # cm, base first: the largest vertex move to the template's rows
        "row_shift_max": shift,
    }
    if dims is not None:  # the template whose rows they are: the fit moves a body's rows from them
        arrays["template_dims_json"] = np.array(json.dumps(template["dims"], sort_keys=True))
    for (a, b), idx in parts["seams"].items():
        arrays[f"seam__{parts['part_names'][a]}__{parts['part_names'][b]}"] = idx
    arrays.update({f"edges__{k}": e for k, e in edge_sets["edges"].items()})
    arrays.update({f"part_edges__{p}__{d}": e for (p, d), e in edge_sets["part_edges"].items()})
    return arrays


def load_parts(parts_npz) -> dict:
    """Read ``build_parts``' npz back.

    Parameters
    ----------
    parts_npz : path
        :func:`kimono_pipeline.library.parts.run`'s npz.

    Returns
    -------
    dict
        ``face_part`` (m,) int; ``part_names``, list of str; ``seams``,
        ``(a, b)`` part-index pair -> (k,) int vertex indices, sorted by pair.
    """
    with np.load(parts_npz) as z:
        names = [str(p) for p in z["part_names"]]
        seams = {}
        for k in z.files:
            if k.startswith("seam__"):
                a, b = k.split("__")[1:]
                seams[(names.index(a), names.index(b))] = z[k]
        return {"face_part": z["face_part"], "part_names": names, "seams": dict(sorted(seams.items()))}


def dimensions_csv(shape_names, roles, bodies: np.ndarray, dim_names, table: np.ndarray) -> str:
    """The library's dimension table as CSV.

    Parameters
    ----------
    shape_names, roles : sequence of str
        Per shape, its id and manifest role.
    bodies : (s, p) float
        Per shape, the body measurements of :data:`BODY_FIELDS`, cm.
    dim_names : sequence of str
        The dimensions' names, d of them.
    table : (s, d) float
        Per shape, its dimensions, cm.

    Returns
    -------
    str
        A header and one row per shape: name, role, body measurements,
        dimensions (cm, 4 decimals).
    """
    head = ["shape", "role"] + [f"body_{k}_cm" for k in BODY_FIELDS] + [f"{d}_cm" for d in dim_names]
    rows = [",".join(head)]
    for name, role, body, dims in zip(shape_names, roles, bodies, table, strict=True):
        rows.append(",".join([name, role] + [f"{x:g}" for x in body] + [f"{x:.4f}" for x in dims]))
    return "\n".join(rows) + "\n"


def run(
    scans: list,
    base_scan: str,
    plys: dict,
    measures: dict,
    template_dir,
    parts_npz,
    edge_sets_npz,
    out_dir,
    *,
    sizing: dict | None = None,
):
    """Stage ``build_library``: the corresponded scans -> library.npz, library.glb,
    dimensions.csv and library.json.

    Everything is built in memory first and written file by file atomically, so
    a failure leaves no new file half-written.

    Parameters
    ----------
    scans : list of dict
        Manifest rows (``id``, ``role``, body measurements), manifest order.
    base_scan : str
        Id of the base row.
    plys, measures : dict
        Scan id -> corresponded PLY, and -> its measure_scan JSON.
    template_dir : path
        The directory of template.npz.
    parts_npz, edge_sets_npz : path
        ``build_parts``' and ``build_edge_sets``' npz.
    out_dir : path
        Gets library.npz (cm), library.glb (m, one morph target per target),
        dimensions.csv and library.json.
    sizing : dict, optional
        :func:`kimono_pipeline.tailoring.sizing.sizing_options`: with it, every scan is
        moved to the template's rows by its body's key rows
        (:func:`build_library` ``dims``).

    Returns
    -------
    dict
        library.json's content: ``unit``, ``base``, ``targets``, ``vertices``,
        ``faces``, ``parts``, ``dimensions`` (shape -> name -> cm),
        ``frame_shift_cm``, ``row_shift_cm_max``, ``offset_cm_max`` and
        ``input_sha256``.

    Raises
    ------
    LibraryError
        A base scan that is no manifest row, a measure_scan JSON made from
        another PLY than the one given, or a PLY without the template's topology.
    """

    out = Path(out_dir)
    t = load_template(template_dir)
    parts = load_parts(parts_npz)
    sets = load_edge_sets(edge_sets_npz)
    ids = [r["id"] for r in scans]
    if base_scan not in ids:
        raise LibraryError(f"base scan {base_scan!r} is not a row of the manifest ({ids})")
    for sid in ids:
        with open(measures[sid], encoding="utf-8") as f:
            m = json.load(f)
        if m["corresponded_sha256"] != sha256(plys[sid]):
            raise LibraryError(
                f"{measures[sid]} (scan {sid}): measured another {plys[sid]} than the one here"
            )
    base = load_corresponded(plys[base_scan], t["F"], scan=base_scan)
    targets = [(sid, load_corresponded(plys[sid], t["F"], scan=sid)) for sid in ids if sid != base_scan]
    rows = {r["id"]: r for r in scans}
    dims = None
    if sizing is not None:
        dims = {sid: body_dimensions(rows[sid], **sizing) for sid in ids}
        dims["base"] = dims[base_scan]
    arrays = build_library(base, targets, t, parts, sets, dims=dims)
    order = [base_scan] + [sid for sid, _ in targets]
    bodies = np.array([[rows[s][k] for k in BODY_FIELDS] for s in order], dtype=np.float64)
    arrays["shape_names"] = np.array(order)
    arrays["body_fields"] = np.array(BODY_FIELDS)
    arrays["body_measurements"] = bodies
    inputs = {"template.npz": t["path"], "parts.npz": parts_npz, "edge_sets.npz": edge_sets_npz}
    inputs.update({f"corresponded/{s}.ply": plys[s] for s in order})
    arrays["input_names"] = np.array(list(inputs))
    arrays["input_sha256"] = np.array([sha256(p) for p in inputs.values()])
    glb = glb_bytes(
        arrays["base_V"],
        t["F"],
        t["uv_corners"],
        morph_offsets=arrays["target_offsets"],
        target_names=[s for s, _ in targets],
        name="kimono_library",
        extras={
            "unit": "m",
            "uv_unit": "m of bolt",
            "base": base_scan,
            "source": "kimono_pipeline build_library",
        },
    )
    csv = dimensions_csv(
        order, [rows[s]["role"] for s in order], bodies, list(arrays["dimension_names"]), arrays["dimensions"]
    )
    fig = {
        "unit": "cm",
        "base": base_scan,
        "targets": [s for s, _ in targets],
        "vertices": int(len(base)),
        "faces": int(len(t["F"])),
        "parts": parts["part_names"],
        "dimensions": {
            s: dict(zip(arrays["dimension_names"].tolist(), row.tolist(), strict=True))
            for s, row in zip(order, arrays["dimensions"], strict=True)
        },
        "frame_shift_cm": {s: sh.tolist() for s, sh in zip(order, arrays["frame_shift"], strict=True)},
        "row_shift_cm_max": {s: float(v) for s, v in zip(order, arrays["row_shift_max"], strict=True)},
        "offset_cm_max": {
            s: float(np.linalg.norm(o, axis=1).max())
            for s, o in zip(arrays["target_names"].tolist(), arrays["target_offsets"], strict=True)
        },
        "input_sha256": dict(
            zip(arrays["input_names"].tolist(), arrays["input_sha256"].tolist(), strict=True)
        ),
    }
    write_npz(out / "library.npz", **arrays)
    write_bytes(out / "library.glb", glb)
    write_text(out / "dimensions.csv", csv)
    write_json(out / "library.json", round_floats(fig, 6))
    return fig
