"""Cloth relaxation (kimono_pipeline.texture.cloth) against analytic shapes and the virtual tailor.

Truths: a sheet rolled onto a cylinder is developable, so its exact development
is its UV; a cylinder of another radius has a known arc length; the polar
factors are those of the SVD; and a fresh body's garment from the generator
(its true UVs and shape) for the shipped method on a truth library.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from kimono_pipeline.mesh.measure import grain_report
from kimono_pipeline.texture import cloth
from kimono_pipeline.texture.uv import W_ANCHOR


def test_polar_factors_are_those_of_the_svd():
    rng = np.random.default_rng(3)
    M = rng.normal(size=(500, 3, 2))
    r0, r1 = cloth._orthonormal_columns(M[:, :, 0].T, M[:, :, 1].T)
    U, _, Vt = np.linalg.svd(M, full_matrices=False)
    np.testing.assert_allclose(np.stack([r0.T, r1.T], axis=2), U @ Vt, atol=1e-9)
    A = rng.normal(size=(500, 2, 2))
    c0, c1 = cloth._rotations(A[:, :, 0].T, A[:, :, 1].T)
    R = np.stack([c0.T, c1.T], axis=2)
    U, _, Vt = np.linalg.svd(A)
    d = np.sign(np.linalg.det(U @ Vt))
    best = U @ (np.stack([np.ones(500), d], 1)[:, :, None] * Vt)  # the nearest with det +1
    np.testing.assert_allclose(R, best, atol=1e-9)
    assert np.allclose(np.linalg.det(R), 1.0)


def _sheet(nu=25, nv=13, width=24.0, length=12.0):
    u, v = np.meshgrid(np.linspace(0, width, nu), np.linspace(0, length, nv))
    UV = np.column_stack([u.ravel(), v.ravel()])
    idx = np.arange(nu * nv).reshape(nv, nu)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    F = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    return UV, F


def _corrector(UV, F, *, pinned: bool):
    """The parts of a UVCorrector the relaxation reads, for one chart: the
    selvedge (u = 0) holds the weft, the middle row the warp."""
    n = len(UV)
    wu, wv = np.zeros(n), np.zeros(n)
    selvedge = np.flatnonzero(UV[:, 0] == 0)
    line = np.flatnonzero(np.isclose(UV[:, 1], np.median(UV[:, 1])))
    wu[selvedge], wv[line] = W_ANCHOR, W_ANCHOR
    return SimpleNamespace(
        F=F,
        uv0=UV[F],
        vertex=np.arange(n),
        Fs=F,
        uvv=UV,
        chart=np.zeros(n, dtype=np.int64),
        anchors=[(line, "sheet", "middle")],
        pinned=np.array([pinned]),
        selvedge=[selvedge],
        wu=wu,
        wv=wv,
        fold=np.zeros((0, 2), dtype=np.int64),
        fold_sign=np.zeros(0),
        anchor_targets=lambda dims: UV.copy(),
    )


#: The radius at which the rolled sheet's 1 cm columns, 0.1 rad apart, are 1 cm chords:
#: every quad a flat 1 x 1 cm square, so the rolled sheet is exactly isometric to its UV.
R0 = 0.5 / np.sin(0.05)


def _roll(UV, radius):
    """The sheet rolled round the y axis, its columns 0.1 rad apart on a circle of ``radius``."""
    a = UV[:, 0] / 10.0
    return np.column_stack([radius * np.sin(a), UV[:, 1], radius * np.cos(a)])


SETTINGS = {"rounds": 8, "iterations": 2}


def test_a_developable_garment_is_left_as_it_is():
    UV, F = _sheet()
    X0 = _roll(UV, R0)
    r = cloth.ClothRelaxer(
        _corrector(UV, F, pinned=False), X0, pull=0.003, pinned_pull=0.003, pinned_weight=0.0, **SETTINGS
    )
    X, uv = r.relax(X0, UV[F], {"ohashori": 0.0})
    assert np.abs(X - X0).max() < 1e-6 and np.abs(uv - UV[F]).max() < 1e-6


def test_the_bolt_follows_a_held_shape_and_the_shape_a_held_bolt():
    UV, F = _sheet()
    X0 = _roll(UV, R0)
    wide = _roll(UV, 1.04 * R0)  # 4 % more cloth round the cylinder than the bolt has
    assert grain_report(wide, F, UV[F])["stretch_dev_p95"] == pytest.approx(0.04, abs=1e-3)
    # a stiff pull holds the shape: the bolt's weft develops the 4 % wider arc
    r = cloth.ClothRelaxer(
        _corrector(UV, F, pinned=False), X0, pull=1e4, pinned_pull=1e4, pinned_weight=0.0, **SETTINGS
    )
    X, uv = r.relax(wide, UV[F], {"ohashori": 0.0})
    assert np.abs(X - wide).max() < 1e-3
    assert np.ptp(uv[..., 0]) == pytest.approx(1.04 * 24.0, rel=1e-3)
    assert np.ptp(uv[..., 1]) == pytest.approx(12.0, rel=1e-4)
    assert grain_report(X, F, uv)["stretch_dev_p95"] < 1e-3
    # a pinned chart holds the bolt: the cloth gives back its 4 %
    r = cloth.ClothRelaxer(
        _corrector(UV, F, pinned=True), X0, pull=1e-4, pinned_pull=1e-4, pinned_weight=1e3, **SETTINGS
    )
    X, uv = r.relax(wide, UV[F], {"ohashori": 0.0})
    assert np.abs(uv - UV[F]).max() < 1e-3
    rep = grain_report(X, F, uv)
    assert rep["stretch_dev_p95"] < 2e-3 and rep["shear_deg_p95"] < 0.1 and rep["flipped"] == 0
    for row in (0, 6, 12):  # along the weft, the cloth is the bolt's 24 cm again (the wide one 24.96)
        P = X[row * 25 : (row + 1) * 25]
        assert np.linalg.norm(np.diff(P, axis=0), axis=1).sum() == pytest.approx(24.0, rel=2e-3)


def test_bad_settings_are_named():
    UV, F = _sheet(nu=5, nv=4)
    c = _corrector(UV, F, pinned=False)
    with pytest.raises(ValueError, match="pull: expected a weight > 0"):
        cloth.ClothRelaxer(c, _roll(UV, R0), pull=0.0, pinned_pull=0.0, pinned_weight=0.0, **SETTINGS)
    with pytest.raises(ValueError, match="rounds, iterations: expected >= 1"):
        cloth.ClothRelaxer(
            c, _roll(UV, R0), pull=1.0, pinned_pull=1.0, pinned_weight=0.0, rounds=0, iterations=2
        )


def test_a_fresh_body_relaxed_is_cloth_with_its_tailors_uv_and_lines(truth_library):
    """The shipped settings on a library of the virtual tailor's garments, for a
    body none of them has. Measured: warp/weft p95 3.58 -> 1.23 %, shear 0.64 deg,
    UV error 0.18 / 0.70 cm, vertex error 2.68 -> 2.93 mm, jump 0.0004 cm off."""
    from kimono_pipeline import fit as fm
    from kimono_pipeline import texture as tx
    from kimono_pipeline.io import load_template
    from kimono_pipeline.mesh.measure import dimensions
    from tests.conftest import CFG, FRESH, ROOT
    from tests.test_fit import _kabsch_mm as kabsch_vertex_errors

    lib, kimono = truth_library
    template = load_template(ROOT / "raw_scans" / "template")
    fitter = fm.Fitter(
        lib, {p: CFG["parts"][p]["measurements"] for p in CFG["parts"]}, fm.settings_from_config(CFG["fit"])
    )
    res, dims = fm.fit_body(fitter, FRESH)
    C = tx.corrector_for(lib, template)
    uv0 = C.correct_global(res["V"], dims)
    target = np.array([dims[d] for d in fitter.dim_names])
    settings = {k: CFG["texture"]["cloth"][k] for k in cloth.SETTINGS}
    X, uv = cloth.relax_cloth(
        C, lib["base_V"], res["V"], uv0, dims, hold=lambda Y: fitter.correct(Y, target), **settings
    )
    before, after = grain_report(res["V"], lib["F"], uv0), grain_report(X, lib["F"], uv)
    err = np.linalg.norm(uv - kimono.uv, axis=2)
    e_fit, e_cloth = kabsch_vertex_errors(res["V"], kimono.V), kabsch_vertex_errors(X, kimono.V)
    got = dimensions(X, {d: lib[f"edges__{d}"] for d in fitter.dim_names})
    jump = tx.ohashori_jump(uv, lib["F"], lib["piece"], template["info"]["uv_probes"])
    assert before["stretch_dev_p95"] > 0.03
    assert after["stretch_dev_p95"] < 0.016 and after["shear_deg_p95"] < 1.0 and after["flipped"] == 0
    assert err.mean() < 0.25 and np.percentile(err, 95) < 0.8, (err.mean(), np.percentile(err, 95))
    assert e_cloth[0] < e_fit[0] + 0.4, (e_fit, e_cloth)  # the cloth moves off the stretchy truth a little
    assert jump == pytest.approx(kimono.dims["mitake"] - kimono.dims["kitake"], abs=0.01)
    assert max(abs(got[d] / dims[d] - 1) for d in fitter.dim_names) < 1e-9  # every line held
