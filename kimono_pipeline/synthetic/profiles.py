"""Scanner profiles: what kinds of real scanners and set-ups deliver, for the virtual scanner.

A profile is the scanner's settings (:class:`~.scanner.ScannerSettings`: views, noise,
density, holes, a turntable) and the files it writes (format, unit, up axis, colours).
The figures are those typical of each kind (docs/method/synthetic.md):

- ``virtual``: the shipped scans' scanner: PLY, mm, +Y up, vertex colours, 16 views.
- ``structured_light``: a tripod structured-light scanner: PLY, mm, no colours, dense
  (depth-9 reconstruction, ~100 000 vertices), 0.3 mm noise, no low views and a few
  dark patches that return nothing (holes).
- ``photogrammetry``: photos on a turntable: OBJ + MTL + JPEG texture atlas, metres,
  Z up (the tools' default), 1.5 mm noise, the turntable under the stand.
- ``phone_lidar``: a phone walked around the form: GLB with vertex colours, metres,
  coarse (~15 000 vertices), 3 mm noise, ten views, large holes.

:func:`write_scan_mesh` writes a scan in a profile's files; only the generator uses it.
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from PIL import Image

from ..io import write_bytes, write_ply, write_text
from .scanner import ScannerSettings


@dataclass(frozen=True)
class ScanProfile:
    """A kind of scanner and set-up.

    Parameters
    ----------
    name : str
    scanner : dict
        Fields of :class:`~.scanner.ScannerSettings` that differ from its defaults.
    format : str
        ``"ply"``, ``"obj"`` (+ MTL + JPEG atlas) or ``"glb"``.
    unit : str
        ``"mm"`` or ``"m"``: the file's unit.
    up : str
        The file's up axis (``"+y"`` or ``"+z"``).
    colors : bool
        Whether the file carries colours (vertex colours, or the OBJ's atlas).
    """

    name: str
    scanner: dict = field(default_factory=dict)
    format: str = "ply"
    unit: str = "mm"
    up: str = "+y"
    colors: bool = True

    def settings(self) -> ScannerSettings:
        """The scanner's settings of this profile."""
        return replace(ScannerSettings(), **self.scanner)


PROFILES = {
    p.name: p
    for p in (
        ScanProfile("virtual"),
        ScanProfile(
            "structured_light",
            scanner={"noise_mm": 0.3, "voxel": 0.2, "poisson_depth": 9, "target_vertices": 100_000,
                     "rings": (8, 4, 0), "holes": 3, "hole_radius": 6.0},
            colors=False,
        ),
        ScanProfile(
            "photogrammetry",
            scanner={"noise_mm": 1.5, "target_vertices": 30_000, "turntable": True},
            format="obj", unit="m", up="+z",
        ),
        ScanProfile(
            "phone_lidar",
            scanner={"noise_mm": 3.0, "voxel": 0.45, "trim_distance": 0.8, "target_vertices": 15_000,
                     "rings": (8, 2, 0), "holes": 5, "hole_radius": 8.0},
            format="glb", unit="m",
        ),
    )
}  # fmt: skip

#: the file name of each format's mesh
MESH_FILE = {"ply": "scan.ply", "obj": "scan.obj", "glb": "scan.glb"}
#: the rotation taking the scanner's +Y to the file's up axis
UP_FROM_Y = {"+y": np.eye(3), "+z": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])}
#: mm per file unit
MM_PER_UNIT = {"mm": 1.0, "m": 1000.0}


def file_frame(profile: ScanProfile) -> np.ndarray:
    """(4, 4) float: the scanner's frame (mm, +Y up) -> the profile's file frame and unit."""
    A = np.eye(4)
    A[:3, :3] = UP_FROM_Y[profile.up] / MM_PER_UNIT[profile.unit]
    return A


def write_scan_mesh(out_dir, V_mm, F, colors, profile: ScanProfile) -> tuple[str, np.ndarray]:
    """Write a scan (mm, the scanner's +Y-up frame) as the profile's scanner writes it.

    Parameters
    ----------
    out_dir : path-like
        The scan directory.
    V_mm : (n, 3) float
    F : (m, 3) int
    colors : (n, 3) uint8
    profile : ScanProfile

    Returns
    -------
    name : str
        The mesh file's name (:data:`MESH_FILE`).
    A : (4, 4) float
        :func:`file_frame`, to carry the true pose into the file's frame.
    """
    out_dir = Path(out_dir)
    A = file_frame(profile)
    V = np.asarray(V_mm, float) @ A[:3, :3].T
    C = colors if profile.colors else None
    name = MESH_FILE[profile.format]
    comment = f"kimono_pipeline virtual scan; units: {profile.unit}"
    if profile.name != "virtual":
        comment = f"kimono_pipeline virtual scan, profile {profile.name}; units: {profile.unit}"
    if profile.format == "ply":
        write_ply(out_dir / name, V, F, C, comment=comment)
    elif profile.format == "obj":
        _write_textured_obj(out_dir, V, F, C, comment)
    elif profile.format == "glb":
        import trimesh  # noqa: PLC0415

        mesh = trimesh.Trimesh(V, F, vertex_colors=C, process=False)
        write_bytes(out_dir / name, mesh.export(file_type="glb"))
    else:
        raise ValueError(f"profile {profile.name!r}: unknown format {profile.format!r}")
    return name, A


def vertex_atlas(colors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A texture atlas holding each vertex's colour in a 2 x 2 texel block.

    Vertex i's block is at row ``2 (i // (w / 2))``, column ``2 (i % (w / 2))``; its
    texture coordinate is the block's centre, where bilinear sampling averages four
    texels of its own colour (so a JPEG's block artefacts blur it little).

    Parameters
    ----------
    colors : (n, 3) uint8

    Returns
    -------
    image : (h, w, 3) uint8
        ``w`` a power of two, ``h`` even.
    uv : (n, 2) float
        OpenGL convention ((0, 0) the image's bottom-left).
    """
    n = len(colors)
    w = 2 * int(2 ** np.ceil(np.log2(max(np.sqrt(n), 1.0))))
    per_row = w // 2
    h = 2 * -(-n // per_row)
    image = np.zeros((h, w, 3), np.uint8)
    i = np.arange(n)
    r, c = 2 * (i // per_row), 2 * (i % per_row)
    for dr in (0, 1):
        for dc in (0, 1):
            image[r + dr, c + dc] = colors
    uv = np.c_[(c + 1.0) / w, 1.0 - (r + 1.0) / h]
    return image, uv


def _write_textured_obj(out_dir: Path, V, F, C, comment: str) -> None:
    lines = [f"# {comment}", "mtllib scan.mtl", "usemtl scan"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in V]
    if C is None:
        lines += [f"f {a} {b} {c}" for a, b, c in np.asarray(F) + 1]
        write_text(out_dir / "scan.mtl", "newmtl scan\nKd 0.8 0.8 0.8\n")
    else:
        image, uv = vertex_atlas(C)
        buf = io.BytesIO()
        Image.fromarray(image).save(buf, format="JPEG", quality=92, subsampling=0)
        write_bytes(out_dir / "scan_atlas.jpg", buf.getvalue())
        write_text(out_dir / "scan.mtl", "newmtl scan\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nmap_Kd scan_atlas.jpg\n")
        lines += [f"vt {u:.7f} {v:.7f}" for u, v in uv]
        lines += [f"f {a}/{a} {b}/{b} {c}/{c}" for a, b, c in np.asarray(F) + 1]
    write_text(out_dir / "scan.obj", "\n".join(lines) + "\n")
