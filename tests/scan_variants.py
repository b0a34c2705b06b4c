"""Harder inputs made from a shipped scan: no colours, a turntable under the stand, a stray object.

``write_variant`` reads a shipped scan directory and writes another one beside the
tests (or anywhere): the same ``meta.yaml`` and ``truth/``, and a ``scan.ply`` without
vertex colours, with a turntable disc under the dress form's stand and a large stray
box far from the garment, each optional. The additions are placed in the template
frame (cm) and carried into the scan's frame (mm) by the true pose, so only tests
and benchmarks may call this (it reads ``truth/``). Deterministic.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np

from kimono_pipeline.io import load_mesh, write_ply

#: cm, template frame: the turntable the stand stands on (the stand's base lies on y = 0)
TURNTABLE = {"radius": 45.0, "thickness": 3.0, "top": 0.0, "spacing": 0.8}
#: cm, template frame: a box (a chair, a cabinet) standing on the floor to the left of the garment
STRAY = {"centre": (-175.0, 30.0, 20.0), "size": (30.0, 60.0, 30.0), "spacing": 1.0}


def turntable(noise_cm: float = 0.05, seed: int = 0):
    """A turntable's top and rim as a triangle mesh, cm, template frame.

    Returns
    -------
    V : (n, 3) float
    F : (m, 3) int
    """
    r, h, top, sp = (TURNTABLE[k] for k in ("radius", "thickness", "top", "spacing"))
    rings = int(np.ceil(r / sp))
    pts = [np.zeros((1, 2))]
    for i in range(1, rings + 1):
        ri = r * i / rings
        k = max(6, int(np.ceil(2 * np.pi * ri / sp)))
        a = 2 * np.pi * (np.arange(k) + 0.5 * (i % 2)) / k
        pts.append(np.c_[ri * np.cos(a), ri * np.sin(a)])
    xz = np.concatenate(pts)
    from scipy.spatial import Delaunay  # noqa: PLC0415

    F_top = Delaunay(xz).simplices
    V_top = np.c_[xz[:, 0], np.full(len(xz), top), xz[:, 1]]
    # the rim: a band of the outer ring's points, down to the floor
    k = len(pts[-1])
    levels = max(2, int(np.ceil(h / sp)) + 1)
    ring = pts[-1]
    V_rim = np.concatenate(
        [np.c_[ring[:, 0], np.full(k, top - h * j / (levels - 1)), ring[:, 1]] for j in range(levels)]
    )
    j = np.arange(levels - 1)[:, None] * k
    i = np.arange(k)[None, :]
    a, b = (j + i).ravel(), (j + (i + 1) % k).ravel()
    F_rim = np.concatenate([np.c_[a, b, a + k], np.c_[b, b + k, a + k]]) + len(V_top)
    V = np.concatenate([V_top, V_rim])
    F = np.concatenate([F_top, F_rim])
    V = V + np.random.default_rng(seed).normal(0.0, noise_cm, V.shape)
    return V, F


def stray_box(noise_cm: float = 0.05, seed: int = 1):
    """A box far from the garment as a triangle mesh (its five visible faces), cm, template frame.

    Returns
    -------
    V : (n, 3) float
    F : (m, 3) int
    """
    c = np.asarray(STRAY["centre"], float)
    size = np.asarray(STRAY["size"], float)
    sp = STRAY["spacing"]
    Vs, Fs, n = [], [], 0
    for axis in range(3):
        for sign in (-1.0, 1.0):
            if axis == 1 and sign < 0:
                continue  # the bottom stands on the floor, unseen
            u, v = [d for d in range(3) if d != axis]
            nu, nv = (int(np.ceil(size[d] / sp)) + 1 for d in (u, v))
            gu, gv = np.meshgrid(np.linspace(-0.5, 0.5, nu), np.linspace(-0.5, 0.5, nv), indexing="ij")
            P = np.zeros((nu * nv, 3))
            P[:, u] = gu.ravel() * size[u]
            P[:, v] = gv.ravel() * size[v]
            P[:, axis] = sign * 0.5 * size[axis]
            ii, jj = np.meshgrid(np.arange(nu - 1), np.arange(nv - 1), indexing="ij")
            q = (ii * nv + jj).ravel()
            Fs.append(np.concatenate([np.c_[q, q + nv, q + nv + 1], np.c_[q, q + nv + 1, q + 1]]) + n)
            Vs.append(P + c)
            n += len(P)
    V = np.concatenate(Vs)
    return V + np.random.default_rng(seed).normal(0.0, noise_cm, V.shape), np.concatenate(Fs)


def write_variant(scan_dir, out_dir, *, colors: bool = False, floor: bool = True, stray: bool = True) -> Path:
    """Write a shipped scan without colours and with a turntable and a stray box.

    Parameters
    ----------
    scan_dir : path-like
        A shipped scan directory (``scan.ply``, ``meta.yaml``, ``truth/``).
    out_dir : path-like
        The new scan directory (created; its ``truth/`` is a copy).
    colors : bool
        Keep the vertex colours (the additions then get a neutral grey).
    floor, stray : bool
        Add the turntable (:data:`TURNTABLE`) and the stray box (:data:`STRAY`).

    Returns
    -------
    Path
        ``out_dir``.
    """
    scan_dir, out_dir = Path(scan_dir), Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    V, F, C = load_mesh(scan_dir / "scan.ply")
    M = np.array(json.loads((scan_dir / "truth" / "pose.json").read_text())["matrix"])  # cm -> scan mm
    parts = []
    if floor:
        parts.append(turntable())
    if stray:
        parts.append(stray_box())
    Vs, Fs, n = [V], [F], len(V)
    for Vp, Fp in parts:
        Vs.append(Vp @ M[:3, :3].T + M[:3, 3])
        Fs.append(Fp + n)
        n += len(Vp)
    Vo, Fo = np.concatenate(Vs), np.concatenate(Fs)
    Co = None
    if colors and C is not None:
        Co = np.concatenate([C, np.full((len(Vo) - len(V), 3), 128, np.uint8)])
    write_ply(out_dir / "scan.ply", Vo, Fo, Co, comment="test variant of a virtual scan; units: mm")
    shutil.copy(scan_dir / "meta.yaml", out_dir / "meta.yaml")
    if (out_dir / "truth").exists():
        shutil.rmtree(out_dir / "truth")
    shutil.copytree(scan_dir / "truth", out_dir / "truth")
    return out_dir
