"""Reading and writing files; every writer is atomic (temporary file + rename).

Units: the package works in cm; scans on disk are in the unit their meta.yaml
names (the virtual scanner writes mm).
"""

from __future__ import annotations

import json
import os
import struct
import tempfile
import zipfile
import zlib
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .errors import FitError, InputError, ManifestError


@contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path``; rename it over ``path`` on success."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o644)  # mkstemp makes 0600; outputs are ordinary files
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_bytes(path, data: bytes) -> None:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def write_text(path, text: str) -> None:
    write_bytes(path, text.encode("utf-8"))


def write_json(path, obj) -> None:
    write_text(path, json.dumps(obj, indent=2, sort_keys=True, default=_json_default) + "\n")


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.integer | np.floating | np.bool_):
        return o.item()
    raise TypeError(f"cannot write {type(o).__name__} to JSON")


def round_floats(obj, ndigits: int = 9):
    """``obj`` with every float rounded: figures from multithreaded libraries
    (open3d's ICP sums in parallel) then come out byte-identical run to run;
    a zero is written without its sign (a residual of -1e-14 and one of +1e-14
    are the same figure)."""
    if isinstance(obj, float | np.floating):
        return round(float(obj), ndigits) + 0.0
    if isinstance(obj, dict):
        return {k: round_floats(v, ndigits) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [round_floats(v, ndigits) for v in obj]
    if isinstance(obj, np.ndarray):
        return round_floats(obj.tolist(), ndigits)
    return obj


def write_npy(path, arr) -> None:
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.save(f, np.asarray(arr), allow_pickle=False)


def write_npz(path, **arrays) -> None:
    """Atomic compressed .npz; numpy stamps every member 1980-01-01, so equal
    arrays give equal bytes."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez_compressed(f, **arrays)


def ply_bytes(V: np.ndarray, F: np.ndarray, colors: np.ndarray | None = None, comment: str = "") -> bytes:
    """Binary little-endian PLY: float32 xyz, optional uint8 rgb, int32 faces."""
    V = np.asarray(V, dtype="<f4")
    F = np.asarray(F, dtype="<i4")
    header = ["ply", "format binary_little_endian 1.0"]
    if comment:
        header.append(f"comment {comment}")
    header += [f"element vertex {len(V)}", "property float x", "property float y", "property float z"]
    if colors is not None:
        header += ["property uchar red", "property uchar green", "property uchar blue"]
    header += [f"element face {len(F)}", "property list uchar int vertex_indices", "end_header"]
    head = ("\n".join(header) + "\n").encode("ascii")
    if colors is not None:
        vdt = np.dtype([("p", "<f4", 3), ("c", "u1", 3)])
        vert = np.empty(len(V), dtype=vdt)
        vert["p"] = V
        vert["c"] = np.asarray(colors, dtype=np.uint8)
    else:
        vert = V
    fdt = np.dtype([("n", "u1"), ("i", "<i4", 3)])
    face = np.empty(len(F), dtype=fdt)
    face["n"] = 3
    face["i"] = F
    return head + vert.tobytes() + face.tobytes()


def write_ply(path, V, F, colors=None, comment: str = "") -> None:
    write_bytes(path, ply_bytes(V, F, colors, comment))


def write_obj(
    path,
    V,
    F,
    uv_corners=None,
    groups=None,
    group_names=None,
    comment: str = "",
    material: tuple | None = None,
) -> None:
    """Wavefront OBJ with per-corner ``vt`` and one group per part.

    ``material``: ``(mtl file name, material name)`` to reference (mtllib, usemtl).
    """
    lines = [f"# {comment}"] if comment else []
    if material is not None:
        lines += [f"mtllib {material[0]}", f"usemtl {material[1]}"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in np.asarray(V)]
    F = np.asarray(F)
    if uv_corners is not None:
        uvs = np.asarray(uv_corners).reshape(-1, 2)
        lines += [f"vt {u:.5f} {v:.5f}" for u, v in uvs]
    order = np.argsort(groups, kind="stable") if groups is not None else np.arange(len(F))
    current = None
    for fi in order:
        if groups is not None and groups[fi] != current:
            current = groups[fi]
            lines.append(f"g {group_names[current] if group_names else current}")
        a, b, c = F[fi] + 1
        if uv_corners is not None:
            t = 3 * fi + 1
            lines.append(f"f {a}/{t} {b}/{t + 1} {c}/{t + 2}")
        else:
            lines.append(f"f {a} {b} {c}")
    write_text(path, "\n".join(lines) + "\n")


def load_npz(path, what: str, fields=(), error=InputError) -> dict:
    """Every array of an .npz (no pickles), checked: a missing file, one that is no
    intact .npz (truncated, another format) or that lacks one of ``fields``
    raises ``error`` naming the file and what was expected, in one line."""
    path = Path(path)
    if not path.is_file():
        raise error(f"{path}: {what} not found")
    try:
        if not zipfile.is_zipfile(path):
            raise ValueError("not a zip archive: truncated or another format")
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, EOFError, ValueError, zipfile.BadZipFile, zlib.error) as exc:
        why = " ".join(str(exc).split())
        raise error(f"{path}: cannot read the {what}: expected an intact .npz archive ({why})") from None
    missing = [k for k in fields if k not in arrays]
    if missing:
        raise error(f"{path}: not a complete {what}: field(s) {missing} missing")
    return arrays


#: Arrays every template.npz carries (the virtual tailor writes them; a real
#: template made in a CAD tool would have to carry the same).
TEMPLATE_FIELDS = ("V", "F", "uv_corners", "face_part", "part_names", "dims_json", "info_json")


def load_template(template_dir) -> dict:
    """The base template's arrays (cm): ``V`` (n, 3), ``F`` (m, 3), ``uv_corners``
    (m, 3, 2), ``face_part`` (m,), ``part_names``, every ``edges_<dimension>``
    (k, 2), and the decoded ``dims`` and ``info``.

    Raises ValueError naming the file and the field that is missing.
    """
    path = Path(template_dir) / "template.npz"
    t = load_npz(path, "template", TEMPLATE_FIELDS)
    t["part_names"] = [str(p) for p in t["part_names"]]
    t["dims"] = json.loads(str(t["dims_json"]))
    t["info"] = json.loads(str(t["info_json"]))
    t["path"] = str(path)
    return t


def load_ply(ply, error=None):
    """``(mesh, V (n, 3) float, F (m, 3) int)`` of a PLY, loaded with
    ``process=False``; a missing, unreadable, empty or non-finite file raises
    ``error`` (default :class:`ManifestError`) naming the file."""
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


def png_bytes(image: np.ndarray, *, px_per_cm: float | None = None) -> bytes:
    """A PNG of an (h, w, 3) uint8 image; ``px_per_cm`` goes into its pHYs chunk
    (pixels per metre), so viewers know the physical scale."""

    img = np.ascontiguousarray(image, dtype=np.uint8)
    h, w, _ = img.shape

    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)

    raw = b"".join(b"\0" + img[y].tobytes() for y in range(h))
    out = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
    if px_per_cm:
        ppm = int(round(px_per_cm * 100))
        out += chunk(b"pHYs", struct.pack(">IIB", ppm, ppm, 1))
    return out + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")


LIBRARY_FIELDS = (
    "base_V", "F", "uv_corners", "piece", "face_part", "part_names", "target_names", "target_offsets",
    "dimension_names", "dimensions", "body_fields", "body_measurements",
)  # fmt: skip


def load_library(path) -> dict:
    """The arrays of a library.npz, as a dict (cm); raises
    :class:`~kimono_pipeline.errors.FitError` naming
    the file for a missing, unreadable or incomplete one."""

    return load_npz(path, "library", LIBRARY_FIELDS, FitError)
