"""Virtual try-on in the browser: ``kimono-pipeline serve``.

A Flask app on loopback serves

- ``/``: the try-on page. Body measurements (cm) go to ``POST /api/tryon``; the
  server sizes, fits and texture-corrects the body and answers with a glb of the
  kimono (positions in m; ``TEXCOORD_0`` the corrected bolt UV, ``TEXCOORD_1`` the
  uncorrected one, both as (u, -v) in bolt cm, so the page tiles any bolt print
  by its repeat) whose ``asset.extras`` hold the published table;
- ``/library``: the library's glb with one slider per named morph target;
- ``/api/limits``, ``/api/bolt/<pattern>.png`` (one repeat of a print, 40 px/cm),
  ``/api/library.glb``; the page's scripts and three.js (the files the pages use,
  shipped in ``web/vendor/three`` at the version ``web/package.json`` pins: no
  internet and no npm step at run time).

Bad requests get a 4xx JSON ``{"error": ..., "field": ...}`` naming the field. The
server reads the library once and keeps the fitter and the UV solver factorised;
their solves run one at a time under a lock (numpy releases the GIL inside, the
objects hold scratch state), so concurrent requests never mix. It writes no file.
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections import OrderedDict
from pathlib import Path

from ..errors import RequestError
from ..fit import FitError, Fitter, fit_body, fit_table, settings_from_config
from ..io import load_library, load_template, png_bytes
from ..mesh.gltf import glb_bytes
from ..tailoring.bolt import LayoutError
from ..tailoring.sizing import BODY_LIMITS, MEASUREMENTS, SizingError
from ..tailoring.sizing import REQUIRED as REQUIRED_MEASUREMENTS
from ..texture.prints import PATTERNS, TILE_CM, bolt_image
from ..texture.uv import corrector_for

#: The pages, their scripts and the vendored three.js.
WEB = Path(__file__).with_name("web")
#: a body's JSON is a few hundred bytes; anything much larger is refused (413)
MAX_REQUEST_BYTES = 4096
#: fitted kimono kept in memory (LRU), by body and nothing else
CACHE_SIZE = 64
#: The fields a try-on request may hold (cm), and those it must.
BODY_KEYS = MEASUREMENTS
REQUIRED = REQUIRED_MEASUREMENTS
#: Scale of the bolt print tiles served at ``/api/bolt/<pattern>.png``.
BOLT_PX_PER_CM = 40


class TryOn:
    """Precompute-once try-on for one library: fitter, UV solver and bolt tiles.

    Parameters
    ----------
    library_npz : str or path-like
        The library; ``library.glb`` beside it is served as ``/api/library.glb``.
    config : dict
        config.yaml (``template``, ``parts``, ``fit``, ``sizing``, ``texture``).

    Attributes
    ----------
    fitter : kimono_pipeline.fit.Fitter
    corrector : kimono_pipeline.texture.uv.UVCorrector
    limits : dict
        Per body measurement (:data:`BODY_KEYS`): ``sizing`` (the sizing's
        [lo, hi] cm), ``required`` (bool), ``accepted`` ([lo, hi] cm a request
        may give) and, for the measurements the library was scanned for,
        ``scanned`` ([lo, hi] cm of its shapes) and ``default`` (the base
        shape's, cm).
    patterns : list of str
        The prints served (:data:`~kimono_pipeline.texture.prints.PATTERNS`).
    tile_cm : dict
        Pattern -> [width, length] of one repeat, cm.
    default_pattern : str
        config.yaml ``texture.pattern``.

    Raises
    ------
    FitError
        For a missing, unreadable or incomplete library.
    InputError
        For a missing or incomplete template.
    """

    def __init__(self, library_npz, config: dict):

        self.library_npz = Path(library_npz).resolve()
        lib = self.lib = load_library(library_npz)
        sizing = {k: v for k, v in config["sizing"].items() if k in ("bolt_width", "formulas")}
        sizing["formulas"] = dict(sizing.get("formulas", {}))
        parts = config["parts"]
        self.fitter = Fitter(
            lib,
            {p: parts[p]["measurements"] for p in parts},
            settings_from_config(config["fit"]),
            sizing=sizing,
        )
        self.corrector = corrector_for(lib, load_template(config["template"]))
        self.base_dims = dict(zip(self.fitter.dim_names, lib["dimensions"][0].tolist(), strict=True))
        self.patterns = list(PATTERNS)
        self.tile_cm = {p: [float(x) for x in TILE_CM[p]] for p in self.patterns}
        self._png = {}
        for p in self.patterns:
            w, h = TILE_CM[p]
            img = bolt_image(p, width_cm=w, length_cm=h, px_per_cm=BOLT_PX_PER_CM)
            self._png[p] = png_bytes(img, px_per_cm=BOLT_PX_PER_CM)
        self.default_pattern = config["texture"]["pattern"]
        lo, hi = self.fitter.body_range
        limit = self.fitter.settings.extrapolation_limit
        self.limits = {}
        for k in BODY_KEYS:
            hard = [float(x) for x in BODY_LIMITS[k]]
            entry = {"sizing": hard, "required": k in REQUIRED}
            if k in self.fitter.body_fields:
                i = self.fitter.body_fields.index(k)
                entry["scanned"] = [float(lo[i]), float(hi[i])]
                # inward to whole mm, so that the page's 0.1 cm slider steps land on them
                entry["accepted"] = [
                    max(hard[0], math.ceil(round(10 * (lo[i] - limit * hi[i]), 6)) / 10),
                    min(hard[1], math.floor(round(10 * (hi[i] + limit * hi[i]), 6)) / 10),
                ]
                entry["default"] = float(lib["body_measurements"][0][i])
            else:
                entry["accepted"] = hard
            self.limits[k] = entry
        self._lock = threading.Lock()
        self._cache: OrderedDict = OrderedDict()

    # ---------------------------------------------------------------- requests
    def parse_body(self, payload) -> dict:
        """The body of a request's JSON object, checked field by field.

        Parameters
        ----------
        payload : object
            The request's decoded JSON.

        Returns
        -------
        dict
            Measurement name -> float, cm, for the fields given.

        Raises
        ------
        RequestError
            Naming the field: status 400 for a payload that is not an object, an
            unknown field, a missing required one or a value that is not a
            finite number; 422 for a value outside ``limits[...]["accepted"]``
            or a waist above the hip.
        """
        if not isinstance(payload, dict):
            raise RequestError(
                f"expected a JSON object of body measurements (cm), got {type(payload).__name__}"
            )
        unknown = sorted(set(payload) - set(BODY_KEYS))
        if unknown:
            raise RequestError(
                f"unknown field {unknown[0]!r}; expected some of {list(BODY_KEYS)}", unknown[0]
            )
        body = {}
        for k in BODY_KEYS:
            v = payload.get(k)
            if v is None:
                if k in REQUIRED:
                    raise RequestError(f"field {k!r} is missing: the body's {k} in cm", k)
                continue
            try:  # an int of a thousand digits does not fit a float
                finite = not isinstance(v, bool) and isinstance(v, int | float) and math.isfinite(v)
            except OverflowError:
                finite = False
            if not finite:
                raise RequestError(f"field {k!r}: expected a finite number of cm, got {str(v)[:40]!r}", k)
            lo, hi = self.limits[k]["accepted"]
            if not lo <= v <= hi:
                where = (
                    "the library's scanned range and its extrapolation limit"
                    if "scanned" in self.limits[k]
                    else "the sizing's adult range"
                )
                raise RequestError(f"field {k!r}: {v:g} cm is outside [{lo:g}, {hi:g}] cm ({where})", k, 422)
            body[k] = float(v)
        if body["waist"] > body["hip"]:
            raise RequestError(
                f"field 'waist': {body['waist']:g} cm exceeds hip {body['hip']:g} cm", "waist", 422
            )
        return body

    def tryon(self, body: dict) -> tuple[bytes, dict]:
        """The fitted, texture-corrected kimono of a body and its table; cached by body.

        Fit and UV correction run one at a time under the server's lock; the
        last :data:`CACHE_SIZE` answers are kept.

        Parameters
        ----------
        body : dict
            Measurements, cm, as :meth:`parse_body` returns them.

        Returns
        -------
        glb : bytes
            The kimono (positions in m; ``TEXCOORD_0`` the corrected bolt UV,
            ``TEXCOORD_1`` the library's, both (u, -v) in bolt cm; ``info`` in
            the asset's ``extras``).
        info : dict
            ``unit``, ``body``, ``dimensions`` (per dimension ``target_cm``,
            ``achieved_cm``, ``rel_error``, ``base_rel_error``),
            ``extrapolated_measurements``, ``ms`` (``fit`` and ``texture``),
            ``cached`` (bool) and ``glb_ms``.

        Raises
        ------
        RequestError
            Status 422 for a body the sizing or the library cannot serve (naming
            the measurement its message names, if any), or whose pieces do not
            fit on the bolt (field ``height``).
        """

        key = tuple(sorted(body.items()))
        with self._lock:
            hit = self._cache.get(key)
            if hit is not None:
                self._cache.move_to_end(key)
                return hit[0], {**hit[1], "cached": True, "glb_ms": 0.0}
            t0 = time.perf_counter()
            try:
                res, target = fit_body(self.fitter, body)
            except (FitError, SizingError) as exc:
                field = next((k for k in BODY_KEYS if f"{k}=" in str(exc) or f"{k} " in str(exc)), None)
                raise RequestError(str(exc), field, 422) from None
            t1 = time.perf_counter()
            try:
                uv = self.corrector.correct_global(res["V"], target)
            except LayoutError as exc:  # a body too tall for the bolt: no cutting layout
                raise RequestError(f"the kimono cannot be cut for this body: {exc}", "height", 422) from None
            t2 = time.perf_counter()
        table = fit_table(target, res["dimensions"], self.base_dims)
        info = {
            "unit": "cm",
            "body": body,
            "dimensions": table,
            "extrapolated_measurements": res["extrapolation"],
            "ms": {"fit": 1000 * (t1 - t0), "texture": 1000 * (t2 - t1)},
        }
        glb = glb_bytes(
            res["V"],
            self.lib["F"],
            uv,
            uv_alt_corners=self.lib["uv_corners"],
            texture_cm=(1.0, 1.0),
            split=(self.corrector.vertex, self.corrector.Fs),
            name="kimono",
            extras={"unit": "m", "uv_unit": "bolt cm as (u, -v)", **info},
        )
        info = {**info, "cached": False, "glb_ms": 1000 * (time.perf_counter() - t2)}
        with self._lock:
            self._cache[key] = (glb, info)
            while len(self._cache) > CACHE_SIZE:
                self._cache.popitem(last=False)
        return glb, info

    def bolt_png(self, pattern: str) -> bytes:
        """One repeat of a print as PNG, at :data:`BOLT_PX_PER_CM`.

        Parameters
        ----------
        pattern : str

        Returns
        -------
        bytes

        Raises
        ------
        RequestError
            Status 404 for a pattern not in :attr:`patterns`.
        """
        if pattern not in self._png:
            raise RequestError(
                f"unknown pattern {pattern!r}; expected one of {self.patterns}", "pattern", 404
            )
        return self._png[pattern]


def find_three(explicit=None) -> Path:
    """The three.js directory the pages load from.

    Parameters
    ----------
    explicit : str or path-like, optional
        A three npm package directory; default: the copy shipped with the
        package (``web/vendor/three``).

    Returns
    -------
    pathlib.Path

    Raises
    ------
    FileNotFoundError
        When the directory lacks ``build/three.module.js`` or
        ``examples/jsm/loaders/GLTFLoader.js``.
    """
    candidates = [Path(explicit)] if explicit else [WEB / "vendor/three"]
    for c in candidates:
        if (c / "build/three.module.js").is_file() and (c / "examples/jsm/loaders/GLTFLoader.js").is_file():
            return c
    raise FileNotFoundError(
        f"{candidates[0]}: no three.js there (expected build/three.module.js and "
        "examples/jsm/loaders/GLTFLoader.js)"
    )


def create_app(tryon: TryOn, *, three_dir=None):
    """The Flask app of a :class:`TryOn`: the pages and the API of the module docstring.

    Parameters
    ----------
    tryon : TryOn
    three_dir : str or path-like, optional
        As ``explicit`` of :func:`find_three`.

    Returns
    -------
    flask.Flask

    Raises
    ------
    FileNotFoundError
        When no three.js is found (:func:`find_three`).
    """
    from flask import Flask, Response, jsonify, request, send_from_directory  # noqa: PLC0415
    from werkzeug.exceptions import HTTPException  # noqa: PLC0415

    three = find_three(three_dir).resolve()
    app = Flask("kimono_pipeline.serve.app", static_folder=None)
    app.config["MAX_CONTENT_LENGTH"] = MAX_REQUEST_BYTES
    library_glb = tryon.library_npz.with_name("library.glb")

    def error(message, field=None, status=400):
        return jsonify({"error": message, "field": field}), status

    @app.errorhandler(RequestError)
    def _bad(exc):
        return error(str(exc), exc.field, exc.status)

    @app.errorhandler(HTTPException)
    def _http(exc):
        return error(f"{exc.code} {exc.name}: {exc.description}", None, exc.code)

    @app.errorhandler(Exception)
    def _crash(exc):  # never a traceback page, never a dead server
        app.logger.exception("request failed")
        return error(f"internal error: {type(exc).__name__}: {exc}", None, 500)

    @app.get("/")
    def page_tryon():
        return send_from_directory(WEB, "tryon.html")

    @app.get("/library")
    def page_library():
        return send_from_directory(WEB, "library.html")

    @app.get("/static/<path:name>")
    def static_file(name):
        return send_from_directory(WEB / "static", name)

    @app.get("/vendor/three/<path:name>")
    def three_file(name):
        return send_from_directory(three, name)

    @app.get("/api/limits")
    def limits():
        return jsonify(
            {
                "unit": "cm",
                "order": list(BODY_KEYS),
                "measurements": tryon.limits,
                "patterns": tryon.patterns,
                "tile_cm": tryon.tile_cm,
                "default_pattern": tryon.default_pattern,
                "targets": [str(t) for t in tryon.lib["target_names"]],
            }
        )

    @app.post("/api/tryon")
    def api_tryon():
        if request.content_length is not None and request.content_length > MAX_REQUEST_BYTES:
            return error(
                f"request body of {request.content_length} bytes; at most {MAX_REQUEST_BYTES}", None, 413
            )
        raw = request.get_data(cache=False)
        try:
            payload = json.loads(raw, parse_constant=_no_constant)
        except ValueError as exc:
            return error(f"malformed JSON: {exc}", None, 400)
        body = tryon.parse_body(payload)
        t0 = time.perf_counter()
        glb, info = tryon.tryon(body)
        resp = Response(glb, mimetype="model/gltf-binary")
        resp.headers["X-Server-Ms"] = f"{1000 * (time.perf_counter() - t0):.1f}"
        resp.headers["X-Glb-Ms"] = f"{info['glb_ms']:.1f}"
        resp.headers["X-Cached"] = "1" if info["cached"] else "0"
        resp.headers["Cache-Control"] = "no-store"
        return resp

    @app.get("/api/bolt/<pattern>.png")
    def bolt(pattern):
        return Response(tryon.bolt_png(pattern), mimetype="image/png")

    @app.get("/api/library.glb")
    def library():
        if not library_glb.is_file():
            return error(f"{library_glb}: no library glb beside the library (run the workflow)", None, 404)
        return send_from_directory(library_glb.parent, library_glb.name, mimetype="model/gltf-binary")

    return app


def _no_constant(name):
    raise ValueError(f"{name} is not a number of cm")


def run(library_npz, config: dict, *, host: str = "127.0.0.1", port: int = 8765, three_dir=None) -> None:
    """Start the server (blocks). Loopback unless ``host`` says otherwise.

    Parameters
    ----------
    library_npz : str or path-like
    config : dict
        config.yaml, as :class:`TryOn` reads it.
    host : str
    port : int
    three_dir : str or path-like, optional
        As ``explicit`` of :func:`find_three`.

    Raises
    ------
    FileNotFoundError
        When the library or three.js is missing.
    FitError
        For an unreadable or incomplete library.
    """
    from werkzeug.serving import run_simple  # noqa: PLC0415

    lib = Path(library_npz)
    if not lib.is_file():
        raise FileNotFoundError(f"{lib}: library not found (build it: snakemake --cores 2)")
    t0 = time.perf_counter()
    app = create_app(TryOn(lib, config), three_dir=three_dir)
    print(
        f"kimono-pipeline serve: ready in {time.perf_counter() - t0:.1f} s at http://{host}:{port}/",
        flush=True,
    )
    run_simple(host, port, app, threaded=True, use_reloader=False, use_debugger=False)
