"""A scan directory as scanners deliver it: PLY, OBJ (+ MTL + texture), GLB/glTF or STL,
or the file meta.yaml names; meta.yaml checked against its schema."""

import shutil
from pathlib import Path

import numpy as np
import pytest
import trimesh
import yaml
from PIL import Image

from kimono_pipeline.config import MESH_FILES, load_manifest, load_meta, scan_mesh_path
from kimono_pipeline.errors import ManifestError
from kimono_pipeline.io import load_mesh, weld_vertices
from kimono_pipeline.scan.files import load_scan

ROOT = Path(__file__).resolve().parents[1]
RAW = ROOT / "raw_scans"
BASE = RAW / "base_9AR"


def test_every_shipped_meta_yaml_passes_its_schema():
    rows = load_manifest(RAW / "manifest.tsv")
    for r in rows:
        meta = load_meta(RAW / r["id"])
        assert meta["units"] == ("m" if r["id"] == "mid_tall" else "mm")  # photogrammetry: metres
        assert meta["body_cm"]["height"] == r["height"]


def _scan_dir(tmp_path, meta_update=None, drop=()):
    d = tmp_path / "scan"
    d.mkdir()
    shutil.copy(BASE / "scan.ply", d / "scan.ply")
    meta = yaml.safe_load((BASE / "meta.yaml").read_text())
    meta.pop("dress_form")  # the form scan is not copied
    meta.update(meta_update or {})
    for k in drop:
        meta.pop(k)
    (d / "meta.yaml").write_text(yaml.safe_dump(meta, allow_unicode=True))
    return d


@pytest.mark.parametrize(
    "update, field, words",
    [
        ({"unit": "mm"}, "'unit'", "unknown"),  # misspelt units
        ({"units": 5}, "'units'", "expected one of 'mm', 'cm', 'm', got 5"),
        ({"up": "+w"}, "'up'", "expected one of '+x', '-x', '+y', '-y', '+z', '-z', got '+w'"),
        (
            {"body_cm": {"height": "tall", "bust": 83, "waist": 64, "hip": 91}},
            "'body_cm.height'",
            "expected a number of cm, got 'tall'",
        ),
        ({"body_cm": {"height": 158, "bust": 83, "waist": 64}}, "'body_cm'", "'hip' is a required"),
        ({"file": "../elsewhere/scan.ply"}, "'file'", "does not match"),
        ({"dress_form": 3}, "'dress_form'", "expected a string, got 3"),
    ],
)
def test_meta_yaml_errors_name_the_file_and_the_field(tmp_path, update, field, words):
    d = _scan_dir(tmp_path, update)
    with pytest.raises(ManifestError) as e:
        load_meta(d)
    msg = str(e.value)
    assert msg.startswith(f"{d / 'meta.yaml'}: field {field}") and words in msg, msg


def test_meta_yaml_that_is_no_yaml_mapping_of_fields_is_refused(tmp_path):
    d = _scan_dir(tmp_path)
    (d / "meta.yaml").write_text("::: not yaml [[[\n")
    with pytest.raises(ManifestError, match=r"meta.yaml: field '::': unknown; expected some of"):
        load_meta(d)
    (d / "meta.yaml").write_text("units: [mm\n")
    with pytest.raises(ManifestError, match="meta.yaml: not valid YAML"):
        load_meta(d)


def test_the_mesh_is_the_one_file_or_the_one_meta_names(tmp_path):
    d = _scan_dir(tmp_path)
    assert scan_mesh_path(d) == d / "scan.ply"
    shutil.copy(d / "scan.ply", d / "scan.stl")  # two candidates: ambiguous
    with pytest.raises(ManifestError, match=r"several scan meshes \(scan.ply, scan.stl\).*'file:'"):
        scan_mesh_path(d)
    meta = yaml.safe_load((d / "meta.yaml").read_text())
    meta["file"] = "scan.ply"
    (d / "meta.yaml").write_text(yaml.safe_dump(meta))
    assert scan_mesh_path(d) == d / "scan.ply"
    meta["file"] = "raw_0001.obj"
    (d / "meta.yaml").write_text(yaml.safe_dump(meta))
    with pytest.raises(ManifestError, match=r"field 'file': .*raw_0001.obj not found"):
        scan_mesh_path(d)
    for f in ("scan.ply", "scan.stl"):
        (d / f).unlink()
    meta.pop("file")
    (d / "meta.yaml").write_text(yaml.safe_dump(meta))
    with pytest.raises(ManifestError) as e:
        scan_mesh_path(d)
    assert all(n in str(e.value) for n in MESH_FILES)


@pytest.fixture(scope="module")
def base_ply():
    V, F, colors = load_mesh(BASE / "scan.ply")
    return V, F, colors


def _same_surface(V, F, V0, F0):
    """The same vertices (as a set) and the same triangles over them."""
    order, order0 = np.lexsort(V.T[::-1]), np.lexsort(V0.T[::-1])
    np.testing.assert_allclose(V[order], V0[order0], atol=1e-6)
    rank, rank0 = np.empty(len(V), int), np.empty(len(V0), int)
    rank[order], rank0[order0] = np.arange(len(V)), np.arange(len(V0))
    tri = np.sort(np.sort(rank[F], axis=1), axis=0)
    tri0 = np.sort(np.sort(rank0[F0], axis=1), axis=0)
    assert len(F) == len(F0)
    np.testing.assert_array_equal(np.unique(tri, axis=0), np.unique(tri0, axis=0))


@pytest.mark.parametrize("fmt", ["stl", "glb", "obj"])
def test_a_scan_re_saved_in_another_format_loads_as_the_same_surface(tmp_path, base_ply, fmt):
    V0, F0, C0 = base_ply
    mesh = trimesh.Trimesh(V0, F0, vertex_colors=C0, process=False)
    d = _scan_dir(tmp_path)
    (d / "scan.ply").unlink()
    mesh.export(d / f"scan.{fmt}")
    V, F, colors, meta = load_scan(d)
    assert meta["units"] == "mm"
    _same_surface(V, F, V0, F0)
    if fmt == "stl":  # no colours in STL; a triangle soup welded back to the surface
        assert colors is None and len(V) == len(V0)
    elif fmt == "glb":
        order, order0 = np.lexsort(V.T[::-1]), np.lexsort(V0.T[::-1])
        np.testing.assert_array_equal(colors[order], C0[order0])


def test_colours_from_a_texture_atlas_are_sampled_at_the_vertices(tmp_path):
    """A quad of two triangles split along its diagonal in UV (as an atlas splits a
    scan), each corner on a texel of known colour."""
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [1, 1, 0], [0, 0, 0]], float)
    F = np.array([[0, 1, 2], [3, 5, 4]])
    uv = np.array(
        [[0.125, 0.125], [0.875, 0.125], [0.875, 0.875], [0.125, 0.875], [0.875, 0.875], [0.125, 0.125]]
    )
    img = np.zeros((4, 4, 3), np.uint8)  # row 0 is the top (v = 1)
    img[3, 0], img[3, 3], img[0, 3], img[0, 0] = (255, 0, 0), (0, 255, 0), (0, 0, 255), (255, 255, 0)
    mat = trimesh.visual.material.SimpleMaterial(image=Image.fromarray(img))
    mesh = trimesh.Trimesh(V, F, visual=trimesh.visual.TextureVisuals(uv=uv, material=mat), process=False)
    text, files = trimesh.exchange.obj.export_obj(mesh, return_texture=True, mtl_name="quad.mtl")
    (tmp_path / "quad.obj").write_text(text)
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
    assert (tmp_path / "quad.mtl").is_file() and "map_Kd" in (tmp_path / "quad.mtl").read_text()
    V2, F2, colors = load_mesh(tmp_path / "quad.obj")
    assert len(V2) == 4 and len(F2) == 2  # the seam's two copies welded
    got = {tuple(np.round(v).astype(int)): tuple(c) for v, c in zip(V2, colors, strict=True)}
    assert got == {
        (0, 0, 0): (255, 0, 0),
        (1, 0, 0): (0, 255, 0),
        (1, 1, 0): (0, 0, 255),
        (0, 1, 0): (255, 255, 0),
    }


def test_welding_keeps_a_mesh_without_duplicates_as_it_is(base_ply):
    V, F, C = base_ply
    V2, F2, C2 = weld_vertices(V, F, C)
    assert V2 is V and F2 is F and C2 is C
    V3, F3, _ = weld_vertices(np.vstack([V, V[:1]]), np.vstack([F, [[len(V), 1, 2], [0, 1, 0]]]))
    assert len(V3) == len(V) and len(F3) == len(F) + 1 and (F3[-1] == [0, 1, 2]).all()


def test_bad_mesh_files_are_refused_naming_them(tmp_path):
    d = _scan_dir(tmp_path)
    (d / "scan.ply").unlink()
    (d / "scan.obj").write_text("this is no obj\n")
    with pytest.raises(ManifestError, match=r"scan.obj: (empty or truncated mesh|cannot read OBJ)"):
        load_scan(d)
    (d / "scan.obj").unlink()
    (d / "scan.glb").write_bytes(b"glTF\x02\x00\x00\x00garbage")
    with pytest.raises(ManifestError, match=r"scan.glb: cannot read GLB"):
        load_scan(d)


def test_a_dress_form_that_is_not_a_scan_directory_is_refused_naming_the_field(tmp_path):
    from kimono_pipeline.scan.clean import run as clean_run

    d = _scan_dir(tmp_path, {"dress_form": "../form"})
    with pytest.raises(ManifestError, match=r"meta.yaml: field 'dress_form': .*form is not a scan directory"):
        clean_run(d, tmp_path / "c.ply", tmp_path / "c.json")
    assert not (tmp_path / "c.json").exists()


def test_an_obj_s_material_and_texture_are_its_companions():
    """The workflow's scan jobs take them as inputs: a changed texture reruns them."""
    from kimono_pipeline.config import mesh_companions

    d = RAW / "mid_tall"
    assert mesh_companions(d / "scan.obj") == [d / "scan.mtl", d / "scan_atlas.jpg"]
    assert mesh_companions(BASE / "scan.ply") == []
