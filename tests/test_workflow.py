"""The whole workflow on the small dataset of .test/ (four of the shipped raw_scans,
linked, and two bodies: snakemake-workflows' convention), in a copy of the
repository, run as ``snakemake --directory .test``. The figures of the full 15
scans and 6 bodies are benchmarks/' (benchmarks/run_all.py)."""

import base64
import csv
import hashlib
import html
import json
import os
import re
import shutil
import signal
import subprocess
import time

import numpy as np
import pytest
import yaml

from kimono_pipeline.config import load_manifest
from kimono_pipeline.io import load_ply, load_template
from kimono_pipeline.mesh.rows import depth_derivative, skirt_faces, template_rows, to_template_rows
from kimono_pipeline.tailoring.sizing import body_dimensions, sizing_options
from tests.conftest import RAW, ROOT, SNAKEMAKE, TEST

pytestmark = pytest.mark.workflow
TEST_CFG = yaml.safe_load((TEST / "config.yaml").read_text())
#: the small dataset's scans (manifest order) and bodies
SCANS = [r["id"] for r in load_manifest(TEST / "raw_scans/manifest.tsv")]
BODIES = [b["name"] for b in TEST_CFG["bodies"]]
#: a target of the small dataset whose dimensions its truth checks (its rows are the template's)
TARGET = "tall_9AT"
#: a target as another scanner writes it: photogrammetry (OBJ + JPEG atlas, metres, Z up
#: without up:, on a turntable): the workflow takes the manifest's mixed formats
OTHER_SCANNER = "mid_tall"


@pytest.fixture(scope="module")
def main_run(workflow_run):
    """``snakemake --cores 2`` from nothing in a copy of the repository (started when
    the tests were collected, conftest), finished: (copy, exit status, its output)."""
    w, proc, out = workflow_run("main")
    return w, proc.wait(timeout=1800), out.read_text()


@pytest.fixture(scope="module")
def repo(main_run):
    """The copy the main run made its outputs in, where every test but the one-core
    comparison works after it."""
    w, code, out = main_run
    assert code == 0, out[-3000:]
    return w


@pytest.fixture(scope="module")
def work(repo):
    """The workflow's working directory: the copy's .test/."""
    return repo / ".test"


def _snakemake(repo, *args):
    return subprocess.run([*SNAKEMAKE, *args], cwd=repo, capture_output=True, text=True)


def test_the_small_dataset_is_the_shipped_config_and_scans():
    """.test/config.yaml is config.yaml but for its bodies (some of config.yaml's);
    its manifest's rows are the shipped manifest's, their scans linked."""
    cfg = yaml.safe_load((ROOT / "config.yaml").read_text())
    same = [k for k in cfg if k != "bodies"]
    assert sorted(TEST_CFG) == sorted(cfg) and all(TEST_CFG[k] == cfg[k] for k in same)
    assert all(b in cfg["bodies"] for b in TEST_CFG["bodies"]) and len(BODIES) == 2
    rows = (TEST / "raw_scans/manifest.tsv").read_text().splitlines()
    shipped = (RAW / "manifest.tsv").read_text().splitlines()
    assert rows[0] == shipped[0] and set(rows[1:]) <= set(shipped[1:]) and len(rows) == 5
    assert SCANS[0] == cfg["base_scan"] and TARGET in SCANS and "petite_7AP" in SCANS
    assert (TEST / "raw_scans" / OTHER_SCANNER / "scan.obj").is_file()
    for sid in [*SCANS, "template"]:
        assert (TEST / "raw_scans" / sid).resolve() == RAW / sid, sid
    assert (TEST / "benchmarks/figures").resolve() == ROOT / "benchmarks/figures"


def test_main_job_summarises_every_scan_and_sizes_every_body(main_run):
    repo, code, out = main_run
    assert code == 0, out[-3000:]
    work = repo / ".test"
    n_scans = len((work / "raw_scans/manifest.tsv").read_text().splitlines()) - 1
    assert n_scans == len(SCANS) == 4
    table = (work / "results/summarize_scans/summary.tsv").read_text().splitlines()
    assert len(table) == n_scans + 1
    assert [line.split("\t")[0] for line in table[1:]] == SCANS
    assert all(int(line.split("\t")[2]) > 25_000 for line in table[1:])  # mid_tall: 30 908
    assert sorted(p.stem for p in (work / "results/size_body").glob("*.json")) == sorted(BODIES)
    assert len(list((work / "results/register_scan").glob("*.ply"))) == n_scans
    assert len(list((work / "results/clean_scan").glob("*.ply"))) == n_scans
    corresponded = sorted((work / "results/correspond_scan").glob("*.ply"))
    assert len(corresponded) == n_scans
    n_template = json.loads((work / "raw_scans/template/template.json").read_text())["vertices"]
    for ply in corresponded:  # the template's vertex count and order: header says so
        assert f"element vertex {n_template}\n".encode() in ply.read_bytes()[:300]
    rules = (
        "summarize_scan",
        "size_body",
        "clean_scan",
        "register_scan",
        "correspond_scan",
        "measure_scan",
        "fit_body",
    )
    for rule in rules + ("build_parts", "build_edge_sets", "build_library"):
        assert any((work / "logs" / rule).iterdir())
        assert any((work / "benchmarks/rule_benchmarks" / rule).iterdir())
    again = _snakemake(repo, "--cores", "2", "-n")
    assert "Nothing to be done" in again.stdout + again.stderr


#: the CLI's name of each rule's stage (the others are the rule's name, dashed)
CLI_NAME = {"size_body": "sizing", "fit_body": "fit", "build_report": "report"}


def test_every_stage_has_a_subcommand_that_gives_the_workflow_s_bytes(work, tmp_path, cli, monkeypatch):
    rules = re.findall(
        r"^rule (\w+):", "".join(p.read_text() for p in (ROOT / "workflow/rules").glob("*.smk")), re.M
    )
    code, helptext, _ = cli(["--quiet", "--help"])
    assert code == 0
    listed = set(re.search(r"\{([\w,-]+)\}", helptext)[1].split(","))
    assert {CLI_NAME.get(r, r.replace("_", "-")) for r in rules} <= listed
    assert {"synth", "sizing", "fit", "report", "serve"} <= listed
    # the stages the workflow runs per scan and over all scans, by hand: the same bytes
    monkeypatch.chdir(work)
    assert cli(["--quiet", "measure-scan", "--id", TARGET, "--out", tmp_path / "m.json"])[0] == 0
    assert (tmp_path / "m.json").read_bytes() == (work / f"results/measure_scan/{TARGET}.json").read_bytes()
    assert cli(["--quiet", "summarize-scans", "--out", tmp_path / "s.tsv"])[0] == 0
    assert (tmp_path / "s.tsv").read_bytes() == (work / "results/summarize_scans/summary.tsv").read_bytes()
    assert cli(["--quiet", "report", "--out", tmp_path / "index.html"])[0] == 0
    assert (tmp_path / "index.html").read_bytes() == (work / "results/report/index.html").read_bytes()


def test_bad_manifest_row_stops_with_row_and_field(repo, work, tmp_path):
    bad = tmp_path / "m.tsv"
    text = (work / "raw_scans/manifest.tsv").read_text().replace("target", "tarjet", 1)
    bad.write_text(text)
    r = _snakemake(repo, "--cores", "1", "-n", "--config", f"manifest={bad}")
    assert r.returncode != 0
    out = r.stdout + r.stderr
    assert "row 3" in out and "field 'role'" in out and str(bad) in out


#: Issue 3's dimension figures are not reached yet: these bounds catch a
#: regression of today's correspondence (per scan: mean 2.2-5.0 %, the five long
#: dimensions within 4.4 %), they are not the targets.
DIMENSION_MEAN_BOUND = 0.055
LONG_DIMENSIONS = ("kitake", "yuki", "sodetake", "maehaba", "ushirohaba")
LONG_DIMENSION_BOUND = 0.05


def test_library_holds_every_scan_as_offsets_from_the_base(work, cli, monkeypatch):
    lib = work / "results/library"
    z = np.load(lib / "library.npz")
    rows = [line.split("\t") for line in (work / "raw_scans/manifest.tsv").read_text().splitlines()[1:]]
    ids = [r[0] for r in rows]
    assert ids == SCANS
    assert list(z["shape_names"]) == ids  # the base is the manifest's first row here
    assert list(z["target_names"]) == ids[1:]
    assert z["target_offsets"].shape == (len(ids) - 1,) + z["base_V"].shape
    _, base, F = load_ply(work / "results/correspond_scan/base_9AR.ply")
    # each corresponded scan, moved into the garment frame (a translation in x and y)
    shift = z["frame_shift"]
    assert shift.shape == (len(ids), 3) and np.all(shift[:, 2] == 0) and np.abs(shift).max() < 1.0
    assert np.array_equal(F, z["F"]) and np.allclose(base + shift[0], z["base_V"], atol=1e-9)
    # ... after it is moved to the template's rows by its body's key rows (kimono_pipeline.mesh.rows)
    t = load_template(work / "raw_scans/template")
    skirt = skirt_faces(t["V"], F)
    tr = template_rows(t["F"], t["uv_corners"], t["face_part"], t["part_names"], t["dims"], skirt)
    D = depth_derivative(t["F"], t["uv_corners"], tr)
    sizing = sizing_options(yaml.safe_load((work / "config.yaml").read_text())["sizing"])
    fields = list(z["body_fields"])
    for i, sid in enumerate(ids[1:]):
        _, X, _ = load_ply(work / f"results/correspond_scan/{sid}.ply")
        dims = body_dimensions(dict(zip(fields, z["body_measurements"][i + 1], strict=True)), **sizing)
        X = to_template_rows(X, tr, D, dims)
        assert np.allclose(z["base_V"] + z["target_offsets"][i], X + shift[i + 1], atol=1e-6), sid
    # under 150 cm (袖付, 衽下がり) or with a bust of 90 (繰越) the key rows are not the template's:
    # of these scans petite_7AP's (test_rows checks which of all 13 shipped bodies move)
    moved = {sid: v for sid, v in zip(ids, z["row_shift_max"], strict=True) if v > 0}
    assert sorted(moved) == ["petite_7AP"] and 1.5 < moved["petite_7AP"] < 2.5
    assert z["body_measurements"].tolist() == [[float(x) for x in r[2:7]] for r in rows]
    hashes = dict(zip(z["input_names"], z["input_sha256"], strict=True))
    ply = (work / f"results/correspond_scan/{TARGET}.ply").read_bytes()
    assert hashes[f"corresponded/{TARGET}.ply"] == hashlib.sha256(ply).hexdigest()
    # measured dimensions against the generator's truth (the library never reads it)
    names = list(z["dimension_names"])
    checked = []
    for i, sid in enumerate(z["shape_names"]):
        if sid in moved:  # its lines measure in the template's rows, not the true garment's
            continue
        truth = json.loads((work / f"raw_scans/{sid}/truth/dimensions.json").read_text())
        rel = np.array([z["dimensions"][i, j] / truth[d] - 1 for j, d in enumerate(names)])
        assert np.abs(rel).mean() <= DIMENSION_MEAN_BOUND, (sid, rel)
        assert max(abs(rel[names.index(d)]) for d in LONG_DIMENSIONS) <= LONG_DIMENSION_BOUND, sid
        checked.append(str(sid))
    assert checked == ["base_9AR", TARGET, OTHER_SCANNER]
    with open(lib / "dimensions.csv") as f:
        csv_rows = f.read().splitlines()
    assert len(csv_rows) == len(ids) + 1 and csv_rows[0].startswith("shape,role,body_height_cm")
    assert float(csv_rows[1].split(",")[2 + 5 + names.index("kitake")]) == pytest.approx(
        z["dimensions"][0, names.index("kitake")], abs=1e-4
    )
    r = subprocess.run(
        ["node", "validate_gltf.mjs", str(lib / "library.glb")],
        cwd=ROOT / "tests/js",
        capture_output=True,
        text=True,
    )
    report = json.loads(r.stdout)
    assert r.returncode == 0 and report["errors"] == 0, report
    r = subprocess.run(
        ["node", "load_three.mjs", str(lib / "library.glb")],
        cwd=ROOT / "tests/js",
        capture_output=True,
        text=True,
    )
    (mesh,) = json.loads(r.stdout)["meshes"]
    assert list(mesh["morphTargets"]) == ids[1:] and mesh["morphPositions"] == len(ids) - 1
    # the CLI builds the same library from the same corresponded scans
    monkeypatch.chdir(work)
    assert cli(["--quiet", "build-library", "--out", work / "cli_library"])[0] == 0
    assert (work / "cli_library/library.npz").read_bytes() == (lib / "library.npz").read_bytes()


def test_every_body_is_fitted_to_its_dimensions(work):
    """Issue 5's dimension figures, on the final joined mesh of every body."""
    bodies = yaml.safe_load((work / "config.yaml").read_text())["bodies"]
    assert [b["name"] for b in bodies] == BODIES
    glbs = []
    for b in bodies:
        d = work / "results/fit_body" / b["name"]
        fig = json.loads((d / "fit.json").read_text())
        rel = {k: abs(v["rel_error"]) for k, v in fig["dimensions"].items()}
        assert rel["kitake"] <= 0.002 and rel["maehaba"] <= 0.002, b["name"]
        assert np.mean(list(rel.values())) <= 0.005 and max(rel.values()) <= 0.015, b["name"]
        assert all(rel[k] <= abs(v["base_rel_error"]) for k, v in fig["dimensions"].items()), b["name"]
        assert fig["extrapolation"] is False  # the bodies lie inside the scanned range
        _, V, F = load_ply(d / "kimono.ply")
        assert len(V) == 12732 and len(F) == 24955
        glbs.append(str(d / "kimono.glb"))
    r = subprocess.run(
        ["node", "validate_gltf.mjs", *glbs], cwd=ROOT / "tests/js", capture_output=True, text=True
    )
    assert r.returncode == 0, r.stdout


def test_every_body_gets_corrected_uv_textured_files_and_renders(work):
    glbs = []
    for b in BODIES:
        d = work / "results/correct_texture" / b
        m = json.loads((d / "metrics.json").read_text())
        assert m["global"]["flipped"] == 0, b
        assert m["global"]["stretch_dev_p95"] < m["before"]["stretch_dev_p95"], b
        # written: the fitted mesh and the global UV relaxed toward cloth (issue 6: 2 %, 2 deg)
        assert m["written"] == "cloth" and m["cloth"]["flipped"] == 0, b
        assert m["cloth"]["stretch_dev_p95"] < 0.02 and m["cloth"]["shear_deg_p95"] < 2.0, b
        assert m["cloth"]["dimension_rel_error_max"] < 1e-5, b
        assert abs(m["cloth"]["ohashori_jump_cm"] - m["ohashori_target_cm"]) < 0.1, b
        # the fold jump follows this body's ohashori (mitake - kitake)
        assert abs(m["global"]["ohashori_jump_cm"] - m["ohashori_target_cm"]) < 0.1, b
        assert np.load(d / "uv_corners.npy").shape == (24955, 3, 2)
        glbs.append(str(d / "kimono.glb"))
        renders = sorted(p.name for p in (work / "results/render_texture" / b).glob("*.png"))
        assert (
            len(renders) == 12 and "asanoha_after_back.png" in renders and "bolt_check_after.png" in renders
        )
    r = subprocess.run(
        ["node", "validate_gltf.mjs", *glbs], cwd=ROOT / "tests/js", capture_output=True, text=True
    )
    assert r.returncode == 0, r.stdout


def _png_size(data: bytes) -> tuple:
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


def test_report_page_shows_every_stage_s_figures_and_images(work):
    page = (work / "results/report/index.html").read_text()
    cfg = yaml.safe_load((work / "config.yaml").read_text())
    bodies = [b["name"] for b in cfg["bodies"]]
    with open(work / "raw_scans/manifest.tsv") as f:
        scans = [r["id"] for r in csv.DictReader(f, delimiter="\t")]
    assert scans == SCANS and bodies == BODIES
    cells = [html.unescape(c) for c in re.findall(r"<td[^>]*>(.*?)</td>", page)]
    for sid in scans:  # a row in the scan table, the stage table and the library table
        assert cells.count(sid) == 3, sid
    with open(work / "results/library/dimensions.csv") as f:
        for row in csv.reader(f):
            if row[0] != "shape":
                i = cells.index(row[0], cells.index(scans[-1], cells.index(scans[-1]) + 1) + 1)
                assert cells[i : i + len(row)] == row
    for b in bodies:  # the published table, row by row, as fit.json has it
        fit = json.loads((work / f"results/fit_body/{b}/fit.json").read_text())
        section = page[page.index(f"<h2 id=body-{b}>") :]
        section = section[: section.index("<h2", 4)]
        sec_cells = [html.unescape(c) for c in re.findall(r"<td[^>]*>(.*?)</td>", section)]
        for dim, d in fit["dimensions"].items():
            i = sec_cells.index(dim)
            assert float(sec_cells[i + 1]) == pytest.approx(d["target_cm"], abs=0.006)
            assert float(sec_cells[i + 2]) == pytest.approx(d["achieved_cm"], abs=0.006)
            assert float(sec_cells[i + 3].rstrip(" %")) == pytest.approx(100 * d["rel_error"], abs=6e-4)
            assert float(sec_cells[i + 4].rstrip(" %")) == pytest.approx(100 * d["base_rel_error"], abs=6e-3)
        met = json.loads((work / f"results/correct_texture/{b}/metrics.json").read_text())
        i = sec_cells.index("global")
        assert float(sec_cells[i + 2]) == pytest.approx(met["global"]["shear_deg_p95"], abs=6e-4)
        i = sec_cells.index("cloth (global relaxed) (written)")
        assert float(sec_cells[i + 1]) == pytest.approx(met["cloth"]["stretch_dev_p95"], abs=6e-4)
        # every render and both layouts, embedded byte for byte
        images = re.findall(r'<img alt="([^"]+)" src="data:image/png;base64,([^"]+)"', section)
        assert len(images) == 10
        for alt, data in images:
            png = work / f"results/render_texture/{b}" / (alt.replace(" ", "_") + ".png")
            assert base64.b64decode(data) == png.read_bytes(), (b, alt)
    # bolt layouts lie along the page: the bolt is longer than it is wide
    w, h = _png_size((work / "results/render_texture/S/bolt_check_after.png").read_bytes())
    assert w > 20 * h
    figures = sorted((work / "benchmarks/figures").glob("*.json"))
    assert [f.name for f in figures] == sorted(p.name for p in (ROOT / "benchmarks/figures").glob("*.json"))
    assert len(figures) >= 4
    for f in figures:
        rec = json.loads(f.read_text())
        assert f"<code>{html.escape(rec['command'])}</code>" in page


def test_report_page_in_a_headless_browser(work, tmp_path):
    shot = tmp_path / "report.png"
    r = subprocess.run(
        ["node", "check_page.mjs", (work / "results/report/index.html").as_uri(), str(shot)],
        cwd=ROOT / "tests/js", capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert r.returncode == 0, r.stdout + r.stderr
    seen = json.loads(r.stdout)
    assert seen["errors"] == [] and seen["broken"] == 0
    assert seen["headings"] == [
        "Scans", "Library", *(f"Body {b}" for b in ("S", "tall")), "Truth comparisons and benchmarks",
    ]  # fmt: skip
    # every image decoded at its own size: the 8 renders of each body are ~400 px wide
    assert len(seen["images"]) == 10 * len(BODIES)
    assert all(i["w"] > 300 for i in seen["images"] if not i["alt"].startswith("bolt"))
    assert _png_size(shot.read_bytes())[1] == seen["height"]
    shutil.copy(shot, work / "results/report/screenshot.png")


def test_snakemake_report_holds_the_flagged_outputs_with_captions(repo, work):
    r = _snakemake(repo, "--report", "report.html")
    assert r.returncode == 0, r.stderr[-3000:]
    text = (work / "report.html").read_text()
    for category in ("1. Report page", "2. Scans", "3. Library", "4. Bodies", "5. Renders"):
        assert category in text
    assert "Bolt grain on the fitted kimono of body" in text  # a caption, rendered per body
    for name in ("asanoha_after_front.png", "bolt_check_after.png", "dimensions.csv", "library.glb"):
        assert name in text


def _dry_run_jobs(repo) -> set:
    r = _snakemake(repo, "--cores", "2", "-n")
    assert r.returncode == 0, r.stderr[-3000:]
    jobs, rule = set(), None
    for line in (r.stdout + r.stderr).splitlines():
        m = re.match(r"^(?:local)?rule (\w+):", line)
        if m:
            if rule:
                jobs.add((rule, ""))
            rule = m.group(1)
        m = re.match(r"^\s+wildcards: (.*)$", line)
        if m and rule:
            jobs.add((rule, m.group(1)))
            rule = None
    if rule:
        jobs.add((rule, ""))
    return jobs


@pytest.fixture
def extra_scan(work):
    """Add raw_scans/<new> (a copy of another scan's files) and its manifest row; undo after."""
    manifest = work / "raw_scans/manifest.tsv"
    original = manifest.read_text()
    added = []

    def add(new, like, body):
        shutil.copytree(RAW / like, work / "raw_scans" / new, ignore=shutil.ignore_patterns("truth"))
        with open(manifest, "a") as f:
            f.write("\t".join([new, "target", *map(str, body), f"copy of {like}"]) + "\n")
        added.append(new)

    yield add
    manifest.write_text(original)
    for new in added:
        shutil.rmtree(work / "raw_scans" / new)


def test_adding_a_scanned_size_reruns_only_its_jobs_and_the_library(repo, extra_scan):
    assert _dry_run_jobs(repo) == set()  # nothing to do after the main job
    extra_scan("tall_9AT_again", "tall_9AT", [168, 85, 66, 93, 69])
    new = "scan=tall_9AT_again"
    expected = {
        (r, new) for r in ("summarize_scan", "clean_scan", "register_scan", "correspond_scan", "measure_scan")
    }
    # the library and the scan table are built from every scan, and every body is
    # fitted again on the new library; the parts, the edge sets, the other scans and
    # the bodies' sizing do not change
    expected |= {("build_library", ""), ("summarize_scans", ""), ("build_report", ""), ("all", "")}
    for rule in ("fit_body", "correct_texture", "render_texture"):
        expected |= {(rule, f"body={b}") for b in BODIES}
    assert _dry_run_jobs(repo) == expected


def test_rejected_scan_stops_the_library_and_keeps_the_last_one(repo, work, extra_scan):
    lib = work / "results/library"
    before = {p.name: p.read_bytes() for p in lib.iterdir()}
    # petite's kimono filed under a tall body: its dimensions give it away
    extra_scan("tall_mixup", "petite_7AP", [168, 85, 66, 93, 69])
    r = _snakemake(repo, "--cores", "2")
    out = r.stdout + r.stderr
    assert r.returncode != 0
    # 裄 gives it away (-11 %): the correspondence takes the centre back's length and the
    # skirt's from the manifest body's sizing, so 着丈 comes out only 5.9 % short (6.7 % with
    # the skirt's alone)
    assert "results/correspond_scan/tall_mixup.ply (scan tall_mixup): rejected: yuki measures" in out
    assert {p.name: p.read_bytes() for p in lib.iterdir()} == before
    for rule in ("clean_scan", "register_scan", "correspond_scan"):
        for p in (work / "results" / rule).glob("tall_mixup.*"):
            p.unlink()


def test_a_run_killed_mid_stage_then_rerun_gives_the_same_outputs(repo, work):
    outputs = ["results/correspond_scan", "results/measure_scan", "results/library"]
    outputs += [f"results/fit_body/{BODIES[-1]}"]

    def snapshot():
        return {
            str(p.relative_to(work)): p.read_bytes() for d in outputs for p in sorted((work / d).rglob("*.*"))
        }

    before = snapshot()
    # one scan's files and the library gone: the run must make them again (Snakemake
    # does not remake an intermediate file whose downstream outputs are up to date)
    for p in (work / "results").glob(f"*/{TARGET}.*"):
        p.unlink()
    shutil.rmtree(work / "results/library")
    log = work / f"logs/correspond_scan/{TARGET}.log"
    log.unlink(missing_ok=True)
    proc = subprocess.Popen(SNAKEMAKE + ["--cores", "2"], cwd=repo, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    deadline = time.time() + 300
    while not log.exists() and time.time() < deadline:  # correspond_scan of TARGET has started
        time.sleep(0.2)
    time.sleep(1.0)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert log.exists() and not (work / f"results/correspond_scan/{TARGET}.ply").exists()
    assert _snakemake(repo, "--unlock").returncode == 0
    r = _snakemake(repo, "--cores", "2", "--rerun-incomplete")
    assert r.returncode == 0, r.stderr[-3000:]
    after = snapshot()
    assert after.keys() == before.keys()
    assert [k for k in before if before[k] != after[k]] == []


def test_regenerating_on_one_core_is_byte_identical(work, workflow_run):
    """Every output of the main run (two cores) against the one-core run's, made from
    nothing in another copy. After the tests above: the rejected scan's outputs are
    gone again and the killed run's are its own bytes again (checked there)."""
    w1, proc, out = workflow_run("one_core")  # started when the tests were collected (conftest)
    assert proc.wait(timeout=1800) == 0, out.read_text()[-3000:]
    outputs = ["results/library", "results/build_parts", "results/build_edge_sets", "results/measure_scan"]
    for rule in ("fit_body", "correct_texture", "render_texture"):
        outputs += [f"results/{rule}/{b}" for b in BODIES]
    outputs += ["results/correspond_scan", "results/register_scan", "results/clean_scan", "results/report"]
    outputs += ["results/summarize_scan", "results/size_body"]

    def snapshot(d):
        return {str(p.relative_to(d)): p.read_bytes() for o in outputs for p in sorted((d / o).iterdir())}

    main, one = snapshot(work), snapshot(w1 / ".test")
    # not the workflow's: the rejected scan's summary, the browser test's screenshot
    left = ("results/summarize_scan/tall_mixup.json", "results/report/screenshot.png")
    main = {k: v for k, v in main.items() if k not in left}
    assert main.keys() == one.keys() and len(main) > 50
    assert [k for k in main if main[k] != one[k]] == []
