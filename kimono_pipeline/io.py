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
    """Yield a temporary path beside ``path``; rename it over ``path`` on success.

    A context manager: the block writes the temporary file, which replaces ``path``
    in one rename when the block ends without an exception, so no reader ever sees
    a half-written file. On an exception the temporary file is removed and the
    exception propagates. The parent directory is created; the file gets mode 0644
    (``mkstemp`` makes 0600).

    Parameters
    ----------
    path : str or path-like
        The file to write.

    Yields
    ------
    pathlib.Path
        The temporary file, in the same directory (so the rename is atomic).
    """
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
    """Write ``data`` to ``path`` atomically (:func:`atomic_path`).

    Parameters
    ----------
    path : str or path-like
    data : bytes
    """
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def write_text(path, text: str) -> None:
    """Write ``text`` to ``path`` atomically, UTF-8 encoded.

    Parameters
    ----------
    path : str or path-like
    text : str
    """
    write_bytes(path, text.encode("utf-8"))


def write_json(path, obj) -> None:
    """Write ``obj`` to ``path`` atomically as JSON: indented by 2, keys sorted, a final newline.

    numpy arrays become lists and numpy scalars Python numbers, so equal objects
    give equal bytes.

    Parameters
    ----------
    path : str or path-like
    obj : JSON-serialisable object
        May contain numpy arrays and numpy scalars.

    Raises
    ------
    TypeError
        For a value of another type that JSON cannot hold.
    """
    write_text(path, json.dumps(obj, indent=2, sort_keys=True, default=_json_default) + "\n")


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.integer | np.floating | np.bool_):
        return o.item()
    raise TypeError(f"cannot write {type(o).__name__} to JSON")


def round_floats(obj, ndigits: int = 9):
    """``obj`` with every float rounded to ``ndigits`` decimals.

    Figures from multithreaded libraries (open3d's ICP sums in parallel) then come
    out byte-identical run to run; a zero is written without its sign (a residual
    of -1e-14 and one of +1e-14 are the same figure).

    Parameters
    ----------
    obj : float, dict, list, tuple, ndarray or any other value, nested
    ndigits : int
        Decimals kept.

    Returns
    -------
    object
        The same structure: floats (also numpy floats) rounded as Python floats,
        dicts as dicts, tuples and arrays as lists; other values unchanged.
    """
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
    """Write ``arr`` to ``path`` atomically as .npy (no pickles).

    Parameters
    ----------
    path : str or path-like
    arr : array_like
    """
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.save(f, np.asarray(arr), allow_pickle=False)


def write_npz(path, **arrays) -> None:
    """Write ``arrays`` to ``path`` atomically as a compressed .npz.

    numpy stamps every member 1980-01-01, so equal arrays give equal bytes.

    Parameters
    ----------
    path : str or path-like
    **arrays : array_like
        Each stored under its keyword's name.
    """
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez_compressed(f, **arrays)


def ply_bytes(V: np.ndarray, F: np.ndarray, colors: np.ndarray | None = None, comment: str = "") -> bytes:
    """A binary little-endian PLY of a triangle mesh.

    Parameters
    ----------
    V : (n, 3) float
        Vertices, in the unit the caller writes (cm for the package's meshes, the
        file unit for cleaned scans); stored as float32.
    F : (m, 3) int
        Triangles, indices into ``V``; stored as int32.
    colors : (n, 3) uint8, optional
        RGB per vertex (properties red, green, blue).
    comment : str
        One ``comment`` line of the header (e.g. the unit); none when empty.

    Returns
    -------
    bytes
        The PLY file.
    """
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
    """Write the PLY of :func:`ply_bytes` to ``path`` atomically.

    Parameters
    ----------
    path : str or path-like
    V : (n, 3) float
        Vertices, in the unit the caller writes.
    F : (m, 3) int
    colors : (n, 3) uint8, optional
    comment : str
        One header comment line; none when empty.
    """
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
    """Write a Wavefront OBJ atomically, with per-corner ``vt`` and one group per part.

    Parameters
    ----------
    path : str or path-like
    V : (n, 3) float
        Vertices (cm in the package's files), written with 6 decimals.
    F : (m, 3) int
        Triangles, 0-based (written 1-based).
    uv_corners : (m, 3, 2) float, optional
        UV of every face corner, one ``vt`` per corner in face order (5 decimals),
        in the unit the caller chooses (bolt cm, or bolt cm / texture size for a
        tiled texture).
    groups : (m,) int, optional
        Group of every face: the faces are written group by group (stable order)
        under a ``g`` line each.
    group_names : sequence of str, optional
        Name of every group index; the index itself when not given.
    comment : str
        A ``#`` first line; none when empty.
    material : tuple of (str, str), optional
        ``(mtl file name, material name)`` to reference (mtllib, usemtl).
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
    """Every array of an .npz (no pickles), checked.

    Parameters
    ----------
    path : str or path-like
    what : str
        What the file is, for the messages (``"template"``, ``"library"``).
    fields : sequence of str
        Arrays the file must hold.
    error : type
        The :class:`~kimono_pipeline.errors.InputError` subclass to raise.

    Returns
    -------
    dict
        ``{name: ndarray}`` of every array in the file.

    Raises
    ------
    InputError
        (``error``) for a missing file, one that is no intact .npz (truncated,
        another format) or one that lacks one of ``fields``; the one-line message
        names the file and what was expected.
    """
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
    """The base template's arrays, checked.

    Parameters
    ----------
    template_dir : str or path-like
        The directory holding ``template.npz``.

    Returns
    -------
    dict
        Every array of the file, and decoded:

        - ``V`` : (n, 3) float, vertices, cm.
        - ``F`` : (m, 3) int, triangles.
        - ``uv_corners`` : (m, 3, 2) float, bolt UV of every face corner, cm.
        - ``face_part`` : (m,) int, bolt piece of every face (index into ``part_names``).
        - ``part_names`` : list of str, the eight pieces
          (:data:`~kimono_pipeline.tailoring.bolt.PART_NAMES`).
        - ``edges_<dimension>`` : (k, 2) int, the vertex pairs of each measuring line.
        - ``dims`` : dict, the template's tailoring dimensions ``{name: cm}``.
        - ``info`` : dict, the generator's facts about the template (e.g. ``uv_probes``).
        - ``path`` : str, the file read.

    Raises
    ------
    InputError
        Naming the file and the field when ``template.npz`` is missing, unreadable
        or lacks one of :data:`TEMPLATE_FIELDS`.
    """
    path = Path(template_dir) / "template.npz"
    t = load_npz(path, "template", TEMPLATE_FIELDS)
    t["part_names"] = [str(p) for p in t["part_names"]]
    t["dims"] = json.loads(str(t["dims_json"]))
    t["info"] = json.loads(str(t["info_json"]))
    t["path"] = str(path)
    return t


def load_ply(ply, error=None):
    """A PLY mesh, loaded with ``process=False`` (vertex order kept) and checked.

    Parameters
    ----------
    ply : str or path-like
    error : type, optional
        The :class:`~kimono_pipeline.errors.InputError` subclass to raise
        (default :class:`~kimono_pipeline.errors.ManifestError`).

    Returns
    -------
    mesh : trimesh.Trimesh
        As loaded (its ``visual`` carries the vertex colours, if any).
    V : (n, 3) float64
        Vertices, in the file's unit.
    F : (m, 3) int64
        Triangles.

    Raises
    ------
    InputError
        (``error``) naming the file, for a missing, unreadable, empty or
        truncated mesh, or vertices with NaN or infinity.
    """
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


#: The mesh formats a scan may come in (read through trimesh).
MESH_SUFFIXES = (".ply", ".obj", ".glb", ".gltf", ".stl")


def load_mesh(path, error=None):
    """A scan's mesh in any of :data:`MESH_SUFFIXES`, with its colours, checked.

    Loaded with ``process=False``; a glTF scene is flattened with its node
    transforms. Colours come from the vertex colours, else from the base colour
    texture (OBJ ``map_Kd``, glTF ``baseColorTexture``) sampled at each vertex's
    texture coordinate. A PLY is read as written (one indexed mesh); in the
    other formats vertices at the same position (an OBJ or glTF split along
    its texture seams, an STL's triangle soup) are welded into one, in the
    order they first appear (:func:`weld_vertices`).

    Parameters
    ----------
    path : str or path-like
    error : type, optional
        The :class:`~kimono_pipeline.errors.InputError` subclass to raise
        (default :class:`~kimono_pipeline.errors.ManifestError`).

    Returns
    -------
    V : (n, 3) float64
        Vertices, in the file's unit.
    F : (m, 3) int64
        Triangles.
    colors : (n, 3) uint8 or None
        RGB per vertex, or None when the file has neither vertex colours nor a
        texture.

    Raises
    ------
    InputError
        (``error``) naming the file: missing, of another format, unreadable,
        empty, or with NaN or infinite coordinates.
    """
    import trimesh  # noqa: PLC0415

    error = error or ManifestError
    path = Path(path)
    if not path.is_file():
        raise error(f"{path}: file not found")
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise error(f"{path}: expected a mesh file ({', '.join(MESH_SUFFIXES)}), got {path.suffix!r}")
    kind = path.suffix.lower().lstrip(".").upper()
    try:
        mesh = trimesh.load(path, process=False, force="mesh")
    except Exception as exc:  # trimesh raises many types on broken files
        why = " ".join(str(exc).split())
        raise error(f"{path}: cannot read {kind} ({why}); expected a complete {kind} mesh") from None
    if not isinstance(mesh, trimesh.Trimesh):
        raise error(f"{path}: no triangle mesh in the {kind} file")
    V = np.asarray(mesh.vertices, float)
    F = np.asarray(mesh.faces, np.int64).reshape(-1, 3)
    if len(V) == 0 or len(F) == 0:
        raise error(f"{path}: empty or truncated mesh (no vertices or faces)")
    if not np.isfinite(V).all():
        raise error(f"{path}: vertex coordinates contain NaN or infinity")
    colors = _mesh_colors(mesh)
    if path.suffix.lower() == ".ply":  # one indexed mesh, read as written
        return V, F, colors
    return weld_vertices(V, F, colors)


def _mesh_colors(mesh) -> np.ndarray | None:
    """(n, 3) uint8 vertex colours of a trimesh mesh: its own, or its texture's."""
    visual = mesh.visual
    if getattr(visual, "kind", None) == "vertex":
        return np.asarray(visual.vertex_colors)[:, :3].astype(np.uint8)
    if getattr(visual, "kind", None) != "texture" or visual.uv is None:
        return None
    material = visual.material
    image = getattr(material, "baseColorTexture", None) or getattr(material, "image", None)
    if image is None:
        return None
    return sample_texture(np.asarray(image.convert("RGB")), np.asarray(visual.uv, float))


def sample_texture(image: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Bilinear colours of an image at texture coordinates, as OpenGL samples them.

    ``(0, 0)`` is the image's bottom-left corner and ``(1, 1)`` its top-right;
    texel ``(i, j)`` (row, column) has its centre at ``((j + 0.5) / w,
    1 - (i + 0.5) / h)``; coordinates repeat outside [0, 1].

    Parameters
    ----------
    image : (h, w, 3) uint8
    uv : (n, 2) float

    Returns
    -------
    (n, 3) uint8
    """
    h, w = image.shape[:2]
    x = np.asarray(uv[:, 0], float) * w - 0.5
    y = (1.0 - np.asarray(uv[:, 1], float)) * h - 0.5
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    x0, y0 = x0.astype(np.int64), y0.astype(np.int64)
    img = image.astype(np.float64)

    def at(yy, xx):
        return img[np.mod(yy, h), np.mod(xx, w)]

    top = at(y0, x0) * (1 - fx) + at(y0, x0 + 1) * fx
    bottom = at(y0 + 1, x0) * (1 - fx) + at(y0 + 1, x0 + 1) * fx
    return np.clip(np.rint(top * (1 - fy) + bottom * fy), 0, 255).astype(np.uint8)


def weld_vertices(V, F, colors=None):
    """Merge vertices of equal coordinates, keeping the order of first appearance.

    Parameters
    ----------
    V : (n, 3) float
    F : (m, 3) int
    colors : (n, k) array, optional
        Per-vertex values; a welded vertex keeps its first copy's.

    Returns
    -------
    V : (n', 3) float
        ``V`` itself when no two vertices are equal.
    F : (m', 3) int64
        Faces renumbered; those left with a repeated vertex dropped.
    colors : (n', k) array or None
    """
    _, first, inverse = np.unique(V, axis=0, return_index=True, return_inverse=True)
    if len(first) == len(V):
        return V, F, colors
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    keep = first[order]
    F = rank[inverse.ravel()][F]
    F = F[(F[:, 0] != F[:, 1]) & (F[:, 1] != F[:, 2]) & (F[:, 2] != F[:, 0])]
    return V[keep], F, (None if colors is None else colors[keep])


def png_bytes(image: np.ndarray, *, px_per_cm: float | None = None) -> bytes:
    """A PNG (8-bit RGB) of an image.

    Parameters
    ----------
    image : (h, w, 3) uint8
        RGB, row 0 at the top.
    px_per_cm : float, optional
        Scale written into the pHYs chunk (as pixels per metre), so viewers know
        the physical size; no pHYs chunk when None.

    Returns
    -------
    bytes
        The PNG file.
    """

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


#: Arrays every library.npz carries (``build_library`` writes them; :func:`load_library` checks them).
LIBRARY_FIELDS = (
    "base_V", "F", "uv_corners", "piece", "face_part", "part_names", "target_names", "target_offsets",
    "dimension_names", "dimensions", "body_fields", "body_measurements",
)  # fmt: skip


def load_library(path) -> dict:
    """The arrays of a library.npz, checked.

    Parameters
    ----------
    path : str or path-like
        The library.npz.

    Returns
    -------
    dict
        Every array of the file (lengths in cm); among them (t targets, n
        vertices, m faces):

        - ``base_V`` : (n, 3) float, the base shape.
        - ``F`` : (m, 3) int, ``uv_corners`` (m, 3, 2) float, bolt cm.
        - ``piece`` : (m,) int, bolt piece of every face; ``face_part`` : (m,) int,
          part of the parts definition (index into ``part_names``).
        - ``target_names`` : (t,) str; ``target_offsets`` : (t, n, 3) float, each
          target's vertex offsets from ``base_V``.
        - ``dimension_names`` : (d,) str; ``dimensions`` : (t + 1, d) float, the
          dimensions of the base, then of each target.
        - ``body_fields`` : (b,) str; ``body_measurements`` : (t + 1, b) float,
          the body each shape was tailored for, base first.

    Raises
    ------
    FitError
        Naming the file, for a missing, unreadable or incomplete library
        (one lacking one of :data:`LIBRARY_FIELDS`).
    """

    return load_npz(path, "library", LIBRARY_FIELDS, FitError)
