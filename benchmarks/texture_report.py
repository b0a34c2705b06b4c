"""Texture (UV) correction against the generator's true UVs, and its speed.

Run after the main job: .venv/bin/python benchmarks/texture_report.py

For three bodies that no scan has (truth: the virtual tailor's garment for the
body, kimono_pipeline.synthetic.synth.kimono_for) and for every target scan left out of
the library in turn (truth: raw_scans/<id>/truth/uv_corners.npy), the body is
fitted, its UVs corrected by both methods, and compared with the true UVs
(per face corner, cm). Also per body: warp/weft stretch |s - 1| p95, shear p95
and flipped triangles of the UV -> 3D map before (the library's UVs on the
fitted mesh) and after, the ohashori UV jump against its true value, the time
of each method, and the stretch and shear of the true UVs on the true garment
(what a perfect correction would show). Then the stage's cloth relaxation
(config.yaml ``texture.cloth``, kimono_pipeline/cloth.py) of the fitted mesh
and each method's UV (the workflow writes ``texture.method``'s): the same figures
for the relaxed mesh and UV, its vertex error against the true garment (mm,
after the best rigid motion) beside the fit's, and its time. Each figure is
printed as the mean over the bodies of a group and as the worst body.
Targets (issue 6): stretch p95 <= 2 %, shear p95 <= 2 deg, no flips; UV error
mean <= 0.5 cm and p95 <= 1.5 cm; ohashori jump within 0.5 cm; global
correction <= 300 ms.
"""

import time
from pathlib import Path

import numpy as np
import yaml
from fit_report import FRESH, kabsch_vertex_errors, loo_library

from kimono_pipeline import fit as fm
from kimono_pipeline import texture
from kimono_pipeline.config import load_manifest
from kimono_pipeline.io import load_library, load_template
from kimono_pipeline.library import build as library
from kimono_pipeline.library.edge_sets import load_edge_sets
from kimono_pipeline.mesh.measure import grain_report
from kimono_pipeline.tailoring.sizing import sizing_options
from kimono_pipeline.texture.cloth import SETTINGS as CLOTH_SETTINGS
from kimono_pipeline.texture.cloth import ClothRelaxer

#: before: the library's UV on the fitted mesh; the two UV methods; each relaxed toward cloth.
STATES = ("before", "global", "local", "cloth_global", "cloth_local")


def row(lib, template, pm, settings, sizing, body, truth_uv, truth_jump, truth_V, tex):
    f = fm.Fitter(lib, pm, settings, sizing=sizing)
    res, dims = fm.fit_body(f, body)
    V = res["V"]
    C = texture.corrector_for(lib, template)
    probes = template["info"]["uv_probes"]
    out = {"before": grain_report(V, lib["F"], lib["uv_corners"])}
    out["before"]["uv"] = np.linalg.norm(lib["uv_corners"] - truth_uv, axis=2).ravel()
    out["before"]["jump"] = texture.ohashori_jump(lib["uv_corners"], lib["F"], lib["piece"], probes)
    corrected = {}
    for name in texture.METHODS:
        t0 = time.perf_counter()
        uv = corrected[name] = texture.correct(C, name, V, dims, lib)
        ms = 1000 * (time.perf_counter() - t0)
        rep = grain_report(V, lib["F"], uv)
        rep["uv"] = np.linalg.norm(uv - truth_uv, axis=2).ravel()
        rep["jump"] = texture.ohashori_jump(uv, lib["F"], lib["piece"], probes)
        rep["ms"] = ms
        out[name] = rep
    out["truth"] = grain_report(truth_V, lib["F"], truth_uv)
    out["true_jump"] = truth_jump
    # the stage's relaxation toward cloth (it starts from texture.method's UV; here from both)
    cloth = tex["cloth"]
    relaxer = ClothRelaxer(C, lib["base_V"], **{k: cloth[k] for k in CLOTH_SETTINGS})
    target = np.array([dims[d] for d in f.dim_names])
    for name, uv0 in corrected.items():
        t0 = time.perf_counter()
        X, uv = relaxer.relax(V, uv0, dims, hold=lambda Y: f.correct(Y, target))
        ms = 1000 * (time.perf_counter() - t0)
        rep = grain_report(X, lib["F"], uv)
        rep["uv"] = np.linalg.norm(uv - truth_uv, axis=2).ravel()
        rep["jump"] = texture.ohashori_jump(uv, lib["F"], lib["piece"], probes)
        rep["ms"] = ms
        rep["vertex_mm"] = kabsch_vertex_errors(X, truth_V)
        out[f"cloth_{name}"] = rep
    out["fit_vertex_mm"] = kabsch_vertex_errors(V, truth_V)
    return out


def show(name, r):
    print(f"== {name}  (true ohashori jump {r['true_jump']:.2f} cm)")
    for m in STATES:
        x = r[m]
        ms = f"{x['ms']:7.1f} ms" if "ms" in x else " " * 10
        print(
            f"  {m:12s}{ms}  uv error mean {x['uv'].mean():5.2f} p95 {np.percentile(x['uv'], 95):5.2f} cm"
            f"  jump {x['jump']:6.2f} ({x['jump'] - r['true_jump']:+.2f})  stretch p95 "
            f"{100 * x['stretch_dev_p95']:5.2f} %  shear p95 {x['shear_deg_p95']:5.2f} deg"
            f"  flips {x['flipped']}"
        )
    e = [r["fit_vertex_mm"]] + [r[f"cloth_{m}"]["vertex_mm"] for m in texture.METHODS]
    print(
        "  vertex error against the true garment, mean / p95 (mm): fit, cloth from global, from local: "
        + ", ".join(f"{x.mean():.2f} / {np.percentile(x, 95):.2f}" for x in e)
    )
    t = r["truth"]
    print(
        f"  the true garment itself: stretch p95 {100 * t['stretch_dev_p95']:.2f} %,"
        f" shear {t['shear_deg_p95']:.2f}"
    )


def main() -> None:
    cfg = yaml.safe_load(Path("config.yaml").read_text())
    lib = load_library("results/library/library.npz")
    t = load_template(cfg["template"])
    pm = {p: cfg["parts"][p]["measurements"] for p in cfg["parts"]}
    settings = fm.settings_from_config(cfg["fit"])
    sizing = sizing_options(cfg["sizing"])
    from kimono_pipeline.synthetic.synth import kimono_for, template_spec

    spec = template_spec()
    rows = {}
    for b in FRESH:
        k = kimono_for(b, spec)
        name = "fresh " + "/".join(f"{b[x]:g}" for x in library.BODY_FIELDS)
        jump = k.dims["mitake"] - k.dims["kitake"]
        rows[name] = row(lib, t, pm, settings, sizing, b, k.uv, jump, k.V, cfg["texture"])
        show(name, rows[name])
    parts = library.load_parts("results/build_parts/parts.npz")
    sets = load_edge_sets("results/build_edge_sets/edge_sets.npz")
    scans = load_manifest(cfg["manifest"])
    raw = Path(cfg["manifest"]).parent
    V = {
        r["id"]: library.load_corresponded(f"results/correspond_scan/{r['id']}.ply", t["F"], scan=r["id"])
        for r in scans
    }
    import json

    for r in scans:
        if r["id"] == cfg["base_scan"]:
            continue
        sub = loo_library(scans, V, cfg["base_scan"], r["id"], t, parts, sets, sizing)
        truth = json.loads((raw / r["id"] / "truth/dimensions.json").read_text())
        body = {k: r[k] for k in library.BODY_FIELDS}
        uv_true = np.load(raw / r["id"] / "truth/uv_corners.npy")
        V_true = np.load(raw / r["id"] / "truth/correspondence.npy").astype(float)
        rows[f"LOO {r['id']}"] = row(
            sub, t, pm, settings, sizing, body, uv_true, truth["ohashori"], V_true, cfg["texture"]
        )
        show(f"LOO {r['id']}", rows[f"LOO {r['id']}"])
    for group in ("fresh", "LOO"):
        rs = [v for k, v in rows.items() if k.startswith(group)]
        for m in STATES:
            per_body = {
                "uv_mean_cm": [x[m]["uv"].mean() for x in rs],
                "uv_p95_cm": [np.percentile(x[m]["uv"], 95) for x in rs],
                "stretch_p95_pct": [100 * x[m]["stretch_dev_p95"] for x in rs],
                "shear_p95_deg": [x[m]["shear_deg_p95"] for x in rs],
            }
            for name, values in per_body.items():
                print(f"{group.lower()}_{m}_{name}: {np.mean(values):.2f}")
                print(f"{group.lower()}_{m}_{name}_worst: {np.max(values):.2f}")
            jump = max(abs(x[m]["jump"] - x["true_jump"]) for x in rs)
            print(f"{group.lower()}_{m}_jump_err_max_cm: {jump:.2f}")
            print(f"{group.lower()}_{m}_flips_max: {max(x[m]['flipped'] for x in rs)}")
        fit_e = np.mean([x["fit_vertex_mm"].mean() for x in rs])
        print(f"{group.lower()}_fit_vertex_error_mm: {fit_e:.2f}")
        for m in texture.METHODS:
            cloth_e = np.mean([x[f"cloth_{m}"]["vertex_mm"].mean() for x in rs])
            print(f"{group.lower()}_cloth_{m}_vertex_error_mm: {cloth_e:.2f}")
        # the floor of the UV-only figures: the true UVs on the true garment
        stretch = np.mean([x["truth"]["stretch_dev_p95"] for x in rs])
        shear = np.mean([x["truth"]["shear_deg_p95"] for x in rs])
        print(f"{group.lower()}_truth_stretch_p95_pct: {100 * stretch:.2f}")
        print(f"{group.lower()}_truth_shear_p95_deg: {shear:.2f}")
    for m in STATES[1:]:
        print(f"texture_{m}_ms_median: {np.median([v[m]['ms'] for v in rows.values()]):.1f}")
    total = [v["global"]["ms"] + v["cloth_global"]["ms"] for v in rows.values()]
    print(f"texture_global_and_cloth_ms_median: {np.median(total):.1f}")


if __name__ == "__main__":
    main()
