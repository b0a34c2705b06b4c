"""Stage ``correct_texture``: a fitted kimono -> corrected bolt UV relaxed toward
cloth, textured OBJ + MTL + PNG and glb."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..errors import TextureError
from ..fit import Fitter, settings_from_config
from ..io import (
    load_library,
    load_ply,
    load_template,
    png_bytes,
    round_floats,
    write_bytes,
    write_json,
    write_npy,
    write_obj,
    write_ply,
    write_text,
)
from ..mesh.gltf import glb_bytes
from ..mesh.measure import dimensions, grain_report
from ..tailoring.sizing import MEASUREMENTS, tailoring_dimensions
from .cloth import SETTINGS as CLOTH_SETTINGS
from .cloth import ClothRelaxer
from .prints import PATTERNS, TILE_CM, bolt_image
from .uv import METHODS, correct, corrector_for, ohashori_jump


def run(
    fitted_ply,
    library_npz,
    template_dir,
    body: dict,
    out_dir,
    *,
    texture: dict,
    sizing: dict | None = None,
    parts: dict | None = None,
    fit: dict | None = None,
):
    """Stage ``correct_texture``: a fitted kimono -> corrected bolt UV, textured OBJ+MTL+PNG and glb.

    Writes ``kimono.obj``, ``kimono.mtl``, ``bolt.png`` (one repeat of the
    print, :data:`~kimono_pipeline.texture.prints.TILE_CM`, at
    ``texture.px_per_cm``), ``kimono.glb`` (m), ``kimono.ply`` (the vertices
    written, cm), ``uv_corners.npy`` ((m, 3, 2) float, bolt cm, the template's
    face order) and ``metrics.json`` (both methods' figures; ``texture.method``
    picks the one written). With ``texture.cloth.enabled`` the fitted mesh and
    that UV are then relaxed toward cloth (:mod:`kimono_pipeline.texture.cloth`),
    every tailoring dimension held by the fit's correction (config ``parts`` and
    ``fit`` build it), and the relaxed mesh and UV are written (``metrics.json``
    ``cloth``).

    Parameters
    ----------
    fitted_ply : str or path-like
        The fitted kimono (``kimono.ply`` of the fit stage), cm, the library's faces.
    library_npz : str or path-like
    template_dir : str or path-like
        The template the library was built on.
    body : dict
        The body's measurements, cm (``height``, ``bust``, ``waist``, ``hip``;
        ``yuki`` and ``neck`` optional).
    out_dir : str or path-like
    texture : dict
        config.yaml ``texture``: ``method`` (one of
        :data:`~kimono_pipeline.texture.uv.METHODS`), ``pattern`` (one of
        :data:`~kimono_pipeline.texture.prints.PATTERNS`), ``px_per_cm`` and,
        optionally, ``cloth`` (``enabled`` and the settings of
        :class:`~kimono_pipeline.texture.cloth.ClothRelaxer`).
    sizing : dict, optional
        config.yaml ``sizing``; its ``bolt_width`` and ``formulas`` are used.
    parts, fit : dict, optional
        config.yaml ``parts`` and ``fit``; required with ``texture.cloth.enabled``.

    Returns
    -------
    dict
        What ``metrics.json`` holds: ``unit``, ``method``, ``pattern``,
        ``ohashori_target_cm``, the UV stretch figures
        (:func:`~kimono_pipeline.mesh.measure.grain_report` and
        ``ohashori_jump_cm``) ``before`` (the library's UV), of ``global`` and
        ``local`` and, relaxed, ``cloth`` (also ``moved_mean_cm``,
        ``moved_max_cm``, ``dimension_rel_error_max``, ``from``), ``written``
        (the method, or ``"cloth"``) and ``texture_tile_cm``; and besides ``ms``,
        the milliseconds of each method and of the relaxation.

    Raises
    ------
    TextureError
        An unknown method or pattern, the relaxation enabled without ``parts``
        and ``fit``, or a fitted PLY that is missing, unreadable or not on the
        library's faces.
    FitError
        For a missing, unreadable or incomplete library.
    InputError
        For a missing or incomplete template.
    SizingError
        For a body the sizing cannot serve.
    LayoutError
        When the body's pieces do not fit on the bolt.
    """

    method, pattern = texture["method"], texture["pattern"]
    if method not in METHODS:
        raise TextureError(f"texture.method: expected one of {list(METHODS)}, got {method!r}")
    if pattern not in PATTERNS:
        raise TextureError(f"texture.pattern: expected one of {list(PATTERNS)}, got {pattern!r}")
    cloth = dict(texture.get("cloth") or {})
    if cloth.get("enabled") and (parts is None or fit is None):
        raise TextureError(
            "texture.cloth.enabled: the relaxation holds the dimensions with the fit's correction;"
            " pass the config's parts and fit"
        )
    lib = load_library(library_npz)
    t = load_template(template_dir)
    _, V, F = load_ply(fitted_ply, TextureError)
    if not np.array_equal(F, lib["F"]):
        raise TextureError(f"{fitted_ply}: not the library's faces ({len(lib['F'])} in its order)")
    sizing = {k: v for k, v in dict(sizing or {}).items() if k in ("bolt_width", "formulas")}
    dims = tailoring_dimensions(**{k: body[k] for k in MEASUREMENTS if body.get(k) is not None}, **sizing)
    corrector = corrector_for(lib, t)
    results = {}
    for name in METHODS:
        t0 = time.perf_counter()
        uv = correct(corrector, name, V, dims, lib)
        results[name] = (uv, 1000 * (time.perf_counter() - t0))
    probes = t["info"]["uv_probes"]
    before = grain_report(V, F, lib["uv_corners"])
    before["ohashori_jump_cm"] = ohashori_jump(lib["uv_corners"], F, lib["piece"], probes)
    fig = {
        "unit": "cm",
        "method": method,
        "pattern": pattern,
        "ohashori_target_cm": float(dims["mitake"] - dims["kitake"]),
        "before": before,
    }
    timing = {}
    for name, (uv, ms) in results.items():
        rep = grain_report(V, F, uv)
        rep["ohashori_jump_cm"] = ohashori_jump(uv, F, lib["piece"], probes)
        fig[name] = rep
        timing[name] = ms
    uv = results[method][0]
    fig["written"] = method
    if cloth.get("enabled"):
        fitter = Fitter(
            lib, {p: parts[p]["measurements"] for p in parts}, settings_from_config(fit), sizing=sizing
        )
        target = np.array([dims[d] for d in fitter.dim_names])
        relaxer = ClothRelaxer(
            corrector,
            lib["base_V"],
            **{k: cloth[k] for k in CLOTH_SETTINGS},
        )
        t0 = time.perf_counter()
        X, uv = relaxer.relax(V, uv, dims, hold=lambda Y: fitter.correct(Y, target))
        timing["cloth"] = 1000 * (time.perf_counter() - t0)
        # the mesh as written (float32 PLY, rounded), as the fit writes its own
        X = np.round(X, 5).astype(np.float32).astype(np.float64)
        rep = grain_report(X, F, uv)
        rep["ohashori_jump_cm"] = ohashori_jump(uv, F, lib["piece"], probes)
        moved = np.linalg.norm(X - V, axis=1)
        rep["moved_mean_cm"], rep["moved_max_cm"] = float(moved.mean()), float(moved.max())
        got = dimensions(X, {d: lib[f"edges__{d}"] for d in fitter.dim_names})
        rep["dimension_rel_error_max"] = float(max(abs(got[d] / dims[d] - 1) for d in fitter.dim_names))
        rep["from"] = method
        fig["cloth"] = rep
        fig["written"] = "cloth"
        V = X
    # one repeat of the bolt's print at physical scale; tiled, it is the whole bolt
    width, length = TILE_CM[pattern]
    px = float(texture["px_per_cm"])
    png = png_bytes(bolt_image(pattern, width_cm=width, length_cm=length, px_per_cm=px), px_per_cm=px)
    fig["texture_tile_cm"] = [float(width), float(length)]
    out = Path(out_dir)
    tex = np.stack([uv[..., 0] / width, uv[..., 1] / length], axis=-1)
    write_bytes(out / "bolt.png", png)
    write_text(
        out / "kimono.mtl",
        f"# one repeat of the {pattern} bolt, {width:g} x {length:g} cm at {px:g} px/cm; tile it\n"
        "newmtl cloth\nKd 1 1 1\nmap_Kd bolt.png\n",
    )
    write_obj(
        out / "kimono.obj",
        V,
        F,
        tex,
        np.asarray(lib["face_part"]),
        [str(p) for p in lib["part_names"]],
        comment=f"kimono ({fig['written']}), corrected bolt UV (vt = bolt cm / texture size); units: cm",
        material=("kimono.mtl", "cloth"),
    )
    glb = glb_bytes(
        V,
        F,
        uv,
        name="kimono",
        texture_png=png,
        texture_cm=(width, length),
        extras={"unit": "m", "texture_tile_cm": [float(width), float(length)], "pattern": pattern},
    )
    write_bytes(out / "kimono.glb", glb)
    write_ply(
        out / "kimono.ply",
        V,
        F,
        comment=f"kimono as written ({fig['written']}): template vertex order; units: cm",
    )
    write_npy(out / "uv_corners.npy", np.round(uv, 6))
    write_json(out / "metrics.json", round_floats(fig, 6))
    fig["ms"] = timing
    return fig
