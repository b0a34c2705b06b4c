"""Harder inputs made from a shipped scan: no colours, a turntable under the stand, a stray object.

``write_variant`` reads a shipped scan directory and writes another one beside the
tests (or anywhere): the same ``meta.yaml`` and ``truth/``, and a ``scan.ply`` without
vertex colours, with a turntable disc under the dress form's stand and a large stray
box far from the garment, each optional. The additions are placed in the template
frame (cm) and carried into the scan's frame (mm) by the true pose, so only tests
and benchmarks may call this (it reads ``truth/``). Deterministic.

``write_case`` writes a shipped scan as another scanner would (:data:`CASES`: PLY in
ASCII, OBJ with a texture atlas, GLB, STL, metres, other up axes with and without
``up:``, a hole in a sleeve, a million vertices), with the true pose carried into the
file's frame; ``process`` runs clean, register and correspond on a scan directory and
gives the correspondence error against the truth (benchmarks/scan_variants.py).
"""

from __future__ import annotations

import functools
import json
import shutil
from pathlib import Path

import numpy as np
import yaml

from kimono_pipeline.io import load_mesh, write_ply
from kimono_pipeline.synthetic.mannequin import TURNTABLE, turntable  # noqa: F401 (the tests' too)

#: cm, template frame: a box (a chair, a cabinet) standing on the floor to the left of the garment
STRAY = {"centre": (-175.0, 30.0, 20.0), "size": (30.0, 60.0, 30.0), "spacing": 1.0}


def stray_box(noise_cm: float = 0.05, seed: int = 1):
    """A box far from the garment as a triangle mesh (its five visible faces), cm, template frame.

    Returns
    -------
    V : (n, 3) float
    F : (m, 3) int
    """
    c = np.asarray(STRAY["centre"], float)
    size = np.asarray(STRAY["size"], float)
    sp = STRAY["spacing"]
    Vs, Fs, n = [], [], 0
    for axis in range(3):
        for sign in (-1.0, 1.0):
            if axis == 1 and sign < 0:
                continue  # the bottom stands on the floor, unseen
            u, v = [d for d in range(3) if d != axis]
            nu, nv = (int(np.ceil(size[d] / sp)) + 1 for d in (u, v))
            gu, gv = np.meshgrid(np.linspace(-0.5, 0.5, nu), np.linspace(-0.5, 0.5, nv), indexing="ij")
            P = np.zeros((nu * nv, 3))
            P[:, u] = gu.ravel() * size[u]
            P[:, v] = gv.ravel() * size[v]
            P[:, axis] = sign * 0.5 * size[axis]
            ii, jj = np.meshgrid(np.arange(nu - 1), np.arange(nv - 1), indexing="ij")
            q = (ii * nv + jj).ravel()
            Fs.append(np.concatenate([np.c_[q, q + nv, q + nv + 1], np.c_[q, q + nv + 1, q + 1]]) + n)
            Vs.append(P + c)
            n += len(P)
    V = np.concatenate(Vs)
    return V + np.random.default_rng(seed).normal(0.0, noise_cm, V.shape), np.concatenate(Fs)


def write_variant(
    scan_dir, out_dir, *, colors: bool = False, floor: bool = True, stray: bool = True,
    dress_form: bool = False,
) -> Path:  # fmt: skip
    """Write a shipped scan without colours and with a turntable and a stray box.

    Parameters
    ----------
    scan_dir : path-like
        A shipped scan directory (``scan.ply``, ``meta.yaml``, ``truth/``).
    out_dir : path-like
        The new scan directory (created; its ``truth/`` is a copy).
    colors : bool
        Keep the vertex colours (the additions then get a neutral grey).
    floor, stray : bool
        Add the turntable (:data:`TURNTABLE`) and the stray box (:data:`STRAY`).
    dress_form : bool
        Keep meta.yaml's ``dress_form`` (and copy the form scan); False: the set-up
        without a form scan, so the shape steps alone remove the form.

    Returns
    -------
    Path
        ``out_dir``.
    """
    scan_dir, out_dir = Path(scan_dir), Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    V, F, C = load_mesh(scan_dir / "scan.ply")
    M = np.array(json.loads((scan_dir / "truth" / "pose.json").read_text())["matrix"])  # cm -> scan mm
    parts = []
    if floor:
        parts.append(turntable())
    if stray:
        parts.append(stray_box())
    Vs, Fs, n = [V], [F], len(V)
    for Vp, Fp in parts:
        Vs.append(Vp @ M[:3, :3].T + M[:3, 3])
        Fs.append(Fp + n)
        n += len(Vp)
    Vo, Fo = np.concatenate(Vs), np.concatenate(Fs)
    Co = None
    if colors and C is not None:
        Co = np.concatenate([C, np.full((len(Vo) - len(V), 3), 128, np.uint8)])
    write_ply(out_dir / "scan.ply", Vo, Fo, Co, comment="test variant of a virtual scan; units: mm")
    meta = yaml.safe_load((scan_dir / "meta.yaml").read_text(encoding="utf-8"))
    if not dress_form:
        meta.pop("dress_form", None)
    _copy_form(scan_dir, out_dir, meta)
    (out_dir / "meta.yaml").write_text(yaml.safe_dump(meta, sort_keys=False), encoding="utf-8")
    if (out_dir / "truth").exists():
        shutil.rmtree(out_dir / "truth")
    shutil.copytree(scan_dir / "truth", out_dir / "truth")
    return out_dir


def _copy_form(scan_dir: Path, out_dir: Path, meta: dict) -> None:
    """The set-up's dress-form scan that meta.yaml's ``dress_form`` names, copied beside."""
    if meta.get("dress_form"):
        dst = out_dir / meta["dress_form"]
        if dst.exists():
            shutil.rmtree(dst)
        shutil.copytree(scan_dir / meta["dress_form"], dst)


# ---------------------------------------------------------------------------------------------
# A shipped scan as other scanners write it: formats, units, axes, occlusion, density
# (benchmarks/scan_variants.py runs every case; tests/test_scan_variants.py a few)

#: The cases of :func:`write_case`, in the order the benchmark runs them.
CASES = (
    "ply",
    "ply_ascii",
    "obj_texture",
    "glb",
    "stl",
    "metres",
    "z_up_with_up",
    "z_up_no_up",
    "minus_x_up_with_up",
    "minus_x_up_no_up",
    "no_colours",
    "turntable_and_box",
    "sleeve_hole_30cm",
    "dense_1M",
    "profile_structured_light",
    "profile_photogrammetry",
    "profile_phone_lidar",
)
#: cm, template frame: the radius of the hole cut in a sleeve (``sleeve_hole_30cm``)
SLEEVE_HOLE_RADIUS = 15.0
#: vertices a ``dense_1M`` scan is subdivided to, about
DENSE_VERTICES = 1_000_000


@functools.cache
def _template_spec():
    from kimono_pipeline.synthetic.synth import template_spec  # noqa: PLC0415

    return template_spec()


def _shipped(scan_dir: Path):
    V, F, C = load_mesh(scan_dir / "scan.ply")
    meta = yaml.safe_load((scan_dir / "meta.yaml").read_text(encoding="utf-8"))
    pose = json.loads((scan_dir / "truth" / "pose.json").read_text())
    return V, F, C, meta, pose


def _finish(scan_dir: Path, out_dir: Path, meta: dict, pose: dict, A=None, unit: str = "mm") -> Path:
    """meta.yaml and truth/ of a variant whose file coordinates are ``A`` (4 x 4) of the shipped ones
    (and the set-up's dress-form scan, which keeps its own frame)."""
    _copy_form(scan_dir, out_dir, meta)
    (out_dir / "meta.yaml").write_text(yaml.safe_dump(meta, sort_keys=False), encoding="utf-8")
    if (out_dir / "truth").exists():
        shutil.rmtree(out_dir / "truth")
    shutil.copytree(scan_dir / "truth", out_dir / "truth")
    if A is not None:  # the true pose, into the variant's file frame
        M = np.asarray(A, float) @ np.array(pose["matrix"])
        new = {"from": "template frame, cm", "to": f"scan frame, {unit}", "matrix": M.tolist()}
        (out_dir / "truth" / "pose.json").write_text(json.dumps(new, indent=2) + "\n")
    return out_dir


def _ascii_ply(path: Path, V, F, C) -> None:
    head = [
        "ply",
        "format ascii 1.0",
        "comment variant of a virtual scan; units: mm",
        f"element vertex {len(V)}",
    ]
    head += ["property float x", "property float y", "property float z"]
    if C is not None:
        head += ["property uchar red", "property uchar green", "property uchar blue"]
    head += [f"element face {len(F)}", "property list uchar int vertex_indices", "end_header"]
    rows = [" ".join(f"{x:.4f}" for x in v) for v in V]
    if C is not None:
        rows = [f"{r} {c[0]} {c[1]} {c[2]}" for r, c in zip(rows, C, strict=True)]
    faces = [f"3 {a} {b} {c}" for a, b, c in F]
    path.write_text("\n".join(head + rows + faces) + "\n")


def bake_atlas(F, C, width: int = 2048):
    """Vertex colours baked into a texture atlas: a 2 x 2 texel cell per triangle.

    Corner k of triangle i samples texel ``(2 r, 2 c) + ((0, 0), (0, 1), (1, 0))[k]`` of
    its cell (row r, column c) at the texel's centre, which holds that corner's vertex
    colour (the fourth texel their mean), so that bilinear sampling at the corners
    gives the vertex colours back exactly.

    Returns
    -------
    image : (h, width, 3) uint8
    uv : (m, 3, 2) float
        Per face corner (OpenGL: (0, 0) the image's bottom-left).
    """
    F, C = np.asarray(F), np.asarray(C)
    per_row = width // 2
    rows = -(-len(F) // per_row)
    h = 2 * rows
    image = np.zeros((h, width, 3), np.uint8)
    i = np.arange(len(F))
    r0, c0 = 2 * (i // per_row), 2 * (i % per_row)
    offsets = ((0, 0), (0, 1), (1, 0))
    uv = np.zeros((len(F), 3, 2))
    for k, (dr, dc) in enumerate(offsets):
        image[r0 + dr, c0 + dc] = C[F[:, k]]
        uv[:, k, 0] = (c0 + dc + 0.5) / width
        uv[:, k, 1] = 1.0 - (r0 + dr + 0.5) / h
    image[r0 + 1, c0 + 1] = C[F].mean(axis=1).astype(np.uint8)
    return image, uv


def _textured_obj(out_dir: Path, V, F, C) -> None:
    from PIL import Image  # noqa: PLC0415

    image, uv = bake_atlas(F, C)
    Image.fromarray(image).save(out_dir / "scan_atlas.png")
    (out_dir / "scan.mtl").write_text(
        "newmtl scan\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nmap_Kd scan_atlas.png\n", encoding="utf-8"
    )
    lines = ["# variant of a virtual scan; units: mm", "mtllib scan.mtl", "usemtl scan"]
    lines += [f"v {x:.4f} {y:.4f} {z:.4f}" for x, y, z in V]
    lines += [f"vt {u:.7f} {v:.7f}" for u, v in uv.reshape(-1, 2)]
    t = 3 * np.arange(len(F)) + 1
    lines += [f"f {a}/{ta} {b}/{ta + 1} {c}/{ta + 2}" for (a, b, c), ta in zip(F + 1, t, strict=True)]
    (out_dir / "scan.obj").write_text("\n".join(lines) + "\n", encoding="utf-8")


def sleeve_point(scan_dir: Path) -> np.ndarray:
    """A point on the left sleeve's lower part, cm, template frame, from the truth.

    The true place (``truth/correspondence.npy``) of the template's ``sode_L`` vertex at
    a fifth of the sleeve's height from its bottom, halfway along it.
    """
    with np.load(scan_dir.parent / "template" / "template.npz") as t:
        names = [str(p) for p in t["part_names"]]
        F, fp = t["F"], t["face_part"]
    true = np.load(scan_dir / "truth" / "correspondence.npy").astype(float)
    sv = np.unique(F[fp == names.index("sode_L")])
    P = true[sv]
    lo, hi = np.percentile(P[:, 1], [0.0, 100.0])
    near = np.abs(P[:, 1] - (lo + 0.2 * (hi - lo))) < 1.5
    Q = P[near]
    return Q[np.argmin(np.abs(Q[:, 0] - np.median(Q[:, 0])))]


def write_case(case: str, scan_dir, out_dir) -> Path:
    """A shipped scan re-saved as case ``case`` of :data:`CASES`, as a scan directory.

    The directory holds ``meta.yaml`` (the shipped one, with ``units``, ``up`` and
    ``file`` as the case's scanner would write them) and the mesh in its format and
    unit, and ``truth/`` with the true pose carried into the file's frame (so that
    ``benchmarks/correspond_report.truth_in_registered_frame`` applies as it is).

    - ``ply``: the shipped file, as it is; ``ply_ascii``: the same in ASCII;
    - ``obj_texture``: OBJ + MTL + PNG atlas (:func:`bake_atlas`), no vertex colours;
    - ``glb``: binary glTF with vertex colours, in metres (glTF's unit);
    - ``stl``: binary STL (no colours), mm; ``metres``: PLY in metres;
    - ``z_up_*`` / ``minus_x_up_*``: the scan turned so that its up is the file's +Z / -X,
      with or without ``up:`` in meta.yaml;
    - ``no_colours``, ``turntable_and_box``: :func:`write_variant`;
    - ``sleeve_hole_30cm``: the faces within :data:`SLEEVE_HOLE_RADIUS` of
      :func:`sleeve_point` (placed by the true pose) removed;
    - ``dense_1M``: subdivided (midpoints, colours interpolated) to about
      :data:`DENSE_VERTICES` vertices;
    - ``profile_<name>``: the scan's garment (meta.yaml's body and seed) made again and
      scanned with that scanner profile (:data:`kimono_pipeline.synthetic.profiles.PROFILES`),
      with its truth.

    Returns
    -------
    Path
        ``out_dir`` (``scan_dir`` itself for ``ply``).
    """
    import trimesh  # noqa: PLC0415

    from kimono_pipeline.scan.register import up_rotation  # noqa: PLC0415

    scan_dir, out_dir = Path(scan_dir), Path(out_dir)
    if case not in CASES:
        raise ValueError(f"unknown case {case!r}; expected one of {CASES}")
    if case == "ply":
        return scan_dir
    if case.startswith("profile_"):
        from kimono_pipeline.synthetic.synth import run_synth  # noqa: PLC0415

        meta = yaml.safe_load((scan_dir / "meta.yaml").read_text(encoding="utf-8"))
        run_synth(
            meta["body_cm"], seed=meta["scanner"]["seed"], out=out_dir, spec=_template_spec(),
            scan_id=meta["id"], profile=case.removeprefix("profile_"),
        )  # fmt: skip
        return out_dir
    if case in ("no_colours", "turntable_and_box"):
        return write_variant(
            scan_dir, out_dir, colors=False, floor=case != "no_colours", stray=case != "no_colours"
        )
    out_dir.mkdir(parents=True, exist_ok=True)
    V, F, C, meta, pose = _shipped(scan_dir)
    A = None
    if case == "ply_ascii":
        _ascii_ply(out_dir / "scan.ply", V, F, C)
    elif case == "obj_texture":
        _textured_obj(out_dir, V, F, C)
    elif case == "glb":
        A = np.diag([1e-3, 1e-3, 1e-3, 1.0])
        m = trimesh.Trimesh(V * 1e-3, F, vertex_colors=C, process=False)
        (out_dir / "scan.glb").write_bytes(m.export(file_type="glb"))
        meta["units"] = "m"
    elif case == "stl":
        (out_dir / "scan.stl").write_bytes(trimesh.Trimesh(V, F, process=False).export(file_type="stl"))
    elif case == "metres":
        A = np.diag([1e-3, 1e-3, 1e-3, 1.0])
        write_ply(out_dir / "scan.ply", V * 1e-3, F, C, comment="variant of a virtual scan; units: m")
        meta["units"] = "m"
    elif case.startswith(("z_up", "minus_x_up")):
        up = "+z" if case.startswith("z_up") else "-x"
        A = np.eye(4)
        A[:3, :3] = up_rotation(up).T  # the file's +Y (up) -> its +Z / -X
        write_ply(out_dir / "scan.ply", V @ A[:3, :3].T, F, C, comment="variant of a virtual scan; units: mm")
        if case.endswith("_with_up"):
            meta["up"] = up
    elif case == "sleeve_hole_30cm":
        M = np.array(pose["matrix"])
        centre = M[:3, :3] @ sleeve_point(scan_dir) + M[:3, 3]
        radius = SLEEVE_HOLE_RADIUS * float(np.cbrt(np.linalg.det(M[:3, :3])))
        near = np.linalg.norm(V - centre, axis=1) < radius
        keep = ~near[F].any(axis=1)
        used = np.unique(F[keep])
        index = np.full(len(V), -1)
        index[used] = np.arange(len(used))
        write_ply(out_dir / "scan.ply", V[used], index[F[keep]], C[used], comment="variant; units: mm")
    elif case == "dense_1M":
        from trimesh.remesh import subdivide  # noqa: PLC0415

        Vd, Fd, Cd = V, F, C.astype(float)
        while len(Vd) < 0.6 * DENSE_VERTICES:
            Vd, Fd, attr = subdivide(Vd, Fd, vertex_attributes={"c": Cd})
            Cd = attr["c"]
        write_ply(out_dir / "scan.ply", Vd, Fd, np.rint(Cd).astype(np.uint8), comment="variant; units: mm")
    return _finish(scan_dir, out_dir, meta, pose, A, unit=meta.get("units", "mm"))


def truth_error(scan_dir, corresponded_ply, register_fig) -> np.ndarray:
    """Per template vertex, mm: the corresponded vertex against its true place, carried into the
    registered frame by the true pose and the registration (as benchmarks/correspond_report.py)."""
    import trimesh  # noqa: PLC0415

    scan_dir = Path(scan_dir)
    pose = np.array(json.loads((scan_dir / "truth" / "pose.json").read_text())["matrix"])
    C = np.array(register_fig["matrix_scan_to_template"]) @ pose
    true = np.load(scan_dir / "truth" / "correspondence.npy").astype(float) @ C[:3, :3].T + C[:3, 3]
    X = np.asarray(trimesh.load(corresponded_ply, process=False).vertices, float)
    return 10.0 * np.linalg.norm(X - true, axis=1)


def process(scan_dir, work, config="config.yaml", template="raw_scans/template") -> dict:
    """clean -> register -> correspond a scan directory through the stages' ``run()``, with
    ``config``'s settings and meta.yaml's body, as ``kimono-pipeline process-scan --config``
    (``config=None``: the package's settings, as without ``--config``).

    Returns
    -------
    dict
        ``accepted`` (bool), ``message`` (the refusal, one line), ``stage`` (the one that
        refused), ``mean_mm`` and ``p95_mm`` (:func:`truth_error`), ``seconds`` and the
        register figures ``up``, ``up_source``.
    """
    import time  # noqa: PLC0415

    from kimono_pipeline.config import load_config  # noqa: PLC0415
    from kimono_pipeline.correspond.stage import run as correspond  # noqa: PLC0415
    from kimono_pipeline.errors import InputError  # noqa: PLC0415
    from kimono_pipeline.scan.clean import run as clean  # noqa: PLC0415
    from kimono_pipeline.scan.files import meta_body  # noqa: PLC0415
    from kimono_pipeline.scan.register import run as register  # noqa: PLC0415
    from kimono_pipeline.tailoring.sizing import sizing_options  # noqa: PLC0415

    cfg = load_config(config) if config is not None else {}
    sizing = sizing_options(cfg["sizing"]) if cfg.get("sizing") else {}
    work = Path(work)
    work.mkdir(parents=True, exist_ok=True)
    out = {"accepted": False, "message": "", "stage": None, "mean_mm": None, "p95_mm": None}
    t0 = time.perf_counter()
    stage = "clean"
    try:
        clean(scan_dir, work / "clean.ply", work / "clean.json", **cfg.get("clean", {}))
        stage = "register"
        rfig = register(
            scan_dir, template, work / "registered.ply", work / "register.json", ply=work / "clean.ply",
            **cfg.get("register", {}),
        )  # fmt: skip
        out.update(up=rfig["up"], up_source=rfig["up_source"])
        stage = "correspond"
        correspond(
            work / "registered.ply", template, work / "corresponded.ply", work / "correspond.json",
            body=meta_body(scan_dir), sizing=sizing, **cfg.get("correspond", {}),
        )  # fmt: skip
    except InputError as exc:
        out.update(message=" ".join(str(exc).split()), stage=stage, seconds=time.perf_counter() - t0)
        return out
    out["seconds"] = time.perf_counter() - t0
    e = truth_error(scan_dir, work / "corresponded.ply", rfig)
    out.update(accepted=True, mean_mm=float(e.mean()), p95_mm=float(np.percentile(e, 95)))
    return out
