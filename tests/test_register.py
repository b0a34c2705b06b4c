"""register_scan against the scanner's true pose (truth/pose.json)."""

import json

import numpy as np
import pytest
import trimesh

from kimono_pipeline.config import ManifestError
from kimono_pipeline.io import write_ply, write_text
from kimono_pipeline.scan.clean import run as clean
from kimono_pipeline.scan.register import RegistrationError, run
from tests.conftest import RAW

TEMPLATE = RAW / "template"


def _errors(scan_id, figures):
    """Rotation error (deg) and displacement of the true surface (cm) after registration."""
    pose = np.array(json.loads((RAW / scan_id / "truth" / "pose.json").read_text())["matrix"])
    C = np.array(figures["matrix_scan_to_template"]) @ pose  # template -> template
    rot = np.degrees(np.arccos(np.clip((np.trace(C[:3, :3]) - 1) / 2, -1, 1)))
    true = np.load(RAW / scan_id / "truth" / "correspondence.npy").astype(float)
    moved = true @ C[:3, :3].T + C[:3, 3]
    return rot, np.linalg.norm(moved - true, axis=1)


@pytest.mark.parametrize("scan_id", ["base_9AR", "petite_7AP", "tall_9AT"])
def test_registration_undoes_the_scanner_pose(tmp_path, scan_id, request):
    if scan_id == "base_9AR":  # cleaned and registered once for the session, as here
        done = request.getfixturevalue("base_9AR_processed")
        fig, registered = json.loads((done / "register.json").read_text()), done / "registered.ply"
    else:
        clean(RAW / scan_id, tmp_path / "c.ply", tmp_path / "c.json")
        fig = run(RAW / scan_id, TEMPLATE, tmp_path / "r.ply", tmp_path / "r.json", ply=tmp_path / "c.ply")
        registered = tmp_path / "r.ply"
    rot, d = _errors(scan_id, fig)
    # measured 0.00-0.13 deg and 0.02-0.20 cm mean (base_9AR 0.09, petite_7AP 0.20, tall_9AT
    # 0.02) with the placement by the hem line and the back's symmetry
    assert rot < 0.5
    assert d.mean() < 0.3 and d.max() < 0.5
    assert fig["unit"] == "mm" and fig["scale"] == 0.1
    # on the final pose, not ICP's: tall_9AT, 10 cm longer than the base, 0.80 (ICP's 0.93)
    assert fig["fitness"] > 0.75
    m = trimesh.load(registered, process=False)
    assert 120 < m.bounds[1, 1] - m.bounds[0, 1] < 180  # cm, upright


def _copy_scan(tmp_path, scan_id="base_9AR"):
    d = tmp_path / scan_id
    d.mkdir()
    meta = (RAW / scan_id / "meta.yaml").read_text()
    # without the set-up's form scan (not copied): these tests replace the scan's mesh
    (d / "meta.yaml").write_text("".join(x for x in meta.splitlines(True) if not x.startswith("dress_form:")))
    m = trimesh.load(RAW / scan_id / "scan.ply", process=False)
    return d, np.asarray(m.vertices, float), np.asarray(m.faces), np.asarray(m.visual.vertex_colors)[:, :3]


def test_metres_without_units_and_any_yaw_give_the_same_registration(tmp_path, base_9AR_processed):
    # base_9AR cleaned and registered (the session's), its cleaned mesh in metres, turned, without units
    d, _, _, _ = _copy_scan(tmp_path)
    m = trimesh.load(base_9AR_processed / "clean.ply", process=False)
    V, F, C = np.asarray(m.vertices), np.asarray(m.faces), np.asarray(m.visual.vertex_colors)[:, :3]
    a = np.radians(137.0)
    R = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    write_ply(d / "scan.ply", (V @ R.T) / 1000.0, F, C)
    meta = (d / "meta.yaml").read_text().replace('units: "mm"\n', "")
    write_text(d / "meta.yaml", meta)
    fig = run(d, TEMPLATE, tmp_path / "b.ply", tmp_path / "b.json")
    assert fig["unit"] == "m" and fig["unit_source"] == "detected from the size"
    A = trimesh.load(base_9AR_processed / "registered.ply", process=False).vertices
    B = trimesh.load(tmp_path / "b.ply", process=False).vertices
    assert np.linalg.norm(A - B, axis=1).mean() < 0.2  # cm


def test_a_sphere_is_refused_and_nothing_is_written(tmp_path):
    d, *_ = _copy_scan(tmp_path)
    # 642 vertices: each of the 12 yaw hypotheses' ICP runs its 2 x 40 iterations on a
    # sphere; at 10 242 (subdivisions=5) that took 40 s of CPU, here 3 s (fitness 0.030)
    s = trimesh.creation.icosphere(subdivisions=3, radius=700.0)
    write_ply(d / "scan.ply", s.vertices, s.faces)
    # no kimono's shape: its up axis cannot be told (no sleeves wider than a skirt)
    with pytest.raises(
        RegistrationError, match=r"scan\.ply: the scan's up axis cannot be told from its shape"
    ):
        run(d, TEMPLATE, tmp_path / "r.ply", tmp_path / "r.json")
    assert not (tmp_path / "r.ply").exists() and not (tmp_path / "r.json").exists()


def test_broken_scans_name_the_file(tmp_path):
    d, V, F, C = _copy_scan(tmp_path)
    V[5, 1] = np.nan
    write_ply(d / "scan.ply", V, F, C)
    with pytest.raises(ManifestError, match=r"scan\.ply: vertex coordinates contain NaN"):
        run(d, TEMPLATE, tmp_path / "r.ply", tmp_path / "r.json")
    (d / "scan.ply").write_bytes((RAW / "base_9AR" / "scan.ply").read_bytes()[:5000])
    with pytest.raises(ManifestError, match=r"scan\.ply: (cannot read PLY|empty or truncated)"):
        run(d, TEMPLATE, tmp_path / "r.ply", tmp_path / "r.json")
    (d / "meta.yaml").unlink()
    with pytest.raises(ManifestError, match=r"meta\.yaml: meta\.yaml not found"):
        run(d, TEMPLATE, tmp_path / "r.ply", tmp_path / "r.json")
    assert not (tmp_path / "r.ply").exists()
