"""The whole workflow on the shipped raw_scans, in a copy of the repository."""

import json
import shutil
import subprocess
import sys

import pytest

from tests.conftest import ROOT

pytestmark = pytest.mark.workflow
SNAKEMAKE = [sys.executable, "-m", "snakemake"]


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    w = tmp_path_factory.mktemp("wf")
    for name in ("Snakefile", "config.yaml", "workflow", "kimono_pipeline", "raw_scans"):
        src = ROOT / name
        (shutil.copytree if src.is_dir() else shutil.copy)(src, w / name)
    return w


def test_main_job_summarises_every_scan_and_sizes_every_body(work):
    r = subprocess.run(SNAKEMAKE + ["--cores", "2"], cwd=work, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-3000:]
    table = (work / "results/summarize_scans/summary.tsv").read_text().splitlines()
    assert len(table) == 12
    assert all(int(line.split("\t")[2]) > 50_000 for line in table[1:])
    assert len(list((work / "results/size_body").glob("*.json"))) == 6
    assert len(list((work / "results/register_scan").glob("*.ply"))) == 11
    assert len(list((work / "results/clean_scan").glob("*.ply"))) == 11
    corresponded = sorted((work / "results/correspond_scan").glob("*.ply"))
    assert len(corresponded) == 11
    n_template = json.loads((work / "raw_scans/template/template.json").read_text())["vertices"]
    for ply in corresponded:  # the template's vertex count and order: header says so
        assert f"element vertex {n_template}\n".encode() in ply.read_bytes()[:300]
    for rule in ("summarize_scan", "size_body", "clean_scan", "register_scan", "correspond_scan"):
        assert any((work / "logs" / rule).iterdir())
        assert any((work / "benchmarks/rule_benchmarks" / rule).iterdir())
    again = subprocess.run(SNAKEMAKE + ["--cores", "2", "-n"], cwd=work, capture_output=True, text=True)
    assert "Nothing to be done" in again.stdout + again.stderr


def test_bad_manifest_row_stops_with_row_and_field(work, tmp_path):
    bad = tmp_path / "m.tsv"
    text = (work / "raw_scans/manifest.tsv").read_text().replace("target", "tarjet", 1)
    bad.write_text(text)
    r = subprocess.run(
        SNAKEMAKE + ["--cores", "1", "-n", "--config", f"manifest={bad}"],
        cwd=work,
        capture_output=True,
        text=True,
    )
    assert r.returncode != 0
    out = r.stdout + r.stderr
    assert "row 3" in out and "field 'role'" in out and str(bad) in out
