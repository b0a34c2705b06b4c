"""Bad inputs through the command line: one consolidated reliability suite.

Every case runs the CLI (``kimono_pipeline.cli.main``, in this process, its
stdout and stderr captured at the file descriptors) and checks the three
promises of the CLI for an input it cannot use:

1. one clear line on stderr, ``kimono-pipeline <cmd>: error: ...``, the last
   line (progress lines may come before it, no traceback), that names the file
   and the row/field/key at fault and what was expected;
2. exit status 2 (an uncaught exception would give 1, and fails the test here);
3. no partial artefact: an output that did not exist before does not exist
   afterwards, and one that existed before keeps its exact bytes.

A few cases (CONSOLE_SCRIPT) also run as a real process of the installed
``kimono-pipeline`` console script: its entry point, exit status and stderr.

The scans are small edits of the shipped ``raw_scans/base_9AR`` or small
trimesh shapes; the fit cases use the session ``truth_library`` of conftest.
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import trimesh

from kimono_pipeline.io import load_template, write_ply
from tests.conftest import RAW, ROOT
from tests.test_manifest import GOOD, _with_cell
from tests.test_register import _copy_scan

CONFIG = ROOT / "config.yaml"
TEMPLATE = RAW / "template"
BODY = ["--height", "157", "--bust", "84", "--waist", "65", "--hip", "92", "--yuki", "65"]


@dataclass
class Bad:
    """One bad input: the CLI arguments, the texts the error line must hold, the outputs."""

    argv: list
    expect: list
    outputs: list


@pytest.fixture(scope="module")
def library_npz(truth_library, tmp_path_factory):
    """A valid library.npz (the virtual tailor's garments, heights 148-168 cm)."""
    path = tmp_path_factory.mktemp("bad_inputs_lib") / "library.npz"
    np.savez_compressed(path, **truth_library[0])
    return path


def _snapshot(path: Path):
    """None (absent), a file's bytes, or {relative path: bytes} of a directory tree."""
    if path.is_file():
        return path.read_bytes()
    if path.is_dir():
        return {str(p.relative_to(path)): p.read_bytes() for p in sorted(path.rglob("*")) if p.is_file()}
    return None


def _error_line(stderr: str, cmd: str) -> str:
    """The one error line: last on stderr, no traceback, nothing after it."""
    assert "Traceback" not in stderr, stderr
    lines = stderr.rstrip("\n").splitlines()
    head = f"kimono-pipeline {cmd}: error: "
    errors = [line for line in lines if line.startswith(head)]
    assert len(errors) == 1 and lines[-1] == errors[0], stderr
    return errors[0]


# ------------------------------------------------------------------ scan inputs
def _scan(tmp: Path, *, meta=None, ply_bytes=None) -> Path:
    """A copy of base_9AR (scan.ply, meta.yaml) with scan.ply's bytes or meta.yaml's text replaced."""
    d, *_ = _copy_scan(tmp)
    (d / "scan.ply").write_bytes(
        (RAW / "base_9AR" / "scan.ply").read_bytes() if ply_bytes is None else ply_bytes
    )
    if meta is not None:
        (d / "meta.yaml").write_text(meta((d / "meta.yaml").read_text()))
    return d


def _stage(cmd: str, d: Path, tmp: Path, *expect, pre_existing=False) -> Bad:
    out = tmp / "out"
    if pre_existing:  # a previous good run's outputs must survive a failing one
        out.mkdir()
        for name in ("clean.ply", "clean.json"):
            (out / name).write_bytes(f"previous {name}\n".encode())
    if cmd == "summarize-scan":
        out = tmp / "summary.json"
    argv = [cmd, "--scan", str(d), "--out", str(out)]
    if cmd in ("register-scan", "process-scan"):
        argv += ["--template", str(TEMPLATE)]
    return Bad(argv, list(expect), [out])


def corrupt_mesh(tmp, _):
    d = _scan(tmp, ply_bytes=np.random.default_rng(0).bytes(4000))
    return _stage("process-scan", d, tmp, f"{d}/scan.ply: cannot read PLY", "expected a complete PLY mesh")


def truncated_mesh(tmp, _):
    d = _scan(tmp, ply_bytes=(RAW / "base_9AR" / "scan.ply").read_bytes()[:5000])
    return _stage(
        "clean-scan",
        d,
        tmp,
        f"{d}/scan.ply: cannot read PLY (PLY is unexpected length!); expected a complete PLY mesh",
        pre_existing=True,
    )


def empty_mesh(tmp, _):
    d, V, _, _ = _copy_scan(tmp)
    write_ply(d / "scan.ply", V[:100], np.zeros((0, 3), int))  # vertices, 0 faces
    return _stage("process-scan", d, tmp, f"{d}/scan.ply: empty or truncated mesh (no vertices or faces)")


def nan_vertices(tmp, _):
    d, V, F, C = _copy_scan(tmp)
    V[[5, 900], 1] = np.nan
    write_ply(d / "scan.ply", V, F, C)
    return _stage("register-scan", d, tmp, f"{d}/scan.ply: vertex coordinates contain NaN or infinity")


def scan_in_cm_meta_says_mm(tmp, _):
    d, V, F, C = _copy_scan(tmp)
    write_ply(d / "scan.ply", V / 10.0, F, C)
    return _stage(
        "process-scan", d, tmp, f"{d}/meta.yaml: field 'units': in 'mm'", "expected 120-400 cm", "in 'cm' it"
    )


def scan_in_mm_meta_says_cm(tmp, _):
    d = _scan(tmp, meta=lambda m: m.replace('units: "mm"', 'units: "cm"'))
    return _stage(
        "register-scan", d, tmp, f"{d}/meta.yaml: field 'units': in 'cm'", "expected 120-400 cm", "in 'mm' it"
    )


def scan_in_mm_meta_says_m(tmp, _):
    d = _scan(tmp, meta=lambda m: m.replace('units: "mm"', 'units: "m"'))
    return _stage("summarize-scan", d, tmp, f"{d}/meta.yaml: field 'units': in 'm'", "expected 120-400 cm")


def meta_unit_unknown(tmp, _):
    d = _scan(tmp, meta=lambda m: m.replace('units: "mm"', 'units: "inch"'))
    return _stage(
        "clean-scan", d, tmp, f"{d}/meta.yaml: field 'units': expected one of 'mm', 'cm', 'm', got 'inch'"
    )


def meta_without_units_and_no_known_size(tmp, _):
    d, V, F, C = _copy_scan(tmp)
    write_ply(d / "scan.ply", V * 0.01, F, C)  # 22 units across: no garment in mm, cm or m
    (d / "meta.yaml").write_text((d / "meta.yaml").read_text().replace('units: "mm"\n', ""))
    return _stage("process-scan", d, tmp, f"{d}/meta.yaml: field 'units' missing", "add units: mm, cm or m")


def meta_missing(tmp, _):
    d, *_ = _copy_scan(tmp)
    (d / "meta.yaml").unlink()
    return _stage("process-scan", d, tmp, f"{d}/meta.yaml: meta.yaml not found")


def meta_not_a_mapping(tmp, _):
    d = _scan(tmp, meta=lambda m: "- mm\n- 158\n")
    return _stage("clean-scan", d, tmp, f"{d}/meta.yaml: expected a mapping of fields", "'units'")


def meta_invalid_yaml(tmp, _):
    d = _scan(tmp, meta=lambda m: m + "scanner: [views: 16\n")
    return _stage("process-scan", d, tmp, f"{d}/meta.yaml: not valid YAML: ", "(line ")


def meta_body_not_a_number(tmp, _):
    d = _scan(tmp, meta=lambda m: m.replace("hip: 91.0", 'hip: "wide"'))
    return _stage(
        "process-scan", d, tmp, f"{d}/meta.yaml: field 'body_cm.hip': expected a number of cm, got 'wide'"
    )


def meta_body_beyond_the_bolt(tmp, _):
    d = _scan(tmp, meta=lambda m: m.replace("hip: 91.0", "hip: 140.0"))
    return _stage("process-scan", d, tmp, f"{d}/meta.yaml: field 'body_cm': ", "hip")


def scan_directory_missing(tmp, _):
    d = tmp / "no_such_scan"
    return _stage(
        "process-scan", d, tmp, f"{d}: scan directory not found", "meta.yaml and a mesh, scan.ply or"
    )


# -------------------------------------------------------- body measurements
def _sizing(*body) -> Bad:
    return Bad(["sizing", *body, "--json"], [], [])


def sizing_negative_height(tmp, _):
    b = _sizing("--height", "-10", "--bust", "83", "--waist", "64", "--hip", "91")
    b.expect = ["height=-10 cm is outside the realistic adult range [135, 185] cm"]
    return b


def sizing_bust_over_3x_height(tmp, _):
    b = _sizing("--height", "158", "--bust", "500", "--waist", "64", "--hip", "91")
    b.expect = ["bust=500 cm is outside the realistic adult range [65, 130] cm"]
    return b


def sizing_waist_over_hip(tmp, _):
    b = _sizing("--height", "158", "--bust", "83", "--waist", "95", "--hip", "91")
    b.expect = ["waist=95 cm exceeds hip=91 cm"]
    return b


def sizing_nan_hip(tmp, _):
    b = _sizing("--height", "158", "--bust", "83", "--waist", "64", "--hip", "nan")
    b.expect = ["body measurement hip=nan is not a finite number"]
    return b


def sizing_hip_beyond_the_bolt(tmp, _):
    b = _sizing("--height", "158", "--bust", "90", "--waist", "70", "--hip", "115")
    b.expect = ["hip=115 cm", "hip limit of a 37.88 cm bolt", "use a wide bolt"]
    return b


# ----------------------------------------------------------------------- fit
def _fit(library, tmp, body, *expect, pre_existing=False) -> Bad:
    out = tmp / "fit"
    if pre_existing:
        out.mkdir()
        for name in ("kimono.ply", "kimono.glb", "fit.json"):
            (out / name).write_bytes(f"previous {name}\n".encode())
    argv = ["fit", "--config", str(CONFIG), "--library", str(library), *body, "--out", str(out)]
    return Bad(argv, list(expect), [out])


def fit_beyond_the_scanned_range(tmp, request):
    body = ["--height", "178", *BODY[2:]]
    return _fit(
        request.getfixturevalue("library_npz"), tmp, body,
        "body measurement height=178 cm is outside the library's scanned range [148, 168] cm",
        "by more than 5 %: add a scan",
        pre_existing=True,
    )  # fmt: skip


def fit_waist_over_hip(tmp, request):
    body = ["--height", "157", "--bust", "84", "--waist", "95", "--hip", "92"]
    return _fit(request.getfixturevalue("library_npz"), tmp, body, "waist=95 cm exceeds hip=92 cm")


def fit_library_truncated(tmp, request):
    lib = tmp / "library.npz"
    lib.write_bytes(request.getfixturevalue("library_npz").read_bytes()[:100_000])
    return _fit(lib, tmp, BODY, f"{lib}: cannot read the library: expected an intact .npz archive")


def fit_library_is_another_npz(tmp, _):
    lib = tmp / "library.npz"
    np.savez(lib, V=np.zeros((3, 3)))
    return _fit(lib, tmp, BODY, f"{lib}: not a complete library: field(s) ['base_V', ")


def fit_library_missing(tmp, _):
    lib = tmp / "none" / "library.npz"
    return _fit(lib, tmp, BODY, f"{lib}: library not found")


# ---------------------------------------------------------- manifest, config
def _validate(config=CONFIG, manifest=None) -> Bad:
    argv = ["validate", "--config", str(config)]
    return Bad(argv + (["--manifest", str(manifest)] if manifest else []), [], [])


def manifest_row_files_missing(tmp, _):
    """A manifest beside its scans (symlinked), one row's directory absent."""
    (tmp / "manifest.tsv").write_text(GOOD)
    for line in GOOD.splitlines()[1:]:
        sid = line.split("\t")[0]
        if sid != "S_7AR":
            (tmp / sid).symlink_to(RAW / sid, target_is_directory=True)
    b = _validate(manifest=tmp / "manifest.tsv")
    b.expect = [f"{tmp}/manifest.tsv: row 4 (id S_7AR), field 'id': {tmp}/S_7AR: scan directory not found",
                "expected meta.yaml and a mesh, scan.ply or scan.obj"]  # fmt: skip
    return b


def manifest_duplicate_id(tmp, _):
    lines = GOOD.splitlines()
    (tmp / "manifest.tsv").write_text("\n".join(lines + [lines[2]]) + "\n")
    b = _validate(manifest=tmp / "manifest.tsv")
    # rows count from the header, row 1: the copy appended is row len(lines) + 1
    b.expect = [f"{tmp}/manifest.tsv: row {len(lines) + 1}, field 'id': duplicate id 'petite_7AP'"]
    return b


def manifest_bad_number(tmp, _):
    (tmp / "manifest.tsv").write_text(_with_cell(3, 3, "ninety"))
    b = _validate(manifest=tmp / "manifest.tsv")
    b.expect = [f"{tmp}/manifest.tsv: row 4 (id S_7AR), field 'bust': expected a number in cm, got 'ninety'"]
    return b


def _config(tmp, change: Callable[[str], str]) -> Path:
    text = CONFIG.read_text()
    changed = change(text)
    assert changed != text
    path = tmp / "config.yaml"
    path.write_text(changed)
    return path


def config_wrong_type(tmp, _):
    cfg = _config(tmp, lambda t: t.replace("bolt_width: 37.88", 'bolt_width: "wide"'))
    b = _validate(cfg)
    b.expect = [f"{cfg}: key 'sizing.bolt_width': 'wide' is not of type 'number'"]
    return b


def config_unknown_key(tmp, _):
    cfg = _config(tmp, lambda t: t.replace("  voxel: 1.5 ", "  voxl: 1.5 "))
    b = _validate(cfg)
    b.expect = [f"{cfg}: key 'register': Additional properties are not allowed ('voxl' was unexpected)"]
    return b


def config_missing_key(tmp, _):
    cfg = _config(tmp, lambda t: t.replace("base_scan: base_9AR\n", ""))
    b = _validate(cfg)
    b.expect = [f"{cfg}: key '(top level)': 'base_scan' is a required property"]
    return b


def config_invalid_yaml(tmp, _):
    cfg = _config(tmp, lambda t: t.replace("bounds: [-1.0, 2.0]", "bounds: [-1.0, 2.0"))
    b = _validate(cfg)
    b.expect = [f"{cfg}: not valid YAML: ", "(line "]
    return b


def config_unknown_texture_pattern(tmp, _):
    cfg = _config(tmp, lambda t: t.replace("pattern: asanoha ", "pattern: paisley "))
    out = tmp / "texture"
    argv = ["correct-texture", "--config", str(cfg), "--fitted", str(tmp / "kimono.ply"), *BODY]
    choices = "['check', 'yagasuri', 'asanoha', 'seigaiha']"
    expect = [f"{cfg}: key 'texture.pattern': 'paisley' is not one of {choices}"]
    return Bad(argv + ["--out", str(out)], expect, [out])


# ------------------------------------------------------ geometry and template
def _correspond(registered: Path, tmp, *expect, template=TEMPLATE) -> Bad:
    out = tmp / "corr"
    argv = ["correspond-scan", "--registered", str(registered), "--template", str(template)]
    return Bad(argv + ["--out", str(out)], list(expect), [out])


def other_garment_closed_sphere(tmp, _):
    s = trimesh.creation.icosphere(subdivisions=4, radius=70.0)
    write_ply(tmp / "sphere.ply", s.vertices + [0, 75, 0], s.faces)
    return _correspond(tmp / "sphere.ply", tmp, f"{tmp}/sphere.ply: the scan has no boundary", "open hem")


def other_garment_open_tube(tmp, _):
    """A tube (a plain skirt) 150 cm long: open ends, but no kimono opening."""
    c = trimesh.creation.cylinder(radius=30.0, height=150.0, sections=64).subdivide().subdivide()
    side = np.abs(c.face_normals[:, 2]) < 0.5
    write_ply(tmp / "tube.ply", c.vertices[:, [0, 2, 1]] + [0, 75, 0], c.faces[side])
    return _correspond(
        tmp / "tube.ply", tmp,
        f"{tmp}/tube.ply: no scan boundary lies along any of the openings ['hem', 'fold', 'neck']",
    )  # fmt: skip


def template_missing(tmp, _):
    return _correspond(
        RAW / "base_9AR" / "scan.ply", tmp, f"{tmp}/none/template.npz: template not found",
        template=tmp / "none",
    )  # fmt: skip


def template_truncated(tmp, _):
    (tmp / "tpl").mkdir()
    (tmp / "tpl" / "template.npz").write_bytes((TEMPLATE / "template.npz").read_bytes()[:50_000])
    return _correspond(
        RAW / "base_9AR" / "scan.ply", tmp,
        f"{tmp}/tpl/template.npz: cannot read the template: expected an intact .npz archive",
        template=tmp / "tpl",
    )  # fmt: skip


# ----------------------------------- defects that need a change in cli.py
def other_garment_box_registered(tmp, _):
    """A plain box (no colours) as scan.ply: clean-scan passes, registration refuses."""
    d, *_ = _copy_scan(tmp)
    b = trimesh.creation.box(extents=(600.0, 1500.0, 300.0)).subdivide().subdivide().subdivide()
    write_ply(d / "scan.ply", b.vertices + [0, 750, 0], b.faces)
    return _stage(
        "register-scan",
        d,
        tmp,
        f"{d}/scan.ply (cleaned: ",
        "the scan's up axis cannot be told from its shape",
    )


def library_scan_of_wrong_topology(tmp, _):
    """build-library with the base's corresponded mesh one vertex short."""
    src = tmp / "corresponded"
    src.mkdir()
    for line in GOOD.splitlines()[1:]:
        sid = line.split("\t")[0]
        (src / f"{sid}.ply").write_bytes(b"")
        (src / f"{sid}.json").write_text('{"scan_to_template_cm": {"mean": 0.05}}\n')
    t = load_template(TEMPLATE)
    write_ply(src / "base_9AR.ply", t["V"][:-1], t["F"][:-10])
    out = tmp / "library"
    return Bad(
        ["build-library", "--config", str(CONFIG), "--corresponded", str(src), "--out", str(out)],
        [f"{src}/base_9AR.ply (scan base_9AR): expected the template's 12732 vertices and 24955 faces"],
        [out],
    )


#: Cases whose message and exit status are right but whose outputs are not: the
#: CLI runs a command's stages one after the other into --out, so what the
#: earlier stages wrote stays behind when a later one refuses. Fixing it needs
#: cli.py (see the report of this module); the test then fails here until the
#: entry is removed.
CLI_LEAVES_PARTIAL: dict = {}

CASES = [
    corrupt_mesh,
    truncated_mesh,
    empty_mesh,
    nan_vertices,
    scan_in_cm_meta_says_mm,
    scan_in_mm_meta_says_cm,
    scan_in_mm_meta_says_m,
    meta_unit_unknown,
    meta_without_units_and_no_known_size,
    meta_missing,
    meta_not_a_mapping,
    meta_invalid_yaml,
    meta_body_not_a_number,
    meta_body_beyond_the_bolt,
    scan_directory_missing,
    sizing_negative_height,
    sizing_bust_over_3x_height,
    sizing_waist_over_hip,
    sizing_nan_hip,
    sizing_hip_beyond_the_bolt,
    fit_beyond_the_scanned_range,
    fit_waist_over_hip,
    fit_library_truncated,
    fit_library_is_another_npz,
    fit_library_missing,
    manifest_row_files_missing,
    manifest_duplicate_id,
    manifest_bad_number,
    config_wrong_type,
    config_unknown_key,
    config_missing_key,
    config_invalid_yaml,
    config_unknown_texture_pattern,
    other_garment_closed_sphere,
    other_garment_open_tube,
    template_missing,
    template_truncated,
    other_garment_box_registered,
    library_scan_of_wrong_topology,
]


def _check(bad: Bad, code, stderr: str, before: dict, case_name: str) -> None:
    assert code == 2, (code, stderr)
    line = _error_line(stderr, bad.argv[0])
    for text in bad.expect:
        assert text in line, (text, line)
    left = [p for p, was in before.items() if _snapshot(p) != was]
    # nor a temporary file of an atomic write beside an output that was not there
    left += [t for p, was in before.items() if was is None for t in p.parent.glob(f".{p.name}.*")]
    known = CLI_LEAVES_PARTIAL.get(case_name)
    if known:
        assert left, f"{case_name} no longer leaves outputs behind: remove it from CLI_LEAVES_PARTIAL"
        pytest.xfail(f"known cli.py defect, left behind: {known}")
    assert not left, f"a failing run left artefacts behind: {left}"


@pytest.mark.parametrize("case", CASES, ids=lambda case: case.__name__)
def test_bad_input_is_refused_in_one_line_with_nothing_written(case, tmp_path, request, cli):
    bad = case(tmp_path, request)
    assert bad.expect, "a case must say what its message holds"
    before = {p: _snapshot(p) for p in bad.outputs}
    code, _, err = cli(bad.argv)
    _check(bad, code, err, before, case.__name__)


#: Cases that also run as a real process of the installed console script (the
#: entry point, the exit status of the process and its stderr): one per kind of
#: input, each cheap.
CONSOLE_SCRIPT = (meta_missing, sizing_negative_height, fit_library_missing, config_invalid_yaml)


@pytest.mark.parametrize("case", CONSOLE_SCRIPT, ids=lambda case: case.__name__)
def test_bad_input_through_the_console_script(case, tmp_path, request):
    exe = Path(sys.executable).with_name("kimono-pipeline")
    assert exe.is_file(), f"{exe}: the console script is not installed (pip install -e .)"
    bad = case(tmp_path, request)
    before = {p: _snapshot(p) for p in bad.outputs}
    r = subprocess.run([str(exe), *bad.argv], cwd=ROOT, capture_output=True, text=True, timeout=300)
    _check(bad, r.returncode, r.stderr, before, case.__name__)
