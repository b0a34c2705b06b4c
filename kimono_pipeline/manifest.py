"""The scan sheet (raw_scans/manifest.tsv) and config.yaml: loading and validation.

Every error names the file, the row (or key) and the field, and says what was
expected. JSON schemas live in ``workflow/schemas/`` and are shipped with the
package under the same names.
"""

from __future__ import annotations

import csv
from pathlib import Path

import jsonschema
import yaml

SCHEMA_DIR = Path(__file__).resolve().parent.parent / "workflow" / "schemas"
NUMERIC = ("height", "bust", "waist", "hip", "yuki")


class ManifestError(ValueError):
    """A bad manifest or config; the message names file, row/key and field."""


def _schema(name: str) -> dict:
    with open(SCHEMA_DIR / f"{name}.schema.yaml", encoding="utf-8") as f:
        return yaml.safe_load(f)


def load_manifest(path) -> list[dict]:
    """Rows of the scan sheet, validated, numbers as float, in file order."""
    path = Path(path)
    if not path.is_file():
        raise ManifestError(f"{path}: manifest not found")
    with open(path, encoding="utf-8", newline="") as f:
        reader = csv.DictReader(f, delimiter="\t")
        rows = list(reader)
        header = reader.fieldnames or []
    schema = _schema("manifest")
    missing = [c for c in schema["required"] if c not in header]
    if missing:
        raise ManifestError(f"{path}: header lacks column(s) {missing}; expected {schema['required']}")
    validator = jsonschema.Draft202012Validator(schema)
    out, seen, bases, lines = [], set(), 0, []
    for i, row in enumerate(rows, start=2):  # line numbers: header is line 1
        rid = row.get("id") or f"line {i}"
        rec = dict(row)
        for k in NUMERIC:
            try:
                rec[k] = float(row[k])
            except (TypeError, ValueError):
                raise ManifestError(
                    f"{path}: row {i} (id {rid}), field '{k}': expected a number in cm, got {row.get(k)!r}"
                ) from None
        err = next(iter(sorted(validator.iter_errors(rec), key=lambda e: list(e.path))), None)
        if err is not None:
            field = ".".join(str(p) for p in err.path) or "(row)"
            raise ManifestError(f"{path}: row {i} (id {rid}), field '{field}': {err.message}")
        if rec["id"] in seen:
            raise ManifestError(f"{path}: row {i}, field 'id': duplicate id {rec['id']!r}")
        seen.add(rec["id"])
        bases += rec["role"] == "base"
        out.append(rec)
        lines.append(i)
    if bases != 1:
        raise ManifestError(f"{path}: field 'role': expected exactly one 'base' row, found {bases}")
    for i, rec in zip(lines, out, strict=True):  # each row's scan: <manifest dir>/<id>/
        scan_dir = path.parent / rec["id"]
        missing = [n for n in ("scan.ply", "meta.yaml") if not (scan_dir / n).is_file()]
        if missing:
            raise ManifestError(
                f"{path}: row {i} (id {rec['id']}), field 'id': {', '.join(missing)} missing; "
                f"expected {scan_dir}/scan.ply and {scan_dir}/meta.yaml"
            )
    return out


def _yaml_problem(exc) -> str:
    """A YAML error in one line: what is wrong and where."""
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or " ".join(str(exc).split())
    return f"{problem} (line {mark.line + 1}, column {mark.column + 1})" if mark else problem


def validate_config(config: dict, path="config.yaml") -> dict:
    """Validate a loaded config.yaml against its schema (and the sizing formulas)."""
    from .sizing import FORMULAS  # noqa: PLC0415

    validator = jsonschema.Draft202012Validator(_schema("config"))
    err = next(iter(sorted(validator.iter_errors(config), key=lambda e: list(e.path))), None)
    if err is not None:
        key = ".".join(str(p) for p in err.path) or "(top level)"
        raise ManifestError(f"{path}: key '{key}': {err.message}")
    for name, choice in config["sizing"].get("formulas", {}).items():
        if name not in FORMULAS or choice not in FORMULAS[name]:
            raise ManifestError(
                f"{path}: key 'sizing.formulas.{name}': expected one of "
                f"{list(FORMULAS.get(name, FORMULAS))}, got {choice!r}"
            )
    names = [b["name"] for b in config["bodies"]]
    if len(set(names)) != len(names):
        raise ManifestError(f"{path}: key 'bodies': body names must be unique, got {names}")
    return config


def load_config(path) -> dict:
    path = Path(path)
    try:
        with open(path, encoding="utf-8") as f:
            config = yaml.safe_load(f)
    except OSError as exc:
        raise ManifestError(f"{path}: cannot read config: {exc.strerror or exc}") from None
    except yaml.YAMLError as exc:
        raise ManifestError(f"{path}: not valid YAML: {_yaml_problem(exc)}") from None
    if not isinstance(config, dict):
        raise ManifestError(f"{path}: expected a mapping at the top level")
    return validate_config(config, path)


def load_meta(scan_dir) -> dict:
    """meta.yaml of a scan directory, checked for the fields the pipeline reads."""
    if not Path(scan_dir).is_dir():
        raise ManifestError(f"{scan_dir}: scan directory not found (expected scan.ply and meta.yaml in it)")
    path = Path(scan_dir) / "meta.yaml"
    if not path.is_file():
        raise ManifestError(f"{path}: meta.yaml not found")
    try:
        meta = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise ManifestError(f"{path}: not valid YAML: {_yaml_problem(exc)}") from None
    if not isinstance(meta, dict):
        raise ManifestError(f"{path}: expected a mapping of fields such as 'units' (mm, cm or m)")
    units = meta.get("units")
    if units is not None and units not in ("mm", "cm", "m"):
        raise ManifestError(f"{path}: field 'units': expected 'mm', 'cm' or 'm', got {units!r}")
    return meta


def meta_body(scan_dir) -> dict | None:
    """The body measurements (cm) of meta.yaml's ``body_cm``, the body the
    scanned kimono was tailored for; None when meta.yaml has none."""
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
    for k in (*NUMERIC, "neck"):
        v = body.get(k)
        if v is None:
            if k in ("yuki", "neck"):
                continue
            raise ManifestError(f"{path}: field 'body_cm.{k}' missing (cm)")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or v != v:
            raise ManifestError(f"{path}: field 'body_cm.{k}': expected a number of cm, got {v!r}")
        out[k] = float(v)
    return out


def load_ply(ply, error=None):
    """``(mesh, V (n, 3) float, F (m, 3) int)`` of a PLY, loaded with
    ``process=False``; a missing, unreadable, empty or non-finite file raises
    ``error`` (default :class:`ManifestError`) naming the file."""
    import numpy as np  # noqa: PLC0415
    import trimesh  # noqa: PLC0415

    error = error or ManifestError
    ply = Path(ply)
    if not ply.is_file():
        raise error(f"{ply}: file not found")
    try:
        mesh = trimesh.load(ply, process=False, force="mesh")
    except Exception as exc:  # trimesh raises many types on broken files
        why = " ".join(str(exc).split())
        raise error(f"{ply}: cannot read PLY ({why}); expected a complete PLY mesh") from None
    V = np.asarray(mesh.vertices, float)
    F = np.asarray(mesh.faces, np.int64)
    if len(V) == 0 or len(F) == 0:
        raise error(f"{ply}: empty or truncated mesh (no vertices or faces)")
    if not np.isfinite(V).all():
        raise error(f"{ply}: vertex coordinates contain NaN or infinity")
    return mesh, V, F


def check_units(V, meta: dict, meta_path) -> None:
    """A scan's size must be a worn kimono's in the unit of its meta.yaml (or,
    without ``units``, in one of mm, cm, m); raises :class:`ManifestError`
    naming the field ``units`` otherwise."""
    import numpy as np  # noqa: PLC0415

    from .register import DIAGONAL_CM, UNIT_TO_CM  # noqa: PLC0415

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

    Raises :class:`ManifestError` naming the file for
    a missing, empty, truncated or non-finite scan, or one whose size does not
    fit the unit of its meta.yaml.
    """
    import numpy as np  # noqa: PLC0415

    scan_dir = Path(scan_dir)
    meta = load_meta(scan_dir)
    ply = Path(ply) if ply is not None else scan_dir / "scan.ply"
    mesh, V, F = load_ply(ply)
    check_units(V, meta, scan_dir / "meta.yaml")
    colors = None
    if getattr(mesh.visual, "kind", None) == "vertex":
        colors = np.asarray(mesh.visual.vertex_colors)[:, :3]
    return V, F, colors, meta
