# Sheet loading, validation and input functions. The package does the checks so
# the workflow and the CLI give the same messages (file, row, field).
import ast
import functools
import sys
from pathlib import Path

sys.path.insert(0, str(Path(workflow.basedir)))

from kimono_pipeline.config import (  # noqa: E402
    NUMERIC as BODY_FIELDS,
    load_manifest,
    load_meta,
    mesh_companions,
    scan_mesh_path,
    validate_config,
)
from kimono_pipeline.report import figure_jsons  # noqa: E402
from kimono_pipeline.tailoring.sizing import sizing_options  # noqa: E402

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
# figures the benchmark scripts measured against ground truth (benchmarks/save_figures.py);
# committed files, so the report never runs minutes of benchmarks nor reads truth itself.
# A fixed list; one not measured yet (a first run_all) is left out of the report.
FIGURE_JSONS = [
    f"benchmarks/figures/{p.name}" for p in figure_jsons(Path(workflow.basedir, "benchmarks/figures"))
]


@functools.cache
def _package_imports(path):
    """The package modules a file imports from, as (module, names) pairs, absolute."""
    base = Path(workflow.basedir)
    pkg = ".".join(path.relative_to(base).with_suffix("").parts)
    pkg = pkg[: -len(".__init__")] if pkg.endswith(".__init__") else pkg.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if not isinstance(node, ast.ImportFrom):
            continue
        if node.level:
            parts = pkg.split(".")
            mod = ".".join(parts[: len(parts) - node.level + 1] + [node.module or ""]).strip(".")
        else:
            mod = node.module or ""
        if mod.split(".")[0] == "kimono_pipeline":
            out.append((mod, tuple(a.name for a in node.names)))
    return tuple(out)


def package_sources(script):
    """The package's source files that workflow/scripts/<script>.py runs: the modules it
    imports and theirs, transitively, with each package's __init__.py (run on import,
    but its own imports are followed only where a script or module imports from that
    package itself). As a rule's input, a change to the fit reruns the fits, not the scans.
    Each file is parsed once per workflow (_package_imports).
    """
    base = Path(workflow.basedir)
    seen, todo = set(), [base / "workflow/scripts" / f"{script}.py"]

    def module_file(dotted):
        p = base.joinpath(*dotted.split("."))
        return p / "__init__.py" if p.is_dir() else p.with_suffix(".py")

    while todo:
        for mod, names in _package_imports(todo.pop()):
            for t in [mod] + [f"{mod}.{n}" for n in names]:
                g = module_file(t)
                if not g.is_file():
                    continue
                parts = t.split(".")
                for k in range(1, len(parts)):  # the parent packages' __init__.py run too
                    seen.add(module_file(".".join(parts[:k])))
                if g not in seen:
                    seen.add(g)
                    todo.append(g)
    return sorted(str(p) for p in seen)


def scan_files(wildcards):
    """A scan's mesh, its meta.yaml, the files the mesh reads (an OBJ's MTL and texture)
    and, when meta.yaml names one, the set-up's dress-form scan (its meta.yaml and mesh)."""
    scan_dir = Path(f"{RAW}/{wildcards.scan}")
    meta = load_meta(scan_dir)
    mesh = scan_mesh_path(scan_dir, meta)
    companions = [str(p) for p in mesh_companions(mesh)]
    if meta.get("dress_form"):
        form = scan_dir / meta["dress_form"]
        companions += [str(form / "meta.yaml"), str(scan_mesh_path(form))]
    return {"ply": str(mesh), "meta": str(scan_dir / "meta.yaml"), "companions": companions}


def body_params(wildcards):
    return next(b for b in config["bodies"] if b["name"] == wildcards.body)


def scan_row(wildcards):
    return next(r for r in SCANS if r["id"] == wildcards.scan)


def scan_body(wildcards):
    row = scan_row(wildcards)
    return {k: row[k] for k in BODY_FIELDS if row.get(k) is not None}


def template_dir(wildcards, input):
    """The template's directory, as the rule's own template input gives it."""
    return str(Path(input.template).parent)
