"""clean, register, correspond on harder variants of shipped scans, against their truth.

Run: PYTHONPATH=. .venv/bin/python benchmarks/clean_shape_report.py [--only base_9AR,petite_7AP,tall_9AT]

Variants (tests/scan_variants.py): ``shipped`` (as shipped, colours), ``no colours``,
``no colours + turntable + stray box``. Per scan and variant: the correspondence error
against the truth as benchmarks/correspond_report.py computes it (mean and p95, mm), the
registration's height error (how far up the registration carries the true surface, mm,
mean over its vertices), the share of cleaned vertices more than 1 cm from the true
surface (what clean left of the dress form, floor, objects) and clean.json's removals.
"""

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np
import trimesh
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from correspond_report import corresponder, errors, truth_in_registered_frame  # noqa: E402

from kimono_pipeline.config import load_manifest  # noqa: E402
from kimono_pipeline.scan.clean import run as clean  # noqa: E402
from kimono_pipeline.scan.register import run as register  # noqa: E402
from kimono_pipeline.tailoring.sizing import body_dimensions, sizing_options  # noqa: E402
from tests.scan_variants import write_variant  # noqa: E402

RAW = Path("raw_scans")
VARIANTS = {
    "shipped": None,
    "no colours": {"colors": False, "floor": False, "stray": False},
    "no colours + turntable + stray box": {"colors": False, "floor": True, "stray": True},
}


def far_from_truth(scan_dir: Path, ply: Path, tol_cm: float = 1.0) -> float:
    """Share of a cleaned scan's vertices farther than ``tol_cm`` from the true kimono surface."""
    import open3d as o3d

    m = trimesh.load(ply, process=False)
    inv = np.linalg.inv(np.array(json.loads((scan_dir / "truth" / "pose.json").read_text())["matrix"]))
    V = np.asarray(m.vertices) @ inv[:3, :3].T + inv[:3, 3]
    t = trimesh.load(scan_dir / "truth" / "kimono_surface.ply", process=False)
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(np.asarray(t.vertices, np.float32)), o3d.core.Tensor(np.asarray(t.faces, np.uint32))
    )
    d = scene.compute_distance(o3d.core.Tensor(V.astype(np.float32))).numpy()
    return float((d > tol_cm).mean())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", default="base_9AR,petite_7AP,tall_9AT")
    ap.add_argument("--variants", default=",".join(VARIANTS))
    a = ap.parse_args()
    _, _, edges, co = corresponder()
    sizing = sizing_options(yaml.safe_load(Path("config.yaml").read_text())["sizing"])
    clean_settings = yaml.safe_load(Path("config.yaml").read_text())["clean"]
    rows = {r["id"]: r for r in load_manifest(RAW / "manifest.tsv")}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for sid in a.only.split(","):
            for name in a.variants.split(","):
                opts = VARIANTS[name]
                d = RAW / sid if opts is None else write_variant(RAW / sid, tmp / f"{sid}_v", **opts)
                cfig = clean(d, tmp / "c.ply", tmp / "c.json", **clean_settings)
                far = far_from_truth(d, tmp / "c.ply")
                line = f"{sid:11s} {name:36s} far from truth {100 * far:5.2f}% of {cfig['vertices_out']}"
                try:
                    rfig = register(d, RAW / "template", tmp / "r.ply", tmp / "r.json", ply=tmp / "c.ply")
                except Exception as exc:  # noqa: BLE001 (the report shows what failed)
                    print(f"{line}  register failed: {exc}", flush=True)
                    continue
                m = trimesh.load(tmp / "r.ply", process=False)
                V, F = np.asarray(m.vertices, float), np.asarray(m.faces)
                X, _ = co.fit(V, F, dims=body_dimensions(rows[sid], **sizing))
                true = truth_in_registered_frame(d, rfig)
                e, _ = errors(X, true, edges, json.loads((d / "truth" / "dimensions.json").read_text()))
                t0 = np.load(d / "truth" / "correspondence.npy").astype(float)
                height = 10.0 * float(np.mean(true[:, 1] - t0[:, 1]))
                removed = {k: v for k, v in cfig.items() if k.endswith("_removed")}
                print(
                    f"{line}  height {height:+5.1f} mm  correspondence mean {e.mean():5.2f}"
                    f" p95 {np.percentile(e, 95):5.2f} mm  removed {removed}",
                    flush=True,
                )


if __name__ == "__main__":
    main()
