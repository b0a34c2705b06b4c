"""The package's layers (docs/architecture.md): imports go down, at the top of a module,
without cycles; the public API resolves; each rule depends on the modules it runs."""

import ast
import functools
import importlib
from pathlib import Path

import pytest

import kimono_pipeline

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "kimono_pipeline"

#: bottom to top; a module may import from its own layer and those below
LAYERS = [
    ("errors", "io"),
    ("tailoring",),
    ("mesh",),
    ("config",),
    ("scan",),
    ("correspond",),
    ("library",),
    ("fit",),
    ("texture",),
    ("report",),
    ("serve",),
    ("cli",),
]
#: the data generator: above everything it uses, and used by the CLI only
SYNTHETIC_MAY_USE = {"errors", "io", "tailoring", "mesh", "texture.prints", "synthetic"}
#: imported inside the functions that need them (0.3-3 s to import each)
HEAVY = {"open3d", "pymeshlab", "igl", "trimesh", "flask", "werkzeug"}


def _modules():
    out = {}
    for p in sorted(PKG.rglob("*.py")):
        if "node_modules" in p.parts or "vendor" in p.parts:
            continue
        parts = list(p.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


MODULES = _modules()


def _imports(path: Path, name: str, *, top_only: bool):
    """(node, absolute module) of every from-import of the package in a file."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    pkg = name if path.name == "__init__.py" else name.rpartition(".")[0]
    nodes = tree.body if top_only else list(ast.walk(tree))
    for node in nodes:
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod.split(".")[0] == "kimono_pipeline":
                yield node, mod


def _layer(module: str) -> int | None:
    rel = module.removeprefix("kimono_pipeline").lstrip(".").split(".")[0]
    for k, names in enumerate(LAYERS):
        if rel in names:
            return k
    return None


def _graph():
    g = {}
    for name, path in MODULES.items():
        deps = set()
        for node, mod in _imports(path, name, top_only=True):
            for a in node.names:
                target = f"{mod}.{a.name}" if f"{mod}.{a.name}" in MODULES else mod
                if target in MODULES and target != name:
                    deps.add(target)
        g[name] = deps
    return g


def test_every_module_imports_on_its_own():
    for name in MODULES:
        importlib.import_module(name)


def test_no_import_cycles_between_modules():
    # a package's __init__ re-exports its modules; the cycles that matter are between modules
    inits = {n for n, p in MODULES.items() if p.name == "__init__.py"}
    g = {n: {d for d in ds if d not in inits} for n, ds in _graph().items() if n not in inits}
    state, cycles = {}, []

    def visit(u, path):
        state[u] = 1
        for v in sorted(g[u]):
            if state.get(v) == 1:
                cycles.append(path[path.index(v) :] + [v])
            elif v not in state:
                visit(v, path + [v])
        state[u] = 2

    for n in sorted(g):
        if n not in state:
            visit(n, [n])
    assert cycles == []


def test_imports_go_down_the_layers():
    wrong = []
    for name, deps in _graph().items():
        rel = name.removeprefix("kimono_pipeline").lstrip(".")
        if rel.split(".")[0] == "synthetic":
            for d in deps:
                drel = d.removeprefix("kimono_pipeline.")
                ok = d == "kimono_pipeline" or any(
                    drel == u or drel.startswith(u + ".") for u in SYNTHETIC_MAY_USE
                )
                if not ok:
                    wrong.append((name, d))
            continue
        k = _layer(name)
        if k is None:  # the package's own __init__: lazy, imports nothing at the top
            assert deps == set(), name
            continue
        for d in deps:
            assert not d.startswith("kimono_pipeline.synthetic") or rel == "cli", (name, d)
            kd = _layer(d)
            if kd is not None and kd > k:
                wrong.append((name, d))
    assert wrong == []


def test_imports_are_at_the_top_but_the_heavy_ones():
    inside = []
    for name, path in MODULES.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        top = {id(n) for n in tree.body}
        for node in ast.walk(tree):
            if not isinstance(node, (ast.Import, ast.ImportFrom)) or id(node) in top:
                continue
            if isinstance(node, ast.ImportFrom) and node.level:
                mod = "kimono_pipeline"
            elif isinstance(node, ast.ImportFrom):
                mod = node.module or ""
            else:
                mod = node.names[0].name
            root = mod.split(".")[0]
            if root in HEAVY or (root == "kimono_pipeline" and name == "kimono_pipeline.cli"):
                continue  # the CLI imports each subcommand's stage when it runs
            if name == "kimono_pipeline" and root == "importlib":
                continue  # the lazy public API
            inside.append(f"{path.relative_to(ROOT)}:{node.lineno}: {mod}")
    assert inside == []


def test_the_public_api_resolves_and_is_documented():
    for name in kimono_pipeline.__all__:
        obj = getattr(kimono_pipeline, name)
        if name != "__version__":
            assert obj.__doc__, name
    for name, path in MODULES.items():
        if path.name != "__init__.py" or name == "kimono_pipeline":
            continue
        mod = importlib.import_module(name)
        assert mod.__doc__ and mod.__doc__.strip(), name
        assert sorted(mod.__all__, key=str.lower) == list(mod.__all__), name
        for n in mod.__all__:
            assert hasattr(mod, n), (name, n)


def test_user_errors_share_one_base_and_bugs_are_not_among_them():
    from kimono_pipeline import errors

    for n in errors.__all__:
        cls = getattr(errors, n)
        assert issubclass(cls, errors.InputError), n
    assert not issubclass(IndexError, errors.InputError)


def _package_sources():
    """common.smk's package_sources (and the _package_imports it uses), run outside
    Snakemake on this checkout."""
    lines = (ROOT / "workflow/rules/common.smk").read_text(encoding="utf-8").splitlines(keepends=True)
    start = next(k for k, line in enumerate(lines) if line.startswith("@functools.cache"))
    last = next(k for k, line in enumerate(lines) if line.startswith("def package_sources("))
    end = next(k for k in range(last + 1, len(lines)) if lines[k].strip() and not lines[k][0].isspace())

    class Workflow:
        basedir = str(ROOT)

    ns = {"ast": ast, "functools": functools, "Path": Path, "workflow": Workflow}
    exec(compile("".join(lines[start:end]), "common.smk", "exec"), ns)
    return ns["package_sources"]


@pytest.mark.parametrize(
    "script, needs, not_needed",
    [
        (
            "fit_body",
            {"fit/fitter.py", "fit/stage.py", "tailoring/sizing.py", "io.py"},
            {"scan/clean.py", "correspond/solver.py"},
        ),
        (
            "clean_scan",
            {"scan/clean.py", "scan/files.py"},
            {"fit/fitter.py", "correspond/solver.py", "texture/uv.py"},
        ),
        (
            "correspond_scan",
            {"correspond/solver.py", "correspond/openings.py", "mesh/arap.py"},
            {"fit/fitter.py", "scan/clean.py", "texture/uv.py"},
        ),
        ("correct_texture", {"texture/stage.py", "texture/cloth.py", "fit/fitter.py"}, {"scan/register.py"}),
    ],
)
def test_rules_depend_on_the_modules_their_script_runs(script, needs, not_needed):
    files = {str(Path(p).relative_to(PKG)) for p in _package_sources()(script)}
    assert needs <= files
    assert not (not_needed & files)
    assert "__init__.py" in files  # the package's __init__ runs on every import
