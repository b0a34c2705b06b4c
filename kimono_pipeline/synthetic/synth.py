"""Synthetic raw scans: body -> tailoring -> worn kimono -> scan + ground truth.

``run_synth`` writes one scan directory; ``make_raw_scans`` regenerates the
shipped ``raw_scans/`` (manifest, template, 15 scans) byte-identically.
Units: scans in the profile's unit (meta.yaml says so), truth and template in cm.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np

from .. import __version__
from ..io import write_json, write_npy, write_npz, write_obj, write_ply, write_text
from ..tailoring.bolt import PART_NAMES
from ..tailoring.sizing import SCANNED, tailoring_dimensions
from .garment import Kimono, build_kimono, make_spec
from .profiles import PROFILES, write_scan_mesh
from .scanner import ScannerSettings, scan

log = logging.getLogger(__name__)

#: The base body (JIS 9AR standard) and the fourteen targets of the shipped library
#: (``profile``: the scanner's, :data:`~.profiles.PROFILES`; default ``virtual``).
BASE = {"id": "base_9AR", "height": 158.0, "bust": 83.0, "waist": 64.0, "hip": 91.0, "yuki": 65.0}
TARGETS = [
    {"id": "petite_7AP", "height": 148.0, "bust": 80.0, "waist": 61.0, "hip": 87.0, "yuki": 61.0},
    {"id": "S_7AR", "height": 153.0, "bust": 80.0, "waist": 61.0, "hip": 89.0, "yuki": 63.0},
    {"id": "S_narrow", "height": 155.0, "bust": 78.0, "waist": 60.0, "hip": 86.0, "yuki": 64.0},
    {"id": "short_wide", "height": 152.0, "bust": 90.0, "waist": 74.0, "hip": 97.0, "yuki": 62.0},
    {"id": "M_long_arm", "height": 158.0, "bust": 83.0, "waist": 64.0, "hip": 91.0, "yuki": 69.0},
    {"id": "M_wide", "height": 158.0, "bust": 88.0, "waist": 70.0, "hip": 96.0, "yuki": 65.0},
    {"id": "L_11AR", "height": 160.0, "bust": 86.0, "waist": 67.0, "hip": 93.0, "yuki": 66.0},
    {"id": "LL_15AR", "height": 160.0, "bust": 92.0, "waist": 76.0, "hip": 99.0, "yuki": 66.0},
    {"id": "tall_slim", "height": 166.0, "bust": 80.0, "waist": 62.0, "hip": 88.0, "yuki": 68.0},
    {"id": "tall_9AT", "height": 168.0, "bust": 85.0, "waist": 66.0, "hip": 93.0, "yuki": 69.0},
    # arms off the yuki ~ 0.4 height + 2 line of the ten above, one longer, one
    # shorter: without them M_long_arm alone carries yuki apart from height, and
    # leaving it out leaves the library blind to arm length (docs/decisions.md;
    # with them, its leave-one-out fit from the truth library is 7.57 mm off the
    # truth, mean: benchmarks/figures/fit_truth_library.json)
    {"id": "S_long_arm", "height": 153.0, "bust": 80.0, "waist": 61.0, "hip": 89.0, "yuki": 66.0},
    {"id": "L_short_arm", "height": 160.0, "bust": 86.0, "waist": 67.0, "hip": 93.0, "yuki": 63.0},
    # two sizes as other kinds of scanners deliver them (profiles.PROFILES): OBJ + JPEG
    # atlas in metres, Z up, on a turntable; a dense PLY without colours, with holes
    {"id": "mid_tall", "height": 163.0, "bust": 84.0, "waist": 65.0, "hip": 92.0, "yuki": 67.0,
     "profile": "photogrammetry"},
    {"id": "short_round", "height": 150.0, "bust": 86.0, "waist": 70.0, "hip": 94.0, "yuki": 62.0,
     "profile": "structured_light"},
]  # fmt: skip
#: The body measurements a scan's meta.yaml and the manifest give.
BODY_KEYS = SCANNED
#: The seed of the base set-up's bare dress-form scan (its own pose and noise).
FORM_SEED = 2000
#: Target edge length of the template, cm (12 732 vertices).
TEMPLATE_EDGE = 1.3


def base_dims() -> dict:
    """The tailoring dimensions of the base body :data:`BASE`, by the standard sizing.

    Returns
    -------
    dict
        :func:`~kimono_pipeline.tailoring.sizing.tailoring_dimensions` of :data:`BASE`, cm.
    """
    return tailoring_dimensions(**{k: BASE[k] for k in BODY_KEYS})


def template_spec() -> dict:
    """The template's grid spec (topology) and weld map, from the base body.

    Returns
    -------
    dict
        :func:`~kimono_pipeline.synthetic.garment.make_spec` of :func:`base_dims`
        at :data:`TEMPLATE_EDGE`, with ``_weld``: the spec every shipped scan's
        garment is built with.
    """
    d = base_dims()
    spec = make_spec(d, edge=TEMPLATE_EDGE)
    return build_kimono(d, spec=spec).spec


def kimono_for(body: dict, spec: dict) -> Kimono:
    """The virtual tailor's kimono for a body, in a given topology.

    Parameters
    ----------
    body : dict
        Body measurements, cm (:data:`BODY_KEYS`; ``yuki`` may be None or absent).
    spec : dict
        Grid spec with ``_weld`` (:func:`template_spec`).

    Returns
    -------
    Kimono

    Raises
    ------
    SizingError
        For a body the standard sizing cannot serve.
    GarmentError
        For a body whose garment cannot be built with ``spec``.
    LayoutError
        When the pieces do not fit on the bolt.
    """
    dims = tailoring_dimensions(**{k: body[k] for k in BODY_KEYS if body.get(k) is not None})
    return build_kimono(dims, spec=spec)


def write_template(out: Path, kimono: Kimono) -> None:
    """Write the base template: npz (source of truth) + OBJ to look at + a JSON summary.

    Parameters
    ----------
    out : path-like
        The template directory; gets ``template.npz`` (``V``, ``F``,
        ``uv_corners``, ``face_part``, ``vertex_param``, ``part_names``,
        ``spec_json``, ``dims_json``, ``info_json``, ``unit`` and
        ``edges_<dimension>``; cm), ``template.obj`` (cm, bolt UV in cm) and
        ``template.json``.
    kimono : Kimono
        The base body's garment.
    """
    out = Path(out)
    spec = {k: v for k, v in kimono.spec.items() if k != "_weld"}
    arrays = {
        "V": kimono.V.astype(np.float64),
        "F": kimono.F.astype(np.int64),
        "uv_corners": kimono.uv.astype(np.float64),
        "face_part": kimono.face_part.astype(np.int64),
        "vertex_param": kimono.vertex_param.astype(np.float64),
        "part_names": np.array(PART_NAMES),
        "spec_json": np.array(json.dumps(spec, sort_keys=True)),
        "dims_json": np.array(json.dumps(kimono.dims, sort_keys=True)),
        "info_json": np.array(json.dumps(kimono.info, sort_keys=True)),
        "unit": np.array("cm"),
    }
    for name, e in kimono.edge_sets.items():
        arrays[f"edges_{name}"] = e.astype(np.int64)
    write_npz(out / "template.npz", **arrays)
    write_obj(
        out / "template.obj",
        kimono.V,
        kimono.F,
        kimono.uv,
        kimono.face_part,
        PART_NAMES,
        comment="kimono_pipeline base template; units: cm (xyz and bolt UV)",
    )
    write_json(
        out / "template.json",
        {
            "unit": "cm",
            "vertices": len(kimono.V),
            "faces": len(kimono.F),
            "edge_sets": sorted(kimono.edge_sets),
            "parts": list(PART_NAMES),
            "generator_version": __version__,
        },
    )


def run_synth(
    body: dict,
    *,
    seed: int,
    out,
    spec: dict | None = None,
    settings: ScannerSettings | None = None,
    scan_id: str | None = None,
    profile: str = "virtual",
    dress_form: str | None = None,
) -> dict:
    """Generate, scan and write one scan directory.

    Writes the mesh as ``profile``'s scanner writes it (``virtual``: ``scan.ply``, mm,
    scan frame, vertex colours; :data:`~.profiles.PROFILES`), ``meta.yaml``
    (``units``, ``file`` unless ``scan.ply``, ``body_cm``, the scanner) and ``truth/``:
    ``kimono_surface.ply`` (cm, template frame and topology),
    ``correspondence.npy`` ((n, 3) float32 cm: the true position of each
    template vertex), ``uv_corners.npy`` ((m, 3, 2) float32, bolt cm),
    ``dimensions.json`` (cm) and ``pose.json`` (template cm -> the file's frame and unit).

    Parameters
    ----------
    body : dict
        Body measurements, cm.
    seed : int
        The scan's random seed (:func:`~kimono_pipeline.synthetic.scanner.scan`).
    out : path-like
        The scan directory.
    spec : dict, optional
        Grid spec with ``_weld``; default: :func:`template_spec`.
    settings : ScannerSettings, optional
        Default: the profile's.
    scan_id : str, optional
        The id in meta.yaml; default: the directory's name.
    profile : str
        A key of :data:`~.profiles.PROFILES`.
    dress_form : str, optional
        meta.yaml's ``dress_form``: the directory (relative to ``out``) where
        :func:`run_form_scan` writes the set-up's bare form.

    Returns
    -------
    dict
        ``id``, ``vertices`` and ``faces`` of the scan, ``bytes`` of its mesh file.

    Raises
    ------
    SizingError, GarmentError, LayoutError
        For a body whose garment cannot be made (:func:`kimono_for`).
    """
    out = Path(out)
    spec = spec or template_spec()
    k = kimono_for(body, spec)
    prof = PROFILES[profile]
    s = settings or prof.settings()
    r = scan(k, body, seed=seed, settings=s)
    name, A = write_scan_mesh(out, r["V"], r["F"], r["colors"], prof)
    if profile != "virtual":
        M = A @ np.array(r["pose"]["matrix"])
        r["pose"] = {"from": "template frame, cm", "to": f"scan frame, {prof.unit}", "matrix": M.tolist()}
    scanner = {
        "kind": "virtual (kimono_pipeline.scanner)",  # as the shipped meta.yaml files say
        "views": int(sum(s.rings)),
        "noise_mm": s.noise_mm,
        "poisson_depth": s.poisson_depth,
        "seed": int(seed),
    }
    if profile != "virtual":
        scanner["kind"] = f"virtual (kimono_pipeline.scanner), profile {profile}"
    meta = {
        "id": scan_id or out.name,
        "units": prof.unit,
        **({"file": name} if name != "scan.ply" else {}),
        **({"dress_form": dress_form} if dress_form else {}),
        "body_cm": {key: float(body[key]) for key in BODY_KEYS if body.get(key) is not None},
        "scanner": scanner,
        "generator_version": __version__,
    }
    write_text(out / "meta.yaml", _yaml(meta))
    truth = out / "truth"
    write_ply(
        truth / "kimono_surface.ply",
        k.V,
        k.F,
        comment="true kimono surface, template topology; units: cm, template frame",
    )
    write_npy(truth / "correspondence.npy", k.V.astype(np.float32))
    write_npy(truth / "uv_corners.npy", k.uv.astype(np.float32))
    write_json(
        truth / "dimensions.json",
        {
            "unit": "cm",
            **{key: v for key, v in k.dims.items() if isinstance(v, float) and not isinstance(v, bool)},
        },
    )
    write_json(truth / "pose.json", r["pose"])
    return {
        "id": meta["id"],
        "vertices": r["stats"]["vertices"],
        "faces": r["stats"]["faces"],
        "bytes": (out / name).stat().st_size,
    }


def run_form_scan(body: dict, *, seed: int, out, spec: dict | None = None, of: str) -> dict:
    """Scan the bare dress form of a kimono's set-up and write it as a scan directory.

    The form stands as it does under the kimono of ``body`` (its neck, hands and stand
    placed from that garment), scanned alone in a pose of its own (``seed``). Writes
    ``scan.ply`` (mm, vertex colours), ``meta.yaml`` (``units``, ``up: +y``, the scanner,
    ``notes``) and ``truth/pose.json`` (template cm -> the form scan's mm).

    Parameters
    ----------
    body : dict
        Body measurements, cm.
    seed : int
    out : path-like
    spec : dict, optional
        Grid spec with ``_weld``; default: :func:`template_spec`.
    of : str
        The id of the kimono scan whose set-up this is (for ``notes``).

    Returns
    -------
    dict
        ``id``, ``vertices``, ``faces``, ``bytes``.
    """
    out = Path(out)
    k = kimono_for(body, spec or template_spec())
    s = ScannerSettings()
    r = scan(k, body, seed=seed, settings=s, garment=False)
    write_ply(
        out / "scan.ply", r["V"], r["F"], r["colors"], comment="bare dress form, virtual scan; units: mm"
    )
    meta = {
        "id": out.name,
        "units": "mm",
        "up": "+y",
        "scanner": {
            "kind": "virtual (kimono_pipeline.scanner)",
            "views": int(sum(s.rings)),
            "seed": int(seed),
        },
        "notes": f"the bare dress form of {of}'s set-up, scanned without the kimono",
        "generator_version": __version__,
    }
    write_text(out / "meta.yaml", _yaml(meta))
    write_json(out / "truth" / "pose.json", r["pose"])
    return {
        "id": meta["id"],
        "vertices": len(r["V"]),
        "faces": len(r["F"]),
        "bytes": (out / "scan.ply").stat().st_size,
    }


def _yaml(obj, indent=0) -> str:
    """Tiny deterministic YAML writer for nested dicts of scalars."""
    lines = []
    pad = "  " * indent
    for key, value in obj.items():
        if isinstance(value, dict):
            lines.append(f"{pad}{key}:")
            lines.append(_yaml(value, indent + 1).rstrip("\n"))
        elif isinstance(value, str):
            lines.append(f"{pad}{key}: {json.dumps(value)}")
        else:
            lines.append(f"{pad}{key}: {value}")
    return "\n".join(lines) + "\n"


def make_raw_scans(out) -> list[dict]:
    """Regenerate ``raw_scans/``: template, manifest, the 15 scans and the base set-up's
    bare dress form (``base_9AR/dress_form/``; deterministic).

    Parameters
    ----------
    out : path-like
        The directory: gets ``template/``, one directory per body of
        :data:`BASE` and :data:`TARGETS` (seeds 1000, 1001, ...) and
        ``manifest.tsv``.

    Returns
    -------
    list of dict
        :func:`run_synth`'s answer per scan, base first.
    """
    out = Path(out)
    d = base_dims()
    spec = make_spec(d, edge=TEMPLATE_EDGE)
    base = build_kimono(d, spec=spec)
    spec = base.spec
    write_template(out / "template", base)
    rows = []
    report = []
    bodies = [BASE, *TARGETS]
    for i, body in enumerate(bodies):
        role = "base" if i == 0 else "target"
        seed = 1000 + i
        log.info("make-raw-scans: scan %d/%d %s", i + 1, len(bodies), body["id"])
        profile = body.get("profile", "virtual")
        form = "dress_form" if body is BASE else None  # the base set-up's bare form, scanned too
        rep = run_synth(
            body,
            seed=seed,
            out=out / body["id"],
            spec=spec,
            scan_id=body["id"],
            profile=profile,
            dress_form=form,
        )
        report.append(rep)
        if form:
            run_form_scan(body, seed=FORM_SEED, out=out / body["id"] / form, spec=spec, of=body["id"])
        source = f"synthetic:kimono_pipeline {__version__} seed={seed}"
        if profile != "virtual":
            source += f" profile={profile}"
        rows.append([body["id"], role] + [f"{body[k]:g}" for k in BODY_KEYS] + [source])
    header = ["id", "role", *BODY_KEYS, "source"]
    write_text(out / "manifest.tsv", "\n".join("\t".join(r) for r in [header, *rows]) + "\n")
    return report
