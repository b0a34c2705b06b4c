"""Each shipped scan re-saved as other scanners write it, processed, against its truth (issue 28, item 7).

Run: PYTHONPATH=. .venv/bin/python benchmarks/scan_variants.py [--scans base_9AR,petite_7AP,tall_9AT | --all]
     [--cases ply,obj_texture,...]

Per scan, every case of ``tests/scan_variants.py``'s ``write_case`` (formats: ``ply``
as shipped, ``ply_ascii``, ``obj_texture`` (OBJ + MTL + PNG atlas, colours only in the
texture), ``glb`` (vertex colours, metres), ``stl`` (no colours), ``metres``; axes:
``z_up`` and ``minus_x_up`` with and without ``up:`` in meta.yaml; ``no_colours``,
``turntable_and_box``, ``sleeve_hole_30cm``, ``dense_1M``) is written as a scan
directory and processed: clean -> register -> correspond through the stages' ``run()``
with config.yaml's settings and meta.yaml's body, as ``kimono-pipeline process-scan
--config config.yaml``. ``dense_1M`` runs that command in a subprocess, timed whole
(imports included), with its peak resident memory (``os.wait4``).

For each: accepted or refused (with the message), the correspondence error against the
truth (mm, mean and p95, truth carried through the true pose and the registration as
benchmarks/correspond_report.py does), the mean's difference to the same scan as
shipped, and the seconds. The issue's figures: every case accepted (without ``up:``
the axis found, or a refusal asking for ``up:``), the mean within 1 mm of the shipped
scan's, p95 <= 8 mm, a 1M-vertex scan in <= 60 s and <= 2 GB. ``ok`` says whether a
case meets them; the summary's ``name: value`` lines are kept by
benchmarks/save_figures.py (figure ``scan_variants``).
"""

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from kimono_pipeline.config import load_manifest  # noqa: E402
from tests.scan_variants import CASES, process, truth_error, write_case  # noqa: E402

RAW = Path("raw_scans")
DEFAULT_SCANS = ("base_9AR", "petite_7AP", "tall_9AT")
MAX_DIFF_MM, MAX_P95_MM, MAX_DENSE_S, MAX_DENSE_MB = 1.0, 8.0, 60.0, 2048.0


def process_in_subprocess(scan_dir: Path, out: Path) -> dict:
    """``kimono-pipeline process-scan --config config.yaml`` in a child process, under
    ``/usr/bin/time -v``: its figures as :func:`tests.scan_variants.process`, with the whole
    process's seconds (imports included) and ``peak_rss_mb`` (its maximum resident set)."""
    code = "import sys; from kimono_pipeline.cli import main; sys.exit(main())"
    usage = out.parent / f"{out.name}.time"
    cmd = ["/usr/bin/time", "-v", "-o", str(usage), sys.executable, "-c", code]
    cmd += ["--quiet", "process-scan", "--config", "config.yaml", "--scan", str(scan_dir), "--out", str(out)]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    t0 = time.perf_counter()
    p = subprocess.run(cmd, env=env, capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    text = usage.read_text()
    rss = float(re.search(r"Maximum resident set size \(kbytes\): (\d+)", text).group(1)) / 1024.0
    cpu = sum(float(re.search(rf"{k} time \(seconds\): ([\d.]+)", text).group(1)) for k in ("User", "System"))
    res = {"accepted": False, "message": "", "stage": None, "mean_mm": None, "p95_mm": None}
    res.update(seconds=seconds, cpu_seconds=cpu, peak_rss_mb=rss)
    if p.returncode or not (out / "corresponded.ply").is_file():
        res["message"] = " ".join((p.stderr.strip().splitlines() or ["(no message)"])[-1].split())
        return res
    rfig = json.loads((out / "register.json").read_text())
    e = truth_error(scan_dir, out / "corresponded.ply", rfig)
    res.update(accepted=True, mean_mm=float(e.mean()), p95_mm=float(np.percentile(e, 95)))
    res.update(up=rfig["up"], up_source=rfig["up_source"])
    return res


def verdict(case: str, r: dict, shipped_mean: float | None) -> bool:
    """Whether a case meets the issue's figures."""
    if not r["accepted"]:  # without up: a refusal asking for it is an answer too
        return case.endswith("_no_up") and "up:" in r["message"]
    ok = r["p95_mm"] <= MAX_P95_MM
    if shipped_mean is not None:
        ok &= abs(r["mean_mm"] - shipped_mean) <= MAX_DIFF_MM
    if case == "dense_1M":
        ok &= r["seconds"] <= MAX_DENSE_S and (r.get("peak_rss_mb") or 0.0) <= MAX_DENSE_MB
    return bool(ok)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scans", default=",".join(DEFAULT_SCANS), help="comma-separated scan ids")
    ap.add_argument("--all", action="store_true", help="every scan of the manifest")
    ap.add_argument("--cases", default=",".join(CASES), help=f"comma-separated, of {','.join(CASES)}")
    a = ap.parse_args()
    scans = [r["id"] for r in load_manifest(RAW / "manifest.tsv")] if a.all else a.scans.split(",")
    cases = a.cases.split(",")
    unknown = sorted(set(cases) - set(CASES))
    if unknown:
        raise SystemExit(f"unknown case(s) {unknown}; expected some of {CASES}")
    if "ply" in cases:  # the shipped scan first: the others are compared with it
        cases = ["ply"] + [c for c in cases if c != "ply"]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for sid in scans:
            shipped = None
            for case in cases:
                d = write_case(case, RAW / sid, tmp / sid / case)
                work = tmp / sid / f"{case}_out"
                if case == "dense_1M":
                    r = process_in_subprocess(d, work)
                else:
                    r = process(d, work)
                if case == "ply" and r["accepted"]:
                    shipped = r["mean_mm"]
                diff = None if (shipped is None or not r["accepted"]) else r["mean_mm"] - shipped
                r.update(scan=sid, case=case, diff_mm=diff, ok=verdict(case, r, shipped))
                rows.append(r)
                print(line(r), flush=True)
                if case != "ply":
                    _rmtree(d)
                _rmtree(work)
    print()
    print_table(rows)
    summary(rows)


def _rmtree(path: Path) -> None:
    shutil.rmtree(path, ignore_errors=True)


def _f(x, fmt=".2f", none="-"):
    return none if x is None else format(x, fmt)


def line(r: dict) -> str:
    s = f"{r['scan']:11s} {r['case']:19s} "
    if r["accepted"]:
        s += f"accepted  mean {r['mean_mm']:5.2f} p95 {r['p95_mm']:5.2f} mm"
        s += f"  diff {_f(r['diff_mm'], '+.2f')} mm"
    else:
        s += f"refused ({r['stage'] or 'process-scan'}): {r['message']}"
    s += f"  {r['seconds']:5.1f} s"
    if r.get("peak_rss_mb") is not None:
        s += f" ({r['cpu_seconds']:.1f} s of CPU)  peak RSS {r['peak_rss_mb']:.0f} MB"
    if r.get("up_source"):
        s += f"  up {r['up']} ({r['up_source']})"
    return s + ("" if r["ok"] else "  FAILS the figures")


def print_table(rows: list) -> None:
    print("| scan | case | result | mean mm | p95 mm | diff to shipped mm | s | peak RSS MB | ok |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        res = "accepted" if r["accepted"] else f"refused: {r['message'][:160]}"
        print(
            f"| {r['scan']} | {r['case']} | {res} | {_f(r['mean_mm'])} | {_f(r['p95_mm'])} |"
            f" {_f(r['diff_mm'], '+.2f')} | {r['seconds']:.1f} | {_f(r.get('peak_rss_mb'), '.0f')} |"
            f" {'yes' if r['ok'] else 'NO'} |"
        )


def summary(rows: list) -> None:
    acc = [r for r in rows if r["accepted"]]
    diffs = [r["diff_mm"] for r in acc if r["diff_mm"] is not None]
    dense = [r for r in rows if r["case"] == "dense_1M"]
    figures = {
        "cases_total": len(rows),
        "cases_accepted": len(acc),
        "cases_meeting_figures": sum(r["ok"] for r in rows),
        "worst_mean_difference_mm": max(diffs) if diffs else None,
        "worst_p95_mm": max(r["p95_mm"] for r in acc) if acc else None,
        "dense_seconds_max": max(r["seconds"] for r in dense) if dense else None,
        "dense_cpu_seconds_max": max(r["cpu_seconds"] for r in dense) if dense else None,
        "dense_peak_rss_mb_max": max((r["peak_rss_mb"] or 0.0) for r in dense) if dense else None,
    }
    print()
    for r in rows:
        if not r["ok"]:
            print(f"fails the figures: {r['scan']} {r['case']}")
    for k, v in figures.items():
        if v is not None:
            print(f"{k}: {v:.2f}" if isinstance(v, float) else f"{k}: {v}")


if __name__ == "__main__":
    main()
