"""Stage ``fit_body``: library + body -> kimono.ply, kimono.glb and the published
table (fit.json)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..io import load_library, round_floats, write_bytes, write_json, write_ply
from ..mesh.gltf import glb_bytes
from ..tailoring.sizing import MEASUREMENTS
from .blend import seam_crease, seam_gaps
from .fitter import Fitter, fit_body
from .settings import settings_from_config


def fit_table(target: dict, achieved: dict, base: dict) -> dict:
    """The published table's columns per dimension.

    Parameters
    ----------
    target, achieved, base : dict
        Dimension name -> cm: the body's tailoring dimensions, the fitted mesh's,
        the base mesh's. Every dimension of ``achieved`` must be in the others.

    Returns
    -------
    dict
        Dimension -> ``target_cm``, ``achieved_cm``, ``rel_error`` and
        ``base_rel_error`` (relative to the target).
    """
    out = {}
    for d in achieved:
        out[d] = {
            "target_cm": float(target[d]),
            "achieved_cm": float(achieved[d]),
            "rel_error": float((achieved[d] - target[d]) / target[d]),
            "base_rel_error": float((base[d] - target[d]) / target[d]),
        }
    return out


def run(library_npz, body: dict, out_dir, *, parts: dict, fit: dict, sizing: dict | None = None) -> dict:
    """Stage ``fit_body``: library + body measurements -> kimono.ply, kimono.glb, fit.json.

    Parameters
    ----------
    library_npz : path
        library.npz (:func:`kimono_pipeline.library.build.run`).
    body : dict
        Body measurements, cm, by name; unknown keys and None values are not fitted.
    out_dir : path
        Gets kimono.ply (cm, the template's vertex order), kimono.glb (m) and
        fit.json.
    parts : dict
        config.yaml ``parts:`` (each part's ``measurements``).
    fit : dict
        config.yaml ``fit:`` (:func:`settings_from_config`).
    sizing : dict, optional
        config.yaml ``sizing:``; its ``bolt_width`` and ``formulas`` are used.

    Returns
    -------
    dict
        fit.json's content: ``unit``, ``body``, ``extrapolation`` (bool) and
        ``extrapolated_measurements``, ``dimensions`` (:func:`fit_table`),
        ``rel_error_mean``/``_max`` and ``base_rel_error_mean``/``_max``,
        ``weights`` and ``prior_weights`` (part -> target -> weight),
        ``iterations``, ``seam_gap_unblended_cm_max`` (:func:`seam_gaps`, by
        ``"a|b"``), ``crease`` (:func:`seam_crease`); plus ``fit_ms`` and
        ``setup_ms``, which fit.json leaves out.

    Raises
    ------
    FitError
        An unreadable library, or a body it cannot fit.
    SizingError
        A body the formulas or the bolt cannot serve.
    """

    t0 = time.perf_counter()
    lib = load_library(library_npz)
    sizing = {k: v for k, v in dict(sizing or {}).items() if k in ("bolt_width", "formulas")}
    sizing["formulas"] = dict(sizing.get("formulas", {}))
    measures = {k: body[k] for k in MEASUREMENTS if body.get(k) is not None}
    fitter = Fitter(
        lib, {p: parts[p]["measurements"] for p in parts}, settings_from_config(fit), sizing=sizing
    )
    t1 = time.perf_counter()
    res, target = fit_body(fitter, measures)
    t2 = time.perf_counter()
    base_dims = dict(zip(fitter.dim_names, lib["dimensions"][0].tolist(), strict=True))
    names = fitter.part_names
    seams = {
        (names.index(k.split("__")[1]), names.index(k.split("__")[2])): lib[k]
        for k in lib
        if k.startswith("seam__")
    }
    # the mesh as written (float32 PLY, rounded): its seams are what a user gets
    V_out = np.round(res["V"], 5).astype(np.float32).astype(np.float64)
    table = fit_table(target, res["dimensions"], base_dims)
    rel = np.array([abs(v["rel_error"]) for v in table.values()])
    base_rel = np.array([abs(v["base_rel_error"]) for v in table.values()])
    fig = {
        "unit": "cm",
        "body": body,
        "extrapolation": bool(res["extrapolation"]),
        "extrapolated_measurements": res["extrapolation"],
        "dimensions": table,
        "rel_error_mean": float(rel.mean()),
        "rel_error_max": float(rel.max()),
        "base_rel_error_mean": float(base_rel.mean()),
        "base_rel_error_max": float(base_rel.max()),
        "weights": {
            p: dict(zip(fitter.target_names, res["weights"][k].tolist(), strict=True))
            for k, p in enumerate(fitter.part_names)
        },
        "prior_weights": {
            p: dict(zip(fitter.target_names, res["prior_weights"][k].tolist(), strict=True))
            for k, p in enumerate(fitter.part_names)
        },
        "iterations": res["iterations"],
        # the joined mesh has one vertex per seam point (the parts share them); this
        # is how far apart the parts would put them had each kept its own weights
        "seam_gap_unblended_cm_max": {
            f"{names[a]}|{names[b]}": g
            for (a, b), g in seam_gaps(
                [fitter.base + np.einsum("t,tvc->vc", w, fitter.D) for w in res["weights"]], seams
            ).items()
        },
        "crease": seam_crease(res["V"], lib["F"], lib["face_part"], fitter.base),
        "fit_ms": 1000 * (t2 - t1),
        "setup_ms": 1000 * (t1 - t0),
    }
    out = Path(out_dir)
    V = V_out
    glb = glb_bytes(
        V, lib["F"], lib["uv_corners"], name="kimono", extras={"unit": "m", "uv_unit": "m of bolt"}
    )
    write_ply(out / "kimono.ply", V, lib["F"], comment="fitted kimono: template vertex order; units: cm")
    write_bytes(out / "kimono.glb", glb)
    timing = {k: fig.pop(k) for k in ("fit_ms", "setup_ms")}
    write_json(out / "fit.json", round_floats(fig, 6))
    fig.update(timing)
    return fig
