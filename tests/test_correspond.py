"""correspond_scan: template -> registered scan, against the generator's truth.

Bounds: the issue's figures are 3 mm mean / 8 mm p95 of correspondence error;
what the method reaches today is printed by benchmarks/correspond_report.py.
The bounds below sit just above today's measured values (given per test), so
a regression fails them.
"""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import trimesh

from kimono_pipeline.config import load_manifest
from kimono_pipeline.correspond.openings import (
    closest_on_segments,
    loop_gaps,
    opening_segments,
    scan_boundary_segments,
    smooth_loop,
    template_openings,
)
from kimono_pipeline.correspond.settings import CorrespondSettings
from kimono_pipeline.correspond.solver import Corresponder, _rotations
from kimono_pipeline.correspond.stage import run
from kimono_pipeline.errors import CorrespondError
from kimono_pipeline.io import write_ply, write_text
from kimono_pipeline.mesh.measure import dimensions
from kimono_pipeline.mesh.topology import edge_chains, vertex_normals
from kimono_pipeline.scan.clean import run as clean
from kimono_pipeline.scan.files import meta_body
from kimono_pipeline.scan.register import run as register

ROOT = Path(__file__).resolve().parents[1]
RAW = ROOT / "raw_scans"
TEMPLATE = RAW / "template"


def _template():
    with np.load(TEMPLATE / "template.npz") as t:
        dims = json.loads(str(t["dims_json"]))
        return t["V"], t["F"], t["face_part"], [str(p) for p in t["part_names"]], dims


def test_closest_point_on_segments_is_exact():
    A = np.array([[0.0, 0, 0], [10, 0, 0]])
    B = np.array([[10.0, 0, 0], [10, 10, 0]])
    Q = np.array([[3.0, 2, 0], [12, 5, 1], [-4, -3, 0], [11, 12, 0]])
    want = np.array([[3.0, 0, 0], [10, 5, 0], [0, 0, 0], [10, 10, 0]])
    np.testing.assert_allclose(closest_on_segments(Q, A, B), want, atol=1e-12)


def test_loop_smoothing_shrinks_a_circle_as_a_gaussian_does():
    r, sigma = 20.0, 1.0
    a = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    P = np.c_[r * np.cos(a), r * np.sin(a), np.zeros_like(a)]
    got = np.linalg.norm(smooth_loop(P, sigma)[:, :2], axis=1)
    # a Gaussian of sigma (arc length) on a circle scales the radius by exp(-sigma^2 / 2r^2)
    np.testing.assert_allclose(got, r * np.exp(-(sigma**2) / (2 * r**2)), rtol=1e-4)


def test_scan_edges_move_out_along_the_surface_by_the_margin():
    # an open tube (a sleeve): r 5 cm, ends at y = 0 and 10; both ends move out along the axis
    a, y = np.meshgrid(np.linspace(0, 2 * np.pi, 120, endpoint=False), np.linspace(0.0, 10.0, 41))
    V = np.c_[5 * np.cos(a).ravel(), y.ravel(), 5 * np.sin(a).ravel()]
    i, j = np.meshgrid(np.arange(40), np.arange(120), indexing="ij")
    q0, q1 = (i * 120 + j).ravel(), (i * 120 + (j + 1) % 120).ravel()
    F = np.r_[np.c_[q0, q1, q1 + 120], np.c_[q0, q1 + 120, q0 + 120]]
    for F_ in (F, F[:, ::-1]):  # either orientation of the faces
        A, _ = scan_boundary_segments(V, F_, min_length=1.0, sigma=1e-3, margin=0.1)
        assert np.sort(np.unique(np.round(A[:, 1], 9))) == pytest.approx([-0.1, 10.1], abs=1e-9)
        np.testing.assert_allclose(np.hypot(A[:, 0], A[:, 2]), 5.0, atol=1e-9)
        A0, B0 = scan_boundary_segments(V, F_, min_length=1.0, sigma=1e-3)
        assert np.sort(np.unique(np.round(A0[:, 1], 9))) == pytest.approx([0.0, 10.0], abs=1e-9)
        # an opening with a margin of its own (the hem) keeps it, the other takes the default
        A1, B1 = scan_boundary_segments(V, F_, min_length=1.0, sigma=1e-3, margin=1.0)
        label = (A0[:, 1] > 5.0).astype(int)  # 0: the end at y = 0, 1: at y = 10
        segs = opening_segments(A0, B0, A1, B1, label, ["hem", "cuff_L"], margin=0.1, margins={"hem": -0.2})
        np.testing.assert_allclose(segs["hem"][0][:, 1], 0.2, atol=1e-9)
        np.testing.assert_allclose(segs["hem"][1][:, 1], 0.2, atol=1e-9)
        np.testing.assert_allclose(segs["cuff_L"][0][:, 1], 10.1, atol=1e-9)
        assert len(segs["hem"][0]) == len(segs["cuff_L"][0]) == 120


def test_polar_rotations_equal_the_svd_ones():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(500, 3))
    Q = np.linalg.qr(rng.normal(size=(500, 3, 3)))[0]
    Q[np.linalg.det(Q) < 0, :, 0] *= -1  # proper rotations
    S = Q @ (np.eye(3) + 0.3 * rng.normal(size=(500, 3, 3))) * np.exp(a[:, :1, None])
    S[:20] = -S[:20]  # reflections: the SVD fallback
    U, _, Vt = np.linalg.svd(S)
    U[:, :, 2] *= np.linalg.det(U @ Vt)[:, None]
    np.testing.assert_allclose(_rotations(S), U @ Vt, atol=1e-9)


def test_loop_gaps_measure_a_slit_and_a_circle():
    # a slit 10 cm long and 2 cm wide with round ends
    t = np.linspace(0, np.pi, 20)
    end = np.c_[np.sin(t), np.cos(t), 0 * t]  # half circle radius 1 at x = 0
    x = np.linspace(0, 10, 50)[1:-1]
    P = np.r_[
        end * [-1, 1, 1],
        np.c_[x, -np.ones_like(x), 0 * x],
        end + [10, 0, 0],
        np.c_[x[::-1], np.ones_like(x), 0 * x],
    ]
    g = loop_gaps(P)
    straight = (P[:, 0] > 2) & (P[:, 0] < 8)
    np.testing.assert_allclose(g[straight], 2.0, atol=0.01)
    a = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    # on a circle: the chord to where the tangent has turned by 120 deg, sqrt(3) r
    # (within the 0.1 cm resampling of the loop)
    np.testing.assert_allclose(
        loop_gaps(np.c_[5 * np.cos(a), 5 * np.sin(a), 0 * a]), 5 * np.sqrt(3), atol=0.05
    )


def test_centre_back_is_the_two_chains_of_the_kitake_line():
    with np.load(TEMPLATE / "template.npz") as t:
        V, F, fp, uv = t["V"], t["F"], t["face_part"], t["uv_corners"]
        names = [str(p) for p in t["part_names"]]
        E, dims = t["edges_kitake"], json.loads(str(t["dims_json"]))
    co = Corresponder(V, F, fp, names, uv, template_dims=dims, centre_back=E)
    lower, upper = V[co.cb_lower], V[co.cb_upper]
    assert np.abs(lower[:, 0]).max() < 1e-6 and np.abs(upper[:, 0]).max() < 1e-6  # the centre plane
    assert lower[0, 1] < 3.0 and np.all(np.diff(lower[:, 1]) > 0)  # from the hem up
    assert upper[0, 1] == pytest.approx(88.05, abs=0.5) and upper[-1, 1] > 125  # the fold to the neck
    # the two chains are the whole line: 着丈 on the template, and the template arc from the top
    length = np.linalg.norm(np.diff(lower, axis=0), axis=1).sum() + co.cb_from_top[0]
    assert length == pytest.approx(dims["kitake"], rel=0.002)
    assert [len(c) for c in edge_chains(np.array([[0, 1], [1, 2], [5, 4]]))] == [3, 2]
    with pytest.raises(CorrespondError, match="two chains"):
        Corresponder(V, F, fp, names, uv, template_dims=dims, centre_back=E[: len(E) // 3])


def test_collar_band_keeps_its_length_as_the_hemmed_openings_do():
    """The held band is erihaba's edge set, half the collar's width long (the
    sizing gives every size 3 寸); without the setting only the openings are held."""
    with np.load(TEMPLATE / "template.npz") as t:
        V, F, fp, uv = t["V"], t["F"], t["face_part"], t["uv_corners"]
        names = [str(p) for p in t["part_names"]]
        E, band, dims = t["edges_kitake"], t["edges_erihaba"], json.loads(str(t["dims_json"]))
    only_band = CorrespondSettings(held_dimensions=())
    held = Corresponder(V, F, fp, names, uv, template_dims=dims, centre_back=E, settings=only_band)
    no_band = CorrespondSettings(hold_collar_band=False, held_dimensions=())
    off = Corresponder(V, F, fp, names, uv, template_dims=dims, centre_back=E, settings=no_band)
    extra = np.sort(np.c_[held.hem_ij[0], held.hem_ij[1]][len(off.hem_len) :], axis=1)
    assert len(held.hem_len) == len(off.hem_len) + len(band)
    assert {tuple(e) for e in extra} == {tuple(e) for e in np.sort(band, axis=1)}
    assert held.hem_len[len(off.hem_len) :].sum() == pytest.approx(0.5 * dims["erihaba"], rel=1e-3)
    assert dims["erihaba"] == pytest.approx(3 * 3.7879, rel=1e-3)  # 3 寸 (kujira-jaku)


def test_held_lines_are_the_back_neckline_the_shoulder_folds_and_the_armhole_seams():
    """Each held line on both sides, as long as the template's dimensions make
    it, and its edges scaled to the scan's dimensions."""
    with np.load(TEMPLATE / "template.npz") as t:
        V, F, fp, uv = t["V"], t["F"], t["face_part"], t["uv_corners"]
        names = [str(p) for p in t["part_names"]]
        edge_sets = {k[6:]: t[k] for k in t.files if k.startswith("edges_")}
        dims = json.loads(str(t["dims_json"]))
    co = Corresponder(
        V, F, fp, names, uv, template_dims=dims, centre_back=edge_sets["kitake"], edge_sets=edge_sets
    )
    i, j = co.hem_ij
    for name, copies, length in (
        ("erikata_aki", 2, dims["erikata_aki"]),  # either side of the centre back
        ("katahaba", 2, dims["katahaba"] - dims["erikata_aki"]),  # neck slit's end -> armhole seam
        ("sodetsuke", 4, dims["sodetsuke"]),  # down the front and the back of each armhole
    ):
        on = co.hem_held == name
        assert co.hem_len[on].sum() == pytest.approx(copies * length, rel=2e-3), name
        P = V[np.r_[i[on], j[on]]]
        assert np.abs(P[:, 0]).max() > 5.0 and abs(P[:, 0].sum()) < 1e-6, name  # symmetric
    assert set(i[co.hem_held == "erikata_aki"]) <= set(co.openings["neck"])
    # the scan's dimensions scale each line to its own length
    scan = dict(dims, katahaba=dims["katahaba"] + 2.6, sodetsuke=dims["sodetsuke"] + 1.0)
    f = co.held_factor(scan)
    assert f[co.hem_held == "erikata_aki"] == pytest.approx(1.0)
    assert f[co.hem_held == "katahaba"] == pytest.approx(1 + 2.6 / (dims["katahaba"] - dims["erikata_aki"]))
    assert f[co.hem_held == "sodetsuke"] == pytest.approx(1 + 1.0 / dims["sodetsuke"])
    assert np.all(f[co.hem_held == ""] == 1.0) and np.all(co.held_factor(None) == 1.0)
    # off with the sizing's stretch (a tailor who strayed from the formulas); a name it cannot find
    strayed = CorrespondSettings(sized_stretch=False)
    off = Corresponder(V, F, fp, names, uv, template_dims=dims, edge_sets=edge_sets, settings=strayed)
    assert len(off.hem_held) and (off.hem_held == "").all()
    with pytest.raises(ValueError, match="held_dimensions"):
        Corresponder(V, F, fp, names, uv, settings=CorrespondSettings(held_dimensions=("yuki",)))


def test_template_openings_are_the_garment_openings():
    V, F, fp, names, dims = _template()
    op = template_openings(V, F, fp, names)
    assert set(op) == {"hem", "fold", "neck", "cuff_L", "cuff_R", "underarm_L", "underarm_R", "skirt_top"}

    def length(L):
        return np.linalg.norm(V[L] - np.roll(V[L], -1, axis=0), axis=1).sum()

    for side in "LR":  # a cuff opening is both edges of 袖口
        assert length(op[f"cuff_{side}"]) == pytest.approx(2 * dims["sodeguchi"], rel=0.01)
    assert np.ptp(V[op["hem"], 1]) < 1e-6 and V[op["hem"], 1].max() < 3.0  # the hem, just above the floor
    assert V[op["fold"], 1].mean() == pytest.approx(88.05, abs=0.5)  # the ohashori fold edge


@pytest.mark.parametrize(
    ("scan_id", "mean_mm", "p95_mm", "sleeve_dy_mm", "centre_back_mm", "surface_cm"),
    [
        # the tallest (the largest errors) and the petite (its key rows moved) of the five the
        # figures below were measured on; L_11AR's bounds were 1.1, 2.5, 1.0, 1.5, 0.065, S_7AR's
        # 1.5, 3.6, 1.0, 3.0, 0.08, M_long_arm's 2.5, 6.0, 3.2, 5.5, 0.065 (benchmarks/correspond_report.py
        # measures all 13)
        ("tall_9AT", 2.7, 7.2, 2.5, 6.0, 0.1),
        ("petite_7AP", 1.8, 4.9, 1.0, 2.5, 0.08),
    ],
)
def test_correspondence_error_against_truth(
    tmp_path, scan_id, mean_mm, p95_mm, sleeve_dy_mm, centre_back_mm, surface_cm
):
    # measured (benchmarks/correspond_report.py) with the back neckline, the shoulder folds and the armhole
    # seams held at the sizing's lengths (held_dimensions) and the whole neckline as landmarks: L_11AR
    # 0.84 / 2.15 mm, S_7AR 1.30 / 3.34, M_long_arm 2.46 / 5.71, tall_9AT 2.41 / 7.07, petite_7AP 1.74 / 4.80;
    # sleeves -0.5, -0.5, 2.2, 1.4, -0.4 mm high or low; centre back 1.0, 3.0, 4.8, 5.3, 2.4 mm; surface
    # distance 0.055, 0.070, 0.055, 0.099, 0.069 cm.
    # Before, on the scans coloured from their range samples, with the
    # hem's landmarks at its scanned edge and the ohashori fold's 1.5 mm out (opening_margins): L_11AR
    # 0.84 / 2.21 mm, S_7AR 1.32 / 3.57, M_long_arm 2.46 / 5.91, tall_9AT 2.44 / 7.26, petite_7AP 1.76 / 4.76;
    # sleeves -0.5, -0.3, 2.3, 1.4, -0.4 mm high or low; centre back 0.9, 2.5, 5.5, 6.8, 2.0 mm; surface
    # distance 0.054, 0.069, 0.054, 0.098, 0.068 cm.
    # Before, on the scans whose colours lay 3 mm off, with the landmarks pulling along the surface only
    # (landmark_normal 0): L_11AR 1.00 / 2.36 mm, S_7AR 1.17 / 3.68, M_long_arm 2.27 / 5.85, tall_9AT
    # 2.45 / 7.21, petite_7AP 1.56 / 4.61; sleeves -0.1, -0.4, 2.1, 1.4, -0.4 mm high or low; centre back
    # 1.0, 2.6, 5.4, 6.7, 2.2 mm.
    # Before, onto the scan's edge, with the body panels' widths (widths) and the back of the
    # neckline 2.5 cm wide: L_11AR 1.03 / 2.48 mm, S_7AR 1.18 / 3.85, M_long_arm 2.27 / 5.92, tall_9AT
    # 2.45 / 6.98, petite_7AP 1.57 / 4.61.
    # Before, with the openings' landmarks 1 mm out from the scan's edge (boundary_margin):
    # L_11AR 1.24 / 2.79 mm, S_7AR 1.36 / 4.09, M_long_arm 2.52 / 6.33, tall_9AT 2.72 /
    # 7.52, petite_7AP 1.83 / 5.01; sleeves 0.0, 0.4, 2.2, 1.4, 0.9 mm high or low; centre back 1.2, 2.8, 6.2,
    # 7.4, 2.6 mm; surface distance 0.053, 0.069, 0.054, 0.088, 0.069 cm.
    # At the scan's edge, on the scans with the dress form's neck out of the collar: L_11AR 1.52 / 2.99 mm,
    # S_7AR 1.64 / 4.45, M_long_arm 2.57 / 6.24, tall_9AT 2.94 / 7.16, petite_7AP 2.08 / 5.04; sleeves 0.1,
    # 0.4, 2.3, 1.5, 0.7 mm high or low; centre back 1.2, 3.2, 6.1, 7.0, 3.0 mm; surface distance 0.052,
    # 0.069, 0.053, 0.087, 0.069 cm (tall_9AT 0.077 on the earlier scan, when one bound of 0.08 held all
    # five). On the earlier scans: L_11AR 1.58 / 2.90 mm, S_7AR 1.75 / 4.61 mm, M_long_arm 2.54 / 6.54 mm,
    # tall_9AT 2.97 / 7.07, petite_7AP 2.27 / 5.02; without the sleeves' sewn edges below the cuffs 1.61 /
    # 2.95, 1.72 / 4.60, 2.57 / 6.56, 3.08 / 7.20, 2.21 / 4.98; with a tangential pull of 0.2 1.62 / 2.97,
    # 1.72 / 4.69, 2.71 / 6.75, 3.14 / 7.24, 2.21 / 5.03 (centre back 3.2, sleeves 0.1); without the key rows
    # petite_7AP 3.32 / 9.56 (its back 9 mm low at the 身八つ口), with the upper body's alone 2.99 / 7.50, the
    # others the same within 0.01; without the centre back's length 1.67 / 3.00, 1.78 / 4.89, 2.74 / 7.13 and
    # 3.44 / 9.67 (the centre back above the fold, mean error 1.1, 3.6, 6.3 and 7.1 mm, was 1.4, 4.0, 8.7 and
    # 11.7); without the sleeves' top fold (and the centre back) 1.66 / 3.00, 1.87 / 4.98 and 3.32 / 7.52
    # (M_long_arm's sleeves 4.8 mm too high, now 2.7); with a per-face scale of 0.85-1.2 and without the
    # sizing's stretch 1.87 / 3.56, 2.32 / 6.24 and 4.63 / 8.60; before the cuffs and underarm openings kept
    # their length 2.14 / 4.09, 2.60 / 7.47 and 5.06 / 10.75
    d = RAW / scan_id
    clean(d, tmp_path / "c.ply", tmp_path / "c.json")
    rfig = register(d, TEMPLATE, tmp_path / "r.ply", tmp_path / "r.json", ply=tmp_path / "c.ply")
    body = next(r for r in load_manifest(RAW / "manifest.tsv") if r["id"] == scan_id)
    fig = run(tmp_path / "r.ply", TEMPLATE, tmp_path / "x.ply", tmp_path / "x.json", body=body)
    X = np.asarray(trimesh.load(tmp_path / "x.ply", process=False).vertices, float)
    pose = np.array(json.loads((d / "truth" / "pose.json").read_text())["matrix"])
    C = np.array(rfig["matrix_scan_to_template"]) @ pose
    true = np.load(d / "truth" / "correspondence.npy").astype(float) @ C[:3, :3].T + C[:3, 3]
    e = np.linalg.norm(X - true, axis=1) * 10.0
    assert e.mean() < mean_mm and np.percentile(e, 95) < p95_mm
    with np.load(TEMPLATE / "template.npz") as t:
        names = [str(p) for p in t["part_names"]]
        sleeves = np.unique(t["F"][np.isin(t["face_part"], [names.index("sode_L"), names.index("sode_R")])])
        centre_back = edge_chains(t["edges_kitake"])
    # a sleeve slides freely up and down in its own plane: its height is the top fold's
    assert abs(10.0 * (X - true)[sleeves, 1].mean()) < sleeve_dy_mm
    # the back, smooth, slides along itself: 着丈 holds it
    upper = max(centre_back, key=lambda c: true[c, 1].max())
    assert e[upper].mean() < centre_back_mm
    assert fig["surface_distance_cm"]["mean"] < surface_cm
    assert fig["openings_used"] == ["hem", "fold", "neck", "cuff_L", "cuff_R", "underarm_L", "underarm_R"]
    # each held line's length in the figures, both sides: the sizing's and the fit's (within 0.21 % on
    # these five scans, 0.36 % at most on LL_15AR's back neckline)
    assert sorted(fig["held_lines_cm"]) == ["erikata_aki", "katahaba", "sodetsuke"]
    for k, line in fig["held_lines_cm"].items():
        assert line["fitted"] == pytest.approx(line["target"], rel=0.004), k
    sized = fig["sized_stretch"]
    assert sorted(sized) == [
        "eri",
        "eri/band",
        "migoro_L",
        "migoro_L/skirt",
        "migoro_R",
        "migoro_R/skirt",
        "okumi_L/skirt",
        "sode_L",
        "sode_R",
        "tomoeri",
    ]
    assert sized["eri"][1] is None and sized["sode_L"][1] == 1.0  # the collar's length: measured
    assert json.loads((tmp_path / "x.json").read_text())["unit"] == "cm"
    # a scanned open edge curls in; its landmarks pull along the surface only (landmark_normal 0): the
    # loops' median offset along the true normals, mm (+: outside), on these five scans: hem -0.68 to
    # -0.98, the ohashori fold's edge -1.00 to -1.39, cuffs -0.29 to +0.55 (on the scans whose colours lay
    # 3 mm off: -0.48 to -0.69, -0.92 to -1.44, -0.27 to +0.57); pulled onto the scan's edge
    # (landmark_normal 1): -1.39 to -1.53, -2.21 to -3.22 and -1.08 to -2.02
    with np.load(TEMPLATE / "template.npz") as t:
        op = template_openings(t["V"], t["F"], t["face_part"], names)
        off = 10.0 * np.einsum("ij,ij->i", X - true, vertex_normals(true, t["F"]))
    assert -1.0 < np.median(off[op["hem"]]) < 0.5
    assert -1.8 < np.median(off[op["fold"]]) < 0.5
    for side in "LR":
        assert abs(np.median(off[op[f"cuff_{side}"]])) < 0.9, side
    # the openings the sizing makes the same in every size, measured on the corresponded mesh:
    # within 0.5 % on these three scans; 5-18 % short while the scan's closed ends pulled them in
    held = ("erikata_aki", "katahaba", "sodetsuke")
    with np.load(TEMPLATE / "template.npz") as t:
        got = dimensions(X, {k: t[f"edges_{k}"] for k in ("miyatsuguchi", "sodeguchi", *held)})
    want = json.loads((d / "truth" / "dimensions.json").read_text())
    for k, v in got.items():
        # the lines held at the sizing's length (held_dimensions): within 0.36 % on these five scans (the
        # back neckline's landmarks pull against the hold); free, 衿肩あき was -0.7 to +3.4 % off, 袖付 -1.4
        # to -0.5, 肩幅 -0.5 to +0.6
        assert v == pytest.approx(want[k], rel=0.005 if k in held else 0.01), k


def test_same_scan_in_metres_and_turned_gives_the_same_mesh(tmp_path, base_9AR_processed, cli):
    """process-scan of a copy in metres, without units, turned by 137 deg, with
    extra floating fragments: the same corresponded mesh within 2 mm mean (of the
    session's process-scan of base_9AR)."""
    d = tmp_path / "copy"
    d.mkdir()
    write_text(d / "meta.yaml", (RAW / "base_9AR" / "meta.yaml").read_text().replace('units: "mm"\n', ""))
    shutil.copytree(RAW / "base_9AR" / "dress_form", d / "dress_form")  # the set-up's form, in its own mm
    m = trimesh.load(RAW / "base_9AR" / "scan.ply", process=False)
    V, F, C = np.asarray(m.vertices, float), np.asarray(m.faces), np.asarray(m.visual.vertex_colors)[:, :3]
    a = np.radians(137.0)
    R = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    blob = trimesh.creation.icosphere(subdivisions=2, radius=30.0)  # mm: floating fragments
    for k, c in enumerate([(400.0, 900.0, 0.0), (-500.0, 300.0, 200.0)]):
        F = np.r_[F, blob.faces + len(V)]
        V = np.r_[V, blob.vertices + c]
        C = np.r_[C, np.full((len(blob.vertices), 3), 90 + 40 * k, np.uint8)]
    write_ply(d / "scan.ply", (V @ R.T) / 1000.0, F, C)
    assert cli(["process-scan", "--template", TEMPLATE, "--scan", d, "--out", tmp_path / "b"])[0] == 0
    A = trimesh.load(base_9AR_processed / "corresponded.ply", process=False).vertices
    B = trimesh.load(tmp_path / "b" / "corresponded.ply", process=False).vertices
    assert np.linalg.norm(A - B, axis=1).mean() < 0.2  # cm


def test_reruns_are_byte_identical(tmp_path, base_9AR_processed):
    """The session's process-scan of base_9AR corresponded again, as process-scan does
    (the body of its meta.yaml, the package's settings): the same bytes."""
    done = base_9AR_processed
    body = meta_body(RAW / "base_9AR")
    run(done / "registered.ply", TEMPLATE, tmp_path / "a.ply", tmp_path / "a.json", body=body, sizing={})
    assert (tmp_path / "a.ply").read_bytes() == (done / "corresponded.ply").read_bytes()
    assert (tmp_path / "a.json").read_bytes() == (done / "correspond.json").read_bytes()


def test_reruns_without_a_body_are_byte_identical(tmp_path, base_9AR_processed):
    """The path without the scan's body (every stretch measured on the fit), twice."""
    reg = base_9AR_processed / "registered.ply"
    for k in ("a", "b"):
        run(reg, TEMPLATE, tmp_path / f"{k}.ply", tmp_path / f"{k}.json")
    assert (tmp_path / "a.ply").read_bytes() == (tmp_path / "b.ply").read_bytes()
    assert (tmp_path / "a.json").read_bytes() == (tmp_path / "b.json").read_bytes()
    # and it is another fit than the sized one
    assert (tmp_path / "a.ply").read_bytes() != (base_9AR_processed / "corresponded.ply").read_bytes()


def test_a_closed_surface_and_broken_files_are_refused(tmp_path):
    s = trimesh.creation.icosphere(subdivisions=5, radius=70.0)
    write_ply(tmp_path / "sphere.ply", s.vertices + [0, 75, 0], s.faces)
    with pytest.raises(CorrespondError, match=r"sphere\.ply: .*no boundary"):
        run(tmp_path / "sphere.ply", TEMPLATE, tmp_path / "x.ply", tmp_path / "x.json")
    (tmp_path / "cut.ply").write_bytes((RAW / "base_9AR" / "scan.ply").read_bytes()[:5000])
    with pytest.raises(CorrespondError, match=r"cut\.ply: (cannot read PLY|empty)"):
        run(tmp_path / "cut.ply", TEMPLATE, tmp_path / "x.ply", tmp_path / "x.json")
    with pytest.raises(CorrespondError, match=r"missing\.ply: file not found"):
        run(tmp_path / "missing.ply", TEMPLATE, tmp_path / "x.ply", tmp_path / "x.json")
    assert not (tmp_path / "x.ply").exists() and not (tmp_path / "x.json").exists()


def test_cli_process_scan_fails_cleanly_without_meta(tmp_path, cli):
    d = tmp_path / "scan"
    d.mkdir()
    shutil.copy(RAW / "base_9AR" / "scan.ply", d / "scan.ply")
    code, _, err = cli(["process-scan", "--scan", d, "--out", tmp_path / "o"])
    assert code == 2
    # progress lines may come first; the error is the one last line
    assert "meta.yaml not found" in err.strip().splitlines()[-1] and "Traceback" not in err
    assert not (tmp_path / "o" / "corresponded.ply").exists()


def test_cli_process_scan_takes_the_stages_settings_from_the_config(tmp_path, cli):
    # what the workflow's rules pass: a bound on the fit's distance the shipped scan cannot meet
    import yaml

    cfg = yaml.safe_load((ROOT / "config.yaml").read_text())
    cfg["correspond"]["max_surface_distance"] = 0.001
    (tmp_path / "config.yaml").write_text(yaml.safe_dump(cfg, allow_unicode=True))
    argv = ["process-scan", "--scan", RAW / "S_7AR", "--config", tmp_path / "config.yaml"]
    code, _, err = cli([*argv, "--out", tmp_path / "o"])
    assert code == 2
    assert "(at most 0.001 cm)" in err.strip().splitlines()[-1] and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def _holes(V, F, C, rng):
    """10 % more of the surface cut away, as 4 cm discs (scan mm)."""
    area = trimesh.Trimesh(V, F, process=False).area_faces
    centres = V[F].mean(axis=1)
    keep = np.ones(len(F), bool)
    while area[~keep].sum() < 0.10 * area.sum():
        keep &= np.linalg.norm(centres - centres[rng.integers(len(F))], axis=1) > 40.0
    return V, F[keep], C


def _remeshed(V, F, C, rng):
    """Half the faces (quadric edge collapse, boundaries kept)."""
    import pymeshlab

    ms = pymeshlab.MeshSet()
    ms.add_mesh(
        pymeshlab.Mesh(
            vertex_matrix=V, face_matrix=F.astype(np.int32), v_color_matrix=np.c_[C / 255, np.ones(len(V))]
        )
    )
    ms.meshing_decimation_quadric_edge_collapse(
        targetfacenum=len(F) // 2, preserveboundary=True, preservetopology=True
    )
    m = ms.current_mesh()
    return m.vertex_matrix(), m.face_matrix(), np.round(m.vertex_color_matrix()[:, :3] * 255).astype(np.uint8)


@pytest.mark.parametrize("change", [_holes, _remeshed], ids=["holes", "remeshed"])
def test_holes_and_remeshing_give_the_same_mesh(tmp_path, change, base_9AR_processed, cli):
    """Against the session's process-scan of base_9AR. Measured: 1.32 mm mean with
    the holes, 0.67 mm remeshed (31 953 vertices)."""
    d = tmp_path / "copy"
    d.mkdir()
    shutil.copy(RAW / "base_9AR" / "meta.yaml", d / "meta.yaml")
    shutil.copytree(RAW / "base_9AR" / "dress_form", d / "dress_form")
    m = trimesh.load(RAW / "base_9AR" / "scan.ply", process=False)
    V, F, C = np.asarray(m.vertices, float), np.asarray(m.faces), np.asarray(m.visual.vertex_colors)[:, :3]
    write_ply(d / "scan.ply", *change(V, F, C, np.random.default_rng(7)))
    assert cli(["process-scan", "--template", TEMPLATE, "--scan", d, "--out", tmp_path / "b"])[0] == 0
    A = trimesh.load(base_9AR_processed / "corresponded.ply", process=False).vertices
    B = trimesh.load(tmp_path / "b" / "corresponded.ply", process=False).vertices
    assert np.linalg.norm(A - B, axis=1).mean() < 0.2  # cm


def test_sized_stretch_is_the_true_pieces_stretch():
    """The stretch the sizing gives each piece against the generator's true UVs
    of that size (area-weighted ratio of UV extents per stretch group)."""
    from kimono_pipeline.correspond import Corresponder
    from kimono_pipeline.tailoring.sizing import body_dimensions

    with np.load(TEMPLATE / "template.npz") as t:
        TV, TF, fp, names, uv = (
            t["V"],
            t["F"],
            t["face_part"],
            [str(p) for p in t["part_names"]],
            t["uv_corners"],
        )
        tdims = json.loads(str(t["dims_json"]))
    co = Corresponder(TV, TF, fp, names, uv, template_dims=tdims)
    base = co.stretch_of_dims(tdims)
    sized = ~np.isnan(base[:, 0])
    assert sized.sum() == 10 and np.all(base[sized][~np.isnan(base[sized])] == 1.0)
    assert np.isnan(co.stretch_of_dims(None)).all()
    rows = {r["id"]: r for r in load_manifest(RAW / "manifest.tsv")}
    for sid in rows:
        got = co.stretch_of_dims(body_dimensions(rows[sid]))
        U = np.load(RAW / sid / "truth" / "uv_corners.npy")
        dU = U[:, [1, 2, 0]] - U[:, [2, 0, 1]]
        for g in np.flatnonzero(sized):
            m = co.group == g
            for ax in np.flatnonzero(~np.isnan(got[g])):
                d0, d1 = np.abs(co.duv[m][:, :, ax]).sum(1), np.abs(dU[m][:, :, ax]).sum(1)
                ok = d0 > 1e-6
                true = (co.area[m][ok] * d1[ok] / d0[ok]).sum() / co.area[m][ok].sum()
                # measured over the 13 scans: sleeves and okumi within 0.0009, the skirt 0.0067
                # (its front and back widen by maehaba and ushirohaba apart), the collar 0.0111,
                # the upper body 0.0526 (the right one, under the left, widens with dakihaba too)
                name = co.group_name[g]
                tol = {"migoro_L": 0.055, "migoro_R": 0.055, "migoro_L/skirt": 0.008, "migoro_R/skirt": 0.008}
                tol = tol.get(name, 0.012 if "eri" in name else 0.002)
                assert got[g, ax] == pytest.approx(true, abs=tol), (sid, name, ax)


def test_key_row_stretch_is_the_true_rows_stretch():
    """The stretch along the bolt that the key rows give the upper body and the
    sleeves, against the generator's true UVs of each scanned size: exact
    between two key rows; across the 身八つ口's bottom -> 剣先 interval of the
    body, where the generator puts one more row (the fronts' crossing, a
    matter of drape) that the sizing does not give, exact in sum."""
    from kimono_pipeline.mesh.rows import KEY_ROW_PIECES, key_row_depths
    from kimono_pipeline.tailoring.sizing import body_dimensions

    with np.load(TEMPLATE / "template.npz") as t:
        TV, TF, fp, uv = t["V"], t["F"], t["face_part"], t["uv_corners"]
        names = [str(p) for p in t["part_names"]]
        tdims = json.loads(str(t["dims_json"]))
    co = Corresponder(TV, TF, fp, names, uv, template_dims=tdims)
    body, sleeve = (co.row_family == k for k in range(2))
    assert list(KEY_ROW_PIECES) == ["migoro", "sode"]
    assert np.isin(fp[sleeve], [names.index("sode_L"), names.index("sode_R")]).all() and sleeve.sum() > 3000
    assert body.sum() > 3000 and co.row_depth[body].max() > co.key_depth["migoro"]["miyatsuguchi_bottom"]
    assert co.vertex_depth[co.vertex_family == 1].max() == pytest.approx(tdims["sodetake"], abs=1e-3)
    faces, hems = co.key_row_stretch(tdims)
    assert np.all(faces == 1.0) and np.all(hems == 1.0)
    assert np.all(co.key_row_stretch(None)[0] == 1.0)
    lo, hi = (co.key_depth["migoro"][k] for k in ("kensaki", "miyatsuguchi_bottom"))
    crossing = body & (co.row_depth > lo) & (co.row_depth < hi)
    d0 = np.ptp(uv[:, :, 1], axis=1)
    i, j = co.hem_ij
    body_side = (co.vertex_family[i] == 0) | (co.vertex_family[j] == 0)  # the 身八つ口's
    sleeve_side = (co.vertex_family[i] == 1) & (co.vertex_family[j] == 1)  # cuffs and 振り
    assert body_side.sum() >= 20 and sleeve_side.sum() >= 100
    # a face of each hem edge and the corners of its two vertices there
    ef, ec = np.zeros(len(i), int), np.zeros((len(i), 2), int)
    for k, (a, b) in enumerate(zip(i, j, strict=True)):
        f = np.flatnonzero((TF == a).any(1) & (TF == b).any(1))[0]
        ef[k], ec[k] = f, (np.flatnonzero(TF[f] == a)[0], np.flatnonzero(TF[f] == b)[0])
    rows = {r["id"]: r for r in load_manifest(RAW / "manifest.tsv")}
    changed = 0
    for sid in rows:
        dims = body_dimensions(rows[sid])
        f = np.ones(len(TF))
        for fam, (t, b) in enumerate(co._key_row_knots(dims)):
            slope = np.diff(b) / np.diff(t)
            m = (co.row_family == fam) & (co.row_depth < t[-1])
            f[m] = slope[np.clip(np.searchsorted(t, co.row_depth[m], side="right") - 1, 0, len(slope) - 1)]
        true_uv = np.load(RAW / sid / "truth" / "uv_corners.npy")
        ratio = np.ptp(true_uv[:, :, 1], axis=1) / np.maximum(d0, 1e-9)
        rows_ok = (sleeve | (body & ~crossing & (co.row_depth < hi))) & (d0 > 0.1)  # faces across two rows
        assert np.abs(f[rows_ok] - ratio[rows_ok]).max() < 2e-4, sid  # the truth is float32
        m = crossing & (d0 > 0.1)
        # measured within 0.07 %: the rows across it differ a little in area
        assert (co.area[m] * f[m]).sum() == pytest.approx((co.area[m] * ratio[m]).sum(), rel=0.002), sid
        want = key_row_depths(dims)
        assert set(want) == set(KEY_ROW_PIECES)
        # the hem edges along the bolt: as long as the true UVs say; the 身八つ口's
        # body side keeps its length (the same 身八つ口 in every size)
        faces, hems = co.key_row_stretch(dims)
        dv0, dv1 = (np.abs(U[ef, ec[:, 0], 1] - U[ef, ec[:, 1], 1]) for U in (uv, true_uv))
        mid = 0.5 * (co.vertex_depth[i] + co.vertex_depth[j])
        along = (dv0 > 0.1) & ~(body_side & (mid > lo) & (mid < hi))  # not across the crossing
        assert along.sum() > 150
        assert np.abs(hems[along] - dv1[along] / dv0[along]).max() < 2e-4, sid
        L = co.hem_len[body_side]
        assert (L * hems[body_side]).sum() == pytest.approx(L.sum(), rel=1e-9), sid
        moved = any(want["migoro"][r] != co.key_depth["migoro"][r] for r in ("armhole_bottom", "kensaki"))
        assert np.allclose(hems[body_side], 1.0) != moved, sid
        changed += moved
        for g in np.unique(co.group[co.row_family >= 0]):
            assert np.average(faces[co.group == g], weights=co.area[co.group == g]) == pytest.approx(1.0)
    assert changed >= 1  # petite_7AP: 袖付 19.7 cm, 衽下がり 20.83 (the template's 20.83, 22.73)


def test_sleeve_folds_are_the_bottom_fold_the_top_fold_and_the_sewn_edge_below_the_cuff():
    """The fold targets' vertices, against the cutting layout: per sleeve, the
    bottom fold and the top fold (the piece's bolt ends and middle) and the
    cuff-side column strictly between the bottom fold and the cuff's bottom,
    袖丈 - 袖口 up the bolt (the template's own dimensions)."""
    with np.load(TEMPLATE / "template.npz") as t:
        V, F, fp, uv = t["V"], t["F"], t["face_part"], t["uv_corners"]
        names = [str(p) for p in t["part_names"]]
        dims = json.loads(str(t["dims_json"]))
    co = Corresponder(V, F, fp, names, uv)
    op = template_openings(V, F, fp, names)
    opening = set(np.concatenate(list(op.values())))
    for side in "LR":
        m = fp == names.index(f"sode_{side}")
        vv, U = F[m].ravel(), uv[m].reshape(-1, 2)
        lo, hi = U[:, 1].min(), U[:, 1].max()
        up = np.minimum(U[:, 1], lo + hi - U[:, 1]) - lo  # cm above the bottom fold, either sheet
        cuff = np.isin(vv, op[f"cuff_{side}"])
        assert np.ptp(U[cuff, 0]) < 1e-9  # the cuff is one column of the piece
        assert up[cuff].min() == pytest.approx(dims["sodetake"] - dims["sodeguchi"], abs=1e-6)
        col = np.abs(U[:, 0] - U[cuff, 0][0]) < 1e-9
        kinds = {k: set(co.fold_idx[co.fold_kind == k]) & set(vv) for k in range(3)}
        assert kinds[0] == set(vv[up < 1e-9]) - opening
        assert kinds[1] == set(vv[np.abs(up - (hi - lo) / 2) < 1e-9]) - opening
        between = col & (up > 1e-6) & (up < dims["sodetake"] - dims["sodeguchi"] - 1e-6)
        assert kinds[2] == set(vv[between]) and len(kinds[2]) > 10
    assert len(
        Corresponder(V, F, fp, names, uv, settings=CorrespondSettings(sleeve_seam_fold=False)).fold_idx
    ) == sum(len(co.fold_idx[co.fold_kind == k]) for k in (0, 1))


def test_width_stretch_is_the_true_faces_stretch():
    """The stretch across the bolt that the tailoring's widths give the body
    panels' faces, against the generator's true garment of each scanned size
    (the u stretch of every face, true 3D over the template's, per bolt cm):
    beside the centre back the neckline keeps its width, the sides take the
    back's change, the fronts go from 前幅 to 抱幅 to the shoulder's; the
    skirt's back is 後幅 wide, its front 前幅 at the hem."""
    from kimono_pipeline.tailoring.sizing import body_dimensions

    with np.load(TEMPLATE / "template.npz") as t:
        TV, TF, fp, uv = t["V"], t["F"], t["face_part"], t["uv_corners"]
        names = [str(p) for p in t["part_names"]]
        tdims = json.loads(str(t["dims_json"]))
    co = Corresponder(TV, TF, fp, names, uv, template_dims=tdims)
    upper = co.row_family == 0
    skirt = np.isfinite(co.skirt_height)
    body = np.isin(fp, [names.index("migoro_L"), names.index("migoro_R")])
    assert np.array_equal(np.isfinite(co.width_stretch(tdims)), upper | skirt)
    assert not (upper & skirt).any() and np.all(body[skirt]) and skirt.sum() > 5000
    np.testing.assert_allclose(co.width_stretch(tdims)[upper | skirt], 1.0, atol=1e-12)
    assert np.isnan(co.width_stretch(None)).all()
    # the back halves lie behind (-z); the upper back beside the centre back seam (u from the seam)
    zc = TV[TF].mean(axis=1)[:, 2]
    back = co.upper_back
    assert back.sum() == pytest.approx(upper.sum() / 2, rel=0.3) and np.all(upper[back])
    assert zc[back].mean() < -3 < 3 < zc[upper & ~back].mean()
    assert zc[co.skirt_back].mean() < -3 < 3 < zc[skirt & ~co.skirt_back].mean()
    assert co.skirt_height[skirt].max() < tdims["kitake"]  # from the hem up, not from the fold
    rows = {r["id"]: r for r in load_manifest(RAW / "manifest.tsv")}
    for sid in rows:
        dims = body_dimensions(rows[sid])
        got = co.width_stretch(dims)
        T = np.load(RAW / sid / "truth" / "correspondence.npy").astype(float)
        true = (np.linalg.norm(co._jacobian(T), axis=1) / co.J0n)[:, 0]
        one = co.stretch_of_dims(dims)[co.group, 0]  # one ratio per piece (NaN: the ohashori band)
        # measured over the 13 scans, upper body: median 0.0000-0.0093, p95 0.0000-0.0479 (M_long_arm),
        # one 肩幅 ratio median up to 0.066; skirt: median <= 1e-5, p95 <= 0.0020 (tall_9AT), one ratio
        # of 前幅 + 後幅 median 0.0017-0.0066, exact where both change alike (base_9AR, M_long_arm)
        for faces, median, p95 in ((upper, 0.01, 0.05), (skirt, 1e-4, 0.0025)):
            ok = faces & ~np.isnan(one)
            err, err_one = np.abs(got - true), np.abs(one - true)
            assert np.median(err[faces]) < median and np.percentile(err[faces], 95) < p95, sid
            if np.median(err_one[ok]) > 1e-3:
                assert np.median(err[ok]) < 0.5 * np.median(err_one[ok]), sid
