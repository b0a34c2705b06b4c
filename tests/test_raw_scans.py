"""The shipped raw_scans against their own ground truth."""

import json

import numpy as np
import pytest
import trimesh
import yaml

from kimono_pipeline.config import load_manifest, scan_mesh_path
from kimono_pipeline.io import load_mesh
from tests.conftest import RAW

ROWS = load_manifest(RAW / "manifest.tsv")
IDS = [r["id"] for r in ROWS]


def test_targets_vary_each_measurement_in_both_directions_and_not_all_together():
    base = next(r for r in ROWS if r["role"] == "base")
    targets = [r for r in ROWS if r["role"] == "target"]
    assert len(targets) == 14
    for key, lo, hi in (("height", 148, 168), ("hip", 86, 99), ("bust", 78, 92)):
        vals = [t[key] for t in targets]
        assert min(vals) <= lo and max(vals) >= hi, key
        assert any(v < base[key] for v in vals) and any(v > base[key] for v in vals), key
    yk = [t["yuki"] for t in targets]
    assert min(yk) <= 61 and max(yk) >= 69
    # not all together: some target is taller but not wider at the hip
    assert any(t["height"] > base["height"] and t["hip"] <= base["hip"] for t in targets)


def test_arm_length_varies_apart_from_height_whichever_target_is_left_out():
    """Leave-one-out fitting (benchmarks/fit_report.py) needs every direction of the
    body measurements in at least two targets: with yuki a linear function of
    height in the rest, a left-out long-armed body cannot be told from a tall one."""
    targets = [r for r in ROWS if r["role"] == "target"]
    for out in targets:
        rest = [t for t in targets if t is not out]
        h = np.array([t["height"] for t in rest])
        y = np.array([t["yuki"] for t in rest])
        A = np.c_[np.ones_like(h), h]
        resid = y - A @ np.linalg.lstsq(A, y, rcond=None)[0]
        assert np.abs(resid).max() >= 1.5, out["id"]


#: per scanner profile: the mesh file, its unit, its up axis, vertices (least, most), largest file
PROFILE_FILES = {
    "virtual": ("scan.ply", "mm", 1, (50_000, 150_000), 3_000_000),
    "photogrammetry": ("scan.obj", "m", 2, (25_000, 40_000), 4_500_000),
    "structured_light": ("scan.ply", "mm", 1, (80_000, 120_000), 4_500_000),
}


@pytest.mark.parametrize("scan_id", IDS)
def test_scan_is_small_in_its_profiles_format_and_has_its_truth(scan_id):
    d = RAW / scan_id
    meta = yaml.safe_load((d / "meta.yaml").read_text())
    row = next(r for r in ROWS if r["id"] == scan_id)
    profile = row["source"].split("profile=")[1] if "profile=" in row["source"] else "virtual"
    name, unit, up_axis, (lo, hi), size = PROFILE_FILES[profile]
    assert scan_mesh_path(d, meta).name == name and meta["units"] == unit
    assert (d / name).stat().st_size <= size
    V, _, C = load_mesh(d / name)
    assert lo <= len(V) <= hi
    assert (C is None) == (profile == "structured_light")
    ext = (V.max(axis=0) - V.min(axis=0)) * {"mm": 1.0, "m": 1000.0}[unit]
    assert 1_200 < ext.max() < 2_000  # a 1.3-1.7 m garment, in millimetres
    M = np.array(json.loads((d / "truth" / "pose.json").read_text())["matrix"])
    up = M[:3, 1] / np.linalg.norm(M[:3, 1])  # the template's +Y in the file's frame
    assert up[up_axis] > np.cos(np.radians(5.01))  # upright along the file's up axis
    corr = np.load(d / "truth" / "correspondence.npy")
    with np.load(RAW / "template" / "template.npz") as t:
        assert corr.shape == t["V"].shape
        assert np.load(d / "truth" / "uv_corners.npy").shape == t["uv_corners"].shape
    dims = json.loads((d / "truth" / "dimensions.json").read_text())
    assert dims["unit"] == "cm" and dims["kitake"] > 100


def test_scan_surface_matches_the_posed_truth_within_noise():
    import open3d as o3d

    d = RAW / IDS[0]
    pose = json.loads((d / "truth" / "pose.json").read_text())
    M = np.array(pose["matrix"])
    truth = trimesh.load(d / "truth" / "kimono_surface.ply", process=False)
    Vt = truth.vertices @ M[:3, :3].T + M[:3, 3]
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(Vt.astype(np.float32)), o3d.core.Tensor(np.asarray(truth.faces, np.uint32))
    )
    scan = trimesh.load(d / "scan.ply", process=False)
    dist = scene.compute_distance(o3d.core.Tensor(np.asarray(scan.vertices, np.float32))).numpy()
    # the garment part of the scan (the mannequin parts and fragments are farther)
    near = dist[dist < 20.0]
    assert near.size > 0.7 * dist.size
    assert np.median(near) < 1.5  # mm: ~1 mm noise, Poisson smoothing
    # the pose is a similarity with the mm scale and a small tilt
    R = np.array(pose["rotation"])
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-9)
    assert pose["scale"] == 10.0 and R[1, 1] > np.cos(np.radians(5.01))


def test_scan_colours_are_the_bolt_print_where_the_cloth_is():
    """A scan vertex has the print's colour at its place on the true cloth (the
    truth's bolt UV), not at a place 2.5-3 mm off along each axis, where the
    Poisson reconstruction's own colours lay on every scan before the scanner
    took them from its range samples (matching then: 0.68 of the garment's
    vertices on M_long_arm, 0.72 shifted back; now 0.91)."""
    from kimono_pipeline.synthetic.scanner import ScannerSettings
    from kimono_pipeline.texture.prints import bolt_color

    d = RAW / "M_long_arm"
    scan = trimesh.load(d / "scan.ply", process=False)
    M = np.array(json.loads((d / "truth" / "pose.json").read_text())["matrix"])
    V = (np.asarray(scan.vertices, float) - M[:3, 3]) @ np.linalg.inv(M[:3, :3]).T  # template frame, cm
    C = np.asarray(scan.visual.vertex_colors)[:, :3] / 255.0
    truth = trimesh.load(d / "truth" / "kimono_surface.ply", process=False)
    uv_corners = np.load(d / "truth" / "uv_corners.npy").astype(float)

    def matching(shift_cm):
        q, dist, f = trimesh.proximity.closest_point(truth, V + shift_cm)
        bary = trimesh.triangles.points_to_barycentric(truth.triangles[f], q)
        uv = np.einsum("ij,ijk->ik", bary, uv_corners[f])
        on = dist < 0.3  # cm: the garment (not the dress form, the fragments)
        err = np.linalg.norm(bolt_color(uv[on], ScannerSettings().pattern) - C[on], axis=1)
        return np.mean(err < 0.1)

    here = matching(np.zeros(3))
    assert here > 0.88
    assert here > matching(np.array([-0.3, -0.25, -0.25])) + 0.05


#: cm: how far a regenerated float may lie from the shipped one. The generator's
#: floats change in their last bits with the CPU (numpy's SIMD paths): on an AMD
#: EPYC the template's V came out up to 3.5e-12 cm off the shipped (made on another
#: machine) on 16164 of 38196 coordinates, the base scan's truth 6.7e-14 cm on 26
FLOAT_ATOL = 1e-9


def _same_floats(a, b, what):
    """``a`` and ``b`` (arrays, JSON values) equal, floats within FLOAT_ATOL."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), what
        for k in a:
            _same_floats(a[k], b[k], f"{what}/{k}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), what
        for k, (x, y) in enumerate(zip(a, b, strict=True)):
            _same_floats(x, y, f"{what}[{k}]")
    elif isinstance(a, float) or (isinstance(a, np.ndarray) and a.dtype.kind == "f"):
        assert (
            np.shape(a) == np.shape(b) and np.abs(np.asarray(a) - np.asarray(b)).max(initial=0) <= FLOAT_ATOL
        ), what
    elif isinstance(a, np.ndarray) and a.dtype.kind == "U" and a.ndim == 0 and str(a)[:1] in "{[":
        _same_floats(json.loads(str(a)), json.loads(str(b)), what)
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and np.array_equal(a, b), what
    else:
        assert a == b, what


def test_shipped_files_are_what_the_generator_makes(tmp_path):
    """`kimono-pipeline make-raw-scans` regenerates the shipped files (checked here
    for the template and the base scan; the command does all 13): byte for byte where
    no float is involved and on the same machine, the floats within FLOAT_ATOL on
    another CPU, and the scan, a Poisson reconstruction of noisy samples, as a surface."""
    import open3d as o3d

    from kimono_pipeline.synthetic.garment import build_kimono, make_spec
    from kimono_pipeline.synthetic.synth import (
        BASE,
        FORM_SEED,
        TEMPLATE_EDGE,
        base_dims,
        run_form_scan,
        run_synth,
        write_template,
    )

    d = base_dims()
    k = build_kimono(d, spec=make_spec(d, edge=TEMPLATE_EDGE))
    for out in ("template", "again"):
        write_template(tmp_path / out, k)
    for name in ("template.npz", "template.obj", "template.json"):
        # deterministic: the same bytes twice on this machine
        assert (tmp_path / "template" / name).read_bytes() == (tmp_path / "again" / name).read_bytes()
    for name in ("template.obj", "template.json"):
        assert (tmp_path / "template" / name).read_bytes() == (RAW / "template" / name).read_bytes()
    with (
        np.load(tmp_path / "template" / "template.npz") as a,
        np.load(RAW / "template" / "template.npz") as b,
    ):
        assert a.files == b.files
        for f in b.files:
            _same_floats(a[f], b[f], f"template.npz:{f}")
    run_synth(
        BASE, seed=1000, out=tmp_path / BASE["id"], spec=k.spec, scan_id=BASE["id"], dress_form="dress_form"
    )
    new, old = tmp_path / BASE["id"], RAW / BASE["id"]
    for rel in ("meta.yaml", "truth/uv_corners.npy", "truth/pose.json", "truth/dimensions.json"):
        assert (new / rel).read_bytes() == (old / rel).read_bytes(), rel
    # the base set-up's bare form: the same meta.yaml and pose, about the same vertices
    run_form_scan(BASE, seed=FORM_SEED, out=new / "dress_form", spec=k.spec, of=BASE["id"])
    for rel in ("meta.yaml", "truth/pose.json"):
        assert (new / "dress_form" / rel).read_bytes() == (old / "dress_form" / rel).read_bytes(), rel
    a, b = (trimesh.load(x / "dress_form" / "scan.ply", process=False) for x in (new, old))
    assert abs(len(a.vertices) - len(b.vertices)) <= 1e-3 * len(b.vertices)
    _same_floats(np.load(new / "truth/correspondence.npy"), np.load(old / "truth/correspondence.npy"), "corr")
    a, b = (trimesh.load(x / "truth/kimono_surface.ply", process=False) for x in (new, old))
    assert np.array_equal(a.faces, b.faces)
    _same_floats(np.asarray(a.vertices, float), np.asarray(b.vertices, float), "kimono_surface.ply")
    # the scan (mm): on the AMD EPYC 62996 vertices against the shipped 62997, its
    # vertices 0.003 mm from the shipped surface on average, p99 0.055, 1.2 at most
    a, b = (trimesh.load(x / "scan.ply", process=False) for x in (new, old))
    assert abs(len(a.vertices) - len(b.vertices)) <= 1e-3 * len(b.vertices)
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(np.asarray(b.vertices, np.float32)), o3d.core.Tensor(np.asarray(b.faces, np.uint32))
    )
    dist = scene.compute_distance(o3d.core.Tensor(np.asarray(a.vertices, np.float32))).numpy()
    assert dist.mean() < 0.02 and np.percentile(dist, 99) < 0.2
    # ... and its colours those of the shipped scan's nearest vertex
    from scipy.spatial import cKDTree

    _, j = cKDTree(np.asarray(b.vertices, float)).query(np.asarray(a.vertices, float))
    ca, cb = (np.asarray(m.visual.vertex_colors)[:, :3].astype(int) for m in (a, b))
    assert np.mean(np.abs(ca - cb[j]).max(axis=1) <= 25) > 0.97
