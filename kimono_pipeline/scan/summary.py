"""Per-scan summary: what a raw scan holds, before any processing.

Stage function :func:`summarize_scan` (arrays in, dict out) and :func:`run`
(paths in, JSON out), used by the workflow rule ``summarize_scan`` and the CLI.
Lengths are reported in cm, converted from the unit in meta.yaml.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import trimesh

from ..config import load_manifest, scan_mesh_path
from ..io import write_json, write_text
from .files import UNIT_TO_CM, detect_unit, load_scan


def summarize_scan(V: np.ndarray, F: np.ndarray, unit: str) -> dict:
    """Counts, extent (cm), components and boundary loops of a scan mesh.

    Parameters
    ----------
    V : (n, 3) float
        Vertices, in ``unit``.
    F : (m, 3) int
    unit : str
        ``"mm"``, ``"cm"`` or ``"m"``.

    Returns
    -------
    dict
        ``vertices``, ``faces`` (int); ``extent_cm``: bounding-box size
        ``[x, y, z]``, cm; ``area_cm2``; ``components`` (face components joined
        by shared edges), ``largest_component_faces``, ``small_components``
        (under 100 faces), ``boundary_edges``, ``non_manifold_edges`` (on more
        than two faces), all int.
    """
    scale = UNIT_TO_CM[unit]
    mesh = trimesh.Trimesh(V * scale, F, process=False)
    comps = trimesh.graph.connected_component_labels(mesh.face_adjacency, len(F))
    sizes = np.bincount(comps)
    edges = np.sort(mesh.edges, axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    ext = mesh.bounds[1] - mesh.bounds[0]
    return {
        "vertices": int(len(V)),
        "faces": int(len(F)),
        "extent_cm": [round(float(x), 3) for x in ext],
        "area_cm2": round(float(mesh.area), 2),
        "components": int(len(sizes)),
        "largest_component_faces": int(sizes.max()),
        "small_components": int((sizes < 100).sum()),
        "boundary_edges": int((counts == 1).sum()),
        "non_manifold_edges": int((counts > 2).sum()),
    }


def run(scan_dir, out_json) -> dict:
    """Summarise ``scan_dir`` (its mesh + meta.yaml) into ``out_json``.

    Parameters
    ----------
    scan_dir : str or path-like
    out_json : str or path-like

    Returns
    -------
    dict
        ``id`` (meta.yaml's, else the directory name), ``unit_in`` (meta.yaml's
        ``units``, else told from the size), the figures of
        :func:`summarize_scan` and ``sha256`` of the mesh file.

    Raises
    ------
    ManifestError
        For a scan directory that :func:`~kimono_pipeline.scan.files.load_scan` refuses.
    RegistrationError
        When no unit is given and none fits the size.
    """
    scan_dir = Path(scan_dir)
    V, F, _, meta = load_scan(scan_dir)
    mesh = scan_mesh_path(scan_dir, meta)

    unit = meta.get("units") or detect_unit(V)  # as registration reads it
    summary = {"id": meta.get("id", scan_dir.name), "unit_in": unit, **summarize_scan(V, F, unit)}
    summary["sha256"] = hashlib.sha256(mesh.read_bytes()).hexdigest()
    write_json(out_json, summary)
    return summary


def run_table(summary_jsons, manifest, out_tsv) -> int:
    """Stage ``summarize_scans``: one TSV row per scan, in manifest order.

    Parameters
    ----------
    summary_jsons : sequence of str or path-like
        The JSONs of :func:`run`, one per scan; the rows follow this order (the
        workflow passes them in manifest order).
    manifest : str or path-like
        The scan sheet (for each scan's role).
    out_tsv : str or path-like
        Written: id, role, the counts and ``extent_{x,y,z}_cm``.

    Returns
    -------
    int
        Number of scan rows written.

    Raises
    ------
    ManifestError
        As :func:`~kimono_pipeline.config.load_manifest`.
    """

    rows = {r["id"]: r for r in load_manifest(manifest)}
    cols = [
        "id",
        "role",
        "vertices",
        "faces",
        "components",
        "small_components",
        "boundary_edges",
        "non_manifold_edges",
        "extent_x_cm",
        "extent_y_cm",
        "extent_z_cm",
    ]
    lines = ["\t".join(cols)]
    for p in summary_jsons:
        s = json.loads(Path(p).read_text())
        ex = s["extent_cm"]
        vals = [
            s["id"],
            rows[s["id"]]["role"],
            s["vertices"],
            s["faces"],
            s["components"],
            s["small_components"],
            s["boundary_edges"],
            s["non_manifold_edges"],
            *ex,
        ]
        lines.append("\t".join(str(v) for v in vals))
    write_text(out_tsv, "\n".join(lines) + "\n")
    return len(lines) - 1
