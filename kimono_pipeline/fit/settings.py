"""The fit's settings (config.yaml ``fit:``)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class FitSettings:
    """Options of :class:`Fitter`.

    The stage ``fit_body`` takes them from config.yaml ``fit:``
    (:func:`settings_from_config`); the others keep these defaults. What the
    defaults give is in docs/results.md: every dimension of the 6 config bodies
    met to 0.0 %, and 3.52 / 8.23 mm leave-one-out, 2.00 / 5.62 mm fresh-body
    vertex error (mean / p95). The reasons behind the method are in
    docs/method/fit.md.

    Parameters
    ----------
    lambdas : tuple of (str, float)
        (dimension, weight) pairs: the weight lambda of each dimension's
        relative residual in the L1 objective (config.yaml ``fit: lambda:``, a
        mapping). A name that is not a dimension of the library is refused.
    default_lambda : float
        The weight of every dimension ``lambdas`` does not name.
    bounds : tuple of float
        (low, high) of every blend weight.
    prior_weight : float
        Weight of the prior: the squared distance of the weights from the
        regression's, measured as mean squared vertex motion (cm^2), not as
        weight change. The dimensions leave the shape between the measured
        lines free; the prior fills it in from the library's shapes.
    ridge : float
        Ridge of each part's linear regression of the library's shapes on its
        driving measurements (standardised units; the intercept is free).
    iterations : int
        Largest number of IRLS iterations.
    tolerance : float
        Stop when an iteration lowers the objective by less than this share of it.
    l1_epsilon : float
        Smoothing of ``|r|`` (relative residual) in the IRLS weights,
        ``lambda / sqrt(r^2 + eps^2)``.
    max_step : float
        Largest change of any weight in one iteration.
    blend_screening : float
        Screening ``s`` of the parts' blend, ``(L + s I) m = s * membership`` on
        the mesh graph: larger is a narrower band at the seams.
    link_distance : float
        cm: when the skirt shares no seam with the other parts, its vertices
        within this distance of the parts cut from the same pieces are linked
        to their nearest vertex there, so that both blend alike at the fold.
    correction_epsilon : float
        ``eps`` of the final correction's smoothness, ``K = L^T L + eps I`` on
        the mesh graph.
    correction_iterations : int
        Gauss-Newton steps of the final correction.
    dimension_correction : bool
        False: stop after the weights (an ablation; the dimensions are then the
        blend's). The correction makes the dimensions exact and hardly moves the
        shape: without it, 3.52 / 8.20 mm leave-one-out, 2.00 / 5.61 fresh.
    extrapolation_limit : float
        How far a body measurement may lie outside the library's scanned range,
        as a share of the range's upper end, and still be fitted (flagged as
        extrapolation); further out it is refused.
    """

    lambdas: tuple = ()
    default_lambda: float = 0.5
    bounds: tuple = (-1.0, 2.0)
    prior_weight: float = 1.0
    ridge: float = 1e-3
    iterations: int = 40
    tolerance: float = 1e-4
    l1_epsilon: float = 1e-6
    max_step: float = 0.5
    blend_screening: float = 0.05
    link_distance: float = 3.0
    correction_epsilon: float = 1e-3
    correction_iterations: int = 3
    dimension_correction: bool = True
    extrapolation_limit: float = 0.05


def settings_from_config(cfg: dict) -> FitSettings:
    """The fit's settings from config.yaml ``fit:``.

    Parameters
    ----------
    cfg : dict
        Field -> value of :class:`FitSettings`; ``lambda`` is the mapping
        dimension -> weight (``lambdas``), ``bounds`` a list.

    Returns
    -------
    FitSettings
    """
    kw = dict(cfg)
    if "lambda" in kw:
        kw["lambdas"] = tuple(sorted(kw.pop("lambda").items()))
    if "bounds" in kw:
        kw["bounds"] = tuple(kw["bounds"])
    return FitSettings(**kw)
