"""`kimono-pipeline serve`: the try-on API against the sizing, bad requests, concurrency,
and both pages in Debian's headless chromium (tests/js/tryon.mjs)."""

import json
import os
import shutil
import socket
import subprocess
import sys
import threading
import time
import urllib.request

import numpy as np
import pygltflib
import pytest

from kimono_pipeline.mesh.gltf import glb_bytes
from kimono_pipeline.tailoring.sizing import tailoring_dimensions
from tests.conftest import CFG, ROOT

BODY = {"height": 158.0, "bust": 83.0, "waist": 64.0, "hip": 91.0}


@pytest.fixture(scope="module")
def served(truth_library, tmp_path_factory):
    """A library of the virtual tailor's garments (npz + glb) and the config to serve it."""
    lib, _ = truth_library
    d = tmp_path_factory.mktemp("serve_lib")
    np.savez_compressed(d / "library.npz", **lib)
    glb = glb_bytes(
        lib["base_V"],
        lib["F"],
        morph_offsets=lib["target_offsets"],
        target_names=[str(t) for t in lib["target_names"]],
    )
    (d / "library.glb").write_bytes(glb)
    cfg = {**CFG, "template": str(ROOT / CFG["template"])}
    (d / "config.json").write_text(json.dumps(cfg))
    return d, cfg


@pytest.fixture(scope="module")
def app(served):
    from kimono_pipeline.serve.app import TryOn, create_app

    d, cfg = served
    tryon = TryOn(d / "library.npz", cfg)
    return create_app(tryon).test_client(), tryon


def _accessor(g, index):
    acc = g.accessors[index]
    view = g.bufferViews[acc.bufferView]
    n = {"VEC2": 2, "VEC3": 3, "SCALAR": 1}[acc.type]
    dtype = np.uint32 if acc.componentType == pygltflib.UNSIGNED_INT else np.float32
    return np.frombuffer(g.binary_blob()[view.byteOffset :][: view.byteLength], dtype).reshape(-1, n)


def _glb(data: bytes):
    g = pygltflib.GLTF2.load_from_bytes(data)
    attrs = g.meshes[0].primitives[0].attributes
    return g, _accessor(g, attrs.POSITION), _accessor(g, attrs.TEXCOORD_0), _accessor(g, attrs.TEXCOORD_1)


def test_tryon_gives_the_fitted_kimono_with_the_published_table(app):
    client, tryon = app
    r = client.post("/api/tryon", json=BODY)
    assert r.status_code == 200 and r.mimetype == "model/gltf-binary"
    g, P, uv_after, uv_before = _glb(r.data)
    table = g.asset.extras["dimensions"]
    sized = tailoring_dimensions(**BODY, bolt_width=CFG["sizing"]["bolt_width"])
    for dim, row in table.items():  # targets are the sizing's, achieved within 0.01 %
        assert row["target_cm"] == pytest.approx(sized[dim], rel=1e-12), dim
        assert abs(row["achieved_cm"] / row["target_cm"] - 1) < 1e-4, dim
        assert set(row) == {"target_cm", "achieved_cm", "rel_error", "base_rel_error"}
    # TEXCOORD_1 is the library's own UV, (u, -v) in bolt cm; TEXCOORD_0 the corrected one
    lib_uv = tryon.lib["uv_corners"]
    np.testing.assert_allclose(
        uv_before.min(0) * [1, -1], [lib_uv[..., 0].min(), lib_uv[..., 1].max()], atol=1e-3
    )
    np.testing.assert_allclose(
        uv_before.max(0) * [1, -1], [lib_uv[..., 0].max(), lib_uv[..., 1].min()], atol=1e-3
    )
    assert not np.allclose(uv_after, uv_before, atol=0.05)
    assert len(P) == len(tryon.corrector.vertex)
    # the mesh is the stage fit_body's for this body (m, float32)
    from kimono_pipeline import fit as fm

    res, _ = fm.fit_body(tryon.fitter, BODY)
    np.testing.assert_allclose(P, res["V"][tryon.corrector.vertex] / 100, atol=1e-6)
    # a taller body: a longer kimono, by most of the height change (the rest goes to the ohashori)
    _, P2, _, _ = _glb(client.post("/api/tryon", json={**BODY, "height": 166.0}).data)
    grow = (np.ptp(P2[:, 1]) - np.ptp(P[:, 1])) * 100
    assert 0.5 * 8.0 < grow < 8.0


def test_limits_name_the_scanned_range_and_the_extrapolation_limit(app):
    client, tryon = app
    m = client.get("/api/limits").get_json()["measurements"]
    lo, hi = m["height"]["scanned"]
    assert (lo, hi) == (148.0, 168.0)  # the library's manifest bodies
    limit = CFG["fit"]["extrapolation_limit"]
    assert m["height"]["accepted"] == pytest.approx([lo - limit * hi, hi + limit * hi])  # 139.6, 176.4
    assert m["hip"]["accepted"] == [81.1, 103.9]  # [86, 99] +- 5 % of 99, inward to whole mm
    assert m["neck"] == {"sizing": [28.0, 45.0], "required": False, "accepted": [28.0, 45.0]}
    # the accepted edge is fitted and flagged, just past it is refused
    edge = {**BODY, "yuki": 65.0, "height": m["height"]["accepted"][0]}
    r = client.post("/api/tryon", json=edge)
    assert r.status_code == 200
    flagged = pygltflib.GLTF2.load_from_bytes(r.data).asset.extras["extrapolated_measurements"]
    assert [f["measurement"] for f in flagged] == ["height"]
    assert client.post("/api/tryon", json={**edge, "height": edge["height"] - 0.1}).status_code == 422
    # the top of the range needs more than a standard bolt (1250 cm): refused, with why
    r = client.post("/api/tryon", json={**BODY, "yuki": 65.0, "height": m["height"]["accepted"][1]})
    assert r.status_code == 422 and r.get_json()["field"] == "height"
    assert "cannot be cut for this body: the parts need" in r.get_json()["error"]


BAD = [
    ("missing_height", {k: v for k, v in BODY.items() if k != "height"}, 400, "height", "is missing"),
    ("height_out_of_range", {**BODY, "height": 200}, 422, "height", "outside [139.6, 176.4] cm"),
    ("negative_bust", {**BODY, "bust": -83}, 422, "bust", "outside"),
    ("neck_not_a_number", {**BODY, "neck": "thin"}, 400, "neck", "expected a finite number"),
    ("null_required", {**BODY, "bust": None}, 400, "bust", "is missing"),
    ("string_number", {**BODY, "hip": "91"}, 400, "hip", "expected a finite number"),
    ("boolean", {**BODY, "waist": True}, 400, "waist", "expected a finite number"),
    ("unknown_field", {**BODY, "shoe": 38}, 400, "shoe", "unknown field 'shoe'"),
    ("yuki_out_of_range", {**BODY, "yuki": 20}, 422, "yuki", "outside"),
    ("not_an_object", [158, 83, 64, 91], 400, None, "expected a JSON object"),
]


@pytest.mark.parametrize("case", BAD, ids=[c[0] for c in BAD])
def test_bad_bodies_get_a_4xx_naming_the_field(app, case):
    client, _ = app
    _, payload, status, field, message = case
    r = client.post("/api/tryon", json=payload)
    assert r.status_code == status
    body = r.get_json()
    assert body["field"] == field and message in body["error"]


RAW = [
    ("malformed_json", b'{"height": 158,', 400, "malformed JSON"),
    ("nan_literal", b'{"height": NaN, "bust": 83, "waist": 64, "hip": 91}', 400, "NaN is not a number"),
    ("infinite_number", b'{"height": 1e400, "bust": 83, "waist": 64, "hip": 91}', 400, "expected a finite"),
    (
        "thousand_digit_int",
        b'{"height": 1' + b"0" * 1000 + b', "bust": 83, "waist": 64, "hip": 91}',
        400,
        "finite",
    ),
    ("empty_body", b"", 400, "malformed JSON"),
    ("huge_body", b'{"height": 158, "pad": "' + b"x" * 100_000 + b'"}', 413, "at most 4096"),
]


@pytest.mark.parametrize("case", RAW, ids=[c[0] for c in RAW])
def test_malformed_and_huge_requests_get_a_4xx(app, case):
    client, _ = app
    _, data, status, message = case
    r = client.post("/api/tryon", data=data, content_type="application/json")
    assert r.status_code == status and message in r.get_json()["error"]


def test_wrong_routes_and_methods_get_a_4xx_and_the_server_goes_on(app):
    client, _ = app
    r = client.get("/api/bolt/paisley.png")
    assert r.status_code == 404 and r.get_json()["field"] == "pattern"
    assert client.get("/api/tryon").status_code == 405
    assert client.get("/static/../serve.py").status_code == 404
    assert client.get("/vendor/three/../../../pyproject.toml").status_code == 404
    png = client.get("/api/bolt/asanoha.png")
    assert png.status_code == 200 and png.data[:8] == b"\x89PNG\r\n\x1a\n"
    assert client.post("/api/tryon", json=BODY).status_code == 200


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def server(served):
    """`kimono-pipeline serve` as a user starts it, on a free loopback port."""
    d, _ = served
    port = _free_port()
    before = sorted(p.name for p in d.iterdir())
    proc = subprocess.Popen(
        [sys.executable, "-m", "kimono_pipeline.cli", "serve", "--library", str(d / "library.npz"),
         "--config", str(d / "config.json"), "--port", str(port)],
        cwd=d, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    url = f"http://127.0.0.1:{port}/"
    deadline = time.time() + 120
    while time.time() < deadline:
        try:
            urllib.request.urlopen(url + "api/limits", timeout=2)
            break
        except OSError:
            assert proc.poll() is None, proc.stdout.read()
            time.sleep(0.3)
    yield url
    proc.terminate()
    proc.wait(timeout=10)
    # the server wrote nothing (its working directory is the library's)
    assert sorted(p.name for p in d.iterdir()) == before


def _post(url, body):
    req = urllib.request.Request(
        url + "api/tryon", data=json.dumps(body).encode(), headers={"Content-Type": "application/json"}
    )
    with urllib.request.urlopen(req, timeout=60) as r:
        return r.read()


def test_concurrent_requests_are_not_mixed_up(server):
    heights = [149.0 + 2.5 * i for i in range(8)]
    results = {}

    def one(h):
        results[h] = _post(server, {**BODY, "height": h})

    threads = [threading.Thread(target=one, args=(h,)) for h in heights]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    kitake = []
    for h in heights:
        g, P, _, _ = _glb(results[h])
        extras = g.asset.extras
        assert extras["body"]["height"] == h  # its own body, not a neighbour's
        sized = tailoring_dimensions(**{**BODY, "height": h}, bolt_width=CFG["sizing"]["bolt_width"])
        assert extras["dimensions"]["kitake"]["target_cm"] == pytest.approx(sized["kitake"], rel=1e-12)
        kitake.append(np.ptp(P[:, 1]))
    assert np.all(np.diff(kitake) > 0)  # each mesh is its body's: longer with height


def test_pages_in_a_headless_browser(server, served, tmp_path):
    r = subprocess.run(
        ["node", "tryon.mjs", server, str(tmp_path), "3"], cwd=ROOT / "tests/js",
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 0, r.stdout + r.stderr
    seen = json.loads(r.stdout)
    assert seen["errors"] == []
    # the height slider's top gives a longer kimono: by the sizing's kitake difference
    assert seen["tall_height_m"] > seen["first_height_m"] + 0.05
    kitake_top = seen["table"]["kitake"]["target_cm"]
    body = seen["tall_body"]  # the top of the scanned heights
    assert body["height"] == seen["slider"][1] == 168
    assert body == {"height": body["height"], "bust": 83, "waist": 64, "hip": 91, "yuki": 65}
    sized = tailoring_dimensions(**body, bolt_width=CFG["sizing"]["bolt_width"])
    assert kitake_top == pytest.approx(sized["kitake"], rel=1e-9)
    assert "on screen in" in seen["status"]
    assert len(seen["latency_ms"]) == 3
    # the library page: one slider per named morph target, and a slider moves the mesh
    with np.load(served[0] / "library.npz") as z:
        assert seen["library_targets"] == [str(t) for t in z["target_names"]]
    assert seen["library_morphed_bbox"] != seen["library_rest_bbox"]
    for name in ("tryon.png", "tryon_check_uncorrected.png", "tryon_check_back.png", "library.png"):
        assert (tmp_path / name).stat().st_size > 20_000, name
    keep = os.environ.get("KIMONO_SCREENSHOTS")
    if keep:  # README's screenshots come from here
        for name in ("tryon.png", "library.png"):
            shutil.copy(tmp_path / name, os.path.join(keep, name))
