"""Key rows (kimono_pipeline.mesh.rows): analytic strips and the generator's truth."""

import json
from pathlib import Path

import numpy as np
import pytest

from kimono_pipeline.config import load_manifest
from kimono_pipeline.io import load_template
from kimono_pipeline.mesh.rows import (
    RowsError,
    depth_derivative,
    dims_row_shift,
    key_row_depths,
    key_row_knots,
    row_shift,
    skirt_faces,
    template_rows,
    to_template_rows,
)
from kimono_pipeline.tailoring.sizing import body_dimensions, sizing_options

RAW = Path(__file__).resolve().parents[1] / "raw_scans"


def _strip(nu=4, nv=6):
    """A flat strip, u across and v along, two triangles per cell; its UV is
    its own (u, v) and the depth grows with v (one family, no fold)."""
    u, v = np.meshgrid(np.arange(nu + 1, dtype=float), np.arange(nv + 1, dtype=float))
    idx = np.arange(u.size).reshape(u.shape)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    F = np.concatenate([np.c_[a, b, d], np.c_[a, d, c]])
    UV = np.c_[u.ravel(), v.ravel()]
    rows = {
        "face_family": np.zeros(len(F), int),
        "face_sign": np.ones(len(F)),
        "vertex_depth": UV[:, 1].copy(),
        "vertex_family": np.zeros(len(UV), int),
    }
    return F, UV[F], UV, rows


def test_depth_derivative_of_a_linear_map_is_exact():
    F, uv, UV, rows = _strip()
    X = np.c_[3.0 * UV[:, 0], 2.0 * UV[:, 1] + 0.5 * UV[:, 0], np.full(len(UV), 7.0)]
    D = depth_derivative(F, uv, rows)
    assert np.allclose(D @ X, [0.0, 2.0, 0.0], atol=1e-12)
    rows["face_sign"][:] = -1.0  # depth against v: the derivative turns
    assert np.allclose(depth_derivative(F, uv, rows) @ X, [0.0, -2.0, 0.0], atol=1e-12)


def test_row_shift_follows_the_knots_and_keeps_the_last_shift_beyond():
    _, _, UV, rows = _strip(nv=6)
    knots = [(np.array([0.0, 2.0, 4.0]), np.array([0.0, 3.0, 4.5]))]  # template -> body depths
    to_body = row_shift(rows, knots, to_template=False)
    assert np.allclose(to_body[UV[:, 1] == 1.0], 0.5) and np.allclose(to_body[UV[:, 1] == 3.0], 0.75)
    assert np.allclose(to_body[UV[:, 1] == 6.0], 0.5)  # beyond the last knot: its shift
    back = row_shift(rows, knots, to_template=True)
    assert np.allclose(back[UV[:, 1] == 3.0], -1.0)  # body depth 3 is template depth 2


def test_key_row_depths_are_the_tailoring_formulas():
    t = load_template(RAW / "template")
    d = t["dims"]
    k = key_row_depths(d)
    assert k["migoro"]["miyatsuguchi_bottom"] == pytest.approx(d["sodetsuke"] + d["miyatsuguchi"])
    assert k["migoro"]["collar_band"] == pytest.approx(d["kurikoshi"] + d["erihaba"] / 2)
    assert k["sode"]["corner_top"] == pytest.approx(d["sodetake"] - d["sode_marumi"])
    assert k["sode"]["armhole_bottom"] == k["migoro"]["armhole_bottom"] == d["sodetsuke"]
    with pytest.raises(RowsError, match="'okumisagari'"):
        key_row_depths({n: v for n, v in d.items() if n != "okumisagari"})
    swapped = {**d, "okumisagari": d["sodetsuke"] - 1.0}  # the 剣先 above the armhole's bottom
    assert key_row_knots(k, key_row_depths(swapped)) is None


def test_to_template_rows_puts_petite_s_sleeve_rows_where_the_template_s_are():
    """petite_7AP (148 cm) has a shorter 袖付 but the same 袖口: its sleeve rows
    between them are 1.6 x as far apart. Moved to the template's rows, every
    sleeve vertex off the seams lands where its template depth lies on the
    true garment (its column resampled exactly)."""
    t = load_template(RAW / "template")
    F, uv = t["F"], t["uv_corners"]
    rows = template_rows(F, uv, t["face_part"], t["part_names"], t["dims"], skirt_faces(t["V"], F))
    D = depth_derivative(F, uv, rows)
    body = next(r for r in load_manifest(RAW / "manifest.tsv") if r["id"] == "petite_7AP")
    dims = body_dimensions(body)
    X = np.load(RAW / "petite_7AP" / "truth" / "correspondence.npy").astype(float)
    C = to_template_rows(X, rows, D, dims)
    sleeve = rows["vertex_family"] == 1
    # each sleeve vertex's column: its u on the bolt and its side of the top fold
    name = {i: str(p) for i, p in enumerate(t["part_names"])}
    u = np.full(len(X), np.nan)
    side = np.zeros(len(X))
    piece = np.full(len(X), -1)
    m = rows["face_family"] == 1
    u[F[m].ravel()] = uv[m, :, 0].ravel()
    side[F[m].ravel()] = np.repeat(rows["face_sign"][m], 3)
    piece[F[m].ravel()] = np.repeat(t["face_part"][m], 3)
    on_body = np.zeros(len(X), bool)
    on_body[F[rows["face_family"] == 0].ravel()] = True
    knots = key_row_knots(rows["key_depth"], key_row_depths(dims))
    to_body = row_shift(rows, knots, to_template=False)
    errors, unmoved, moved = [], [], 0
    for key in {(piece[i], side[i], round(u[i], 6)) for i in np.flatnonzero(sleeve)}:
        col = np.flatnonzero(sleeve & (piece == key[0]) & (side == key[1]) & (np.round(u, 6) == key[2]))
        col = col[np.argsort(rows["vertex_depth"][col])]
        if len(col) < 10 or on_body[col].any() or name[key[0]] not in ("sode_L", "sode_R"):
            continue
        d = rows["vertex_depth"][col]
        material = d + to_body[col]  # where each vertex lies on the true garment
        want = np.stack([np.interp(d, material, X[col, k]) for k in range(3)], 1)
        inside = (d > material.min()) & (d < material.max())
        errors.append(np.linalg.norm(C[col] - want, axis=1)[inside])
        unmoved.append(np.linalg.norm(X[col] - want, axis=1)[inside])
        moved += int((np.abs(to_body[col]) > 0.5).sum())
    e = 10.0 * np.concatenate(errors)  # mm
    assert len(errors) > 20 and moved > 50
    e0 = 10.0 * np.concatenate(unmoved)
    # measured: p95 0.29 mm, max 3.0 (first order along the surface: where a column
    # bends, the max); left where they were, 10.2 and 11.4
    assert np.percentile(e, 95) < 0.4 and e.max() < 3.5
    assert np.percentile(e0, 95) > 9.0
    # the base body's rows are the template's: nothing moves
    base = next(r for r in load_manifest(RAW / "manifest.tsv") if r["id"] == "base_9AR")
    Xb = np.load(RAW / "base_9AR" / "truth" / "correspondence.npy").astype(float)
    assert to_template_rows(Xb, rows, D, body_dimensions(base)) is Xb
    assert json.loads(json.dumps(rows["key_depth"])) == key_row_depths(t["dims"])


def test_the_shipped_bodies_whose_key_rows_are_not_the_template_s():
    """Of the 15 shipped scans' bodies, with config.yaml's sizing: under 150 cm (袖付,
    衽下がり) or with a bust of 90 (繰越), the three whose garments the library moves to
    the template's rows (the workflow's test sees petite_7AP's moved, on its three)."""
    import yaml

    t = load_template(RAW / "template")
    F, uv = t["F"], t["uv_corners"]
    rows = template_rows(F, uv, t["face_part"], t["part_names"], t["dims"], skirt_faces(t["V"], F))
    cfg = yaml.safe_load((RAW.parent / "config.yaml").read_text())
    sizing = sizing_options(cfg["sizing"])
    manifest = load_manifest(RAW / "manifest.tsv")
    moved = {}
    for r in manifest:
        shift = dims_row_shift(rows, body_dimensions(r, **sizing), to_template=True)
        if shift is not None:
            moved[r["id"]] = np.abs(shift).max()
    assert len(manifest) == 15 and sorted(moved) == ["LL_15AR", "petite_7AP", "short_wide"]
    assert all(v > 0.1 for v in moved.values()), moved
