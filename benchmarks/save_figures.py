"""Run the benchmark and truth-comparison scripts and keep what they print.

Run after the main job: .venv/bin/python benchmarks/save_figures.py [NAME ...]
(the others take about 15 minutes on 2 cores, scan_variants about 12 more).

Each script's standard output is kept whole in ``benchmarks/figures/<NAME>.json``
with its ``name: value`` lines parsed, the command that made it, the commit and the
date. The report rule (``results/report/index.html``) shows these files; they are
committed, so the report of a run shows the figures measured on the code of that
commit without rerunning minutes of benchmarks inside the workflow. The pipeline
never reads ground truth; only these scripts do.
"""

from __future__ import annotations

import datetime
import json
import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks/figures"

#: name -> (script, arguments, what it compares)
SCRIPTS = {
    "run_all": ("run_all.py", [], "headline timings and memory (issue 7)"),
    "register": ("register_report.py", [], "clean and register against the true pose (issue 28)"),
    "correspond": ("correspond_report.py", [], "scan processing against the scanner's truth (issue 3)"),
    "fit": ("fit_report.py", [], "fitting against the virtual tailor's garments (issue 5)"),
    "fit_truth_library": (
        "fit_report.py",
        ["--truth-library"],
        "fitting with perfect correspondences: the fit's own error (issue 5)",
    ),
    "texture": ("texture_report.py", [], "UV correction against the true UVs (issue 6)"),
    "uv_floor": ("uv_floor.py", [], "the least stretch and shear any UV map of the garments has (issue 6)"),
    "serve": ("serve_latency.py", [], "try-on latency in headless chromium (issue 8)"),
    "scan_variants": (
        "scan_variants.py",
        [],
        "three shipped scans in every format, axis, colour, clutter, occlusion, density and scanner"
        " profile (issue 28)",
    ),
}
FIGURE = re.compile(r"^\s*([A-Za-z_][\w]*): (-?[\d.]+)\b", flags=re.M)


def parse_figures(text: str) -> dict[str, float]:
    """Every ``name: value`` line of ``text`` (later lines win), as floats."""
    return {k: float(v) for k, v in FIGURE.findall(text)}


def code_version() -> str:
    """The commit of the measured code, with a mark when the package, workflow or
    benchmark scripts differ from it (the figure files themselves do not count)."""
    git = ["git", "-C", str(ROOT)]
    commit = subprocess.run(
        [*git, "rev-parse", "--short", "HEAD"], capture_output=True, text=True
    ).stdout.strip()
    changed = subprocess.run(
        [*git, "status", "--porcelain", "--untracked-files=no", "--", "kimono_pipeline", "workflow",
         "benchmarks", ":(exclude)benchmarks/figures"],
        capture_output=True, text=True,
    ).stdout.strip()  # fmt: skip
    return commit + (" + uncommitted changes" if changed else "")


def save(name: str) -> Path:
    script, args, about = SCRIPTS[name]
    cmd = [sys.executable, str(ROOT / "benchmarks" / script), *args]
    commit = code_version()  # before the run: what is measured
    r = subprocess.run(
        cmd, cwd=ROOT, capture_output=True, text=True, env={**os.environ, "PYTHONHASHSEED": "0"}
    )
    if r.returncode:
        raise SystemExit(f"benchmarks/{script} failed (exit {r.returncode}):\n{r.stderr[-3000:]}")
    record = {
        "name": name,
        "about": about,
        "command": f".venv/bin/python benchmarks/{script} {' '.join(args)}".strip(),
        "commit": commit,
        "date": datetime.date.today().isoformat(),
        "figures": parse_figures(r.stdout),
        "stdout": r.stdout,
    }
    OUT.mkdir(exist_ok=True)
    path = OUT / f"{name}.json"
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(record, indent=1, ensure_ascii=False) + "\n")
    tmp.replace(path)
    return path


def main(argv=None) -> None:
    names = (argv if argv is not None else sys.argv[1:]) or list(SCRIPTS)
    unknown = sorted(set(names) - set(SCRIPTS))
    if unknown:
        raise SystemExit(f"save_figures: unknown name(s) {unknown}; expected some of {sorted(SCRIPTS)}")
    for name in names:
        print(f"{name}: {save(name).relative_to(ROOT)}", flush=True)


if __name__ == "__main__":
    main()
