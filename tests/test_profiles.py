"""Scanner profiles: the files each kind of scanner writes, read back as the pipeline reads them."""

import numpy as np
import pytest

from kimono_pipeline.io import load_mesh
from kimono_pipeline.synthetic.profiles import PROFILES, file_frame, vertex_atlas, write_scan_mesh
from tests.conftest import RAW


@pytest.fixture(scope="module")
def base_scan():
    return load_mesh(RAW / "base_9AR" / "scan.ply")


@pytest.mark.parametrize("name", sorted(PROFILES))
def test_a_profile_s_file_reads_back_as_the_scan_in_its_frame_and_unit(tmp_path, base_scan, name):
    V, F, C = base_scan
    p = PROFILES[name]
    file, A = write_scan_mesh(tmp_path, V, F, C, p)
    V2, F2, C2 = load_mesh(tmp_path / file)
    X = V @ A[:3, :3].T  # mm, +Y up -> the file's frame and unit
    assert len(V2) == len(V) and np.array_equal(F2, F)
    np.testing.assert_allclose(V2, X, atol=2e-6 if p.unit == "m" else 1e-3)
    up = np.array([0.0, 1.0, 0.0]) @ A[:3, :3].T
    assert np.argmax(np.abs(up)) == {"+y": 1, "+z": 2}[p.up] and up.max() > 0
    if not p.colors:
        assert C2 is None
        return
    err = np.abs(C2.astype(int) - C.astype(int)).max(axis=1)
    if p.format == "obj":  # a JPEG atlas: each vertex's 2 x 2 block blurred by its neighbours'
        # measured on base_9AR's colours: mean 3.0, p99 8, max 14 (of 255, the worst channel)
        assert np.mean(err) < 3.5 and np.percentile(err, 99) <= 10 and err.max() <= 20
    else:
        assert err.max() == 0


def test_the_vertex_atlas_gives_each_vertex_its_colour_back_exactly():
    from kimono_pipeline.io import sample_texture

    C = np.random.default_rng(0).integers(0, 256, (1000, 3)).astype(np.uint8)
    image, uv = vertex_atlas(C)
    assert image.shape[1] & (image.shape[1] - 1) == 0 and image.shape[0] % 2 == 0
    assert np.array_equal(sample_texture(image, uv), C)


def test_file_frames_are_rotations_times_the_unit():
    for p in PROFILES.values():
        R = file_frame(p)[:3, :3] * {"mm": 1.0, "m": 1000.0}[p.unit]
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
