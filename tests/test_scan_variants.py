"""base_9AR as other scanners write it: accepted, and corresponded within 1 mm of the shipped scan.

A few cases of ``tests/scan_variants.py``'s ``write_case`` (benchmarks/scan_variants.py runs
all of them on three scans, docs/method/scans.md has its table): the colours only in an
OBJ's texture atlas, the scan lying on its side (+Z up) without ``up:`` in meta.yaml, and a
30 cm hole in a sleeve. The correspondence error is against the truth, carried through the
true pose and the registration as benchmarks/correspond_report.py does.
"""

import json

import numpy as np
import pytest

from kimono_pipeline.io import load_mesh
from tests.conftest import RAW
from tests.scan_variants import process, truth_error, write_case


@pytest.fixture(scope="module")
def shipped_mean(base_9AR_processed):
    """The shipped base_9AR's correspondence error (mm, mean), processed with the package's settings."""
    rfig = json.loads((base_9AR_processed / "register.json").read_text())
    return float(truth_error(RAW / "base_9AR", base_9AR_processed / "corresponded.ply", rfig).mean())


def test_an_obj_with_its_colours_in_a_texture_atlas_loads_as_the_ply(tmp_path):
    """The same vertices and, through load_mesh's texture sampling, exactly the same colours:
    so it corresponds as the PLY does (benchmarks/scan_variants.py: +0.00 mm)."""
    d = write_case("obj_texture", RAW / "base_9AR", tmp_path / "obj_texture")
    V0, F0, C0 = load_mesh(RAW / "base_9AR" / "scan.ply")
    V, F, C = load_mesh(d / "scan.obj")
    assert len(V) == len(V0) and len(F) == len(F0) and np.abs(V - V0).max() < 1e-3  # mm: 4 decimals
    assert np.array_equal(C, C0)


@pytest.mark.parametrize("case", ["z_up_no_up", "sleeve_hole_30cm"])
def test_a_variant_is_accepted_and_corresponds_as_shipped(tmp_path, shipped_mean, case):
    d = write_case(case, RAW / "base_9AR", tmp_path / case)
    r = process(d, tmp_path / "out", config=None)
    assert r["accepted"], r["message"]
    # measured (benchmarks/scan_variants.py, config.yaml's settings): shipped 1.03 mm;
    # z_up_no_up +0.00, sleeve_hole_30cm -0.03 (p95 2.39, 2.19)
    assert abs(r["mean_mm"] - shipped_mean) < 1.0
    assert r["p95_mm"] <= 8.0
    if case == "z_up_no_up":
        assert (r["up"], r["up_source"]) == ("+z", "detected from the shape")
