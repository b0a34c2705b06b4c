"""How well the scan's bolt print says where the cloth lies (a study for issue 3).

Run: .venv/bin/python benchmarks/pattern_study.py [--only ID,ID]   (after ``snakemake --cores 2``)

The virtual scanner colours each scan with the bolt's print (yagasuri: 6 cm
columns, 8 cm repeat). A print locates the cloth where the surface is smooth:
a patch of the scan matched against the print at the cloth coordinates
(u, v, bolt cm) its vertices should have gives the offset, in the cloth, of
where the patch really lies. This study gives the print the truth's cloth
coordinates (truth/uv_corners.npy: an oracle, which the pipeline has not got)
to measure what the print can tell at best. Per scan, in mm:

- ``colour offset``: the 3D shift of the scan's colours against its geometry
  that matches the print best at the shipped correspondence (results/), found
  by a coordinate search;
- ``patch at truth``: the median offset a 6 cm patch finds with the vertices at
  their true places (0 if the print and the colours agree), without and with
  the colour offset taken off;
- ``cloth error``: where in the cloth the shipped correspondence's vertices lie
  against where they should (median, p95), and how far a patch's estimate of it
  is off (median).
"""

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import open3d as o3d
import trimesh
from scipy.spatial import cKDTree

from kimono_pipeline.config import load_manifest
from kimono_pipeline.synthetic.scanner import ScannerSettings
from kimono_pipeline.texture.prints import bolt_color

sys.path.insert(0, str(Path(__file__).parent))
from correspond_report import truth_in_registered_frame  # noqa: E402

RAW, RESULTS = Path("raw_scans"), Path("results")
LUMINANCE = np.array([0.3, 0.59, 0.11])
#: barycentric samples per face: the template's faces are about 1.8 cm across,
#: the print's column lines 0.5 cm wide
SAMPLES = np.array(
    [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1 / 3, 1 / 3, 1 / 3], [0.6, 0.2, 0.2], [0.2, 0.6, 0.2],
     [0.2, 0.2, 0.6], [0.5, 0.5, 0], [0, 0.5, 0.5], [0.5, 0, 0.5]]
)  # fmt: skip
PATCH_CM, PATCHES = 6.0, 100
#: the print the virtual scanner colours the garment with (meta.yaml does not say)
PATTERN = ScannerSettings().pattern
BLUR_CM = 0.35  # a scan vertex's colour is its samples' average over about a voxel (0.3 cm)


def printed(uv):
    """Luminance of the print at ``uv`` ((k, 2) bolt cm), blurred as a scan's colours are."""
    ang = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    off = np.r_[[[0.0, 0.0]], BLUR_CM * np.c_[np.cos(ang), np.sin(ang)]]
    return np.mean([bolt_color(uv + o, PATTERN) @ LUMINANCE for o in off], axis=0)


class Surface:
    """A triangle mesh ``V`` (n, 3), ``F`` (m, 3) to look values up on at its closest points."""

    def __init__(self, V, F):
        self.V, self.F = np.asarray(V, float), np.asarray(F)
        self.scene = o3d.t.geometry.RaycastingScene()
        self.scene.add_triangles(
            o3d.core.Tensor(self.V.astype(np.float32)), o3d.core.Tensor(self.F.astype(np.uint32))
        )

    def closest(self, P):
        """Face (k,) int and barycentric weights (k, 3) of the closest point to each of ``P`` (k, 3)."""
        a = self.scene.compute_closest_points(o3d.core.Tensor(P.astype(np.float32)))
        b = a["primitive_uvs"].numpy().astype(float)
        return a["primitive_ids"].numpy().astype(int), np.c_[1 - b.sum(axis=1), b]


class Scan(Surface):
    def __init__(self, ply):
        m = trimesh.load(ply, process=False)
        super().__init__(m.vertices, m.faces)
        self.lum = (np.asarray(m.visual.vertex_colors)[:, :3] / 255.0) @ LUMINANCE

    def colour(self, P):
        f, w = self.closest(P)
        return (self.lum[self.F[f]] * w).sum(axis=1)


def patch_offsets(Q, part, observed, centres):
    """Per patch around ``centres`` (sample indices): the cloth offset (cm) that
    matches the print to ``observed`` best (normalised correlation), coarse to fine."""
    grids = [np.arange(-0.8, 0.8001, 0.1), np.arange(-0.1, 0.1001, 0.02)]
    grids = [np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2) for g in grids]
    trees = {p: (np.flatnonzero(part == p), cKDTree(Q[part == p])) for p in np.unique(part)}
    out = []
    for c in centres:
        idx, tree = trees[part[c]]
        m = idx[tree.query_ball_point(Q[c], PATCH_CM)]
        o = observed[m] - observed[m].mean()
        best = np.zeros(2)
        for G in grids:
            P = printed((Q[m][None] + (best + G)[:, None]).reshape(-1, 2)).reshape(len(G), len(m))
            P -= P.mean(axis=1, keepdims=True)
            score = (P @ o) / np.sqrt((P**2).sum(axis=1) * (o**2).sum() + 1e-12)
            best = best + G[np.argmax(score)]
        out.append(best)
    return np.array(out)


def study(sid, template):
    F, fp = template["F"], template["face_part"]
    reg_json, corr_ply = RESULTS / "register_scan" / f"{sid}.json", RESULTS / "correspond_scan" / f"{sid}.ply"
    for p in (reg_json, corr_ply):
        if not p.exists():
            sys.exit(f"{p}: missing; run `snakemake --cores 2` first")
    scan = Scan(RESULTS / "register_scan" / f"{sid}.ply")
    true = truth_in_registered_frame(RAW / sid, json.loads(reg_json.read_text()))
    X = np.asarray(trimesh.load(corr_ply, process=False).vertices, float)
    uv = np.load(RAW / sid / "truth" / "uv_corners.npy")
    fs = np.repeat(np.arange(len(F)), len(SAMPLES))
    bs = np.tile(SAMPLES, (len(F), 1))
    at = lambda Y: np.einsum("ij,ijk->ik", bs, Y[F[fs]])  # noqa: E731
    Q, part, P_true, P_ours = np.einsum("ij,ijk->ik", bs, uv[fs]), fp[fs], at(true), at(X)
    expected = printed(Q)

    def agreement(shift):
        return np.corrcoef(scan.colour(P_ours + shift), expected)[0, 1]

    shift = np.zeros(3)
    best = unshifted = agreement(shift)
    for step in (0.2, 0.1, 0.05):
        for _ in range(2):
            for axis in range(3):
                for sign in (-1, 1):
                    s = shift.copy()
                    s[axis] += sign * step
                    a = agreement(s)
                    if a > best:
                        shift, best = s, a
    centres = np.random.default_rng(0).choice(len(Q), PATCHES, replace=False)
    at_truth = [patch_offsets(Q, part, scan.colour(P_true + s), centres) for s in (np.zeros(3), shift)]
    # the true cloth coordinate where each of our samples lies: the truth's
    # surface at the sample's closest point on it, in the sample's own piece
    f, w = Surface(true, F).closest(P_ours)
    err = np.einsum("ij,ijk->ik", w, uv[f]) - Q
    same = fp[f] == part
    e = 10 * np.linalg.norm(err[same], axis=1)
    est = patch_offsets(Q, part, scan.colour(P_ours + shift), centres)
    ok = same[centres]
    miss = 10 * np.linalg.norm(est[ok] - err[centres[ok]], axis=1)
    print(
        f"{sid:12s} colour offset {np.round(10 * shift, 1)} mm (agreement {unshifted:.3f} -> "
        f"{best:.3f})  patch at truth {10 * np.median(np.linalg.norm(at_truth[0], axis=1)):.1f} -> "
        f"{10 * np.median(np.linalg.norm(at_truth[1], axis=1)):.1f} mm  cloth error {np.median(e):.1f} / "
        f"{np.percentile(e, 95):.1f} mm, patch estimate off by {np.median(miss):.1f} mm",
        flush=True,
    )


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", default="M_long_arm,tall_9AT,S_7AR", help="comma-separated scan ids")
    a = ap.parse_args()
    known = {r["id"] for r in load_manifest(RAW / "manifest.tsv")}
    with np.load(RAW / "template" / "template.npz") as t:
        template = {"F": t["F"], "face_part": t["face_part"]}
    for sid in a.only.split(","):
        if sid not in known:
            sys.exit(f"--only: {sid!r} is not in {RAW / 'manifest.tsv'}")
        study(sid, template)


if __name__ == "__main__":
    main()
