# Sheet loading, validation and input functions. The package does the checks so
# the workflow and the CLI give the same messages (file, row, field).
import sys
from pathlib import Path

sys.path.insert(0, str(Path(workflow.basedir)))

from kimono_pipeline.manifest import NUMERIC as BODY_FIELDS, validate_config, load_manifest  # noqa: E402
from kimono_pipeline.report import figure_jsons  # noqa: E402
from kimono_pipeline.sizing import sizing_options  # noqa: E402

validate_config(config, "config.yaml")
SCANS = load_manifest(config["manifest"])
SCAN_IDS = [row["id"] for row in SCANS]
SIZING = sizing_options(config["sizing"])  # bolt_width, formulas: every job that sizes a body
if config["base_scan"] not in SCAN_IDS:
    raise ValueError(
        f"config.yaml: key 'base_scan': {config['base_scan']!r} is not an id of {config['manifest']}"
    )
BODY_NAMES = [b["name"] for b in config["bodies"]]
RAW = str(Path(config["manifest"]).parent)
# the package's own sources are inputs, so code changes rerun what they affect
# figures the benchmark scripts measured against ground truth (benchmarks/save_figures.py);
# committed files, so the report never runs minutes of benchmarks nor reads truth itself.
# A fixed list; one not measured yet (a first run_all) is left out of the report.
FIGURE_JSONS = [
    f"benchmarks/figures/{p.name}" for p in figure_jsons(Path(workflow.basedir, "benchmarks/figures"))
]
PACKAGE = sorted(str(p) for p in Path(workflow.basedir, "kimono_pipeline").glob("*.py"))


report: "../report/workflow.rst"


wildcard_constraints:
    scan="|".join(SCAN_IDS),
    body="|".join(BODY_NAMES),


def scan_files(wildcards):
    return {
        "ply": f"{RAW}/{wildcards.scan}/scan.ply",
        "meta": f"{RAW}/{wildcards.scan}/meta.yaml",
    }


def body_params(wildcards):
    return next(b for b in config["bodies"] if b["name"] == wildcards.body)


def scan_row(wildcards):
    return next(r for r in SCANS if r["id"] == wildcards.scan)


def scan_body(wildcards):
    row = scan_row(wildcards)
    return {k: row[k] for k in BODY_FIELDS if row.get(k) is not None}
