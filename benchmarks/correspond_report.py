"""process-scan (clean, register, correspond) on every shipped scan, against its truth.

Run: .venv/bin/python benchmarks/correspond_report.py [--nricp SCAN_ID]

Per scan: correspondence time, the per-vertex correspondence error (mm) against
truth/correspondence.npy carried into the registered frame by the true pose and
the registration (so the registration's own error does not count), the distance
of the corresponded vertices to the scan (mm), and the relative error of every
3D edge-set dimension against truth/dimensions.json. Targets (issue 3):
correspondence mean <= 3 mm, p95 <= 8 mm, surface distance mean <= 1 mm,
dimensions within 0.5 % mean and 1 % max, <= 20 s per scan, on every scan (the
summary says how many scans miss each). Under each scan, every dimension more
than 0.8 % off: its length error against the truth's correspondence and how much
of it the edge set's ends make by lying off their true places along the line
(the rest is the line's shape: wiggles, the offset off the surface).

``--nricp ID`` also runs trimesh.registration.nricp_sumner (default steps) on
the same registered scan and truth, from the same affine-free start (the
template), and prints both times and both errors.
"""

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import trimesh
import yaml

from kimono_pipeline.config import load_manifest
from kimono_pipeline.correspond.solver import Corresponder
from kimono_pipeline.mesh.measure import EDGE_SET_SCALE, UV_EDGE_SETS, dimensions
from kimono_pipeline.mesh.topology import edge_chains
from kimono_pipeline.scan.clean import run as clean
from kimono_pipeline.scan.register import run as register
from kimono_pipeline.tailoring.sizing import body_dimensions, sizing_options

RAW = Path("raw_scans")


def truth_in_registered_frame(scan_dir: Path, register_fig: dict) -> np.ndarray:
    pose = np.array(json.loads((scan_dir / "truth" / "pose.json").read_text())["matrix"])
    C = np.array(register_fig["matrix_scan_to_template"]) @ pose
    return np.load(scan_dir / "truth" / "correspondence.npy").astype(float) @ C[:3, :3].T + C[:3, 3]


def errors(X, true, edges, true_dims):
    e = np.linalg.norm(X - true, axis=1) * 10.0
    md = dimensions(X, edges)
    rel = {k: 100.0 * abs(md[k] / true_dims[k] - 1.0) for k in md}
    return e, rel


def ends_slide(X, true, edges) -> float:
    """How much of an edge set's length error (cm) its chains' ends make by
    lying off their true places along the chain (the true end tangents)."""
    slide = 0.0
    for c in edge_chains(edges):
        ta, tb = true[c[1]] - true[c[0]], true[c[-1]] - true[c[-2]]
        slide += (X[c[-1]] - true[c[-1]]) @ (tb / np.linalg.norm(tb))
        slide -= (X[c[0]] - true[c[0]]) @ (ta / np.linalg.norm(ta))
    return slide


def corresponder():
    """The base template's ``V``, ``F``, its 3D edge sets and a :class:`Corresponder` on it, with
    the same settings as correspond.run (each scan's sizing comes from its manifest row)."""
    with np.load(RAW / "template" / "template.npz") as t:
        TV, TF, fp, names = t["V"], t["F"], t["face_part"], [str(p) for p in t["part_names"]]
        uv = t["uv_corners"]
        edges = {k[6:]: t[k] for k in t.files if k.startswith("edges_") and k[6:] not in UV_EDGE_SETS}
        template_dims = json.loads(str(t["dims_json"]))
        centre_back = t["edges_kitake"]
    co = Corresponder(
        TV, TF, fp, names, uv, template_dims=template_dims, centre_back=centre_back, edge_sets=edges
    )
    return TV, TF, edges, co


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--nricp", default=None, help="scan id for the trimesh nricp_sumner comparison")
    ap.add_argument("--only", default=None, help="comma-separated scan ids")
    a = ap.parse_args()
    TV, TF, edges, co = corresponder()
    sizing = sizing_options(yaml.safe_load(Path("config.yaml").read_text())["sizing"])
    held = set(co.s.held_dimensions) if co.s.sized_stretch else set()
    rows_by_id = {r["id"]: r for r in load_manifest(RAW / "manifest.tsv")}
    rows, times = [], []
    ids = a.only.split(",") if a.only else [r["id"] for r in load_manifest(RAW / "manifest.tsv")]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for sid in ids:
            d = RAW / sid
            clean(d, tmp / "c.ply", tmp / "c.json")
            rfig = register(d, RAW / "template", tmp / "r.ply", tmp / "r.json", ply=tmp / "c.ply")
            m = trimesh.load(tmp / "r.ply", process=False)
            V, F = np.asarray(m.vertices, float), np.asarray(m.faces)
            t0 = time.perf_counter()
            X, fig = co.fit(V, F, dims=body_dimensions(rows_by_id[sid], **sizing))
            times.append(time.perf_counter() - t0)
            true = truth_in_registered_frame(d, rfig)
            true_dims = json.loads((d / "truth" / "dimensions.json").read_text())
            e, rel = errors(X, true, edges, true_dims)
            worst = max(rel, key=rel.get)
            surf = fig["surface_distance_cm"]["mean"] * 10.0
            free = [v for k, v in rel.items() if k not in held]
            rows.append(
                (e.mean(), np.percentile(e, 95), surf, np.mean(list(rel.values())), rel[worst])
                + (np.mean(free), max(free))
            )
            print(
                f"{sid:12s} {times[-1]:5.1f} s  correspondence mean {e.mean():5.2f}"
                f" p95 {np.percentile(e, 95):5.2f} max {e.max():5.1f} mm  surface {surf:.2f} mm"
                f"  dims mean {rows[-1][3]:.2f}% "
                f"max {rel[worst]:.2f}% ({worst})  openings {','.join(fig['openings_used'])}",
                flush=True,
            )
            for k in sorted(rel, key=lambda k: -rel[k]):
                if rel[k] > 0.8:  # where the error comes from: the ends along the chain, or its shape
                    scale = EDGE_SET_SCALE.get(k, 1.0)
                    err = 10.0 * (dimensions(X, {k: edges[k]})[k] - dimensions(true, {k: edges[k]})[k])
                    slide = 10.0 * scale * ends_slide(X, true, edges[k])
                    print(
                        f"  {k:12s} {rel[k]:5.2f}% off: length {err:+5.1f} mm against the truth's"
                        f" correspondence, {slide:+5.1f} of it from the ends along the line"
                    )
            if sid == a.nricp:
                nricp(TV, TF, V, F, true, edges, true_dims, times[-1], e, rel)
    r = np.array(rows)
    print(
        f"over {len(rows)} scans: correspondence mean {r[:, 0].mean():.2f} mm"
        f" (worst scan {r[:, 0].max():.2f}),"
        f" p95 {r[:, 1].mean():.2f} (worst {r[:, 1].max():.2f}), surface {r[:, 2].mean():.2f} mm"
        f" (worst {r[:, 2].max():.2f}), dims mean {r[:, 3].mean():.2f}% (worst {r[:, 3].max():.2f}),"
        f" max {r[:, 4].max():.2f}%; the {len(edges) - len(held)} dimensions not held"
        f" (held: {', '.join(sorted(held)) or 'none'}) mean {r[:, 5].mean():.2f}%"
        f" (worst {r[:, 5].max():.2f}), max {r[:, 6].max():.2f}%; time median {np.median(times):.1f} s"
    )
    # the issue asks every figure of every scan: how many scans miss each
    for label, col, limit in (
        ("correspondence mean > 3 mm", 0, 3.0),
        ("p95 > 8 mm", 1, 8.0),
        ("surface > 1 mm", 2, 1.0),
        ("dims mean > 0.5 %", 3, 0.5),
        ("dims max > 1 %", 4, 1.0),
        ("dims not held mean > 0.5 %", 5, 0.5),
        ("dims not held max > 1 %", 6, 1.0),
    ):
        print(f"scans with {label}: {int((r[:, col] > limit).sum())} of {len(rows)}")
    for name, value in (
        ("correspondence_mean_mm", r[:, 0].mean()),
        ("correspondence_p95_mm", r[:, 1].mean()),
        ("surface_mean_mm", r[:, 2].mean()),
        ("surface_mean_mm_worst_scan", r[:, 2].max()),
        ("dims_mean_pct", r[:, 3].mean()),
        ("dims_mean_pct_worst_scan", r[:, 3].max()),
        ("dims_max_pct", r[:, 4].max()),
        ("dims_not_held_mean_pct", r[:, 5].mean()),
        ("dims_not_held_max_pct", r[:, 6].max()),
        ("correspond_s_median", np.median(times)),
    ):
        print(f"{name}: {value:.2f}")


def nricp(TV, TF, V, F, true, edges, true_dims, own_s, own_e, own_rel):
    from trimesh.registration import nricp_sumner

    src = trimesh.Trimesh(TV.copy(), TF, process=False)
    tgt = trimesh.Trimesh(V.copy(), F, process=False)
    t0 = time.perf_counter()
    Xn = nricp_sumner(src, tgt)
    dt = time.perf_counter() - t0
    e, rel = errors(np.asarray(Xn), true, edges, true_dims)
    for name, s, ee, rr in (("own", own_s, own_e, own_rel), ("nricp_sumner", dt, e, rel)):
        print(
            f"  {name:13s} {s:6.1f} s  correspondence mean {ee.mean():5.2f}"
            f" p95 {np.percentile(ee, 95):5.2f} mm"
            f"  dims mean {np.mean(list(rr.values())):.2f}%"
        )
    print(f"  speed-up {dt / own_s:.1f}x")


if __name__ == "__main__":
    main()
