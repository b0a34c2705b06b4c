"""Scans as real set-ups deliver them: another up axis, said in meta.yaml's up: or found
from the scan's shape; a wrong up: or a shape whose up cannot be told is refused; clutter
and occlusion that do not move the registration."""

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh
import yaml
from scipy.spatial import cKDTree

from kimono_pipeline.errors import RegistrationError
from kimono_pipeline.io import load_mesh, load_template, write_ply
from kimono_pipeline.scan.files import load_scan
from kimono_pipeline.scan.register import UP_AXES, RegisterSettings, detect_up, register, up_rotation

ROOT = Path(__file__).resolve().parents[1]
BASE = ROOT / "raw_scans/base_9AR"


@pytest.mark.parametrize("up", sorted(UP_AXES))
def test_up_rotation_turns_the_axis_up_and_is_a_rotation(up):
    R = up_rotation(up)
    np.testing.assert_allclose(R @ np.array(UP_AXES[up]), [0.0, 1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)


@pytest.fixture(scope="module")
def template():
    t = load_template(ROOT / "raw_scans/template")
    return t["V"], t["F"]


@pytest.fixture(scope="module")
def shipped(template):
    V, F, colors, meta = load_scan(BASE)
    return V, F, colors, register(V, F, "mm", *template)


def _turned(tmp_path, shipped, up, meta_up):
    """The shipped scan as a scanner with ``up`` as its up axis writes it."""
    V, F, colors, _ = shipped
    d = tmp_path / f"scan_{up}"
    d.mkdir()
    write_ply(d / "scan.ply", V @ up_rotation(up), F, colors)  # R^T: +Y -> the file's up
    meta = yaml.safe_load((BASE / "meta.yaml").read_text())
    if meta_up:
        meta["up"] = up
    (d / "meta.yaml").write_text(yaml.safe_dump(meta, allow_unicode=True))
    return d


@pytest.mark.parametrize("up", ["-x"])
def test_a_scan_with_another_up_axis_registers_as_the_shipped_one(tmp_path, template, shipped, up):
    V0, _, _, r0 = shipped
    d = _turned(tmp_path, shipped, up, meta_up=True)
    V, F, _, meta = load_scan(d)
    r = register(V, F, meta["units"], *template, up=meta["up"])
    assert r["up"] == up and r["up_source"] == "meta.yaml"
    X0 = V0 @ r0["matrix"][:3, :3].T + r0["matrix"][:3, 3]
    X = V @ r["matrix"][:3, :3].T + r["matrix"][:3, 3]
    # the same registered surface: ICP's sampling of a turned cloud differs slightly
    assert np.abs(X - X0).max() < 0.3  # cm
    assert abs(r["tilt_deg"] - r0["tilt_deg"]) < 0.5


def test_the_up_axis_of_every_shipped_scan_is_told_from_its_shape():
    for d in sorted(p for p in (ROOT / "raw_scans").iterdir() if (p / "meta.yaml").is_file()):
        V, _, _, _ = load_scan(d)
        r = detect_up(V)
        up = yaml.safe_load((d / "meta.yaml").read_text()).get("up", "+z" if d.name == "mid_tall" else "+y")
        # mid_tall: photogrammetry writes Z up, and its meta.yaml does not say so
        assert r["up"] == up and r["ratio"] > 3.0 and r["ratio"] > 2.0 * r["next_ratio"], (d.name, r)


@pytest.mark.parametrize("up", ["-y"])
def test_without_up_the_axis_is_found_and_the_scan_registered_as_shipped(tmp_path, template, shipped, up):
    V0, _, _, r0 = shipped
    d = _turned(tmp_path, shipped, up, meta_up=False)
    V, F, _, meta = load_scan(d)
    r = register(V, F, meta["units"], *template)
    assert r["up"] == up and r["up_source"] == "detected from the shape"
    X0 = V0 @ r0["matrix"][:3, :3].T + r0["matrix"][:3, 3]
    X = V @ r["matrix"][:3, :3].T + r["matrix"][:3, 3]
    assert np.abs(X - X0).max() < 0.3  # cm


def test_a_wrong_up_in_meta_yaml_is_caught(tmp_path, template, shipped):
    d = _turned(tmp_path, shipped, "+z", meta_up=False)
    V, F, _, meta = load_scan(d)
    with pytest.raises(RegistrationError, match=r"meta.yaml's up: -x disagrees with the scan's shape, whose "
                       r"up axis is \+z \(width ratio \d"):  # fmt: skip
        register(V, F, meta["units"], *template, up="-x")


def test_a_shape_whose_up_cannot_be_told_is_refused_asking_for_up(template):
    ball = trimesh.creation.icosphere(subdivisions=4, radius=700.0)  # mm: a garment's size, no kimono
    with pytest.raises(
        RegistrationError, match=r"up axis cannot be told from its shape .*set up: in meta.yaml"
    ):
        register(np.asarray(ball.vertices), np.asarray(ball.faces), "mm", *template)


def _registered_offset(r, r0, X):
    """Mean displacement, mm, of the points ``X`` (scan frame) between two registrations."""
    A = X @ r["matrix"][:3, :3].T + r["matrix"][:3, 3]
    B = X @ r0["matrix"][:3, :3].T + r0["matrix"][:3, 3]
    return 10.0 * np.linalg.norm(A - B, axis=1).mean()


def test_a_turntable_a_stray_box_or_a_missing_sleeve_bottom_do_not_move_the_registration(
    template, base_9AR_processed
):
    """The pose comes from the hem line and the back's symmetry, not from extreme points:
    with the height from the lowest vertices and x from the widest ones, the turntable
    moved the garment by 45 mm, the box by 637 mm and the missing sleeve end by 36 mm."""
    from tests.scan_variants import stray_box, turntable

    V, F, C = load_mesh(base_9AR_processed / "clean.ply")
    pose = np.array(json.loads((BASE / "truth" / "pose.json").read_text())["matrix"])  # cm -> mm
    r0 = register(V, F, "mm", *template)
    assert r0["fitness"] > 0.99 and r0["tilt_deg"] < 5.0

    def add(Vp, Fp):
        return np.concatenate([V, Vp @ pose[:3, :3].T + pose[:3, 3]]), np.concatenate([F, Fp + len(V)])

    def without(gone):
        index = np.cumsum(~gone) - 1
        return V[~gone], index[F[~gone[F].any(axis=1)]]

    inv = np.linalg.inv(pose)
    X = V @ inv[:3, :3].T + inv[:3, 3]  # template frame, cm
    bottom = (X[:, 0] > 40.0) & (X[:, 1] < 95.0)  # the left sleeve's lower half
    end = X[:, 0] > 56.0  # its outer 8 cm
    cases = {
        "turntable": add(*turntable()),
        "stray box": add(*stray_box()),
        "no sleeve bottom": without(bottom),
        "no sleeve end": without(end),
    }
    for name, (Vc, Fc) in cases.items():
        r = register(Vc, Fc, "mm", *template, up="+y")  # clean removes these before up is found
        assert _registered_offset(r, r0, V) < 0.5, name  # mm; the garment's own vertices


def test_register_figures_are_those_of_the_final_pose(template, base_9AR_processed):
    """fitness and RMSE are measured after the hem and symmetry moves: recomputed from the
    returned matrix on the same voxel samples, they agree."""
    import open3d as o3d

    V, F, _ = load_mesh(base_9AR_processed / "clean.ply")
    tall = ROOT / "raw_scans/tall_9AT"  # moved most by the hem (its hem is 10 cm below the base's)
    for Vs, Fs in ((V, F), load_mesh(tall / "scan.ply")[:2]):
        r = register(Vs, Fs, "mm", *template)
        s = RegisterSettings()
        src = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(Vs, float) * 0.1))
        src = src.voxel_down_sample(s.voxel)
        P = (np.asarray(src.points) / 0.1) @ r["matrix"][:3, :3].T + r["matrix"][:3, 3]  # mm -> cm
        tV, tF = template
        d, _ = cKDTree(np.concatenate([tV, tV[tF].mean(axis=1)])).query(P)
        inl = d < s.fine_corr
        assert abs(inl.mean() - r["fitness"]) < 0.01
        assert abs(np.sqrt(np.mean(d[inl] ** 2)) - r["inlier_rmse_cm"]) < 0.02
