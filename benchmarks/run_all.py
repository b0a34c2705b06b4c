"""Every headline figure of the pipeline, each printed as ``name: value``.

Run: .venv/bin/python benchmarks/run_all.py   (about 8 minutes on 2 cores)

- pipeline_cold_s: `snakemake --cores 2` on the shipped raw_scans and config.yaml in a
  fresh copy of the repository (nothing cached; goal <= 300 s);
- add_scan_s: the same copy after one more scanned size (a scan directory and its
  manifest row): only its jobs, the library and the bodies rerun (goal <= 90 s);
- job_peak_rss_mb: the largest resident memory of any job (Snakemake's benchmark files);
- correspond_s, correspond_error_mm, nricp_s, nricp_error_mm, nricp_speedup: our
  correspondence and trimesh's nricp_sumner on the same registered scan (S_7AR) and truth;
- fit_ms_median, fit_cli_s_median: benchmarks/fit_speed.py on the new library;
- texture_global_ms_median, texture_local_ms_median: the UV correction per body;
  texture_cloth_ms_median: the relaxation toward cloth after it (all in the workflow's jobs).
"""

import csv
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SNAKEMAKE = [sys.executable, "-m", "snakemake"]


def timed(cmd, cwd) -> float:
    t0 = time.perf_counter()
    r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    if r.returncode:
        raise SystemExit(f"{' '.join(map(str, cmd))} failed:\n{r.stderr[-2000:]}")
    return time.perf_counter() - t0


def figures(text: str) -> dict:
    return dict(re.findall(r"^(\w+): ([-\d.]+)", text, flags=re.M))


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for name in (
            "Snakefile",
            "config.yaml",
            "workflow",
            "kimono_pipeline",
            "raw_scans",
            "benchmarks/figures",
        ):
            src = ROOT / name
            if src.is_dir():
                shutil.copytree(src, work / name, ignore=shutil.ignore_patterns("__pycache__"))
            else:
                shutil.copy(src, work / name)
        print(f"pipeline_cold_s: {timed(SNAKEMAKE + ['--cores', '2'], work):.1f}", flush=True)
        shutil.copytree(
            work / "raw_scans/S_7AR", work / "raw_scans/S_7AR_again", ignore=shutil.ignore_patterns("truth")
        )
        with open(work / "raw_scans/manifest.tsv", "a") as f:
            f.write("S_7AR_again\ttarget\t153\t80\t61\t89\t63\tcopy of S_7AR\n")
        print(f"add_scan_s: {timed(SNAKEMAKE + ['--cores', '2'], work):.1f}", flush=True)
        rss = []
        for tsv in (work / "benchmarks/rule_benchmarks").rglob("*.tsv"):
            with open(tsv) as f:
                rss += [
                    float(row["max_rss"])
                    for row in csv.DictReader(f, delimiter="\t")
                    if row["max_rss"] != "-"
                ]
        print(f"job_peak_rss_mb: {max(rss):.0f}", flush=True)

        r = subprocess.run(
            [sys.executable, str(ROOT / "benchmarks/correspond_report.py"), "--nricp", "S_7AR", "--only", "S_7AR"],  # noqa: E501
            cwd=ROOT, capture_output=True, text=True, check=True,
        )  # fmt: skip
        own = re.search(r"own\s+([\d.]+) s\s+correspondence mean\s+([\d.]+)", r.stdout)
        peer = re.search(r"nricp_sumner\s+([\d.]+) s\s+correspondence mean\s+([\d.]+)", r.stdout)
        print(f"correspond_s: {float(own[1]):.1f}")
        print(f"correspond_error_mm: {float(own[2]):.2f}")
        print(f"nricp_s: {float(peer[1]):.1f}")
        print(f"nricp_error_mm: {float(peer[2]):.2f}")
        print(f"nricp_speedup: {float(peer[1]) / float(own[1]):.1f}", flush=True)

        lib = work / "results/library/library.npz"
        r = subprocess.run(
            [sys.executable, str(ROOT / "benchmarks/fit_speed.py"), "--library", str(lib), "--repeats", "20"],
            cwd=work, capture_output=True, text=True, check=True,
        )  # fmt: skip
        f = figures(r.stdout)
        print(f"fit_ms_median: {f['fit_ms_median']}")
        print(f"fit_cli_s_median: {f['cli_s_median']}", flush=True)

        import json

        ms = {"global": [], "local": [], "cloth": []}
        for m in sorted((work / "results/correct_texture").glob("*/metrics.json")):
            log = (work / "logs/correct_texture" / f"{m.parent.name}.log").read_text()
            found = re.search(r"ms (\{.*\})", log)
            for k, v in json.loads(found[1].replace("'", '"')).items():
                ms[k].append(v)
        print(f"texture_global_ms_median: {np.median(ms['global']):.1f}")
        print(f"texture_local_ms_median: {np.median(ms['local']):.1f}")
        if ms["cloth"]:
            print(f"texture_cloth_ms_median: {np.median(ms['cloth']):.1f}")


if __name__ == "__main__":
    main()
