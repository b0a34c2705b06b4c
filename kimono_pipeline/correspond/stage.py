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
    """One call: the template's vertices ((n, 3), cm) on scan ``V``, ``F`` and the
    figures; ``dims``, ``template_dims`` (cm), ``centre_back`` (the template's
    着丈 edge set) and ``edge_sets`` as in :class:`Corresponder`."""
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
    """Stage ``correspond_scan``: registered scan (cm, template frame) -> the
    template's vertices on it (PLY in the template's vertex order, cm) + figures JSON.

    ``body``: the measurements (cm) the scanned kimono was tailored for; its
    tailoring dimensions (:func:`kimono_pipeline.tailoring.sizing.tailoring_dimensions`
    with ``sizing``: ``bolt_width``, ``formulas``) give the pieces' stretch.

    Raises :class:`CorrespondError` naming the file when an opening is missing
    or the fit stays far from the scan; nothing is written then.
    """

    _, V, F = load_ply(registered_ply, CorrespondError)
    t = load_template(template_dir)
    TV, TF, fp, names, uv = t["V"], t["F"], t["face_part"], t["part_names"], t["uv_corners"]
    max_mean = settings.pop("max_surface_distance", 0.5)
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
    if fig["surface_distance_cm"]["mean"] > max_mean:
        raise CorrespondError(
            f"{registered_ply}: the fitted template stays {fig['surface_distance_cm']['mean']:.2f} cm "
            f"from the scan on average (at most {max_mean} cm): not this garment"
        )
    fig["unit"] = "cm"
    fig["vertices"] = int(len(X))
    # float32 on disk, like every PLY here; rounded so that reruns are byte-identical
    write_ply(out_ply, np.round(X, 5), TF, comment="corresponded: template topology on the scan; units: cm")
    write_json(out_json, round_floats(fig, 6))
    return fig
