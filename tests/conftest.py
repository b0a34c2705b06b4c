import logging
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from kimono_pipeline.cli import main as cli_main
from kimono_pipeline.synthetic.synth import BODY_KEYS, kimono_for

ROOT = Path(__file__).resolve().parents[1]
RAW = ROOT / "raw_scans"
CFG = yaml.safe_load((ROOT / "config.yaml").read_text())
#: the workflow's small dataset (snakemake-workflows' .test/) and how the tests run it
TEST = ROOT / ".test"
SNAKEMAKE = [sys.executable, "-m", "snakemake", "--directory", ".test"]
#: what a run in .test/ leaves there (git ignores them), not copied with it
_RUN_FILES = ("results", "logs", ".snakemake", "rule_benchmarks", "report.html")

#: The scans whose generated garments (in perfect correspondence) make the truth library.
LIBRARY_IDS = ("petite_7AP", "S_narrow", "short_wide", "M_long_arm", "LL_15AR", "tall_slim", "tall_9AT")
#: Inside the range of LIBRARY_IDS, and unlike any of them.
FRESH = {"height": 157.0, "bust": 84.0, "waist": 65.0, "hip": 92.0, "yuki": 65.0}

#: Seven bodies from petite (148 cm) to tall (168 cm): the generator's test set.
SEVEN_BODIES = [
    {"height": 148, "bust": 80, "waist": 61, "hip": 87, "yuki": 61},
    {"height": 153, "bust": 80, "waist": 61, "hip": 89, "yuki": 63},
    {"height": 155, "bust": 78, "waist": 60, "hip": 86, "yuki": 64},
    {"height": 158, "bust": 83, "waist": 64, "hip": 91, "yuki": 65},
    {"height": 160, "bust": 86, "waist": 67, "hip": 93, "yuki": 66},
    {"height": 166, "bust": 80, "waist": 62, "hip": 88, "yuki": 68},
    {"height": 168, "bust": 85, "waist": 66, "hip": 93, "yuki": 69},
]


@pytest.fixture(scope="session")
def template_spec():
    from kimono_pipeline.synthetic.synth import template_spec as ts

    return ts()


@pytest.fixture(scope="session")
def kimono_of(template_spec):
    """``kimono_of(body)``: the virtual tailor's garment for a body (``kimono_for`` of
    its measurements), made once per body for the session, so the fixtures below
    share the garments of the bodies they have in common. Shared: read, never change."""
    made = {}

    def get(body):
        key = tuple((k, float(body[k])) for k in BODY_KEYS if body.get(k) is not None)
        if key not in made:
            made[key] = kimono_for(body, template_spec)
        return made[key]

    return get


@pytest.fixture(scope="session")
def seven_kimono(kimono_of):
    return [kimono_of(b) for b in SEVEN_BODIES]


def _truth_library(rows: bool):
    from kimono_pipeline.io import load_template
    from kimono_pipeline.library import build as library
    from kimono_pipeline.library import edge_sets as es
    from kimono_pipeline.library import parts
    from kimono_pipeline.synthetic.synth import BASE, TARGETS
    from kimono_pipeline.tailoring.sizing import body_dimensions

    t = load_template(ROOT / "raw_scans" / "template")
    fp, names, seams = parts.build_parts(t["V"], t["F"], t["face_part"], t["part_names"], CFG["parts"])
    definitions = {k[len("edges_") :]: v for k, v in t.items() if k.startswith("edges_")}
    sets = es.build_edge_sets(
        t["V"], t["F"], definitions, fp, names, {p: CFG["parts"][p]["dimensions"] for p in names}
    )
    bodies = [BASE] + [b for b in TARGETS if b["id"] in LIBRARY_IDS]
    # the generator's garments in the template's topology are the shipped scans' true
    # correspondences (float32 cm: 7.6e-6 cm from kimono_for's on base_9AR; make-raw-scans writes them)
    shapes = [
        np.load(ROOT / "raw_scans" / b["id"] / "truth" / "correspondence.npy").astype(float) for b in bodies
    ]
    dims = None
    if rows:
        dims = {b["id"]: body_dimensions(b) for b in bodies}
        dims["base"] = dims[BASE["id"]]
    lib = library.build_library(
        shapes[0],
        [(b["id"], V) for b, V in zip(bodies[1:], shapes[1:], strict=True)],
        t,
        {"face_part": fp, "part_names": names, "seams": seams},
        sets,
        dims=dims,
    )
    lib["body_fields"] = np.array(library.BODY_FIELDS)
    lib["body_measurements"] = np.array([[b[k] for k in library.BODY_FIELDS] for b in bodies])
    lib["shape_names"] = np.array([b["id"] for b in bodies])
    return lib


@pytest.fixture(scope="session")
def truth_library(kimono_of):
    """A library of the virtual tailor's own garments for base + LIBRARY_IDS (perfect
    correspondence), and the tailor's garment for FRESH: (library arrays, Kimono)."""
    return _truth_library(rows=False), kimono_of(FRESH)


@pytest.fixture(scope="session")
def truth_library_rows():
    """The same library with every garment moved to the template's rows by its
    body's key rows, as the workflow builds it (library arrays)."""
    return _truth_library(rows=True)


@pytest.fixture(scope="session")
def base_9AR_processed(tmp_path_factory):
    """``kimono-pipeline process-scan`` of the shipped base_9AR with the package's
    settings (no --config): the directory of its clean.ply/.json, registered.ply,
    register.json, corresponded.ply and correspond.json, made once for every test
    that starts from the base scan cleaned, registered or corresponded."""
    out = tmp_path_factory.mktemp("base_9AR_processed") / "out"
    logger = logging.getLogger("kimono_pipeline")
    handlers, level, propagate = logger.handlers[:], logger.level, logger.propagate
    try:
        argv = ["--quiet", "process-scan", "--template", RAW / "template", "--scan", RAW / "base_9AR"]
        assert cli_main([str(a) for a in [*argv, "--out", out]]) == 0
    finally:
        logger.handlers[:] = handlers
        logger.setLevel(level)
        logger.propagate = propagate
    return out


@pytest.fixture
def cli(capfd, monkeypatch):
    """The command line in this process: ``cli(argv) -> (exit status, stdout, stderr)``
    of ``kimono_pipeline.cli.main`` run in the repository, as ``kimono-pipeline
    *argv`` would be (argparse's exits give their status). The output is captured at
    the file descriptors, so what a library prints there is seen too. The CLI's
    progress handler is taken off its logger afterwards."""
    logger = logging.getLogger("kimono_pipeline")
    handlers, level, propagate = logger.handlers[:], logger.level, logger.propagate
    monkeypatch.chdir(ROOT)

    def run(argv):
        capfd.readouterr()
        try:
            code = cli_main([str(a) for a in argv])
        except SystemExit as exc:
            code = exc.code
        out, err = capfd.readouterr()
        return code, out, err

    yield run
    logger.handlers[:] = handlers
    logger.setLevel(level)
    logger.propagate = propagate


def copy_workflow(w: Path) -> Path:
    """The workflow and the package copied into ``w``, with .test/ (its scans linked to
    the shipped raw_scans, not copied): run it there as ``SNAKEMAKE`` from ``w``."""
    skip = shutil.ignore_patterns("__pycache__", "node_modules")
    for name in ("Snakefile", "workflow", "kimono_pipeline", "benchmarks/figures"):
        src = ROOT / name
        (shutil.copytree(src, w / name, ignore=skip) if src.is_dir() else shutil.copy(src, w / name))
    shutil.copytree(TEST, w / ".test", symlinks=True, ignore=shutil.ignore_patterns(*_RUN_FILES))
    (w / "raw_scans").symlink_to(RAW, target_is_directory=True)
    return w


#: test_workflow.py's two runs of the workflow from nothing, each in a copy of its own:
#: "main" on two cores (the copy its tests then work in) and "one_core" on one (the last
#: test compares their outputs). Each starts as soon as the tests are collected, when a
#: test that needs it is among them, and runs beside the tests before the workflow's
#: (most of them one Python thread): name -> (copy, process, its output file).
_RUNS: dict = {}
RUN_CORES = {"main": 2, "one_core": 1}
ONE_CORE_TEST = "test_regenerating_on_one_core_is_byte_identical"
#: the workflow tests that need no run (the others need the main one)
NO_RUN_TESTS = ("test_the_small_dataset_is_the_shipped_config_and_scans",)


def _start_run(tmp_path_factory, name: str):
    if name not in _RUNS:
        w = copy_workflow(tmp_path_factory.mktemp(f"wf_{name}"))
        out = w / "snakemake.out"
        with open(out, "w") as f:
            cmd = [*SNAKEMAKE, "--cores", str(RUN_CORES[name])]
            proc = subprocess.Popen(cmd, cwd=w, stdout=f, stderr=subprocess.STDOUT, start_new_session=True)
        _RUNS[name] = (w, proc, out)
    return _RUNS[name]


def pytest_collection_finish(session):
    if session.config.option.collectonly:
        return
    workflow = [item for item in session.items if item.get_closest_marker("workflow")]
    names = [getattr(item, "originalname", item.name) for item in workflow]
    factory = session.config._tmp_path_factory  # the tmp_path_factory fixture's
    if ONE_CORE_TEST in names:
        _start_run(factory, "one_core")
    if any(n not in NO_RUN_TESTS for n in names):
        _start_run(factory, "main")


def pytest_sessionfinish(session):
    for _, proc, _ in _RUNS.values():  # a run cut short (-x, ^C): it and its jobs
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    _RUNS.clear()


@pytest.fixture(scope="session")
def workflow_run(tmp_path_factory):
    """``workflow_run(name)``: (copy, process, output file) of one of the two runs
    (started at collection, or now)."""
    return lambda name: _start_run(tmp_path_factory, name)
