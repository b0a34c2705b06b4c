"""The package stands alone: installed (not editable) into a fresh venv, run outside the
checkout, `kimono-pipeline` validates a config, processes scans, builds a library, fits,
corrects the texture and serves the try-on page with its three.js, from package data."""

import json
import os
import shutil
import socket
import subprocess
import sys
import sysconfig
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
import yaml

from kimono_pipeline.io import write_ply

ROOT = Path(__file__).resolve().parents[1]
SCANS = ("base_9AR", "S_7AR", "L_11AR")  # the base and two targets either side of it


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """A venv with the package installed from a copy of the checkout (no editable
    install, no repo on sys.path); its dependencies are this environment's, reached
    through a .pth file (pip fetches only the build backend, setuptools)."""
    tmp = tmp_path_factory.mktemp("install")
    src = tmp / "src"
    src.mkdir()
    files = subprocess.run(
        ["git", "ls-files", "-co", "--exclude-standard", "pyproject.toml", "README.md", "kimono_pipeline"],
        cwd=ROOT, capture_output=True, text=True, check=True,
    ).stdout.split()  # fmt: skip
    for f in files:
        (src / f).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / f, src / f)
    venv = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    site = Path(
        subprocess.run(
            [str(venv / "bin/python"), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            capture_output=True, text=True, check=True,
        ).stdout.strip()
    )  # fmt: skip
    (site / "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run(
        [str(venv / "bin/python"), "-m", "pip", "install", "-q", "--no-deps", str(src)],
        check=True,
    )  # fmt: skip
    shutil.rmtree(src)  # nothing may be read from the copy any more
    work = tmp / "work"
    raw = work / "raw"
    raw.mkdir(parents=True)
    for d in (*SCANS, "template"):
        (raw / d).symlink_to(ROOT / "raw_scans" / d)
    rows = (ROOT / "raw_scans/manifest.tsv").read_text().splitlines()
    keep = [rows[0]] + [r for r in rows[1:] if r.split("\t")[0] in SCANS]
    (raw / "manifest.tsv").write_text("\n".join(keep) + "\n")
    cfg = yaml.safe_load((ROOT / "config.yaml").read_text())
    cfg["manifest"] = str(raw / "manifest.tsv")
    cfg["template"] = str(raw / "template")
    (work / "config.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False, allow_unicode=True))
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["PATH"] = f"{venv / 'bin'}:{env['PATH']}"
    return {"venv": venv, "work": work, "env": env}


def _cli(installed, *args, check=True):
    """The installed console script, run in the work directory outside the checkout."""
    r = subprocess.run(
        [str(installed["venv"] / "bin/kimono-pipeline"), "--quiet", *args],
        cwd=installed["work"], env=installed["env"], capture_output=True, text=True,
    )  # fmt: skip
    if check:
        assert r.returncode == 0, r.stderr
    return r


def test_the_installed_package_is_the_copy_not_the_checkout(installed):
    r = subprocess.run(
        [str(installed["venv"] / "bin/python"), "-c",
         "import kimono_pipeline, kimono_pipeline.config as c; print(kimono_pipeline.__file__); "
         "print(c.SCHEMA_DIR)"],
        cwd=installed["work"], env=installed["env"], capture_output=True, text=True, check=True,
    )  # fmt: skip
    pkg, schemas = r.stdout.split()
    assert str(installed["venv"]) in pkg and str(ROOT) not in pkg
    assert (Path(schemas) / "config.schema.yaml").is_file() and str(installed["venv"]) in schemas


def test_validate_from_the_installed_schemas(installed):
    r = _cli(installed, "validate", "--config", "config.yaml")
    assert r.stdout.startswith("ok: 3 scans, 6 bodies"), r.stdout
    bad = yaml.safe_load((installed["work"] / "config.yaml").read_text())
    bad["fit"]["screening"] = "lots"
    (installed["work"] / "bad.yaml").write_text(yaml.safe_dump(bad))
    r = _cli(installed, "validate", "--config", "bad.yaml", check=False)
    assert r.returncode == 2
    assert "bad.yaml" in r.stderr and "screening" in r.stderr, r.stderr


def test_process_fit_texture_and_serve_from_the_install(installed):
    work = installed["work"]
    # one scan through every scan stage of the installed CLI; the library's two
    # targets are their true correspondences (test data: this test is about the install)
    _cli(installed, "process-scan", "--scan", "raw/base_9AR", "--template", "raw/template",
         "--config", "config.yaml", "--out", "p")  # fmt: skip
    cor = work / "corresponded"
    cor.mkdir()
    shutil.copy(work / "p/corresponded.ply", cor / "base_9AR.ply")
    shutil.copy(work / "p/correspond.json", cor / "base_9AR.json")
    F = np.load(ROOT / "raw_scans/template/template.npz")["F"]
    for s in SCANS[1:]:
        write_ply(cor / f"{s}.ply", np.load(ROOT / "raw_scans" / s / "truth/correspondence.npy"), F)
        (cor / f"{s}.json").write_text(
            json.dumps({"scan_to_template_cm": {"mean": 0.0}, "surface_distance_cm": {"mean": 0.0}})
        )
    _cli(
        installed,
        "build-library",
        "--config",
        "config.yaml",
        "--corresponded",
        "corresponded",
        "--out",
        "lib",
    )
    lib = np.load(work / "lib/library.npz")
    assert [str(t) for t in lib["target_names"]] == ["S_7AR", "L_11AR"]

    body = ["--height", "156", "--bust", "82", "--waist", "63", "--hip", "90"]
    _cli(installed, "fit", "--library", "lib/library.npz", "--config", "config.yaml", *body, "--out", "fit")
    fit = json.loads((work / "fit/fit.json").read_text())
    assert fit["rel_error_max"] < 0.01, fit["rel_error_max"]
    _cli(
        installed, "correct-texture", "--fitted", "fit/kimono.ply", "--library", "lib/library.npz",
        "--config", "config.yaml", *body, "--out", "tex",
    )  # fmt: skip
    metrics = json.loads((work / "tex/metrics.json").read_text())
    assert metrics["written"] == "cloth" and metrics["cloth"]["flipped"] == 0
    assert metrics["cloth"]["stretch_dev_p95"] < 0.02

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = subprocess.Popen(
        [str(installed["venv"] / "bin/kimono-pipeline"), "--quiet", "serve", "--library", "lib/library.npz",
         "--config", "config.yaml", "--port", str(port)],
        cwd=work, env=installed["env"], stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        base = f"http://127.0.0.1:{port}"
        for _ in range(300):
            try:
                with urllib.request.urlopen(f"{base}/api/limits", timeout=1) as r:
                    limits = json.load(r)
                break
            except OSError:
                assert server.poll() is None, server.stderr.read()
                time.sleep(0.2)
        assert "height" in json.dumps(limits)
        with urllib.request.urlopen(f"{base}/", timeout=5) as r:
            page = r.read().decode()
        assert "/vendor/three/build/three.module.js" in page
        for f in ("build/three.module.js", "build/three.core.js", "examples/jsm/loaders/GLTFLoader.js"):
            with urllib.request.urlopen(f"{base}/vendor/three/{f}", timeout=5) as r:
                assert r.status == 200 and len(r.read()) > 10_000, f
        body_json = json.dumps({"height": 156, "bust": 82, "waist": 63, "hip": 90}).encode()
        req = urllib.request.Request(
            f"{base}/api/tryon", data=body_json, headers={"Content-Type": "application/json"}
        )
        with urllib.request.urlopen(req, timeout=30) as r:
            glb = r.read()
        assert glb[:4] == b"glTF"
    finally:
        server.terminate()
        server.wait(timeout=10)
