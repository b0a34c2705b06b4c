"""Scans as real set-ups deliver them: another up axis, said in meta.yaml's up: or found
from the scan's shape; a wrong up: or a shape whose up cannot be told is refused."""

from pathlib import Path

import numpy as np
import pytest
import trimesh
import yaml

from kimono_pipeline.errors import RegistrationError
from kimono_pipeline.io import load_template, write_ply
from kimono_pipeline.scan.files import load_scan
from kimono_pipeline.scan.register import UP_AXES, detect_up, register, up_rotation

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
    return V, F, colors, register(V, "mm", *template)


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
    V, _, _, meta = load_scan(d)
    r = register(V, meta["units"], *template, up=meta["up"])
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
        assert r["up"] == "+y" and r["ratio"] > 3.0 and r["ratio"] > 2.0 * r["next_ratio"], (d.name, r)


@pytest.mark.parametrize("up", ["-y"])
def test_without_up_the_axis_is_found_and_the_scan_registered_as_shipped(tmp_path, template, shipped, up):
    V0, _, _, r0 = shipped
    d = _turned(tmp_path, shipped, up, meta_up=False)
    V, _, _, meta = load_scan(d)
    r = register(V, meta["units"], *template)
    assert r["up"] == up and r["up_source"] == "detected from the shape"
    X0 = V0 @ r0["matrix"][:3, :3].T + r0["matrix"][:3, 3]
    X = V @ r["matrix"][:3, :3].T + r["matrix"][:3, 3]
    assert np.abs(X - X0).max() < 0.3  # cm


def test_a_wrong_up_in_meta_yaml_is_caught(tmp_path, template, shipped):
    d = _turned(tmp_path, shipped, "+z", meta_up=False)
    V, _, _, meta = load_scan(d)
    with pytest.raises(RegistrationError, match=r"meta.yaml's up: -x disagrees with the scan's shape, whose "
                       r"up axis is \+z \(width ratio \d"):  # fmt: skip
        register(V, meta["units"], *template, up="-x")


def test_a_shape_whose_up_cannot_be_told_is_refused_asking_for_up(template):
    ball = trimesh.creation.icosphere(subdivisions=4, radius=700.0)  # mm: a garment's size, no kimono
    with pytest.raises(
        RegistrationError, match=r"up axis cannot be told from its shape .*set up: in meta.yaml"
    ):
        register(np.asarray(ball.vertices), "mm", *template)
