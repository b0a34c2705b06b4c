"""A scan directory: its ``meta.yaml`` and its mesh, loaded and checked (units, body)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..config import load_meta, scan_mesh_path
from ..errors import ManifestError, RegistrationError
from ..io import load_mesh
from ..tailoring.sizing import MEASUREMENTS

#: cm per file unit, for each unit meta.yaml may name.
UNIT_TO_CM = {"mm": 0.1, "cm": 1.0, "m": 100.0}
#: A worn kimono with its mannequin spans about 1.2-2.2 m: bounding-box diagonal
#: ranges used to tell the unit when meta.yaml does not say it.
DIAGONAL_CM = (120.0, 400.0)


def detect_unit(V: np.ndarray) -> str:
    """Unit of a scan from its size: the one that makes its diagonal plausible.

    Parameters
    ----------
    V : (n, 3) float
        Vertices, in the file's unit.

    Returns
    -------
    str
        The first of ``"mm"``, ``"cm"``, ``"m"`` in which the bounding-box
        diagonal lies within :data:`DIAGONAL_CM`.

    Raises
    ------
    RegistrationError
        When it fits none of them.
    """
    diag = float(np.linalg.norm(V.max(0) - V.min(0)))
    for unit, f in UNIT_TO_CM.items():
        if DIAGONAL_CM[0] <= diag * f <= DIAGONAL_CM[1]:
            return unit
    raise RegistrationError(
        f"scan diagonal {diag:g} (file units) is no garment in mm, cm or m "
        f"(expected {DIAGONAL_CM[0]:g}-{DIAGONAL_CM[1]:g} cm)"
    )


def meta_body(scan_dir) -> dict | None:
    """The body the scanned kimono was tailored for, from meta.yaml's ``body_cm``.

    Parameters
    ----------
    scan_dir : str or path-like

    Returns
    -------
    dict or None
        ``{measurement: cm}`` (float) of the
        :data:`~kimono_pipeline.tailoring.sizing.MEASUREMENTS` given (``yuki`` and
        ``neck`` optional); None when meta.yaml has no ``body_cm``.

    Raises
    ------
    ManifestError
        Naming the field: ``body_cm`` not a mapping, a required measurement
        missing or one that is not a number (as :func:`load_meta` too).
    """
    meta = load_meta(scan_dir)
    body = meta.get("body_cm")
    if body is None:
        return None
    path = Path(scan_dir) / "meta.yaml"
    if not isinstance(body, dict):
        raise ManifestError(
            f"{path}: field 'body_cm': expected a mapping of measurements in cm (height: 158, ...)"
        )
    out = {}
    for k in MEASUREMENTS:
        v = body.get(k)
        if v is None:
            if k in ("yuki", "neck"):
                continue
            raise ManifestError(f"{path}: field 'body_cm.{k}' missing (cm)")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or v != v:
            raise ManifestError(f"{path}: field 'body_cm.{k}': expected a number of cm, got {v!r}")
        out[k] = float(v)
    return out


def check_units(V, meta: dict, meta_path) -> None:
    """Check that a scan's size is a worn kimono's in the unit of its meta.yaml.

    Without ``units`` the size must fit one of mm, cm, m.

    Parameters
    ----------
    V : (n, 3) float
        Vertices, in the file's unit.
    meta : dict
        The scan's meta.yaml (:func:`load_meta`).
    meta_path : str or path-like
        For the messages.

    Raises
    ------
    ManifestError
        Naming the field ``units`` when the bounding-box diagonal, in that unit,
        lies outside :data:`DIAGONAL_CM` (with a hint at the unit that fits).
    """

    diag = float(np.linalg.norm(V.max(axis=0) - V.min(axis=0)))
    lo, hi = DIAGONAL_CM
    fits = [u for u, f in UNIT_TO_CM.items() if lo <= diag * f <= hi]
    units = meta.get("units")
    if units is None:
        if not fits:
            raise ManifestError(
                f"{meta_path}: field 'units' missing and the scan ({diag:g} file units across) is no "
                f"worn kimono in mm, cm or m (expected {lo:g}-{hi:g} cm across); add units: mm, cm or m"
            )
    elif units not in fits:
        hint = f"; in {fits[0]!r} it would be {diag * UNIT_TO_CM[fits[0]]:.0f} cm" if fits else ""
        raise ManifestError(
            f"{meta_path}: field 'units': in {units!r} the scan is {diag * UNIT_TO_CM[units]:.4g} cm "
            f"across (bounding-box diagonal), expected {lo:g}-{hi:g} cm for a worn kimono{hint}"
        )


def load_scan(scan_dir, ply=None):
    """Vertices, faces, colours and meta of a scan directory, checked.

    Parameters
    ----------
    scan_dir : str or path-like
        Holds ``meta.yaml`` and the scan's mesh (:func:`~kimono_pipeline.config.scan_mesh_path`:
        ``scan.<ply|obj|glb|gltf|stl>`` or the one meta.yaml's ``file`` names).
    ply : str or path-like, optional
        A mesh read instead (e.g. the cleaned scan), in the unit of
        ``scan_dir/meta.yaml``.

    Returns
    -------
    V : (n, 3) float64
        Vertices, in the file's unit.
    F : (m, 3) int64
    colors : (n, 3) uint8 or None
        RGB per vertex: the file's vertex colours, or its texture sampled at the
        vertices (:func:`~kimono_pipeline.io.load_mesh`).
    meta : dict
        The scan's meta.yaml.

    Raises
    ------
    ManifestError
        Naming the file for a missing, unreadable, empty, truncated or
        non-finite scan, or one whose size does not fit the unit of its meta.yaml.
    """

    scan_dir = Path(scan_dir)
    meta = load_meta(scan_dir)
    mesh = Path(ply) if ply is not None else scan_mesh_path(scan_dir, meta)
    V, F, colors = load_mesh(mesh)
    check_units(V, meta, scan_dir / "meta.yaml")
    return V, F, colors, meta
