"""Parts, measurement edge sets, the library's files (npz, glb, csv).

Truths: the template's own tailoring dimensions (the virtual tailor made it from
them), analytic offsets of scaled shapes, and the Khronos glTF validator.
"""

import json
import shutil
import subprocess

import numpy as np
import pytest
import yaml

from kimono_pipeline.io import load_template, round_floats, write_ply
from kimono_pipeline.library import build as library
from kimono_pipeline.library import edge_sets as es
from kimono_pipeline.library import parts
from kimono_pipeline.mesh.gltf import glb_bytes, split_by_uv
from kimono_pipeline.tailoring.constants import EDGE_SET_TEMPLATE_RTOL
from tests.conftest import ROOT

JS = ROOT / "tests" / "js"


@pytest.fixture(scope="module")
def template():
    return load_template(ROOT / "raw_scans" / "template")


@pytest.fixture(scope="module")
def part_defs():
    return yaml.safe_load((ROOT / "config.yaml").read_text())["parts"]


@pytest.fixture(scope="module")
def built(template, part_defs):
    fp, names, seams = parts.build_parts(
        template["V"], template["F"], template["face_part"], template["part_names"], part_defs
    )
    definitions = {k[len("edges_") :]: v for k, v in template.items() if k.startswith("edges_")}
    carried = {p: part_defs[p]["dimensions"] for p in names}
    sets = es.build_edge_sets(template["V"], template["F"], definitions, fp, names, carried)
    return {"face_part": fp, "part_names": names, "seams": seams, "sets": sets, "definitions": definitions}


def _seam_length(V, F, face_part, seam, a, b):
    E = es.mesh_edges(F)
    E = E[np.isin(E, seam).all(axis=1)]
    c = es.edge_face_parts(F, face_part, len(V), E)
    E = E[(c[:, a] > 0) & (c[:, b] > 0)]
    return float(np.linalg.norm(V[E[:, 0]] - V[E[:, 1]], axis=1).sum())


def test_parts_cover_every_face_once_and_follow_the_pieces(template, built, part_defs):
    fp, names = built["face_part"], built["part_names"]
    assert names == list(part_defs)
    assert (fp >= 0).all() and np.bincount(fp).min() > 0
    for i, n in enumerate(names):
        pieces = {template["part_names"][p] for p in np.unique(template["face_part"][fp == i])}
        assert pieces <= set(part_defs[n]["pieces"]), n
    # the skirt layer ends at the hem; the upper body hangs over it and reaches the collar
    y = template["V"][:, 1]
    skirt_v = np.unique(template["F"][fp == names.index("lower_body")])
    upper_v = np.unique(template["F"][fp == names.index("upper_body")])
    assert y[skirt_v].min() == y.min()
    assert y[upper_v].min() > template["info"]["fold_edge_y"] - 1.0


def test_sleeve_seam_is_the_sleeve_attachment(template, built):
    # each sleeve is attached along 袖付け on its front and on its back: 4 × sodetsuke
    names = built["part_names"]
    a, b = names.index("upper_body"), names.index("sleeves")
    length = _seam_length(template["V"], template["F"], built["face_part"], built["seams"][(a, b)], a, b)
    assert length == pytest.approx(4 * template["dims"]["sodetsuke"], rel=EDGE_SET_TEMPLATE_RTOL)
    # the skirt is its own layer: no seam joins it to another part
    low = names.index("lower_body")
    assert not any(low in pair for pair in built["seams"])


@pytest.mark.parametrize(
    "change, message",
    [
        ({"sleeves": {"pieces": ["sode_X"]}}, "parts.sleeves.pieces: ['sode_X'] are not pieces"),
        (
            {"collar": {"pieces": ["eri", "tomoeri", "sode_L"]}},
            "parts.collar: 3952 faces are also in part 'sleeves'",
        ),
        ({"collar": None}, "parts: 967 faces of pieces ['eri', 'tomoeri'] are in no part"),
        ({"lower_body": {"layer": "middle"}}, "parts.lower_body.layer: expected one of"),
    ],
)
def test_bad_part_definitions_are_refused_by_key(template, part_defs, change, message):
    defs = {k: dict(v) for k, v in part_defs.items()}
    for k, v in change.items():
        if v is None:
            del defs[k]
        else:
            defs[k].update(v)
    with pytest.raises(parts.PartsError) as exc:
        parts.build_parts(template["V"], template["F"], template["face_part"], template["part_names"], defs)
    assert message in str(exc.value)


def test_edge_sets_measure_the_template_dimensions(template, built):
    check = es.template_check(template["V"], built["sets"]["edges"], template["dims"])
    assert len(check) == len(built["definitions"]) - 1  # 繰越 is measured in UV
    for name, c in check.items():
        assert abs(c["rel_error"]) <= EDGE_SET_TEMPLATE_RTOL, name


def test_part_edge_sets_split_each_line_exactly(template, built, part_defs):
    sets = built["sets"]
    for name, whole in sets["edges"].items():
        pieces = [e for (p, d), e in sets["part_edges"].items() if d == name]
        joined = np.concatenate(pieces)
        assert len(joined) == len(whole), name
        assert np.array_equal(np.unique(np.sort(joined, 1), axis=0), np.unique(np.sort(whole, 1), axis=0))
    # 裄 = 肩幅 + 袖幅, split where the sleeve is attached
    V = template["V"]
    sleeve_yuki = es.dimensions(V, {"y": sets["part_edges"][("sleeves", "yuki")]})["y"]
    assert sleeve_yuki == pytest.approx(template["dims"]["sodehaba"], rel=EDGE_SET_TEMPLATE_RTOL)


def test_wrong_measuring_lines_are_refused(template, built):
    F, V = template["F"], template["V"]
    kitake = built["definitions"]["kitake"]
    with pytest.raises(es.EdgeSetError, match="'kitake': .* not template edges"):
        es.check_paths("kitake", np.vstack([kitake, [[0, len(V) - 1]]]), F, len(V))
    with pytest.raises(es.EdgeSetError, match="listed twice"):
        es.check_paths("kitake", np.vstack([kitake, kitake[:1]]), F, len(V))
    # one row too short: a real edge path, but not the tailor's line
    short = {**built["sets"]["edges"], "sodetake": built["definitions"]["sodetake"][:-3]}
    with pytest.raises(es.EdgeSetError, match="'sodetake': measures .* at most 0.20 %"):
        es.template_check(V, short, template["dims"])
    # a part that claims a dimension none of whose edges it holds
    carried = {"upper_body": ["kitake", "sodetake"], "lower_body": ["kitake"]}
    with pytest.raises(es.EdgeSetError):
        es.build_edge_sets(V, F, built["definitions"], built["face_part"], built["part_names"], carried)


def test_glb_splits_uv_seams_and_keeps_the_shape(template):
    import trimesh

    vertex, uv, faces = split_by_uv(template["F"], template["uv_corners"])
    assert np.array_equal(vertex[faces], template["F"])
    assert np.allclose(uv[faces], template["uv_corners"], atol=1e-6)
    glb = glb_bytes(template["V"], template["F"], template["uv_corners"])
    scene = trimesh.load(trimesh.util.wrap_as_stream(glb), file_type="glb", process=False)
    (mesh,) = scene.geometry.values()
    assert np.allclose(mesh.vertices, template["V"][vertex] / 100.0, atol=1e-6)  # metres


def _node(script, paths):
    r = subprocess.run(["node", str(JS / script), *map(str, paths)], capture_output=True, text=True, cwd=JS)
    return r.returncode, [json.loads(line) for line in r.stdout.splitlines()]


def _validate(paths):
    """Khronos glTF validator: (exit code, one report per file)."""
    return _node("validate_gltf.mjs", paths)


def load_in_three(paths):
    """three.js GLTFLoader, as a web page loads a glb: (exit code, what it sees per file)."""
    return _node("load_three.mjs", paths)


def test_library_from_scaled_shapes(tmp_path, template, built):
    """A library of the template and two scaled copies: analytic offsets and dimensions."""
    V, F = template["V"], template["F"]
    pivot = np.array([0.0, 0.0, 0.0])
    shapes = {"base": V, "big": (V - pivot) * 1.05 + pivot, "small": (V - pivot) * 0.95 + pivot}
    plys, measures, rows = {}, {}, []
    sets = built["sets"]
    for i, (sid, X) in enumerate(shapes.items()):
        plys[sid] = tmp_path / f"{sid}.ply"
        write_ply(plys[sid], np.round(X, 5), F)
        measures[sid] = tmp_path / f"{sid}.json"
        measures[sid].write_text(json.dumps({"corresponded_sha256": library.sha256(plys[sid])}))
        rows.append({"id": sid, "role": "base" if i == 0 else "target", "height": 158.0 + i, "bust": 83.0,
                     "waist": 64.0, "hip": 91.0, "yuki": 65.0})  # fmt: skip
    np.savez(tmp_path / "parts.npz", face_part=built["face_part"], part_names=np.array(built["part_names"]))
    arrays = {f"edges__{k}": e for k, e in sets["edges"].items()}
    arrays.update({f"part_edges__{p}__{d}": e for (p, d), e in sets["part_edges"].items()})
    np.savez(tmp_path / "edge_sets.npz", **arrays)
    out = tmp_path / "library"
    run = lambda: library.run(  # noqa: E731
        rows, "base", plys, measures, ROOT / "raw_scans/template", tmp_path / "parts.npz",
        tmp_path / "edge_sets.npz", out,
    )  # fmt: skip
    fig = run()
    z = np.load(out / "library.npz")
    assert list(z["target_names"]) == ["big", "small"]
    base = z["base_V"]
    # the template is in its own garment frame; the scaled copies come back to the floor
    hem_y = V[library.garment_frame_anchors(template)[0], 1].mean()
    assert np.allclose(base, V, atol=1e-5) and np.allclose(z["frame_shift"][0], 0.0, atol=1e-5)
    for i, k in enumerate((0.05, -0.05)):
        assert np.allclose(z["frame_shift"][i + 1], [0.0, -k * hem_y, 0.0], atol=1e-5)
        assert np.allclose(z["target_offsets"][i], base * k + [0.0, -k * hem_y, 0.0], atol=2e-5)
    dims = dict(zip(z["dimension_names"], z["dimensions"][0], strict=True))
    for name in ("kitake", "yuki", "sodehaba"):
        assert dims[name] == pytest.approx(template["dims"][name], rel=EDGE_SET_TEMPLATE_RTOL)
        i = list(z["dimension_names"]).index(name)
        assert z["dimensions"][1, i] == pytest.approx(1.05 * z["dimensions"][0, i], rel=1e-5)
    assert z["body_measurements"][:, 0].tolist() == [158.0, 159.0, 160.0]
    assert dict(zip(z["input_names"], z["input_sha256"], strict=True))[
        "corresponded/big.ply"
    ] == library.sha256(plys["big"])
    assert fig["targets"] == ["big", "small"]
    csv = (out / "dimensions.csv").read_text().splitlines()
    assert len(csv) == 4 and csv[2].startswith("big,target,159,")
    # byte-identical when built again
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    run()
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    # the glb: one morph target per target, named, and valid for Khronos' validator
    import pygltflib

    g = pygltflib.GLTF2().load(str(out / "library.glb"))
    assert g.meshes[0].extras["targetNames"] == ["big", "small"]
    assert len(g.meshes[0].primitives[0].targets) == 2
    code, reports = _validate([out / "library.glb"])
    assert code == 0 and reports[0]["errors"] == 0, reports
    code, seen = load_in_three([out / "library.glb"])
    (mesh,) = seen[0]["meshes"]
    assert code == 0 and mesh["morphTargets"] == {"big": 0, "small": 1} and mesh["morphPositions"] == 2
    assert mesh["triangles"] == len(F) and mesh["uv"]


def test_garment_frame_undoes_a_registration_offset_and_keeps_the_true_frame(template):
    """The generator's kimono stand on the floor, left and right alike: their
    true correspondences are in the garment frame already (within 0.05 mm),
    and a shifted copy comes back by exactly its shift in x and y (z is left)."""
    from tests.conftest import RAW

    anchors = library.garment_frame_anchors(template)
    hem, seam = anchors
    assert len(hem) > 20 and len(seam) > 20
    assert np.allclose(template["V"][seam, 0], 0.0, atol=1e-6)  # the back seam is the centre plane
    for sid in ("petite_7AP", "LL_15AR", "M_long_arm"):
        T = np.load(RAW / sid / "truth" / "correspondence.npy").astype(float)
        _, shift0 = library.to_garment_frame(T, template, anchors)
        assert np.abs(shift0).max() < 0.005, (sid, shift0)
        off = np.array([0.3, -0.45, 0.2])
        X, shift = library.to_garment_frame(T + off, template, anchors)
        assert np.allclose(shift, shift0 - [0.3, -0.45, 0.0], atol=1e-9)
        assert np.allclose(X, T + [0.0, 0.0, 0.2] + shift0, atol=1e-9)


def test_library_refuses_a_scan_that_is_not_the_template_topology(tmp_path, template):
    bad = tmp_path / "x.ply"
    write_ply(bad, template["V"][:-1], template["F"][:-10])
    with pytest.raises(
        library.LibraryError, match=r"x.ply \(scan S_x\): expected the template's 12732 vertices"
    ):
        library.load_corresponded(bad, template["F"], scan="S_x")


def test_validator_catches_a_broken_glb(tmp_path, template):
    # the validator itself must be able to fail: a glb whose index buffer points past the vertices
    good = glb_bytes(template["V"][:3], np.array([[0, 1, 2]]))
    broken = good.replace(b'"count":3,"type":"SCALAR"', b'"count":9,"type":"SCALAR"')
    assert broken != good
    (tmp_path / "broken.glb").write_bytes(broken)
    code, reports = _validate([tmp_path / "broken.glb"])
    assert code == 1 and reports[0]["errors"] > 0


def test_scan_filed_under_another_body_is_rejected(template, built):
    V = template["V"]
    measured = library.measure_3d(V, built["sets"]["edges"])
    accept = yaml.safe_load((ROOT / "config.yaml").read_text())["library"]["accept"]
    figures = {"scan_to_template_cm": {"mean": 0.05}}
    right = {"height": 158, "bust": 83, "waist": 64, "hip": 91, "yuki": 65}
    library.check_scan(measured, right, figures, accept=accept, scan="base", ply="b.ply")
    wrong = {"height": 148, "bust": 80, "waist": 61, "hip": 87, "yuki": 61}
    with pytest.raises(
        library.LibraryError, match=r"b.ply \(scan base\): rejected: kitake measures 131.2 cm"
    ):
        library.check_scan(measured, wrong, figures, accept=accept, scan="base", ply="b.ply")
    far = {"scan_to_template_cm": {"mean": 0.4}}
    with pytest.raises(library.LibraryError, match="rejected: the scan lies 0.400 cm from the corresponded"):
        library.check_scan(measured, right, far, accept=accept, scan="base", ply="b.ply")


def test_node_and_the_validator_are_installed():
    assert shutil.which("node"), "node is needed for the glTF validator (make setup installs it)"
    assert (JS / "node_modules" / "gltf-validator").is_dir(), "run make setup (npm ci in tests/js)"


def test_cli_builds_parts_and_edge_sets_and_names_missing_scans(tmp_path, cli):
    code, _, _ = cli(["build-edge-sets", "--config", ROOT / "config.yaml", "--out", tmp_path / "e"])
    assert code == 0
    fig = json.loads((tmp_path / "e/edge_sets.json").read_text())
    assert fig["parts"]["sleeves"]["sodetake"] == 38 and set(fig["template"]) >= {"kitake", "yuki"}
    code, _, err = cli(["build-library", "--corresponded", tmp_path, "--out", tmp_path / "lib"])
    assert code == 2
    assert err.strip() == (
        f"kimono-pipeline build-library: error: {tmp_path}/base_9AR.ply: missing: "
        "run correspond-scan for scan base_9AR first"
    )
    assert not (tmp_path / "lib").exists()


def test_figures_are_rounded_and_a_zero_has_no_sign():
    # a fit's residual of -1e-14 or +1e-14 is the same figure: the same bytes either way
    got = round_floats({"a": -1e-14, "b": [np.float32(0.1234567891234), 2.5e-10], "c": -3.0000000004, "n": 3})
    assert json.dumps(got) == '{"a": 0.0, "b": [0.123456791, 0.0], "c": -3.0, "n": 3}'
    assert json.dumps(round_floats(1e-14)) == json.dumps(round_floats(-1e-14))
