"""clean_scan against the true kimono surface of the shipped scans."""

import json

import numpy as np
import pytest
import trimesh

from kimono_pipeline.scan.clean import run
from tests.conftest import RAW


def _distances(points, mesh_V, mesh_F):
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(np.asarray(mesh_V, np.float32)), o3d.core.Tensor(np.asarray(mesh_F, np.uint32))
    )
    return scene.compute_distance(o3d.core.Tensor(np.asarray(points, np.float32))).numpy()


@pytest.mark.parametrize("scan_id", ["base_9AR", "LL_15AR"])
def test_cleaning_keeps_the_garment_and_nothing_else(tmp_path, scan_id, request):
    d = RAW / scan_id
    out = tmp_path
    if scan_id == "base_9AR":  # cleaned once for the session (process-scan's first stage)
        out = request.getfixturevalue("base_9AR_processed")
        fig = json.loads((out / "clean.json").read_text())
    else:
        fig = run(d, out / "clean.ply", out / "clean.json")
    m = trimesh.load(out / "clean.ply", process=False)
    inv = np.linalg.inv(np.array(json.loads((d / "truth" / "pose.json").read_text())["matrix"]))
    V = np.asarray(m.vertices) @ inv[:3, :3].T + inv[:3, 3]  # template frame, cm
    truth = trimesh.load(d / "truth" / "kimono_surface.ply", process=False)
    dist = _distances(V, truth.vertices, truth.faces)
    # measured: 0 of 58k vertices beyond 1 cm, p99 0.31-0.36 cm
    assert (dist > 1.0).mean() < 1e-3
    assert np.percentile(dist, 99) < 0.6
    samples, _ = trimesh.sample.sample_surface(truth, 20_000, seed=0)
    coverage = (_distances(samples, V, m.faces) < 1.0).mean()
    assert coverage > 0.97  # measured 0.990-0.993 (0.990-0.991 while the colours lay 3 mm off)
    assert fig["two_manifold"] and fig["non_manifold_edges"] == 0
    # the scanner's four floating fragments (16 vertices each) at least: as far, or as small
    assert fig["components_removed"] + fig["far_vertices_removed"] // 16 >= 4
    assert json.loads((out / "clean.json").read_text())["vertices_out"] == len(m.vertices)
