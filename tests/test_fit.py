"""Fitting a body, against the virtual tailor's own garments.

The library here is made of generated kimono in perfect correspondence (vertex i
of every garment is template vertex i), so the fitted mesh of a body that no
garment of the library has can be compared with the generator's garment for
that body: an independent truth, free of scan and correspondence error.
"""

import json
import subprocess
import sys

import numpy as np
import pytest

from kimono_pipeline import fit as fm
from kimono_pipeline.library import edge_sets as es
from tests.conftest import CFG, FRESH, ROOT

PM = {p: CFG["parts"][p]["measurements"] for p in CFG["parts"]}


def _kabsch_mm(X, Y):
    mx, my = X.mean(0), Y.mean(0)
    U, _, Vt = np.linalg.svd((X - mx).T @ (Y - my))
    R = U @ np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))]) @ Vt
    e = 10 * np.linalg.norm((X - mx) @ R + my - Y, axis=1)
    return e.mean(), np.percentile(e, 95)


@pytest.fixture(scope="module")
def fitter(truth_library):
    return fm.Fitter(truth_library[0], PM, fm.settings_from_config(CFG["fit"]))


def test_fresh_body_matches_the_tailors_garment(fitter, truth_library):
    truth = truth_library[1].V
    res, target = fm.fit_body(fitter, FRESH)
    mean, p95 = _kabsch_mm(res["V"], truth)
    # measured 2.68 / 6.55 mm: the garment is not linear in the body, so a blend of
    # eight has a floor even in perfect correspondence; the fit beats its prior
    assert mean <= 3.0 and p95 <= 7.5, (mean, p95)
    p = np.array([FRESH[k] for k in fitter.body_fields])
    assert mean < _kabsch_mm(fitter.shape(fitter.prior_weights(p)), truth)[0] - 0.1
    edges = {d: fitter.library[f"edges__{d}"] for d in fitter.dim_names}
    measured = es.dimensions(res["V"], edges)  # re-measured here, on the returned mesh
    for d in fitter.dim_names:
        assert measured[d] == pytest.approx(target[d], rel=1e-6), d
    assert not res["extrapolation"]


def test_prior_alone_is_worse_than_the_fit_on_dimensions(fitter):
    # the regression alone leaves the dimensions off; the fit meets them
    target = fitter.tailoring(FRESH)
    p = np.array([FRESH[k] for k in fitter.body_fields])
    d0, _ = fitter.measure(fitter.prior_weights(p))
    t = np.array([target[d] for d in fitter.dim_names])
    assert np.abs(d0 / t - 1).max() > 1e-3


def test_jacobian_matches_finite_differences(fitter):
    rng = np.random.default_rng(3)
    W = rng.uniform(-0.2, 0.4, (fitter.K, fitter.T))
    d, J = fitter.measure(W)
    h = 1e-6
    for j in rng.choice(fitter.K * fitter.T, 6, replace=False):
        Wp = W.ravel().copy()
        Wp[j] += h
        dp, _ = fitter.measure(Wp.reshape(W.shape))
        assert np.allclose((dp - d) / h, J[:, j], rtol=1e-4, atol=1e-6)


def test_blended_mesh_is_the_weighted_sum_and_seams_are_shared(fitter):
    M = fitter.M
    assert np.allclose(M.sum(axis=1), 1.0) and M.min() > -1e-9
    # one weight set everywhere: every part follows the same blend exactly
    W = np.tile(np.linspace(0.1, 0.5, fitter.T), (fitter.K, 1))
    expected = fitter.base + np.einsum("t,tvc->vc", W[0], fitter.D)
    assert np.allclose(fitter.shape(W), expected, atol=1e-9)
    # far from the seam a sleeve vertex takes its own part's weights (the blend
    # decays over about 1/sqrt(0.05) = 4.5 edges: 0.9965 at the cuff here)
    F, fp = fitter.F, fitter.library["face_part"]
    sleeve, skirt = fitter.part_names.index("sleeves"), fitter.part_names.index("lower_body")
    assert M[np.unique(F[fp == sleeve]), sleeve].max() > 0.99
    # the skirt is linked to the upper body it hangs under, at the fold, and to nothing else
    upper = np.unique(F[fp == fitter.part_names.index("upper_body")])
    skirt_v = np.unique(F[fp == skirt])
    assert len(fitter.links) > 100
    assert np.isin(fitter.links[:, 0], skirt_v).all() and np.isin(fitter.links[:, 1], upper).all()
    assert fitter.base[fitter.links[:, 0], 1].min() > fitter.library["base_V"][:, 1].min() + 50


def test_correction_meets_lengths_and_leaves_a_met_mesh_alone(fitter):
    X = fitter.base
    d, _ = fitter.measure(np.zeros((fitter.K, fitter.T)))
    assert np.allclose(fitter.correct(X, d), X, atol=1e-9)
    target = d * np.linspace(0.99, 1.01, len(d))
    target[fitter.dim_names.index("yuki")] = (
        target[fitter.dim_names.index("katahaba")] + target[fitter.dim_names.index("sodehaba")]
    )
    Y = fitter.correct(X, target)
    edges = {n: fitter.library[f"edges__{n}"] for n in fitter.dim_names}
    got = es.dimensions(Y, edges)
    for i, n in enumerate(fitter.dim_names):
        assert got[n] == pytest.approx(target[i], rel=1e-7), n
    assert np.linalg.norm(Y - X, axis=1).max() < 3.0  # cm: a local, smooth change


def test_outside_the_scanned_range_is_flagged_then_refused(fitter):
    near = {**FRESH, "height": 170.0}  # library heights 148-168
    res, _ = fm.fit_body(fitter, near)
    assert res["extrapolation"] == [{"measurement": "height", "value": 170.0, "range": [148.0, 168.0]}]
    with pytest.raises(
        fm.FitError, match=r"height=178 cm is outside the library's scanned range \[148, 168\]"
    ):
        fm.fit_body(fitter, {**FRESH, "height": 178.0})


@pytest.fixture(scope="module")
def library_file(truth_library, tmp_path_factory):
    path = tmp_path_factory.mktemp("lib") / "library.npz"
    np.savez_compressed(path, **truth_library[0])
    return path


def _fit(cli, *args):
    """``kimono-pipeline fit --config config.yaml *args`` (in this process): (exit status, stderr)."""
    code, _, err = cli(["fit", "--config", ROOT / "config.yaml", *args])
    return code, err


def test_cli_fit_writes_mesh_glb_and_the_published_table(library_file, tmp_path, truth_library, cli):
    body = ["--height", "157", "--bust", "84", "--waist", "65", "--hip", "92", "--yuki", "65"]
    code, err = _fit(cli, "--library", library_file, *body, "--out", tmp_path / "a")
    assert code == 0, err
    fig = json.loads((tmp_path / "a/fit.json").read_text())
    kitake = fig["dimensions"]["kitake"]
    assert set(kitake) == {"target_cm", "achieved_cm", "rel_error", "base_rel_error"}
    assert abs(kitake["rel_error"]) < 1e-6 and abs(kitake["base_rel_error"]) > 5e-3
    assert fig["extrapolation"] is False and set(fig["weights"]) == set(CFG["parts"])
    from kimono_pipeline.io import load_ply

    _, V, F = load_ply(tmp_path / "a/kimono.ply")
    assert np.array_equal(F, truth_library[0]["F"])
    assert _kabsch_mm(V, truth_library[1].V)[0] <= 3.0
    node = subprocess.run(
        ["node", "validate_gltf.mjs", str(tmp_path / "a/kimono.glb")],
        cwd=ROOT / "tests/js",
        capture_output=True,
    )
    assert node.returncode == 0 and json.loads(node.stdout)["errors"] == 0
    # deterministic
    assert _fit(cli, "--library", library_file, *body, "--out", tmp_path / "b")[0] == 0
    for name in ("kimono.ply", "kimono.glb", "fit.json"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name


@pytest.mark.parametrize(
    "body, message",
    [
        (
            ["--height", "178", "--bust", "84", "--waist", "65", "--hip", "92", "--yuki", "65"],
            "scanned range",
        ),
        (
            ["--height", "157", "--bust", "84", "--waist", "95", "--hip", "92"],
            "waist=95 cm exceeds hip=92 cm",
        ),
        (["--height", "157", "--bust", "300", "--waist", "65", "--hip", "92"], "bust=300 cm is outside"),
    ],
)
def test_cli_fit_refuses_bad_bodies_and_writes_nothing(library_file, tmp_path, body, message, cli):
    code, err = _fit(cli, "--library", library_file, *body, "--out", tmp_path / "x")
    assert code == 2 and message in err and err.count("\n") == 1
    assert not (tmp_path / "x").exists()


def test_cli_fit_names_a_missing_library(tmp_path, cli):
    body = ["--height", "157", "--bust", "84", "--waist", "65", "--hip", "92"]
    code, err = _fit(cli, "--library", tmp_path / "none.npz", *body, "--out", tmp_path / "x")
    assert code == 2 and f"{tmp_path}/none.npz: library not found" in err


def test_verbose_gives_the_traceback(tmp_path):
    """A real process (the traceback printed by the interpreter's own stderr)."""
    cmd = [
        sys.executable,
        "-m",
        "kimono_pipeline.cli",
        "--verbose",
        "fit",
        "--library",
        str(tmp_path / "none.npz"),
    ]
    cmd += ["--height", "157", "--bust", "84", "--waist", "65", "--hip", "92", "--out", str(tmp_path / "x")]
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2 and "Traceback (most recent call last)" in r.stderr
    assert r.stderr.strip().splitlines()[-1].startswith("kimono-pipeline fit: error: ")


def test_a_body_under_150_cm_blends_in_the_template_s_rows(truth_library, truth_library_rows, template_spec):
    """The sizing shortens 袖付 and 衽下がり under 150 cm (petite_7AP, one of the
    library's garments, is so cut). Blended in the template's rows and moved to
    the body's own key rows after, a 149 cm body's kimono is nearer the
    generator's; one above 150 cm with a bust under 90 is not moved at all."""
    from kimono_pipeline.synthetic.synth import kimono_for

    small = {"height": 149.0, "bust": 80.0, "waist": 61.0, "hip": 88.0, "yuki": 62.0}
    truth = kimono_for(small, template_spec).V
    settings = fm.settings_from_config(CFG["fit"])
    plain = fm.Fitter(truth_library[0], PM, settings)
    rows = fm.Fitter(truth_library_rows, PM, settings)
    assert plain.rows is None and rows.rows is not None
    assert np.abs(rows._row_shift(rows.tailoring(small))).max() == pytest.approx(1.894, abs=0.01)
    assert rows._row_shift(rows.tailoring(FRESH)) is None
    res_plain, _ = fm.fit_body(plain, small)
    res_rows, target = fm.fit_body(rows, small)
    # measured 2.13 -> 1.38 mm mean (the fresh body of 157 cm: 2.68 -> 2.57)
    assert _kabsch_mm(res_rows["V"], truth)[0] < 1.5 < 2.0 < _kabsch_mm(res_plain["V"], truth)[0]
    for d in rows.dim_names:
        assert res_rows["dimensions"][d] == pytest.approx(target[d], rel=1e-6), d
    z = truth_library_rows
    assert z["row_shift_max"][0] == 0.0 and z["row_shift_max"].max() == pytest.approx(1.9, abs=0.1)
