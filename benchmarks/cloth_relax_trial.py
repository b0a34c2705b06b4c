"""Trial (not a pipeline stage): the fitted kimono relaxed toward cloth cut from its corrected bolt UV.

Run after the main job: .venv/bin/python benchmarks/cloth_relax_trial.py [--weights 1,0.1,0.01,0.003]

Issue 6 wants the UV -> 3D map's warp/weft stretch p95 within 2 % and shear
within 2 deg. The texture correction changes only the UVs: on the 3 fresh
bodies it reaches 4.7 % / 4.7 deg (benchmarks/texture_report.py), and no UV map
of the virtual tailor's own garments gets below 5.1 % (benchmarks/uv_floor.py).
Real cloth barely stretches, so this trial moves the 3D surface instead: an
as-rigid-as-possible relaxation of each face toward an isometry of its bolt
triangle (the corrected UVs, cm), ``sum_f A_f |J_f - R_f|^2 + w sum_v m_v |x_v -
x_fit,v|^2`` (local polar step, one factorised global solve per weight). It
prints, per fresh body and weight ``w``: the stretch and shear after, the
vertex error against the generator's garment (mm, after the best rigid
motion), how far the surface moved, and how far the dimensions moved from the
fit's exact ones. The UVs, and so the UV error, do not change.
"""

import argparse
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import yaml
from fit_report import FRESH, kabsch_vertex_errors
from scipy.sparse.linalg import splu

from kimono_pipeline import fit as fm
from kimono_pipeline import texture
from kimono_pipeline.io import load_template
from kimono_pipeline.measure import dimensions, grain_report
from kimono_pipeline.sizing import sizing_options
from kimono_pipeline.synth import kimono_for, template_spec


def relax_to_bolt(X0: np.ndarray, F: np.ndarray, uv: np.ndarray, w: float, iterations=20) -> np.ndarray:
    """(n, 3) cm: ``X0`` moved toward an isometry of the bolt triangles ``uv`` ((m, 3, 2) cm)."""
    n, m = len(X0), len(F)
    E = np.stack([uv[:, 1] - uv[:, 0], uv[:, 2] - uv[:, 0]], axis=2)  # (m, 2, 2): edges as columns
    A = 0.5 * np.abs(np.linalg.det(E))
    G = np.einsum("ij,fjk->fik", np.array([[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]]), np.linalg.inv(E))
    rows = np.broadcast_to(np.arange(2 * m).reshape(m, 1, 2), (m, 3, 2))
    cols = np.broadcast_to(F[:, :, None], (m, 3, 2))
    # J_f = X[F_f]^T G_f: two rows per face, one column per vertex, the same for x, y and z
    grad = sp.csr_matrix((G.ravel(), (rows.ravel(), cols.ravel())), shape=(2 * m, n))
    Wf = sp.diags(np.repeat(A, 2))
    mass = np.zeros(n)
    np.add.at(mass, F.ravel(), np.repeat(A / 3.0, 3))
    lu = splu((grad.T @ Wf @ grad + w * sp.diags(mass)).tocsc())
    X = X0.copy()
    for _ in range(iterations):
        U, _, Vt = np.linalg.svd(np.einsum("fic,fik->fck", X[F], G), full_matrices=False)
        R = U @ Vt  # (m, 3, 2): the nearest isometry of each face
        X = lu.solve(grad.T @ (Wf @ R.transpose(0, 2, 1).reshape(2 * m, 3)) + w * mass[:, None] * X0)
    return X


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--weights", default="1,0.1,0.01,0.003")
    a = ap.parse_args()
    cfg = yaml.safe_load(Path("config.yaml").read_text())
    lib = fm.load_library("results/library/library.npz")
    t = load_template(cfg["template"])
    pm = {p: cfg["parts"][p]["measurements"] for p in cfg["parts"]}
    fitter = fm.Fitter(lib, pm, fm.settings_from_config(cfg["fit"]), sizing=sizing_options(cfg["sizing"]))
    corrector = texture.corrector_for(lib, t)
    F = np.asarray(lib["F"], dtype=np.int64)
    edges = {d: lib[f"edges__{d}"] for d in fitter.dim_names}
    spec = template_spec()
    for body in FRESH:
        truth = kimono_for(body, spec).V
        res, dims = fm.fit_body(fitter, body)
        V = res["V"]
        uv = texture.correct(corrector, "global", V, dims, lib)
        fitted = dimensions(V, edges)
        name = "/".join(f"{body[k]:g}" for k in ("height", "bust", "waist", "hip", "yuki"))
        for w in [None] + [float(x) for x in a.weights.split(",")]:
            X = V if w is None else relax_to_bolt(V, F, uv, w)
            g = grain_report(X, F, uv)
            e = kabsch_vertex_errors(X, truth)
            moved = 10 * np.linalg.norm(X - V, axis=1)
            got = dimensions(X, edges)
            rel = 100 * np.array([abs(got[d] / fitted[d] - 1) for d in fitter.dim_names])
            label = "fit" if w is None else f"w {w:g}"
            print(
                f"{name:20s} {label:8s} stretch p95 {100 * g['stretch_dev_p95']:5.2f} %  shear p95"
                f" {g['shear_deg_p95']:5.2f} deg  flips {g['flipped']}  vertex error {e.mean():5.2f} /"
                f" {np.percentile(e, 95):5.2f} mm  moved {moved.mean():5.2f} / max {moved.max():5.1f} mm"
                f"  dimensions vs the fit: mean {rel.mean():.2f} % max {rel.max():.2f} %"
            )


if __name__ == "__main__":
    main()
