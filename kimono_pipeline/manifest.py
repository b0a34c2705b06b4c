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
    out, seen, bases = [], set(), 0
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
    if bases != 1:
        raise ManifestError(f"{path}: field 'role': expected exactly one 'base' row, found {bases}")
    return out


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
    except (OSError, yaml.YAMLError) as exc:
        raise ManifestError(f"{path}: cannot read config: {exc}") from None
    if not isinstance(config, dict):
        raise ManifestError(f"{path}: expected a mapping at the top level")
    return validate_config(config, path)


def load_meta(scan_dir) -> dict:
    """meta.yaml of a scan directory, checked for the fields the pipeline reads."""
    path = Path(scan_dir) / "meta.yaml"
    if not path.is_file():
        raise ManifestError(f"{path}: meta.yaml not found")
    try:
        meta = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise ManifestError(f"{path}: not valid YAML: {exc}") from None
    if not isinstance(meta, dict):
        raise ManifestError(f"{path}: expected a mapping")
    units = meta.get("units")
    if units is not None and units not in ("mm", "cm", "m"):
        raise ManifestError(f"{path}: field 'units': expected 'mm', 'cm' or 'm', got {units!r}")
    return meta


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
        raise error(f"{ply}: cannot read PLY ({exc})") from None
    V = np.asarray(mesh.vertices, float)
    F = np.asarray(mesh.faces, np.int64)
    if len(V) == 0 or len(F) == 0:
        raise error(f"{ply}: empty or truncated mesh (no vertices or faces)")
    if not np.isfinite(V).all():
        raise error(f"{ply}: vertex coordinates contain NaN or infinity")
    return mesh, V, F


def load_scan(scan_dir, ply=None):
    """Vertices, faces, colours and meta of a scan directory, checked.

    Raises :class:`ManifestError` naming the file for
    a missing, empty, truncated or non-finite scan.
    """
    import numpy as np  # noqa: PLC0415

    scan_dir = Path(scan_dir)
    meta = load_meta(scan_dir)
    ply = Path(ply) if ply is not None else scan_dir / "scan.ply"
    mesh, V, F = load_ply(ply)
    colors = None
    if getattr(mesh.visual, "kind", None) == "vertex":
        colors = np.asarray(mesh.visual.vertex_colors)[:, :3]
    return V, F, colors, meta
