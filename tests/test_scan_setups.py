"""Scans as real set-ups deliver them: another up axis (meta.yaml's up:), and a scan
whose up axis was not said, refused instead of registered on its side."""

import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from kimono_pipeline.errors import RegistrationError
from kimono_pipeline.io import load_template, write_ply
from kimono_pipeline.scan.files import load_scan
from kimono_pipeline.scan.register import UP_AXES, register, up_rotation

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


@pytest.mark.parametrize("up", ["+z", "-x"])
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


@pytest.mark.parametrize("up", ["+z", "-y"])
def test_a_scan_on_its_side_without_up_is_refused_asking_for_it(tmp_path, template, shipped, up):
    """Turned 90 degrees ICP finds no fit; upside down it fits the sleeves and the skirt
    to each other (the tilt gives it away). Either way the message asks for up:."""
    d = _turned(tmp_path, shipped, up, meta_up=False)
    V, _, _, meta = load_scan(d)
    with pytest.raises(RegistrationError) as e:
        register(V, meta["units"], *template, up=meta.get("up"))
    msg = str(e.value)
    assert re.search(r"registration is implausible: (fitness|tilt) ", msg), msg
    assert "from the up axis +y (assumed +y); if the scan's up is another axis, set up: in meta.yaml" in msg
