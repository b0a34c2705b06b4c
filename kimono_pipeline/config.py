"""The project's input sheets: config.yaml and the scan manifest, validated against
the JSON schemas shipped with the package (``kimono_pipeline/schemas``)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import jsonschema
import yaml

from .errors import ManifestError
from .tailoring.sizing import FORMULAS, SCANNED

SCHEMA_DIR = Path(__file__).with_name("schemas")
#: The manifest's numeric columns: the body each scanned kimono was tailored for, cm.
NUMERIC = SCANNED


def _schema(name: str) -> dict:
    with open(SCHEMA_DIR / f"{name}.schema.yaml", encoding="utf-8") as f:
        return yaml.safe_load(f)


def load_manifest(path) -> list[dict]:
    """Rows of the scan sheet (manifest.tsv), validated, in file order.

    Each row is checked against ``manifest.schema.yaml``; the ids are unique,
    exactly one row has role ``base``, and every row's scan directory
    ``<manifest dir>/<id>/`` holds a valid ``meta.yaml`` and one mesh
    (:func:`scan_mesh_path`).

    Parameters
    ----------
    path : str or path-like
        The tab-separated manifest.

    Returns
    -------
    list of dict
        One dict per row, keyed by column: ``id`` and ``role`` (``"base"`` or
        ``"target"``) str, the body measurements of :data:`NUMERIC` as float
        (cm), ``source`` str.

    Raises
    ------
    ManifestError
        Naming the file, the row (line and id) and the field: a missing file or
        column, a value that is no number or breaks the schema, a duplicate id,
        not exactly one base row, or a scan directory without its files.
    """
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
        try:
            scan_mesh_path(path.parent / rec["id"])
        except ManifestError as exc:
            raise ManifestError(f"{path}: row {i} (id {rec['id']}), field 'id': {exc}") from None
    return out


#: The mesh file names a scan directory may hold (one of them), in the order looked for.
MESH_FILES = tuple(f"scan.{ext}" for ext in ("ply", "obj", "glb", "gltf", "stl"))


def load_meta(scan_dir) -> dict:
    """A scan directory's ``meta.yaml``, validated against ``meta.schema.yaml``.

    Parameters
    ----------
    scan_dir : str or path-like

    Returns
    -------
    dict
        The parsed fields: ``units`` (``"mm"``, ``"cm"``, ``"m"``), ``up`` (one of
        ``+x -x +y -y +z -z``), ``file``, ``dress_form``, ``body_cm`` (cm) and
        the free-form ``scanner``, ``notes``, ``id``, ``generator_version``; each
        optional.

    Raises
    ------
    ManifestError
        Naming the file and the field: a missing directory or meta.yaml, invalid
        YAML, no mapping, an unknown (e.g. misspelt) field, a wrong type or an
        impossible value.
    """
    if not Path(scan_dir).is_dir():
        meshes = " or ".join(MESH_FILES)
        raise ManifestError(
            f"{scan_dir}: scan directory not found (expected meta.yaml and a mesh, {meshes}, in it)"
        )
    path = Path(scan_dir) / "meta.yaml"
    if not path.is_file():
        raise ManifestError(f"{path}: meta.yaml not found")
    try:
        meta = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise ManifestError(f"{path}: not valid YAML: {_yaml_problem(exc)}") from None
    if not isinstance(meta, dict):
        raise ManifestError(f"{path}: expected a mapping of fields such as 'units' (mm, cm or m)")
    schema = _schema("meta")
    for key in meta:
        if key not in schema["properties"]:
            raise ManifestError(
                f"{path}: field {key!r}: unknown; expected some of {sorted(schema['properties'])}"
            )
    validator = jsonschema.Draft202012Validator(schema)
    err = next(iter(sorted(validator.iter_errors(meta), key=lambda e: [str(p) for p in e.path])), None)
    if err is not None:
        field = ".".join(str(p) for p in err.path) or "(top level)"
        raise ManifestError(f"{path}: field '{field}': {_expected(err)}")
    return meta


def _expected(err) -> str:
    """A schema violation said as what was expected and what was found."""
    if err.validator == "type":
        what = {"number": "a number", "string": "a string", "object": "a mapping", "integer": "an integer"}
        unit = " of cm" if err.schema.get("type") == "number" and "body_cm" in err.path else ""
        return f"expected {what.get(err.validator_value, err.validator_value)}{unit}, got {err.instance!r}"
    if err.validator == "enum":
        return f"expected one of {', '.join(repr(v) for v in err.validator_value)}, got {err.instance!r}"
    return err.message


def scan_mesh_path(scan_dir, meta: dict | None = None) -> Path:
    """The mesh file of a scan directory: ``meta.yaml``'s ``file``, else its one
    ``scan.<ply|obj|glb|gltf|stl>``.

    Parameters
    ----------
    scan_dir : str or path-like
    meta : dict, optional
        The directory's meta.yaml, when already loaded (:func:`load_meta`).

    Returns
    -------
    Path

    Raises
    ------
    ManifestError
        Naming the directory: no mesh (listing the names looked for), several,
        or a ``file`` that is not there.
    """
    scan_dir = Path(scan_dir)
    meta = load_meta(scan_dir) if meta is None else meta
    if meta.get("file"):
        mesh = scan_dir / meta["file"]
        if not mesh.is_file():
            raise ManifestError(f"{scan_dir / 'meta.yaml'}: field 'file': {mesh} not found")
        return mesh
    found = [scan_dir / n for n in MESH_FILES if (scan_dir / n).is_file()]
    if not found:
        raise ManifestError(
            f"{scan_dir}: no scan mesh; expected one of {', '.join(MESH_FILES)}, "
            "or meta.yaml's 'file:' naming it"
        )
    if len(found) > 1:
        raise ManifestError(
            f"{scan_dir}: several scan meshes ({', '.join(p.name for p in found)}); "
            "name the one to use in meta.yaml's 'file:'"
        )
    return found[0]


def mesh_companions(mesh) -> list[Path]:
    """The files a mesh file reads beside it: an OBJ's material libraries and their
    texture maps, a glTF's external buffers and images (the workflow's inputs too, so
    a changed texture reruns the scan's jobs).

    Parameters
    ----------
    mesh : str or path-like

    Returns
    -------
    list of Path
        Those that exist, in the order the files name them (a PLY, GLB or STL: none).
    """
    mesh = Path(mesh)
    names = []
    suffix = mesh.suffix.lower()
    if suffix == ".obj":
        for line in mesh.read_text(encoding="utf-8", errors="replace").splitlines():
            if line.startswith("mtllib "):
                mtl = line.split(None, 1)[1].strip()
                names.append(mtl)
                if (mesh.parent / mtl).is_file():
                    for m in (mesh.parent / mtl).read_text(encoding="utf-8", errors="replace").splitlines():
                        if m.strip().startswith("map_"):
                            names.append(m.split()[-1])
    elif suffix == ".gltf":
        doc = json.loads(mesh.read_text(encoding="utf-8"))
        for item in [*doc.get("buffers", []), *doc.get("images", [])]:
            uri = item.get("uri", "")
            if uri and not uri.startswith("data:"):
                names.append(uri)
    out = []
    for n in names:
        p = mesh.parent / n
        if p.is_file() and p not in out:
            out.append(p)
    return out


def _yaml_problem(exc) -> str:
    """A YAML error in one line: what is wrong and where."""
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or " ".join(str(exc).split())
    return f"{problem} (line {mark.line + 1}, column {mark.column + 1})" if mark else problem


def validate_config(config: dict, path="config.yaml") -> dict:
    """A loaded config.yaml, validated against its schema and the sizing formulas.

    Parameters
    ----------
    config : dict
        The parsed YAML.
    path : str or path-like
        The file it came from, for the messages.

    Returns
    -------
    dict
        ``config`` itself, unchanged.

    Raises
    ------
    ManifestError
        Naming the key: a schema violation, a ``sizing.formulas`` entry that is
        not one of :data:`~kimono_pipeline.tailoring.sizing.FORMULAS`, or body
        names that are not unique.
    """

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
    """Read and validate config.yaml (:func:`validate_config`).

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    dict
        The validated config (lengths in cm).

    Raises
    ------
    ManifestError
        Naming the file: unreadable, not valid YAML (with line and column), not a
        mapping at the top level, or invalid (:func:`validate_config`).
    """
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
