"""Stage ``correspond_scan``: a registered scan -> the template's topology on it."""

from __future__ import annotations

import numpy as np

from ..errors import CorrespondError
from ..io import load_ply, load_template, round_floats, write_json, write_ply
from ..tailoring.sizing import body_dimensions
from .settings import CorrespondSettings
from .solver import Corresponder


def correspond(
    template_V,
    template_F,
    face_part,
    part_names,
    V,
    F,
    *,
    uv=None,
    settings=None,
    dims=None,
    template_dims=None,
    centre_back=None,
    edge_sets=None,
):
    """Put one scan into correspondence with the template, in one call.

    :class:`Corresponder` set up for the template, then :meth:`Corresponder.fit`.

    Parameters
    ----------
    template_V : (n, 3) float
        Base template vertices, cm, template frame.
    template_F : (m, 3) int
        Its faces.
    face_part : (m,) int
        Bolt piece of every template face (index into ``part_names``).
    part_names : sequence of str
        The pieces' names.
    V : (k, 3) float
        The registered scan's vertices, cm, template frame.
    F : (f, 3) int
        The scan's faces.
    uv : (m, 3, 2) float, optional
        The template's bolt UV per face corner, cm.
    settings : CorrespondSettings, optional
    dims : dict, optional
        The scanned kimono's tailoring dimensions, name -> cm.
    template_dims : dict, optional
        The template's tailoring dimensions, name -> cm.
    centre_back : (k, 2) int, optional
        The template's 着丈 edge set.
    edge_sets : dict, optional
        The template's edge sets, dimension -> (k, 2) int.

    Returns
    -------
    X : (n, 3) float
        The template's vertices on the scan, cm.
    figures : dict
        As :meth:`Corresponder.fit`.

    Raises
    ------
    CorrespondError
        As :class:`Corresponder` and :meth:`Corresponder.fit`.
    RowsError
        ``dims`` without a dimension the key rows need.
    """
    co = Corresponder(
        template_V,
        template_F,
        face_part,
        part_names,
        uv,
        settings=settings,
        template_dims=template_dims,
        centre_back=centre_back,
        edge_sets=edge_sets,
    )
    return co.fit(V, F, dims=dims)


def run(registered_ply, template_dir, out_ply, out_json, *, body=None, sizing=None, **settings) -> dict:
    """Stage ``correspond_scan``: registered scan -> the template's vertices on it.

    Parameters
    ----------
    registered_ply : path
        The registered scan (cm, template frame).
    template_dir : path
        The directory of template.npz (:func:`kimono_pipeline.io.load_template`).
    out_ply : path
        Gets the template's vertices on the scan and its faces, in the
        template's vertex order, cm.
    out_json : path
        Gets the figures.
    body : dict, optional
        The measurements (cm) the scanned kimono was tailored for; its
        tailoring dimensions
        (:func:`kimono_pipeline.tailoring.sizing.tailoring_dimensions` with
        ``sizing``) give the pieces' stretch and the rows that need them.
    sizing : dict, optional
        ``bolt_width`` and ``formulas``.
    **settings
        Fields of :class:`CorrespondSettings`, ``max_surface_distance`` (cm,
        default 0.5): the largest mean distance of the scan from the fitted
        template, and ``min_coverage`` (default 0.6): the least share of the
        template's vertices within 1 cm of the scan.

    Returns
    -------
    dict
        The figures written (:meth:`Corresponder.fit`'s, plus ``unit`` and
        ``vertices``).

    Raises
    ------
    CorrespondError
        Naming the file: an unreadable scan, a missing opening, a scan farther
        from the fit than ``max_surface_distance`` (not this garment) or one that
        covers less of it than ``min_coverage``; nothing is written then.
    SizingError
        A ``body`` the formulas or the bolt cannot serve.
    InputError
        An unreadable or incomplete template.
    """

    _, V, F = load_ply(registered_ply, CorrespondError)
    t = load_template(template_dir)
    TV, TF, fp, names, uv = t["V"], t["F"], t["face_part"], t["part_names"], t["uv_corners"]
    max_mean = settings.pop("max_surface_distance", 0.5)
    min_coverage = settings.pop("min_coverage", 0.6)
    dims = None
    if body is not None:
        dims = body_dimensions(body, **(sizing or {}))
    try:
        X, fig = correspond(
            TV,
            TF,
            fp,
            names,
            V,
            F,
            uv=uv,
            settings=CorrespondSettings(**settings),
            dims=dims,
            template_dims=t["dims"],
            centre_back=t.get("edges_kitake"),
            edge_sets={k[6:]: v for k, v in t.items() if k.startswith("edges_")},
        )
    except CorrespondError as exc:
        raise CorrespondError(f"{registered_ply}: {exc}") from None
    # this garment: the fitted template explains the scan (the scan's holes, a
    # scanner's occlusions, are no reason to refuse it) and covers enough of it
    if fig["scan_to_template_cm"]["mean"] > max_mean:
        raise CorrespondError(
            f"{registered_ply}: the scan lies {fig['scan_to_template_cm']['mean']:.2f} cm from the fitted "
            f"template on average (at most {max_mean} cm): not this garment"
        )
    if fig["coverage"] < min_coverage:
        raise CorrespondError(
            f"{registered_ply}: the scan covers {100 * fig['coverage']:.0f} % of the fitted template "
            f"(at least {100 * min_coverage:.0f} %): too little of the garment was scanned"
        )
    fig["unit"] = "cm"
    fig["vertices"] = int(len(X))
    # float32 on disk, like every PLY here; rounded so that reruns are byte-identical
    write_ply(out_ply, np.round(X, 5), TF, comment="corresponded: template topology on the scan; units: cm")
    write_json(out_json, round_floats(fig, 6))
    return fig
