"""The run's report: one self-contained HTML page (``results/report/index.html``).

It shows, from the artefacts of a run (units: cm unless a column names another):

- the scans, with the figures of each stage (clean, register, correspond, measure);
- the library's dimension table;
- per body the published table's columns (target, achieved, relative error, the
  base mesh's error), the extrapolation flag and the texture metrics before and
  after, with the renders before/after and the parts laid on the bolt;
- the truth comparisons and benchmark figures kept in ``benchmarks/figures/*.json``
  (``benchmarks/save_figures.py``): the pipeline never reads ground truth itself,
  so the page shows what those scripts measured, with the command and commit.

Images are embedded as data URIs, so the page is one file that can be sent on.
The page is a pure function of its inputs (no clock, no host name): the same run
gives the same bytes.
"""

from __future__ import annotations

import base64
import csv
import html
import json
from pathlib import Path

from .errors import InputError
from .io import write_text

#: the renders shown per body, in this order (render.run writes them)
RENDER_NAMES = [
    f"{pattern}_{state}_{view}"
    for pattern in ("check", "asanoha")
    for state in ("before", "after")
    for view in ("front", "back")
]
#: the bolt layouts shown per body, in this order (render.run writes them)
LAYOUT_NAMES = ["bolt_check_before", "bolt_check_after"]
#: benchmarks/figures/<name>.json shown, in this order (benchmarks/save_figures.py writes them)
FIGURE_NAMES = (
    "run_all", "register", "correspond", "scan_variants", "fit", "fit_truth_library", "texture",
    "uv_floor", "serve",
)  # fmt: skip

_CSS = """
body{font:14px/1.4 system-ui,sans-serif;margin:1.5em auto;max-width:1200px;color:#222;padding:0 1em}
h1{font-size:1.6em}h2{border-bottom:2px solid #8b1e3f;padding-bottom:.2em;margin-top:2em}
table{border-collapse:collapse;margin:.6em 0;font-variant-numeric:tabular-nums}
td,th{border:1px solid #ccc;padding:2px 7px;text-align:right}th{background:#f3eef0}
td:first-child,th:first-child{text-align:left}
.bad{background:#fbd3d3}.ok{background:#dff2df}
.imgs{display:flex;flex-wrap:wrap;gap:6px}.imgs figure{margin:0;text-align:center;font-size:12px}
.imgs img{height:260px;border:1px solid #ddd;background:#fff}
.layout{overflow-x:auto;margin:.4em 0}.layout figure{margin:0;text-align:left;font-size:12px}
.layout img{display:block;border:1px solid #ddd}
pre{background:#f6f6f6;padding:.6em;overflow-x:auto;font-size:12px;max-height:28em}
nav a{margin-right:1em}.wide{overflow-x:auto}
"""


def _fmt(v, nd: int = 3) -> str:
    if isinstance(v, bool) or v is None:
        return html.escape(str(v))
    if isinstance(v, float):
        return f"{v:.{nd}f}"
    return html.escape(str(v))


def _table(header, rows, classes=None) -> str:
    """An HTML table; ``classes[i][j]`` (optional) is the CSS class of a cell."""
    out = ['<div class="wide"><table><tr>', *(f"<th>{html.escape(str(h))}</th>" for h in header), "</tr>"]
    for i, row in enumerate(rows):
        cells = []
        for j, v in enumerate(row):
            c = classes[i][j] if classes else ""
            cells.append(f'<td class="{c}">{v}</td>' if c else f"<td>{v}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</table></div>")
    return "".join(out)


def _img(png: Path, caption: str) -> str:
    data = base64.b64encode(Path(png).read_bytes()).decode("ascii")
    return (
        f'<figure><img alt="{html.escape(caption)}" src="data:image/png;base64,{data}">'
        f"<figcaption>{html.escape(caption)}</figcaption></figure>"
    )


def _read_json(path) -> dict:
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError) as e:
        raise InputError(f"{path}: cannot read the JSON the report needs ({e})") from e


def scans_section(summary_tsv, stage_jsons: dict) -> str:
    """The report's scans section: the scan summary and each scan's stage figures.

    Parameters
    ----------
    summary_tsv : path
        ``summarize_scans``' table, shown as it is.
    stage_jsons : dict
        Scan id -> ``clean``/``register``/``correspond``/``measure`` -> the
        stage's JSON path.

    Returns
    -------
    str
        HTML; surface distances in mm, the rest as the stages give them.

    Raises
    ------
    InputError
        A stage JSON that cannot be read.
    """
    with open(summary_tsv, newline="") as f:
        summary = list(csv.DictReader(f, delimiter="\t"))
    header = list(summary[0]) if summary else []
    parts = ["<h2 id=scans>Scans</h2>", f"<p>{len(summary)} scans, from <code>{summary_tsv}</code>.</p>"]
    parts.append(_table(header, [[html.escape(r[h]) for h in header] for r in summary]))
    rows = []
    for sid, paths in stage_jsons.items():
        c = _read_json(paths["clean"])
        g = _read_json(paths["register"])
        k = _read_json(paths["correspond"])
        m = _read_json(paths["measure"])
        dev = m.get("checked_against_sizing", {})
        worst = max(dev.items(), key=lambda kv: abs(kv[1]["deviation"])) if dev else ("", {"deviation": 0.0})
        sd = k.get("surface_distance_cm", {})
        rows.append(
            [
                html.escape(sid),
                _fmt(c.get("faces_in")),
                _fmt(c.get("faces_out")),
                _fmt(c.get("mannequin_vertices_removed")),
                _fmt(c.get("components_removed")),
                _fmt(g.get("fitness")),
                _fmt(g.get("inlier_rmse_cm")),
                _fmt(g.get("yaw_deg"), 1),
                _fmt(10 * sd.get("mean", float("nan")), 2),
                _fmt(10 * sd.get("p95", float("nan")), 2),
                _fmt(k.get("edge_stretch", {}).get("median")),
                f"{html.escape(worst[0])} {100 * worst[1]['deviation']:+.2f} %",
            ]
        )
    parts.append(
        "<h3>Stage figures per scan</h3><p>Every scan shown passed measure_scan: its long dimensions are "
        "within the library's acceptance limit of its manifest body's sizing.</p>"
    )
    parts.append(
        _table(
            [
                "scan",
                "faces in",
                "faces kept",
                "mannequin vertices removed",
                "fragments removed",
                "ICP fitness",
                "ICP RMSE (cm)",
                "yaw (deg)",
                "surface dist. mean (mm)",
                "surface dist. p95 (mm)",
                "edge stretch median",
                "worst dimension vs sizing",
            ],
            rows,
        )
    )
    return "\n".join(parts)


def library_section(dimensions_csv, library_json) -> str:
    """The report's library section: the library's dimension table.

    Parameters
    ----------
    dimensions_csv : path
        ``build_library``'s dimensions.csv (cm), shown as it is.
    library_json : path
        ``build_library``'s library.json (its ``base``).

    Returns
    -------
    str
        HTML.

    Raises
    ------
    InputError
        A library.json that cannot be read.
    """
    with open(dimensions_csv, newline="") as f:
        rows = list(csv.reader(f))
    lib = _read_json(library_json)
    head = (
        f"<h2 id=library>Library</h2><p>{len(rows) - 1} shapes (base "
        f"<code>{html.escape(str(lib.get('base')))}</code>), dimensions in cm, "
        f"from <code>{dimensions_csv}</code>.</p>"
    )
    return head + _table(rows[0], [[html.escape(v) for v in r] for r in rows[1:]])


def body_section(name: str, fit_json, metrics_json, render_dir) -> str:
    """The report's section of one fitted body.

    The published table's columns (a relative error within 0.5 % is marked
    ok), the extrapolation flag, the texture metrics of every UV state, the
    renders (:data:`RENDER_NAMES`) and the bolt layouts (:data:`LAYOUT_NAMES`),
    embedded.

    Parameters
    ----------
    name : str
        The body's name.
    fit_json : path
        ``fit_body``'s fit.json.
    metrics_json : path
        ``correct_texture``'s metrics.json.
    render_dir : path
        ``render_texture``'s directory of PNGs.

    Returns
    -------
    str
        HTML; lengths in cm, the cloth relaxation's moves in mm.

    Raises
    ------
    InputError
        A fit.json or metrics.json that cannot be read.
    """
    fit = _read_json(fit_json)
    met = _read_json(metrics_json)
    rows, classes = [], []
    for dim, d in sorted(fit["dimensions"].items()):
        rows.append(
            [
                html.escape(dim),
                _fmt(d["target_cm"], 2),
                _fmt(d["achieved_cm"], 2),
                f"{100 * d['rel_error']:+.3f} %",
                f"{100 * d['base_rel_error']:+.2f} %",
            ]
        )
        classes.append(["", "", "", "ok" if abs(d["rel_error"]) <= 0.005 else "bad", ""])
    ex = fit.get("extrapolation")
    flag = (
        f"<p class=bad>extrapolated: {html.escape(json.dumps(fit.get('extrapolated_measurements')))}</p>"
        if ex
        else "<p>within the scanned range</p>"
    )
    parts = [
        f"<h2 id=body-{html.escape(name)}>Body {html.escape(name)}</h2>",
        f"<p>body (cm): {html.escape(json.dumps(fit.get('body', {}), sort_keys=True))}</p>",
        flag,
        "<h3>Dimensions: the published table</h3>",
        _table(
            ["dimension", "target (cm)", "achieved (cm)", "relative error", "base mesh error"], rows, classes
        ),
        f"<p>mean |error| {100 * fit['rel_error_mean']:.4f} %, max {100 * fit['rel_error_max']:.4f} % "
        f"(base mesh: mean {100 * fit['base_rel_error_mean']:.2f} %, "
        f"max {100 * fit['base_rel_error_max']:.2f} %); "
        "seam gap the parts would leave unblended: "
        + html.escape(", ".join(f"{k} {v:.2f} cm" for k, v in fit["seam_gap_unblended_cm_max"].items()))
        + f"; dihedral change at the seams p95 {fit['crease']['seam_p95_deg']:.1f} deg.</p>",
        "<h3>Texture: bolt grain on the cloth</h3>",
    ]
    states = [s for s in ("before", "global", "local", "cloth") if s in met]
    written = met.get("written", met.get("method"))

    def label(state: str) -> str:
        text = f"cloth ({met['cloth']['from']} relaxed)" if state == "cloth" else state
        return html.escape(text + (" (written)" if state == written else ""))

    keys = ["stretch_dev_p95", "shear_deg_p95", "flipped", "ohashori_jump_cm"]
    parts.append(
        _table(
            ["UVs", "warp/weft |s-1| p95", "shear p95 (deg)", "flipped triangles", "ohashori jump (cm)"],
            [[label(s)] + [_fmt(met[s][k]) for k in keys] for s in states],
        )
    )
    relaxed = ""
    if "cloth" in met:
        c = met["cloth"]
        relaxed = (
            f" Relaxed toward cloth, the vertices moved {10 * c['moved_mean_cm']:.2f} mm on average"
            f" (max {10 * c['moved_max_cm']:.1f} mm) from the fit, every dimension within"
            f" {100 * c['dimension_rel_error_max']:.4f} % of its target."
        )
    parts.append(
        f"<p>pattern {html.escape(str(met.get('pattern')))}, ohashori jump to reach "
        f"{_fmt(met.get('ohashori_target_cm'), 2)} cm (mitake − kitake).{relaxed}</p>"
    )
    render_dir = Path(render_dir)
    parts.append('<div class="imgs">')
    parts += [_img(render_dir / f"{n}.png", n.replace("_", " ")) for n in RENDER_NAMES]
    parts.append(
        "</div><h3>UV layout: the parts on the bolt</h3><p>The bolt unrolled from its start (left), "
        "at its true scale (3 px/cm); the cloth each part shows is printed, the rest (seam allowances, "
        "cloth folded out of sight) faded. Scroll sideways.</p>"
    )
    parts += [
        f'<div class="layout">{_img(render_dir / f"{n}.png", n.replace("_", " "))}</div>'
        for n in LAYOUT_NAMES
    ]
    return "\n".join(parts)


def figures_section(figure_jsons) -> str:
    """The report's section of the truth comparisons and benchmark figures.

    Parameters
    ----------
    figure_jsons : sequence of path
        ``benchmarks/figures/*.json`` records (``benchmarks/save_figures.py``:
        ``name``, ``about``, ``command``, ``commit``, ``date``, ``figures``,
        ``stdout``).

    Returns
    -------
    str
        HTML: per record, its figures and its full output.

    Raises
    ------
    InputError
        A record that cannot be read.
    """
    parts = [
        "<h2 id=figures>Truth comparisons and benchmarks</h2>",
        "<p>Measured by the benchmark scripts against the generator's ground truth (which the pipeline never "
        "reads), kept in <code>benchmarks/figures/</code>; rerun them with "
        "<code>.venv/bin/python benchmarks/save_figures.py</code>.</p>",
    ]
    for path in figure_jsons:
        rec = _read_json(path)
        parts.append(
            f"<h3>{html.escape(rec['name'])}: {html.escape(rec['about'])}</h3>"
            f"<p><code>{html.escape(rec['command'])}</code> at commit "
            f"<code>{html.escape(rec['commit'])}</code>, "
            f"{html.escape(rec['date'])}</p>"
        )
        figs = rec.get("figures", {})
        if figs:
            parts.append(_table(["figure", "value"], [[html.escape(k), _fmt(v, 3)] for k, v in figs.items()]))
        parts.append(
            f"<details><summary>full output</summary><pre>{html.escape(rec['stdout'])}</pre></details>"
        )
    return "\n".join(parts)


def build_report(*, summary_tsv, stage_jsons, dimensions_csv, library_json, bodies, figure_jsons) -> str:
    """The report page as a string.

    Parameters
    ----------
    summary_tsv : path
        ``summarize_scans``' table.
    stage_jsons : dict
        scan id -> {"clean", "register", "correspond", "measure"} -> JSON path.
    dimensions_csv, library_json : path
        ``build_library``'s dimensions.csv and library.json.
    bodies : dict
        body name -> {"fit", "metrics", "renders"}: fit.json, metrics.json, render directory.
    figure_jsons : list of path
        ``benchmarks/figures/*.json`` records.

    Returns
    -------
    str
        One self-contained HTML page, images embedded; the same inputs give the
        same text.

    Raises
    ------
    InputError
        An input JSON that cannot be read.
    """
    nav = "".join(
        f'<a href="#{a}">{html.escape(t)}</a>'
        for a, t in [("scans", "Scans"), ("library", "Library")]
        + [(f"body-{b}", b) for b in bodies]
        + [("figures", "Truth and benchmarks")]
    )
    sections = [
        scans_section(summary_tsv, stage_jsons),
        library_section(dimensions_csv, library_json),
        *(body_section(b, p["fit"], p["metrics"], p["renders"]) for b, p in bodies.items()),
        figures_section(figure_jsons),
    ]
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        "<title>kimono_pipeline report</title>"
        f"<style>{_CSS}</style></head><body>\n<h1>kimono_pipeline report</h1>\n"
        f"<nav>{nav}</nav>\n" + "\n".join(sections) + "\n</body></html>\n"
    )


def run(*, summary_tsv, stage_jsons, dimensions_csv, library_json, bodies, figure_jsons, out_html) -> int:
    """Write the report page atomically.

    Parameters
    ----------
    summary_tsv, stage_jsons, dimensions_csv, library_json, bodies, figure_jsons
        As :func:`build_report`.
    out_html : path
        The page written.

    Returns
    -------
    int
        The page's size in bytes (UTF-8).

    Raises
    ------
    InputError
        An input JSON that cannot be read; nothing is written then.
    """
    text = build_report(
        summary_tsv=summary_tsv,
        stage_jsons=stage_jsons,
        dimensions_csv=dimensions_csv,
        library_json=library_json,
        bodies=bodies,
        figure_jsons=figure_jsons,
    )
    write_text(out_html, text)
    return len(text.encode("utf-8"))


def inputs_from_results(results_dir, figures_dir, body_names=None) -> dict:
    """The keyword arguments of :func:`run` for a results directory laid out by the workflow.

    Parameters
    ----------
    results_dir : path
        The workflow's results directory; the scan ids come from its summary
        table.
    figures_dir : path
        ``benchmarks/figures``.
    body_names : sequence of str, optional
        The bodies, in config.yaml's order; by default every body in
        ``fit_body/``, sorted.

    Returns
    -------
    dict
        ``summary_tsv``, ``stage_jsons``, ``dimensions_csv``, ``library_json``,
        ``bodies`` and ``figure_jsons`` (all but ``out_html``).

    Raises
    ------
    FileNotFoundError
        No scan summary, or any other input missing (the first is named, with
        how many are missing).
    """
    r = Path(results_dir)
    summary = r / "summarize_scans/summary.tsv"
    if not summary.exists():
        raise FileNotFoundError(f"{summary}: no scan summary; run the workflow first")
    with open(summary, newline="") as f:
        ids = [row["id"] for row in csv.DictReader(f, delimiter="\t")]
    stages = {
        "clean": "clean_scan",
        "register": "register_scan",
        "correspond": "correspond_scan",
        "measure": "measure_scan",
    }
    stage_jsons = {s: {k: r / d / f"{s}.json" for k, d in stages.items()} for s in ids}
    names = list(body_names) if body_names else sorted(p.parent.name for p in r.glob("fit_body/*/fit.json"))
    bodies = {
        b: {
            "fit": r / "fit_body" / b / "fit.json",
            "metrics": r / "correct_texture" / b / "metrics.json",
            "renders": r / "render_texture" / b,
        }
        for b in names
    }
    missing = [
        str(p)
        for p in [summary, r / "library/dimensions.csv", r / "library/library.json"]
        + [p for d in stage_jsons.values() for p in d.values()]
        + [p for d in bodies.values() for p in d.values()]
        if not Path(p).exists()
    ]
    if missing:
        raise FileNotFoundError(
            f"{missing[0]}: missing ({len(missing)} report inputs missing); run the workflow first"
        )
    return {
        "summary_tsv": summary,
        "stage_jsons": stage_jsons,
        "dimensions_csv": r / "library/dimensions.csv",
        "library_json": r / "library/library.json",
        "bodies": bodies,
        "figure_jsons": figure_jsons(figures_dir),
    }


def figure_jsons(figures_dir) -> list[Path]:
    """The benchmark figure files that exist, in :data:`FIGURE_NAMES` order.

    Parameters
    ----------
    figures_dir : path
        ``benchmarks/figures``.

    Returns
    -------
    list of Path
        ``<figures_dir>/<name>.json`` per name of :data:`FIGURE_NAMES`; one not
        measured yet (a first run) is left out.
    """
    return [f for n in FIGURE_NAMES if (f := Path(figures_dir) / f"{n}.json").exists()]
