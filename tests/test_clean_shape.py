"""clean_scan without colours: dress form, turntable and a far box removed by shape, against the truth."""

import json

import numpy as np
import pytest
import trimesh

from kimono_pipeline.scan.clean import run as clean
from kimono_pipeline.scan.register import run as register
from tests.conftest import RAW
from tests.scan_variants import write_variant
from tests.test_clean import _distances


def _to_template(scan_dir, V):
    inv = np.linalg.inv(np.array(json.loads((scan_dir / "truth" / "pose.json").read_text())["matrix"]))
    return np.asarray(V) @ inv[:3, :3].T + inv[:3, 3]


@pytest.mark.parametrize("scan_id, bound", [("base_9AR", 0.002), ("petite_7AP", 0.002)])
def test_without_colours_the_form_turntable_and_box_go(tmp_path, scan_id, bound):
    d = write_variant(RAW / scan_id, tmp_path / scan_id, colors=False, floor=True, stray=True)
    fig = clean(d, tmp_path / "c.ply", tmp_path / "c.json")
    m = trimesh.load(tmp_path / "c.ply", process=False)
    truth = trimesh.load(d / "truth" / "kimono_surface.ply", process=False)
    dist = _distances(_to_template(d, m.vertices), truth.vertices, truth.faces)
    # measured: 0.07 % (base_9AR), 0.04 % (petite_7AP) of ~59k vertices beyond 1 cm of the
    # true surface; before the shape steps 29 % (the form, the turntable and the box)
    assert (dist > 1.0).mean() < bound
    samples, _ = trimesh.sample.sample_surface(truth, 20_000, seed=0)
    coverage = (_distances(samples, _to_template(d, m.vertices), m.faces) < 1.0).mean()
    assert coverage > 0.97  # the garment stays: as with colours (0.990-0.993)
    assert fig["far_vertices_removed"] >= 8525  # the box's vertices, at least
    assert len(fig["shape"]["floor_planes"]) >= 1 and fig["floor_vertices_removed"] > 10_000
    assert fig["neck_vertices_removed"] > 1500 and fig["hands_vertices_removed"] > 800
    assert fig["mannequin_vertices_removed"] == 0


def test_without_colours_the_registration_height_stays(tmp_path):
    """Registered without colours, petite_7AP stands where it stands with them (it stood 12.5 mm high)."""
    d = write_variant(RAW / "petite_7AP", tmp_path / "v", colors=False, floor=False, stray=False)
    true = np.load(d / "truth" / "correspondence.npy").astype(float)
    heights = []
    for k, scan_dir in enumerate((RAW / "petite_7AP", d)):
        clean(scan_dir, tmp_path / f"c{k}.ply", tmp_path / f"c{k}.json")
        r = register(
            scan_dir, RAW / "template", tmp_path / "r.ply", tmp_path / "r.json", ply=tmp_path / f"c{k}.ply"
        )
        pose = np.array(json.loads((scan_dir / "truth" / "pose.json").read_text())["matrix"])
        C = np.array(r["matrix_scan_to_template"]) @ pose
        heights.append(10.0 * np.mean((true @ C[:3, :3].T + C[:3, 3])[:, 1] - true[:, 1]))
    # measured: +2.0 mm with colours, +2.1 mm without (before the shape steps: +14.1)
    assert abs(heights[1] - heights[0]) < 0.5


def test_a_scan_of_the_bare_dress_form_removes_the_form_without_colours(tmp_path):
    """base_9AR without colours, with its set-up's form scan (dress_form/): what lies on the
    registered form goes, before the shape steps, and nothing of the garment."""
    d = write_variant(
        RAW / "base_9AR", tmp_path / "v", colors=False, floor=False, stray=False, dress_form=True
    )
    fig = clean(d, tmp_path / "c.ply", tmp_path / "c.json")
    form = fig["dress_form"]
    # measured: 3 807 vertices (of the 3 880 the scanner coloured as the form), fitness 0.48,
    # 0.17 cm RMS
    assert fig["form_vertices_removed"] >= 3700 and form["fitness"] > 0.45 and form["rmse_cm"] < 0.2
    assert fig["neck_vertices_removed"] + fig["hands_vertices_removed"] < 100  # the form took them
    m = trimesh.load(tmp_path / "c.ply", process=False)
    truth = trimesh.load(d / "truth" / "kimono_surface.ply", process=False)
    assert (_distances(_to_template(d, m.vertices), truth.vertices, truth.faces) > 1.0).mean() < 0.002
    samples, _ = trimesh.sample.sample_surface(truth, 20_000, seed=0)
    assert (_distances(samples, _to_template(d, m.vertices), m.faces) < 1.0).mean() > 0.985


def test_the_form_scan_of_another_set_up_is_refused(tmp_path):
    """petite_7AP's kimono with base_9AR's form (the hands stand elsewhere): refused, naming
    the form's directory and the figures (measured 0.39 of its points, 0.28 cm RMS)."""
    import shutil

    import yaml

    from kimono_pipeline.errors import ManifestError

    d = write_variant(RAW / "petite_7AP", tmp_path / "v", colors=False, floor=False, stray=False)
    shutil.copytree(RAW / "base_9AR" / "dress_form", d / "dress_form")
    meta = yaml.safe_load((d / "meta.yaml").read_text())
    (d / "meta.yaml").write_text(yaml.safe_dump({**meta, "dress_form": "dress_form"}))
    with pytest.raises(ManifestError, match=r"v/dress_form: the dress form's scan does not register onto"):
        clean(d, tmp_path / "c.ply", tmp_path / "c.json")
    assert not (tmp_path / "c.ply").exists()
