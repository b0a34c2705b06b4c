"""Fitting against ground truth: dimensions, leave-one-scan-out and fresh bodies.

Run after the main job (it reads results/): .venv/bin/python benchmarks/fit_report.py

1. Every body of config.yaml, fitted on results/library/library.npz: the
   dimensions measured on the final mesh against the sizing (kitake, maehaba,
   mean, max) and the base mesh's errors beside them.
2. Leave-one-out: for every target scan, the library is rebuilt from the other
   corresponded scans (library.build_library), that scan's manifest body is
   fitted and compared with its truth/correspondence.npy.
3. Bodies no scan has: the generator's garment for each (the virtual tailor,
   kimono_pipeline.synthetic.synth.kimono_for) is the truth.

``--truth-library`` builds the leave-one-out libraries from the generator's
truth/correspondence.npy instead of the corresponded scans: what the fit
itself reaches with perfect correspondences (the difference to the default is
what the correspondence costs).

Before the leave-one-out: how far each corresponded scan's frame lies from its
true frame, relative to the base's, as registered and in the garment frame the
library builds in (library.to_garment_frame).

Vertex errors in mm after the best rigid motion (Kabsch), and raw; for the
fit itself also per bolt piece. Targets
(issue 5): kitake and maehaba within 0.2 %, mean within 0.5 %, max within 1.5 %;
vertex error mean <= 4 mm and p95 <= 10 mm. Ablations: the prior alone, the
weights without the final dimension correction, and the published L1 fit
without prior (weights in [0, 1]).
"""

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np
import yaml

from kimono_pipeline import fit as fm
from kimono_pipeline.config import load_manifest
from kimono_pipeline.io import load_library, load_template
from kimono_pipeline.library import build as library
from kimono_pipeline.library.edge_sets import load_edge_sets
from kimono_pipeline.tailoring.sizing import sizing_options

FRESH = [
    {"height": 156.0, "bust": 82.0, "waist": 63.0, "hip": 90.0, "yuki": 64.0},
    {"height": 163.0, "bust": 87.0, "waist": 68.0, "hip": 94.0, "yuki": 67.0},
    {"height": 150.0, "bust": 84.0, "waist": 66.0, "hip": 92.0, "yuki": 62.0},
]


def kabsch_vertex_errors(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """(n,) |X - Y| in mm after the best rigid motion of X onto Y (cm)."""
    mx, my = X.mean(0), Y.mean(0)
    U, _, Vt = np.linalg.svd((X - mx).T @ (Y - my))
    R = U @ np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))]) @ Vt
    return 10 * np.linalg.norm((X - mx) @ R + my - Y, axis=1)


def kabsch_errors(X: np.ndarray, Y: np.ndarray):
    """(Kabsch mean, Kabsch p95, raw mean) of |X - Y| in mm, X and Y in cm."""
    e = kabsch_vertex_errors(X, Y)
    return e.mean(), np.percentile(e, 95), 10 * np.linalg.norm(X - Y, axis=1).mean()


def piece_errors(e: np.ndarray, template: dict) -> dict:
    """Mean of the vertex errors ``e`` ((n,) mm) over each bolt piece's vertices."""
    F, fp = template["F"], template["face_part"]
    names = template["part_names"]
    return {names[i]: float(e[np.unique(F[fp == i])].mean()) for i in np.unique(fp)}


def loo_library(rows, V, base_scan, drop, template, parts, sets, sizing=None) -> dict:
    """The library rebuilt without scan ``drop``: what build_library makes of the other scans
    (with ``sizing``, each moved to the template's rows by its body's key rows, as the workflow does)."""
    others = [q for q in rows if q["id"] not in (drop, base_scan)]
    dims = None
    if sizing is not None:
        from kimono_pipeline.tailoring.sizing import body_dimensions

        dims = {q["id"]: body_dimensions(q, **sizing) for q in rows}
        dims["base"] = dims[base_scan]
    sub = library.build_library(
        V[base_scan], [(q["id"], V[q["id"]]) for q in others], template, parts, sets, dims=dims
    )
    by_id = {q["id"]: q for q in rows}
    sub["body_fields"] = np.array(library.BODY_FIELDS)
    order = [base_scan] + [q["id"] for q in others]
    sub["body_measurements"] = np.array([[by_id[s][k] for k in library.BODY_FIELDS] for s in order])
    return sub


def frame_errors(rows, V, base_scan, template, raw: Path, res_dir: Path) -> dict:
    """Per target: how far its corresponded scan's frame lies from its true
    frame, relative to the base's (mean vertex distance, mm), as registered
    and after :func:`library.to_garment_frame`. The truth is carried into the
    registered frame by the true pose and the registration
    (correspond_report.truth_in_registered_frame), so the correspondence's own
    error does not count."""
    from correspond_report import truth_in_registered_frame  # noqa: PLC0415 (a sibling script)

    anchors = library.garment_frame_anchors(template)
    d = {}
    for r in rows:
        reg = json.loads((res_dir / "register_scan" / f"{r['id']}.json").read_text())
        T = np.load(raw / r["id"] / "truth/correspondence.npy").astype(float)
        moved = truth_in_registered_frame(raw / r["id"], reg) - T  # (n, 3): the registered frame's error
        d[r["id"]] = (moved, moved + library.to_garment_frame(V[r["id"]], template, anchors)[1])
    b = d[base_scan]
    return {
        sid: [10 * np.linalg.norm(e[k] - b[k], axis=1).mean() for k in (0, 1)]
        for sid, e in d.items()
        if sid != base_scan
    }


def variants(base: fm.FitSettings) -> dict:
    return {
        "ours": base,
        "no correction": dataclasses.replace(base, dimension_correction=False),
        "published L1": dataclasses.replace(
            base, prior_weight=0.0, bounds=(0.0, 1.0), dimension_correction=False
        ),
    }


def shape_rows(lib: dict, pm: dict, settings: fm.FitSettings, sizing: dict, body: dict, truth: np.ndarray):
    out = {}
    for name, s in variants(settings).items():
        f = fm.Fitter(lib, pm, s, sizing=sizing)
        res, target = fm.fit_body(f, body)
        if name == "ours":
            out["vertex errors"] = kabsch_vertex_errors(res["V"], truth)
            p = np.array([float(body[k]) for k in f.body_fields])
            out["prior alone"] = kabsch_errors(f.shape(f.prior_weights(p)), truth)
            out["extrapolation"] = bool(res["extrapolation"])
        out[name] = kabsch_errors(res["V"], truth)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="config.yaml")
    ap.add_argument("--results", default="results")
    ap.add_argument(
        "--truth-library",
        action="store_true",
        help="leave-one-out libraries from the truth correspondences (the fit's own error)",
    )
    a = ap.parse_args()
    cfg = yaml.safe_load(Path(a.config).read_text())
    res_dir = Path(a.results)
    lib = load_library(res_dir / "library/library.npz")
    pm = {p: cfg["parts"][p]["measurements"] for p in cfg["parts"]}
    settings = fm.settings_from_config(cfg["fit"])
    sizing = sizing_options(cfg["sizing"])

    print("== config bodies: dimensions on the final mesh (relative error, %)")
    fitter = fm.Fitter(lib, pm, settings, sizing=sizing)
    base = dict(zip(fitter.dim_names, lib["dimensions"][0], strict=True))
    worst = 0.0
    for b in cfg["bodies"]:
        body = {k: v for k, v in b.items() if k != "name"}
        res, target = fm.fit_body(fitter, body)
        t = fm.fit_table(target, res["dimensions"], base)
        rel = np.array([abs(v["rel_error"]) for v in t.values()])
        brel = np.array([abs(v["base_rel_error"]) for v in t.values()])
        worse = [d for d, v in t.items() if abs(v["rel_error"]) > abs(v["base_rel_error"])]
        worst = max(worst, rel.max())
        kit, mae = (100 * abs(t[d]["rel_error"]) for d in ("kitake", "maehaba"))
        print(
            f"{b['name']:11s} kitake {kit:.4f}  maehaba {mae:.4f}  mean {100 * rel.mean():.4f}"
            f"  max {100 * rel.max():.4f}   base mesh: mean {100 * brel.mean():.2f}"
            f" max {100 * brel.max():.2f}"
            f"   worse than base: {worse}   extrapolation {bool(res['extrapolation'])}"
        )
    print(f"dims_max_pct: {100 * worst:.4f}")

    source = "truth correspondences" if a.truth_library else "corresponded scans"
    print(f"== shape against truth (mm: Kabsch mean / p95, raw mean); leave-one-out from the {source}")
    t = load_template(cfg["template"])
    parts = library.load_parts(res_dir / "build_parts/parts.npz")
    sets = load_edge_sets(res_dir / "build_edge_sets/edge_sets.npz")
    rows = load_manifest(cfg["manifest"])
    raw = Path(cfg["manifest"]).parent

    def shape_of(sid: str) -> np.ndarray:
        if a.truth_library:
            return np.load(raw / sid / "truth/correspondence.npy").astype(float)
        return library.load_corresponded(res_dir / "correspond_scan" / f"{sid}.ply", t["F"], scan=sid)

    V = {r["id"]: shape_of(r["id"]) for r in rows}
    if not a.truth_library:
        print("== frame error relative to the base (mm): as registered -> in the garment frame")
        fe = frame_errors(rows, V, cfg["base_scan"], t, raw, res_dir)
        print("  ".join(f"{sid} {b:.2f} -> {g:.2f}" for sid, (b, g) in fe.items()))
        for k, name in enumerate(("registered", "garment")):
            print(f"frame_error_{name}_mean_mm: {np.mean([v[k] for v in fe.values()]):.2f}")
    table = {}
    for r in rows:
        if r["id"] == cfg["base_scan"]:
            continue
        sub = loo_library(rows, V, cfg["base_scan"], r["id"], t, parts, sets, sizing)
        body = {k: r[k] for k in library.BODY_FIELDS}
        truth = np.load(raw / r["id"] / "truth/correspondence.npy")
        table[f"LOO {r['id']}"] = shape_rows(sub, pm, settings, sizing, body, truth)
    from kimono_pipeline.synthetic.synth import kimono_for, template_spec

    spec = template_spec()
    for b in FRESH:
        name = "fresh " + "/".join(f"{b[k]:g}" for k in library.BODY_FIELDS)
        table[name] = shape_rows(lib, pm, settings, sizing, b, kimono_for(b, spec).V)
    names = ["ours", "prior alone", "no correction", "published L1"]
    print(f"{'body':28s}" + "".join(f"{n:>24s}" for n in names) + "  extrapolated")
    for k, row in table.items():
        print(
            f"{k:28s}" + "".join(f"{row[n][0]:9.2f} /{row[n][1]:6.2f} ({row[n][2]:5.2f})" for n in names),
            row["extrapolation"],
        )
    pieces = [t["part_names"][i] for i in np.unique(t["face_part"])]
    print("== ours per bolt piece (mm, Kabsch mean over the piece's vertices)")
    print(f"{'body':28s}" + "".join(f"{n:>10s}" for n in pieces))
    for k, row in table.items():
        pe = piece_errors(row["vertex errors"], t)
        print(f"{k:28s}" + "".join(f"{pe[n]:10.2f}" for n in pieces))
    for group in ("LOO", "fresh"):
        rs = [row for k, row in table.items() if k.startswith(group)]
        for n in names:
            m = np.mean([row[n][0] for row in rs])
            p95 = np.mean([row[n][1] for row in rs])
            prefix = "loo_truth_library" if a.truth_library and group == "LOO" else group.lower()
            key = f"{prefix}_{n.replace(' ', '_')}"
            print(f"{key}_mean_mm: {m:.2f}\n{key}_p95_mm: {p95:.2f}")


if __name__ == "__main__":
    main()
