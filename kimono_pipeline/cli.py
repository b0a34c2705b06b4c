"""``kimono-pipeline``: the command line of every stage (units: cm unless named)."""

from __future__ import annotations

import argparse
import json
import logging
import os
import shutil
import sys
import tempfile
import time
import traceback
from pathlib import Path

import numpy as np

from .errors import InputError
from .tailoring.sizing import MEASUREMENTS

log = logging.getLogger("kimono_pipeline.cli")


#: what a --scan directory holds
SCAN_DIR_HELP = "scan directory (meta.yaml and its mesh: scan.ply, .obj, .glb, .gltf or .stl)"


def _body_args(p):
    p.add_argument("--height", type=float, required=True, help="cm")
    p.add_argument("--bust", type=float, required=True, help="cm")
    p.add_argument("--waist", type=float, required=True, help="cm")
    p.add_argument("--hip", type=float, required=True, help="cm")
    p.add_argument("--yuki", type=float, default=None, help="measured 裄, cm (optional)")
    p.add_argument("--neck", type=float, default=None, help="neck girth, cm (optional)")


def _body(a) -> dict:
    return {k: getattr(a, k) for k in MEASUREMENTS if getattr(a, k) is not None}


def main(argv=None) -> int:
    """Run one ``kimono-pipeline`` subcommand.

    A user error (an :class:`~kimono_pipeline.errors.InputError`, or a file that
    cannot be read or written) is printed on one line on stderr, with its
    traceback under ``--verbose``; progress lines go to stderr unless
    ``--quiet``; each subcommand prints its result on stdout.

    Parameters
    ----------
    argv : list of str, optional
        The arguments; default: ``sys.argv[1:]``.

    Returns
    -------
    int
        The exit status: 0 on success, 2 for a user error.

    Raises
    ------
    SystemExit
        From argparse, for bad arguments (status 2) or ``--help`` (status 0).
    """
    ap = argparse.ArgumentParser(prog="kimono-pipeline", description=__doc__)
    ap.add_argument("--verbose", action="store_true", help="print the traceback of an error")
    ap.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    sub = ap.add_subparsers(dest="cmd", required=True)

    p = sub.add_parser("sizing", help="body measurements -> tailoring dimensions (cm)")
    _body_args(p)
    p.add_argument("--bolt-width", type=float, default=None, help="cm")
    p.add_argument("--formula", action="append", default=[], metavar="NAME=CHOICE")
    p.add_argument("--json", action="store_true", help="print a JSON object")

    p = sub.add_parser("synth", help="generate a kimono for a body and scan it")
    _body_args(p)
    p.add_argument("--seed", type=int, required=True)
    p.add_argument("--out", required=True)
    p.add_argument(
        "--template", default=None, help="template directory whose topology to use (default: rebuild)"
    )
    p.add_argument(
        "--profile",
        default="virtual",
        help="scanner profile: virtual (default), structured_light, photogrammetry or phone_lidar",
    )

    p = sub.add_parser("make-raw-scans", help="regenerate the shipped raw_scans/")
    p.add_argument("--out", default="raw_scans")

    p = sub.add_parser("validate", help="check config.yaml and the manifest")
    p.add_argument("--config", default="config.yaml")
    p.add_argument("--manifest", default=None)

    p = sub.add_parser("summarize-scan", help="per-scan summary JSON")
    p.add_argument("--scan", required=True)
    p.add_argument("--out", required=True)

    p = sub.add_parser("summarize-scans", help="per-scan summary JSONs -> summary.tsv in manifest order")
    p.add_argument("--config", default="config.yaml", help="its manifest gives the scans")
    p.add_argument("--summaries", default="results/summarize_scan", help="directory of <id>.json")
    p.add_argument("--out", required=True)

    p = sub.add_parser("clean-scan", help="remove duplicates, mannequin parts, fragments")
    p.add_argument(
        "--scan",
        required=True,
        help=SCAN_DIR_HELP,
    )
    p.add_argument("--out", required=True, help="writes clean.ply and clean.json")

    p = sub.add_parser("register-scan", help="clean, then scan -> template frame and unit (cm)")
    p.add_argument(
        "--scan",
        required=True,
        help=SCAN_DIR_HELP,
    )
    p.add_argument("--template", default="raw_scans/template")
    p.add_argument("--out", required=True, help="writes clean.ply/.json and registered.ply, register.json")

    sized = "the sizing of its meta.yaml's body_cm gives the pieces' stretch"
    defaults = "default: the standard sizing and the package's settings, which config.yaml repeats"
    p = sub.add_parser("correspond-scan", help="template deformed onto a registered scan (cm)")
    p.add_argument("--registered", required=True, help="registered scan PLY (cm, template frame)")
    p.add_argument("--scan", help=f"the scan directory it came from: {sized} (default: measured on the fit)")
    p.add_argument("--template", default="raw_scans/template")
    p.add_argument("--config", help=f"config.yaml whose sizing: and correspond: are used ({defaults})")
    p.add_argument("--out", required=True, help="writes corresponded.ply and correspond.json")

    p = sub.add_parser("process-scan", help="clean, register and correspond one scan directory")
    p.add_argument("--scan", required=True, help=f"scan directory (meta.yaml and its mesh); {sized}")
    p.add_argument("--template", default="raw_scans/template")
    p.add_argument(
        "--config", help=f"config.yaml whose sizing:, clean:, register: and correspond: are used ({defaults})"
    )
    p.add_argument(
        "--out",
        required=True,
        help="writes clean.ply, registered.ply, corresponded.ply and clean/register/correspond.json",
    )

    for name, text in (
        ("build-parts", "template -> parts.npz/.json (face label per part, seams)"),
        ("build-edge-sets", "template -> parts and edge_sets.npz/.json (measuring lines per part)"),
    ):
        p = sub.add_parser(name, help=text)
        p.add_argument("--config", default="config.yaml", help="its template and parts: are used")
        p.add_argument("--out", required=True)

    p = sub.add_parser("measure-scan", help="one corresponded scan -> its dimensions (cm), accepted or not")
    p.add_argument("--config", default="config.yaml", help="manifest, template and library.accept")
    p.add_argument("--id", required=True, help="the scan's manifest id")
    p.add_argument("--corresponded", default="results/correspond_scan", help="directory of <id>.ply/.json")
    p.add_argument("--edge-sets", default="results/build_edge_sets/edge_sets.npz")
    p.add_argument("--out", required=True, help="the measure JSON")

    p = sub.add_parser(
        "build-library", help="corresponded scans -> library.npz, library.glb, dimensions.csv (cm; glb in m)"
    )
    p.add_argument("--config", default="config.yaml", help="manifest, template, base_scan, parts, library")
    p.add_argument(
        "--corresponded",
        default="results/correspond_scan",
        help="directory of <id>.ply and <id>.json from correspond-scan, one per manifest row",
    )
    p.add_argument("--out", required=True, help="also gets parts.npz, edge_sets.npz and measure/<id>.json")

    p = sub.add_parser("fit", help="library + body measurements -> kimono.ply, kimono.glb, fit.json (cm)")
    p.add_argument("--library", default="results/library/library.npz")
    _body_args(p)
    p.add_argument("--config", default="config.yaml", help="its parts, fit and sizing settings are used")
    p.add_argument("--out", required=True)

    p = sub.add_parser(
        "correct-texture", help="fitted kimono -> corrected bolt UV, OBJ+MTL+PNG, glb, metrics.json (cm)"
    )
    p.add_argument("--fitted", required=True, help="kimono.ply of `fit`")
    p.add_argument("--library", default="results/library/library.npz")
    _body_args(p)
    p.add_argument(
        "--config",
        default="config.yaml",
        help="its template, texture, sizing, parts and fit settings are used",
    )
    p.add_argument("--out", required=True)

    p = sub.add_parser(
        "render-texture", help="front/back renders before/after and the parts on the bolt (PNG)"
    )
    p.add_argument("--fitted", required=True, help="kimono.ply of `fit`")
    p.add_argument("--uv", required=True, help="uv_corners.npy of `correct-texture`")
    p.add_argument(
        "--corrected", default=None, help="kimono.ply of `correct-texture` (the mesh its UV is for)"
    )
    p.add_argument("--library", default="results/library/library.npz")
    p.add_argument("--config", default="config.yaml")
    p.add_argument("--out", required=True)

    p = sub.add_parser("report", help="the run's report page results/report/index.html (self-contained)")
    p.add_argument("--results", default="results", help="a results directory laid out by the workflow")
    p.add_argument("--figures", default="benchmarks/figures", help="benchmark figure JSONs to show")
    p.add_argument("--config", default="config.yaml", help="its bodies, in this order")
    p.add_argument("--out", default="results/report/index.html")

    p = sub.add_parser("serve", help="try-on and library pages in the browser (loopback web server)")
    p.add_argument("--library", default="results/library/library.npz")
    p.add_argument("--config", default="config.yaml", help="its template, parts, fit, sizing, texture")
    p.add_argument("--host", default="127.0.0.1", help="loopback by default")
    p.add_argument("--port", type=int, default=8765)
    p.add_argument(
        "--three",
        default=None,
        help="a three.js npm package directory (default: the copy shipped in the package)",
    )

    a = ap.parse_args(argv)
    _progress_to_stderr(a.quiet)
    try:
        return _dispatch(a)
    except (
        InputError,
        OSError,
    ) as exc:  # the package's user errors and unreadable files; a bug keeps its traceback
        if a.verbose:
            traceback.print_exc()
        print(f"kimono-pipeline {a.cmd}: error: {exc}", file=sys.stderr)
        return 2


class _Elapsed(logging.Formatter):
    def format(self, record):
        return f"[{record.relativeCreated / 1000:6.1f} s] {record.getMessage()}"


class _staged:
    """A temporary directory beside ``out`` for a command of several steps; its files
    move into ``out`` only when every step has succeeded, so a refused step leaves
    nothing of the earlier ones (and an existing ``out`` keeps its files)."""

    def __init__(self, out):

        self.out = Path(out)

    def __enter__(self):

        self.out.parent.mkdir(parents=True, exist_ok=True)
        self.tmp = Path(tempfile.mkdtemp(prefix=f".{self.out.name}.", suffix=".tmp", dir=self.out.parent))
        return self.tmp

    def __exit__(self, kind, exc, tb):

        try:
            if kind is None:
                for src in sorted(p for p in self.tmp.rglob("*") if p.is_file()):
                    dst = self.out / src.relative_to(self.tmp)
                    dst.parent.mkdir(parents=True, exist_ok=True)
                    os.replace(src, dst)
        finally:
            shutil.rmtree(self.tmp, ignore_errors=True)
        return False


def _progress_to_stderr(quiet: bool) -> None:
    """Long stages log their steps (``kimono_pipeline.*`` loggers, INFO); the CLI
    shows them on stderr, timed from the start, so stdout keeps only the result."""
    root = logging.getLogger("kimono_pipeline")
    root.handlers.clear()
    if quiet:
        root.setLevel(logging.WARNING)
        return
    h = logging.StreamHandler(sys.stderr)
    h.setFormatter(_Elapsed())
    root.addHandler(h)
    root.setLevel(logging.INFO)
    root.propagate = False


def _dispatch(a) -> int:
    if a.cmd == "sizing":
        from .tailoring.sizing import DIMENSION_NAMES, tailoring_dimensions

        formulas = {}
        for item in a.formula:
            if "=" not in item:
                raise InputError(f"--formula expects NAME=CHOICE, got {item!r}")
            k, v = item.split("=", 1)
            formulas[k] = v
        kw = {"formulas": formulas}
        if a.bolt_width is not None:
            kw["bolt_width"] = a.bolt_width
        d = tailoring_dimensions(**_body(a), **kw)
        if a.json:
            print(json.dumps(d, indent=2))
        else:
            for k in DIMENSION_NAMES:
                print(f"{k:14s} {d[k]:8.2f} cm")
        return 0
    if a.cmd == "synth":
        from .synthetic.profiles import PROFILES
        from .synthetic.synth import run_synth, template_spec

        if a.profile not in PROFILES:
            raise InputError(f"--profile: {a.profile!r} is not one of {', '.join(PROFILES)}")
        spec = template_spec() if a.template is None else _spec_from_template(a.template)
        rep = run_synth(_body(a), seed=a.seed, out=a.out, spec=spec, profile=a.profile)
        print(json.dumps(rep))
        return 0
    if a.cmd == "make-raw-scans":
        from .synthetic.synth import make_raw_scans

        t0 = time.perf_counter()
        rep = make_raw_scans(a.out)
        for r in rep:
            print(json.dumps(r))
        print(f"generated {len(rep)} scans in {time.perf_counter() - t0:.1f} s")
        return 0
    if a.cmd == "validate":
        from .config import load_config, load_manifest

        cfg = load_config(a.config)
        rows = load_manifest(a.manifest or cfg["manifest"])
        ids = [r["id"] for r in rows]
        if cfg["base_scan"] not in ids:
            raise InputError(f"{a.config}: key 'base_scan': {cfg['base_scan']!r} is not a manifest id")
        print(f"ok: {len(rows)} scans, {len(cfg['bodies'])} bodies")
        return 0
    if a.cmd == "clean-scan":
        from .scan.clean import run as run_clean

        out = Path(a.out)
        print(json.dumps(run_clean(a.scan, out / "clean.ply", out / "clean.json")))
        return 0
    if a.cmd == "register-scan":
        from .scan.clean import run as run_clean
        from .scan.register import run

        with _staged(a.out) as out:
            run_clean(a.scan, out / "clean.ply", out / "clean.json")
            fig = run(
                a.scan, a.template, out / "registered.ply", out / "register.json", ply=out / "clean.ply"
            )
        print(json.dumps({k: fig[k] for k in ("unit", "fitness", "inlier_rmse_cm", "yaw_deg")}))
        return 0
    if a.cmd in ("correspond-scan", "process-scan"):
        from .config import ManifestError, load_config
        from .correspond.stage import run as run_correspond
        from .scan.files import meta_body
        from .tailoring.sizing import body_dimensions, sizing_options

        body = meta_body(a.scan) if a.scan else None
        sizing, stage = {}, {"clean": {}, "register": {}, "correspond": {}}
        if a.config:  # the workflow's settings; without, the package's defaults (config.yaml repeats them)
            cfg = load_config(a.config)
            sizing = sizing_options(cfg["sizing"])
            stage.update({k: dict(cfg[k]) for k in stage if cfg.get(k)})
        if body is not None:
            try:
                body_dimensions(body, **sizing)
            except InputError as exc:
                raise ManifestError(f"{Path(a.scan) / 'meta.yaml'}: field 'body_cm': {exc}") from None
        else:
            log.warning(
                "%s: no body_cm in meta.yaml: every stretch is measured on the fit", a.scan or a.registered
            )
        with _staged(a.out) as out:
            registered = Path(a.registered) if a.cmd == "correspond-scan" else out / "registered.ply"
            if a.cmd == "process-scan":
                from .scan.clean import run as run_clean
                from .scan.register import run as run_register

                log.info("process-scan: 1/3 clean %s", a.scan)
                run_clean(a.scan, out / "clean.ply", out / "clean.json", **stage["clean"])
                log.info("process-scan: 2/3 register")
                run_register(
                    a.scan,
                    a.template,
                    registered,
                    out / "register.json",
                    ply=out / "clean.ply",
                    **stage["register"],
                )
                log.info("process-scan: 3/3 correspond")
            fig = run_correspond(
                registered,
                a.template,
                out / "corresponded.ply",
                out / "correspond.json",
                body=body,
                sizing=sizing,
                **stage["correspond"],
            )
        print(json.dumps({k: fig[k] for k in ("surface_distance_cm", "openings_used", "sized_stretch")}))
        return 0
    if a.cmd == "fit":
        from .config import load_config
        from .fit import run as run_fit

        cfg = load_config(a.config)
        if not Path(a.library).is_file():
            raise InputError(f"{a.library}: library not found (build it: snakemake --cores 2)")
        fig = run_fit(a.library, _body(a), a.out, parts=cfg["parts"], fit=cfg["fit"], sizing=cfg["sizing"])
        keys = ("rel_error_mean", "rel_error_max", "base_rel_error_mean", "extrapolation", "fit_ms")
        print(json.dumps({k: fig[k] for k in keys}))
        return 0
    if a.cmd in ("correct-texture", "render-texture"):
        from .config import load_config

        cfg = load_config(a.config)
        if a.cmd == "correct-texture":
            from .texture.stage import run as run_texture

            fig = run_texture(
                a.fitted,
                a.library,
                cfg["template"],
                _body(a),
                a.out,
                texture=cfg["texture"],
                sizing=cfg["sizing"],
                parts=cfg["parts"],
                fit=cfg["fit"],
            )
            print(json.dumps({k: fig[k] for k in ("before", "global", "local", "cloth", "ms") if k in fig}))
        else:
            from .texture.render import run as run_render

            tx = cfg["texture"]
            names = run_render(
                a.fitted,
                a.uv,
                a.library,
                a.out,
                px_per_cm=tx["render_px_per_cm"],
                patterns=tx["render_patterns"],
                corrected_ply=a.corrected,
            )
            print(json.dumps(names))
        return 0
    if a.cmd in ("build-parts", "build-edge-sets", "build-library"):
        return _library_stages(a)
    if a.cmd == "report":
        from .config import load_config
        from .report import inputs_from_results, run

        names = [b["name"] for b in load_config(a.config)["bodies"]]
        size = run(out_html=a.out, **inputs_from_results(a.results, a.figures, names))
        print(json.dumps({"out": a.out, "bytes": size}))
        return 0
    if a.cmd == "serve":
        from .config import load_config
        from .serve.app import run

        run(a.library, load_config(a.config), host=a.host, port=a.port, three_dir=a.three)
        return 0
    if a.cmd in ("summarize-scans", "measure-scan"):
        from .config import load_config, load_manifest

        cfg = load_config(a.config)
        rows = load_manifest(cfg["manifest"])
        if a.cmd == "summarize-scans":
            from .scan.summary import run_table

            jsons = [Path(a.summaries) / f"{r['id']}.json" for r in rows]
            missing = [str(j) for j in jsons if not j.is_file()]
            if missing:
                raise InputError(f"{missing[0]}: missing: run summarize-scan for every manifest row first")
            print(json.dumps({"scans": run_table(jsons, cfg["manifest"], a.out), "out": a.out}))
            return 0
        from .library.build import run_measure

        row = next((r for r in rows if r["id"] == a.id), None)
        if row is None:
            raise InputError(f"--id: {a.id!r} is not an id of {cfg['manifest']}")
        src = Path(a.corresponded)
        fig = run_measure(
            a.id, row, src / f"{a.id}.ply", src / f"{a.id}.json", cfg["template"], a.edge_sets, a.out,
            accept=cfg["library"]["accept"],
        )  # fmt: skip
        print(json.dumps(fig["checked_against_sizing"]))
        return 0
    if a.cmd == "summarize-scan":
        from .scan.summary import run

        print(json.dumps(run(a.scan, a.out)))
        return 0
    raise AssertionError(a.cmd)


def _library_stages(a) -> int:

    from .config import load_config, load_manifest
    from .library import build as library
    from .library import edge_sets, parts
    from .tailoring.sizing import sizing_options

    cfg = load_config(a.config)
    if a.cmd == "build-library":  # every input first: no stage output is written for a run that cannot end
        rows = load_manifest(cfg["manifest"])
        src = Path(a.corresponded)
        plys = {r["id"]: src / f"{r['id']}.ply" for r in rows}
        for r in rows:
            for f in (plys[r["id"]], src / f"{r['id']}.json"):
                if not f.is_file():
                    raise InputError(f"{f}: missing: run correspond-scan for scan {r['id']} first")
    with _staged(a.out) as out:
        fig = parts.run(cfg["template"], out / "parts.npz", out / "parts.json", parts=cfg["parts"])
        if a.cmd == "build-parts":
            result = fig["faces_per_part"]
        else:
            fig = edge_sets.run(
                cfg["template"], out / "parts.npz", out / "edge_sets.npz", out / "edge_sets.json",
                parts=cfg["parts"],
            )  # fmt: skip
            result = fig["parts"]
        if a.cmd == "build-library":
            measures = {r["id"]: out / "measure" / f"{r['id']}.json" for r in rows}
            for i, r in enumerate(rows):
                log.info("build-library: measure %d/%d %s", i + 1, len(rows), r["id"])
                library.run_measure(
                    r["id"], r, plys[r["id"]], src / f"{r['id']}.json", cfg["template"],
                    out / "edge_sets.npz", measures[r["id"]], accept=cfg["library"]["accept"],
                )  # fmt: skip
            fig = library.run(
                rows, cfg["base_scan"], plys, measures, cfg["template"], out / "parts.npz",
                out / "edge_sets.npz", out, sizing=sizing_options(cfg["sizing"]),
            )  # fmt: skip
            result = {"base": fig["base"], "targets": fig["targets"], "out": str(Path(a.out) / "library.npz")}
    print(json.dumps(result))
    return 0


def _spec_from_template(path) -> dict:

    from .synthetic.synth import template_spec

    with np.load(f"{path}/template.npz") as z:
        spec = json.loads(str(z["spec_json"]))
    # the weld map is rebuilt from the same spec (deterministic)
    full = template_spec()
    if {k: v for k, v in full.items() if k != "_weld"} != spec:
        raise InputError(f"{path}/template.npz: field 'spec_json' differs from this generator's")
    return full


if __name__ == "__main__":
    raise SystemExit(main())
