"""The lowest warp/weft stretch and shear any UV map reaches on the generator's garments.

Run: .venv/bin/python benchmarks/uv_floor.py

Issue 6 asks the corrected UVs for a stretch p95 <= 2 % and a shear p95 <= 2 deg.
How low can a UV map of these surfaces go at all? Every chart (a connected piece
of cloth in UV) of the true garment is flattened with libigl's ARAP
parameterisation, its boundary free and started from the true bolt UV, then
rotated onto the bolt's grain (least squares against the true UV). A surface
that is not developable cannot be flattened without stretch, so what remains is
in the garment's shape (the sleeve bags, the shoulders and the collar), not in
any correction. Printed per garment: the true bolt UVs and the free flattening,
area-weighted p95 of |s - 1| over warp and weft (%) and of |shear| (deg), as
kimono_pipeline.mesh.measure.grain_report computes them.
"""

from pathlib import Path

import igl
import numpy as np

from kimono_pipeline.config import load_manifest
from kimono_pipeline.mesh.gltf import split_by_uv
from kimono_pipeline.mesh.measure import grain_report
from kimono_pipeline.mesh.topology import vertex_components

RAW = Path("raw_scans")
ARAP_ITERATIONS = 100  # the figures do not change from 50 to 300


def free_flattening(V: np.ndarray, F: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """(m, 3, 2) UV: each chart of ``uv`` ((m, 3, 2) cm) re-flattened by ARAP with
    a free boundary and rotated onto the grain of ``uv``."""
    vertex, uvv, Fs = split_by_uv(F, uv)
    Vs = V[vertex]
    chart = vertex_components(Fs, len(vertex))
    out = np.zeros((len(Fs), 3, 2))
    for c in np.unique(chart):
        fm = chart[Fs[:, 0]] == c
        used = np.unique(Fs[fm])
        local = np.full(len(vertex), -1)
        local[used] = np.arange(len(used))
        Fc, Vc, U0 = local[Fs[fm]], Vs[used], uvv[used]
        data = igl.ARAPData()
        data.with_dynamics = True  # no constraint: libigl needs the dynamic term then
        data.max_iter = ARAP_ITERATIONS
        b = np.array([0], dtype=np.int64)
        igl.arap_precomputation(Vc, Fc, 2, b, data)
        U = igl.arap_solve(U0[b], data, U0.copy())
        mu, m0 = U.mean(0), U0.mean(0)
        W, _, Zt = np.linalg.svd((U - mu).T @ (U0 - m0))
        if np.linalg.det(W @ Zt) < 0:
            W[:, -1] *= -1
        out[fm] = ((U - mu) @ (W @ Zt) + m0)[Fc]
    return out


def main() -> None:
    with np.load(RAW / "template" / "template.npz") as t:
        F = t["F"].astype(np.int64)
        garments = [("template", t["V"].astype(float), t["uv_corners"].astype(float))]
    for r in load_manifest(RAW / "manifest.tsv"):
        if r["role"] == "target":
            d = RAW / r["id"] / "truth"
            garments.append(
                (r["id"], np.load(d / "correspondence.npy").astype(float), np.load(d / "uv_corners.npy"))
            )
    rows = []
    for name, V, uv in garments:
        true = grain_report(V, F, uv)
        free = grain_report(V, F, free_flattening(V, F, uv))
        row = [100 * true["stretch_dev_p95"], true["shear_deg_p95"]]
        row += [100 * free["stretch_dev_p95"], free["shear_deg_p95"]]
        rows.append(row)
        print(
            f"{name:12s} true bolt UV: stretch p95 {row[0]:5.2f} % shear p95 {row[1]:5.2f} deg"
            f"   free ARAP flattening: {row[2]:5.2f} % {row[3]:5.2f} deg  flips {free['flipped']}"
        )
    r = np.array(rows)  # means over the 13 garments
    for key, col in (
        ("true_uv_stretch_p95_pct", 0),
        ("true_uv_shear_p95_deg", 1),
        ("free_flattening_stretch_p95_pct", 2),
        ("free_flattening_shear_p95_deg", 3),
    ):
        print(f"{key}: {r[:, col].mean():.2f}")


if __name__ == "__main__":
    main()
