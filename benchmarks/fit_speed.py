"""Speed of fitting one body with the library loaded, and of the fit CLI end to end.

Run after the main job: .venv/bin/python benchmarks/fit_speed.py [--repeats 50]

``fit_ms_median``: sizing, the weights of every part, the join (blended
weights, one mesh) and the final dimension correction, then every dimension
re-measured on the final mesh; median over the config.yaml bodies x repeats,
on a Fitter built once (what an interactive try-on keeps in memory). The
Fitter's one-off set-up is printed beside it. ``cli_s_median``:
``kimono-pipeline fit ... --out DIR`` as a new process (import, library load,
set-up, fit, PLY + glb + JSON written), median of 5. Targets (issue 5):
<= 20 ms and <= 2 s.
"""

import argparse
import subprocess
import sys
import tempfile
import time

import numpy as np
import yaml

from kimono_pipeline import fit as fm
from kimono_pipeline.io import load_library
from kimono_pipeline.mesh.measure import dimensions
from kimono_pipeline.tailoring.sizing import sizing_options


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--library", default="results/library/library.npz")
    ap.add_argument("--config", default="config.yaml")
    ap.add_argument("--repeats", type=int, default=50)
    a = ap.parse_args()
    cfg = yaml.safe_load(open(a.config))
    lib = load_library(a.library)
    pm = {p: cfg["parts"][p]["measurements"] for p in cfg["parts"]}
    sizing = sizing_options(cfg["sizing"])
    t0 = time.perf_counter()
    fitter = fm.Fitter(lib, pm, fm.settings_from_config(cfg["fit"]), sizing=sizing)
    setup = time.perf_counter() - t0
    edges = {d: lib[f"edges__{d}"] for d in fitter.dim_names}
    times = []
    for _ in range(a.repeats):
        for b in cfg["bodies"]:
            body = {k: v for k, v in b.items() if k != "name"}
            t0 = time.perf_counter()
            res, _ = fm.fit_body(fitter, body)
            dimensions(res["V"], edges)  # re-measured on the final mesh (fit() already does; counted twice)
            times.append(time.perf_counter() - t0)
    print(f"fitter_setup_ms: {1000 * setup:.0f}")
    print(f"fit_ms_median: {1000 * np.median(times):.2f}")
    print(f"fit_ms_p95: {1000 * np.percentile(times, 95):.2f}")
    cli = []
    for _ in range(5):
        with tempfile.TemporaryDirectory() as out:
            cmd = [
                sys.executable,
                "-m",
                "kimono_pipeline.cli",
                "fit",
                "--library",
                a.library,
                "--config",
                a.config,
            ]
            cmd += [
                "--height",
                "156",
                "--bust",
                "82",
                "--waist",
                "63",
                "--hip",
                "90",
                "--yuki",
                "64",
                "--out",
                out,
            ]
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True)
            cli.append(time.perf_counter() - t0)
    print(f"cli_s_median: {np.median(cli):.2f}")


if __name__ == "__main__":
    main()
