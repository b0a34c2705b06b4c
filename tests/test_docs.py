"""The documentation holds: docs/results.md quotes benchmarks/figures/*.json, every link
and every docs/ citation in the code resolves, and the README stays a user's page."""

import json
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FIGURES = {
    p.name: json.loads(p.read_text(encoding="utf-8")) for p in (ROOT / "benchmarks/figures").glob("*.json")
}
NUMBER = re.compile(r"(?<![\w.])-?\d+(?:\.\d+)?")


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def test_results_md_quotes_each_field_as_its_json_has_it():
    lines = (ROOT / "docs/results.md").read_text(encoding="utf-8").splitlines()
    checked, wrong = 0, []
    for line in lines:
        if not line.startswith("|") or "`" not in line:
            continue
        cells = _cells(line)
        fields = re.findall(r"`([a-z0-9_]+)`", cells[-1])
        known = [f for f in fields if any(f in j.get("figures", {}) for j in FIGURES.values())]
        if not known:
            continue
        text = [re.sub(r"(?<=\d)[ ,\u202f](?=\d{3}\b)", "", c).replace("−", "-") for c in cells[1:-1]]
        numbers = [n for c in text for n in NUMBER.findall(c)]
        for f in known:
            values = {j["figures"][f] for j in FIGURES.values() if f in j.get("figures", {})}
            ok = any(
                abs(float(n) - float(v)) <= 0.5 * 10 ** -(len(n.split(".")[1]) if "." in n else 0) + 1e-9
                for n in numbers
                for v in values
                if isinstance(v, (int, float))
            )
            checked += 1
            if not ok:
                wrong.append((f, sorted(values), numbers))
    assert checked >= 30  # the page's tables, not a handful of rows
    assert wrong == []


def test_results_md_gives_each_file_s_commit_and_date():
    text = (ROOT / "docs/results.md").read_text(encoding="utf-8")
    for name, j in FIGURES.items():
        row = next((line for line in text.splitlines() if line.startswith(f"| `{name}` |")), None)
        assert row is not None, name
        commit = str(j["commit"]).split()[0][:7]
        assert commit in row and str(j["date"])[:10] in row, (name, row)


def _links(md: Path):
    for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", md.read_text(encoding="utf-8")):
        if "://" not in target:
            yield target


def test_every_relative_link_of_the_readme_and_docs_resolves():
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
    broken = [(p.relative_to(ROOT), t) for p in pages for t in _links(p) if not (p.parent / t).exists()]
    assert len(pages) > 10
    assert broken == []


def test_what_the_code_cites_in_docs_exists():
    cited = set()
    for p in [*(ROOT / "kimono_pipeline").rglob("*.py"), *(ROOT / "tests").glob("*.py")]:
        if "vendor" in p.parts:
            continue
        cited |= set(re.findall(r"docs/[\w/]+\.md", p.read_text(encoding="utf-8")))
    assert cited  # the sizing, the bolt and the method cite docs/
    assert sorted(c for c in cited if not (ROOT / c).is_file()) == []
    text = (ROOT / "docs/tailoring.md").read_text(encoding="utf-8")
    for section in ("2.6", "3.1", "3.2", "3.3"):  # sizing.py, constants.py and bolt.py cite these
        assert re.search(rf"^#+ {re.escape(section)} ", text, re.M), section


def test_readme_is_a_user_s_page():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 200
    assert not re.search(r"20\d\d-\d\d-\d\d", text)  # no dated figures
    for command in ("make run", "make test", "make serve"):
        assert command in text


def test_the_report_shows_every_figure_file_save_figures_writes():
    import importlib.util

    from kimono_pipeline.report import FIGURE_NAMES

    spec = importlib.util.spec_from_file_location("save_figures", ROOT / "benchmarks/save_figures.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert (
        sorted(FIGURE_NAMES)
        == sorted(mod.SCRIPTS)
        == sorted(p.stem for p in (ROOT / "benchmarks/figures").glob("*.json"))
    )
