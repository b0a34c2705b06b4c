"""Bolt textures at physical scale and the warp/weft metrics of a UV map.

Truths: the patterns' own geometry (repeats, lattice points) and analytic UV
maps of a flat sheet with known stretch and shear.
"""

import struct
import zlib

import numpy as np
import pytest

from kimono_pipeline import texture as tx
from kimono_pipeline.errors import TextureError
from kimono_pipeline.mesh.measure import grain_report, grain_stretch


def _color(u, v, pattern):
    return tx.bolt_color(np.array([[u, v]], dtype=float), pattern)[0]


@pytest.mark.parametrize("pattern", tx.PATTERNS)
def test_every_pattern_repeats_at_its_physical_size(pattern):
    rng = np.random.default_rng(5)
    uv = rng.uniform(0, 37.88, (4000, 2))
    period = {
        "check": [(2 * tx.CHECK_CM, 0), (0, 2 * tx.CHECK_CM)],
        "yagasuri": [(12.0, 0), (0, 8.0)],
        "asanoha": [(tx.ASANOHA_CM, 0), (tx.ASANOHA_CM / 2, tx.ASANOHA_CM * np.sqrt(3) / 2)],
        "seigaiha": [(2 * tx.SEIGAIHA_CM, 0), (tx.SEIGAIHA_CM, tx.SEIGAIHA_CM / 2)],
    }[pattern]
    c = tx.bolt_color(uv, pattern)
    for d in period:
        shifted = tx.bolt_color(uv + np.array(d), pattern)
        assert np.mean(np.all(np.isclose(shifted, c), axis=1)) > 0.995, (pattern, d)  # float edges aside
    # and not at half of it: a pattern at the wrong scale fails here
    half = tx.bolt_color(uv + np.array(period[0]) / 2, pattern)
    assert np.mean(np.all(np.isclose(half, c), axis=1)) < 0.9


def test_asanoha_lines_meet_at_corners_and_centres():
    a = tx.ASANOHA_CM
    h = a * np.sqrt(3) / 2
    line, ground = _color(0.0, 0.0, "asanoha"), _color(a / 2 + 0.4, h / 6, "asanoha")
    assert not np.allclose(line, ground)
    assert np.allclose(_color(a / 2, h / 3, "asanoha"), line)  # a triangle's centre
    assert np.allclose(_color(a, 0.0, "asanoha"), line)  # a lattice corner
    assert np.allclose(_color(a / 4, h / 2, "asanoha"), line)  # on a triangle edge


def test_check_squares_are_their_size_in_the_image():
    px = 10
    im = tx.bolt_image("check", width_cm=20.0, length_cm=8.0, px_per_cm=px)
    assert im.shape == (80, 200, 3)
    row = im[-1, :, 0].astype(int)  # v = 0 is the bottom row of the image
    edges = np.flatnonzero(np.diff(row) != 0) + 1
    assert np.all(np.diff(edges) == tx.CHECK_CM * px)


def test_png_is_valid_and_carries_the_scale():
    im = tx.bolt_image("seigaiha", width_cm=6.0, length_cm=3.0, px_per_cm=20)
    data = png_bytes(im, px_per_cm=20)
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, chunks = 8, {}
    while pos < len(data):
        (n,) = struct.unpack(">I", data[pos : pos + 4])
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + n]
        (crc,) = struct.unpack(">I", data[pos + 8 + n : pos + 12 + n])
        assert crc == zlib.crc32(kind + body) & 0xFFFFFFFF, kind
        chunks[kind] = body
        pos += 12 + n
    w, h = struct.unpack(">II", chunks[b"IHDR"][:8])
    assert (w, h) == (120, 60)
    assert struct.unpack(">IIB", chunks[b"pHYs"]) == (2000, 2000, 1)  # 20 px/cm = 2000 px/m
    raw = np.frombuffer(zlib.decompress(chunks[b"IDAT"]), np.uint8).reshape(h, 1 + 3 * w)
    assert (raw[:, 0] == 0).all() and np.array_equal(raw[:, 1:].reshape(h, w, 3), im)


def _sheet(n=12):
    u, v = np.meshgrid(np.arange(n, dtype=float), np.arange(n, dtype=float))
    UV = np.column_stack([u.ravel(), v.ravel()])
    idx = np.arange(n * n).reshape(n, n)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    F = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    return UV, F


def test_grain_stretch_of_known_maps():
    UV, F = _sheet()
    uv = UV[F]
    V = np.column_stack([1.1 * UV[:, 0], 0.9 * UV[:, 1], np.zeros(len(UV))])
    su, sv, shear, uv_area, _ = grain_stretch(V, F, uv)
    assert np.allclose(su, 1.1) and np.allclose(sv, 0.9) and np.allclose(shear, 0.0, atol=1e-9)
    theta = np.radians(7.0)
    V = np.column_stack([UV[:, 0] + np.tan(theta) * UV[:, 1], UV[:, 1], np.zeros(len(UV))])
    su, sv, shear, _, _ = grain_stretch(V, F, uv)
    assert np.allclose(shear, 7.0) and np.allclose(su, 1.0)
    # rolled onto a cylinder the sheet keeps its lengths (developable)
    r = 5.0
    V = np.column_stack([r * np.sin(UV[:, 0] / r), UV[:, 1], r * np.cos(UV[:, 0] / r)])
    rep = grain_report(V, F, uv)
    assert rep["stretch_dev_p95"] < 2e-3 and rep["shear_deg_p95"] < 0.1 and rep["flipped"] == 0
    mirrored = uv.copy()
    mirrored[..., 0] *= -1
    assert grain_report(V, F, mirrored)["flipped"] == len(F)


# ------------------------------------------------------------------ UV correction
from kimono_pipeline import fit as fm  # noqa: E402
from kimono_pipeline.io import load_template, png_bytes  # noqa: E402
from tests.conftest import CFG, FRESH, ROOT  # noqa: E402


@pytest.fixture(scope="module")
def template():
    return load_template(ROOT / "raw_scans" / "template")


@pytest.fixture(scope="module")
def corrector(truth_library, template):
    return tx.corrector_for(truth_library[0], template)


def test_correction_of_the_template_gives_back_its_uv(template, truth_library, corrector):
    # the template's own shape and dimensions: its bolt UV is the answer. Measured
    # 0.153 / 0.475 cm: the fronts wrap with up to 9 deg of shear, which a solve
    # that keeps the grain and the lengths spreads, not reproduces
    uv = corrector.correct_global(template["V"], template["dims"])
    err = np.linalg.norm(uv - template["uv_corners"], axis=2)
    assert err.mean() < 0.2 and np.percentile(err, 95) < 0.6, (err.mean(), np.percentile(err, 95))
    # only the collar's charts (its band folded round the neck) move as a whole
    pinned = {name for (_, name, _), pin in zip(corrector.anchors, corrector.pinned, strict=True) if pin}
    assert "tomoeri" in pinned and pinned <= {"eri", "tomoeri"}


def test_true_shape_of_a_tall_scan_gets_its_true_uv(corrector):
    """The correction of a garment's true shape, against the generator's UVs for it.
    tall_slim (166 cm): measured 0.52 / 0.90 cm; holding one vertex of the bodice's
    anchor line (at the neck slit, which moves with erikata_aki) instead of the
    selvedge seam left the bodice 0.6 cm off across the bolt: 0.69 / 1.21 cm."""
    from kimono_pipeline.config import load_manifest
    from kimono_pipeline.tailoring.sizing import tailoring_dimensions

    (row,) = [r for r in load_manifest(ROOT / "raw_scans/manifest.tsv") if r["id"] == "tall_slim"]
    truth = ROOT / "raw_scans/tall_slim/truth"
    dims = tailoring_dimensions(**{k: row[k] for k in ("height", "bust", "waist", "hip", "yuki")})
    uv = corrector.correct_global(np.load(truth / "correspondence.npy").astype(float), dims)
    err = np.linalg.norm(uv - np.load(truth / "uv_corners.npy"), axis=2)
    assert err.mean() < 0.6 and np.percentile(err, 95) < 1.05, (err.mean(), np.percentile(err, 95))


def test_fresh_body_gets_the_tailors_uv(truth_library, corrector):
    lib, kimono = truth_library
    fitter = fm.Fitter(lib, {p: CFG["parts"][p]["measurements"] for p in CFG["parts"]})
    res, dims = fm.fit_body(fitter, FRESH)
    uv = corrector.correct_global(res["V"], dims)
    err = np.linalg.norm(uv - kimono.uv, axis=2)
    before = np.linalg.norm(lib["uv_corners"] - kimono.uv, axis=2)
    # measured 0.19 / 0.55 cm (before: 1.6 / 4.9 cm); issue 6 asks 0.5 / 1.5 cm
    assert err.mean() <= 0.3 and np.percentile(err, 95) <= 0.8, (err.mean(), np.percentile(err, 95))
    assert before.mean() > 1.0
    jump = tx.ohashori_jump(
        uv, lib["F"], lib["piece"], load_template(ROOT / "raw_scans/template")["info"]["uv_probes"]
    )
    assert jump == pytest.approx(kimono.dims["mitake"] - kimono.dims["kitake"], abs=0.1)
    after, was = grain_report(res["V"], lib["F"], uv), grain_report(res["V"], lib["F"], lib["uv_corners"])
    assert after["flipped"] == 0 and after["stretch_dev_p95"] < was["stretch_dev_p95"]
    # the published local propagation, the reference: every vertex placed, worse than the global solve
    edges = {str(d): lib[f"edges__{d}"] for d in lib["dimension_names"]}
    local = corrector.correct_local(res["V"], dims, edges, lib["base_V"])
    e_local = np.linalg.norm(local - kimono.uv, axis=2)
    assert np.isfinite(local).all() and err.mean() < e_local.mean() < 1.5


def test_correct_texture_writes_every_output_or_nothing(tmp_path, truth_library):
    from kimono_pipeline.io import write_ply

    lib, _ = truth_library
    libfile = tmp_path / "library.npz"
    np.savez_compressed(libfile, **lib)
    fitter = fm.Fitter(lib, {p: CFG["parts"][p]["measurements"] for p in CFG["parts"]})
    res, _ = fm.fit_body(fitter, FRESH)
    write_ply(tmp_path / "kimono.ply", np.round(res["V"], 5), lib["F"])
    args = (tmp_path / "kimono.ply", libfile, ROOT / "raw_scans/template", FRESH)
    settings = {"method": "global", "pattern": "seigaiha", "px_per_cm": 20}
    fig = tx.run(*args, tmp_path / "out", texture=settings)
    names = {p.name for p in (tmp_path / "out").iterdir()}
    assert names == {
        "kimono.obj",
        "kimono.mtl",
        "bolt.png",
        "kimono.glb",
        "kimono.ply",
        "uv_corners.npy",
        "metrics.json",
    }
    uv = np.load(tmp_path / "out/uv_corners.npy")
    assert uv.shape == (len(lib["F"]), 3, 2)
    assert fig["global"]["flipped"] == 0 and fig["ms"]["global"] < 300
    obj = (tmp_path / "out/kimono.obj").read_text()
    assert obj.splitlines()[1:3] == ["mtllib kimono.mtl", "usemtl cloth"]
    assert "map_Kd bolt.png" in (tmp_path / "out/kimono.mtl").read_text()
    import subprocess

    r = subprocess.run(["node", "validate_gltf.mjs", str(tmp_path / "out/kimono.glb")], cwd=ROOT / "tests/js")
    assert r.returncode == 0
    # the embedded print is one repeat: TEXCOORD_0 counts repeats (t down the image)
    import pygltflib

    g = pygltflib.GLTF2().load(str(tmp_path / "out/kimono.glb"))
    acc = g.accessors[g.meshes[0].primitives[0].attributes.TEXCOORD_0]
    view = g.bufferViews[acc.bufferView]
    tex = np.frombuffer(g.binary_blob()[view.byteOffset :][: view.byteLength], np.float32).reshape(-1, 2)
    w, h = tx.TILE_CM["seigaiha"]
    np.testing.assert_allclose(tex.min(0) * [w, -h], [uv[..., 0].min(), uv[..., 1].max()], atol=1e-4)
    np.testing.assert_allclose(tex.max(0) * [w, -h], [uv[..., 0].max(), uv[..., 1].min()], atol=1e-4)
    with pytest.raises(TextureError, match="texture.method: expected one of"):
        tx.run(*args, tmp_path / "bad", texture={**settings, "method": "magic"})
    assert not (tmp_path / "bad").exists()
    # relaxed toward cloth: the relaxed mesh and its UV are what is written, every line held
    from kimono_pipeline.io import load_ply
    from kimono_pipeline.mesh.measure import dimensions

    relaxed = {**settings, "cloth": CFG["texture"]["cloth"]}
    with pytest.raises(TextureError, match="texture.cloth.enabled: .* pass the config's parts and fit"):
        tx.run(*args, tmp_path / "bad", texture=relaxed)
    assert not (tmp_path / "bad").exists()
    fig = tx.run(*args, tmp_path / "cloth", texture=relaxed, parts=CFG["parts"], fit=CFG["fit"])
    assert fig["written"] == "cloth" and fig["cloth"]["from"] == "global"
    assert fig["cloth"]["stretch_dev_p95"] < 0.5 * fig["global"]["stretch_dev_p95"]
    _, X, F = load_ply(tmp_path / "cloth/kimono.ply")
    assert np.array_equal(F, lib["F"]) and 0.02 < np.linalg.norm(X - res["V"], axis=1).mean() < 0.2
    uv = np.load(tmp_path / "cloth/uv_corners.npy")
    assert grain_report(X, F, uv)["stretch_dev_p95"] == pytest.approx(
        fig["cloth"]["stretch_dev_p95"], abs=1e-4
    )
    got = dimensions(X, {str(d): lib[f"edges__{d}"] for d in lib["dimension_names"]})
    for d, v in got.items():
        assert v == pytest.approx(fitter.tailoring(FRESH)[d], rel=1e-6), d


def test_render_shows_the_check_at_its_size():
    from kimono_pipeline.texture.render import render

    # a 40 x 32 cm sheet facing the camera (+Z), its UV its own x, y in cm
    UV, F = _sheet(n=41)
    UV = UV * np.array([1.0, 0.8])
    V = np.column_stack([UV[:, 0], UV[:, 1], np.zeros(len(UV))])
    px = 4
    front = render(V, F, UV[F], "check", view="front", px_per_cm=px)
    back = render(V, F, UV[F], "check", view="back", px_per_cm=px)
    # the image starts 2 cm beyond the sheet; sample the middle of every check square
    u = np.arange(tx.CHECK_CM / 2, 40, tx.CHECK_CM)
    v = np.arange(tx.CHECK_CM / 2, 32, tx.CHECK_CM)
    U, Vv = np.meshgrid(u, v)
    cols = ((U + 2) * px).astype(int)
    rows = ((32 + 2 - Vv) * px).astype(int)
    dark = front[rows, cols, 2] > front[rows, cols, 0]  # the check's dark squares are blue
    expected = ((np.floor(U / tx.CHECK_CM) + np.floor(Vv / tx.CHECK_CM)) % 2) > 0
    assert np.array_equal(dark, expected)
    assert np.array_equal(back[:, ::-1][rows, cols, 2] > back[:, ::-1][rows, cols, 0], expected)
