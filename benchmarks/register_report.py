"""clean_scan then register_scan (as the workflow runs them) on every shipped scan,
against its true pose.

Run: .venv/bin/python benchmarks/register_report.py
Prints per scan: time, fitness and inlier RMSE on the final pose, rotation error (deg),
the displacement of the true kimono surface after registration (cm) and its mean
offset along x, y, z (mm); then the means over the scans (issue 28, item 4: the
placement by the hem line and the back's symmetry).
"""

import json
import tempfile
import time
from pathlib import Path

import numpy as np

from kimono_pipeline.config import load_manifest
from kimono_pipeline.scan.clean import run as clean
from kimono_pipeline.scan.register import run

RAW = Path("raw_scans")
times, errs, axes = [], [], []
with tempfile.TemporaryDirectory() as tmp:
    for row in load_manifest(RAW / "manifest.tsv"):
        d = RAW / row["id"]
        cfig = clean(d, Path(tmp) / "c.ply", Path(tmp) / "c.json")
        t0 = time.perf_counter()
        fig = run(d, RAW / "template", Path(tmp) / "r.ply", Path(tmp) / "r.json", ply=Path(tmp) / "c.ply")
        times.append(time.perf_counter() - t0)
        pose = np.array(json.loads((d / "truth" / "pose.json").read_text())["matrix"])
        C = np.array(fig["matrix_scan_to_template"]) @ pose
        rot = np.degrees(np.arccos(np.clip((np.trace(C[:3, :3]) - 1) / 2, -1, 1)))
        true = np.load(d / "truth" / "correspondence.npy").astype(float)
        D = true @ C[:3, :3].T + C[:3, 3] - true
        err = np.linalg.norm(D, axis=1)
        errs.append(err.mean())
        axes.append(D.mean(axis=0))
        print(
            f"{row['id']:12s} {times[-1]:.1f}s fitness {fig['fitness']:.3f} "
            f"rmse {fig['inlier_rmse_cm']:.2f} cm rot_err {rot:.2f} deg "
            f"surface_displacement mean {err.mean():.2f} max {err.max():.2f} cm "
            "(x y z " + " ".join(f"{10 * v:+.2f}" for v in D.mean(axis=0)) + " mm) "
            f"(clean: {cfig['mannequin_vertices_removed']} mannequin vertices, "
            f"{cfig['components_removed']} components, {cfig['holes_closed']} holes closed)"
        )
print(f"register_s_median: {np.median(times):.2f}")
print(f"surface_displacement_mean_mm: {10 * np.mean(errs):.2f}")
print(f"surface_displacement_worst_scan_mm: {10 * np.max(errs):.2f}")
for k, name in enumerate("xyz"):
    print(f"offset_{name}_mean_abs_mm: {10 * np.mean(np.abs(np.array(axes)[:, k])):.2f}")
