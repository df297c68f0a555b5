"""The package's layout: wings import the scoring pipeline and never the reverse, no import
cycles (imports inside functions included), modules and functions of a readable size, and a
numpydoc-valid public API.

The import graph is read from the sources with :mod:`ast`, so lazy imports count as much as
the ones at the top of a module; nothing is imported to build it.
"""

import ast
import inspect
import warnings
from pathlib import Path

import pytest
from numpydoc.validate import validate

import sampeff

ROOT = Path(__file__).resolve().parent.parent

#: rank of each wing: an import goes to a lower rank, or stays inside its own wing
RANKS = {
    "core": 0,  # the scoring pipeline: sampeff's top-level modules and io/
    "viz": 1,
    "unwrap": 1,
    "sphere": 1,
    "perf": 2,
    "bake": 2,
    "batch": 2,
    "blender": 2,
    "optimize": 2,  # over unwrap: it ranks the optimised layouts of a comparison
    "cli": 3,
}

#: entry points: they start the command line, so they sit at its rank
ENTRY_POINTS = {"sampeff.__main__", "sampeff.blender.__main__", "sphere.__main__", "sphere.cli"}

#: the package itself (``sampeff/__init__.py``): the public API over every wing, and the home
#: of ``__version__``; its own imports are not ranked
FACADE = "sampeff"

#: import cycles that stay, each with its reason
KNOWN_CYCLES = {}

#: largest module of the scoring pipeline, in lines
MAX_MODULE_LINES = 700
#: pipeline modules allowed to be longer, with the reason
LONG_MODULES = {
    "sampeff/io/_obj.py": "a file parser",
    "sampeff/io/_gltf.py": "a file parser",
}

#: largest function, in lines (decorators and docstring included)
MAX_FUNCTION_LINES = 120
#: functions allowed to be longer, with the reason (compiled kernels are exempt by rule)
LONG_FUNCTIONS = {}

#: numpydoc checks every public function and class passes (numpydoc.validate codes): a
#: docstring, its summary line, its closing quotes, and every parameter documented once,
#: in order, with a Returns section for functions
NUMPYDOC_CHECKS = {"GL02", "GL03", "GL08", "SS01", "SS02", "SS03", "SS04", "SS05", "SS06",
                   "PR01", "PR02", "PR03", "PR10", "RT01"}  # fmt: skip
#: classes whose fields are documented as attributes (``#:`` comments), not as parameters
FIELDS_AS_ATTRIBUTES = {"FaceMetrics", "Report", "Scores"}

#: public functions computing a quantity a paper defines: their References name it
PAPER_DEFINED = {"face_metrics": "Snyder", "max_gamma": "Snyder"}


def _modules():
    out = {}
    for package in ("sampeff", "sphere"):
        for path in sorted((ROOT / package).rglob("*.py")):
            rel = path.relative_to(ROOT).with_suffix("")
            parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
            out[".".join(parts)] = (path, rel.name == "__init__")
    return out


MODULES = _modules()

#: modules the add-on's build writes into its zip (sampeff/blender/build.py), absent from the
#: sources: leaves of the graph, importing nothing of the package
GENERATED = {"sampeff.blender.addon._build", "sampeff.blender.addon._colormaps"}


def _imports(name):
    """``(target module, line)`` of every import in module ``name``, lazy ones included."""
    path, is_package = MODULES[name]
    package = name if is_package else name.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        targets = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[: len(parts) - node.level + 1] + ([base] if base else []))
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES.keys() | GENERATED else base
                       for a in node.names]  # fmt: skip
        for target in targets:
            if target in GENERATED or any(target.startswith(g + ".") for g in GENERATED):
                continue
            while target and target not in MODULES:
                target = target.rpartition(".")[0]
            if target and target != name:
                found.append((target, node.lineno))
    return found


GRAPH = {name: _imports(name) for name in MODULES}


def _wing(name):
    parts = name.split(".")
    if name in ENTRY_POINTS:
        return "cli"
    if parts[0] == "sphere":
        return "sphere"
    if len(parts) > 1 and parts[1] in RANKS:
        return parts[1]
    return "core"


def _cycles():
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []
    for start in MODULES:
        if start in index:
            continue
        work = [(start, iter(GRAPH[start]))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            node, edges = work[-1]
            for target, _ in edges:
                if target not in index:
                    index[target] = low[target] = len(index)
                    stack.append(target)
                    on_stack.add(target)
                    work.append((target, iter(GRAPH[target])))
                    break
                if target in on_stack:
                    low[node] = min(low[node], index[target])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = set()
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.add(member)
                        if member == node:
                            break
                    if len(component) > 1:
                        out.append(frozenset(component))
    return out


def test_the_graph_sees_lazy_imports():
    """The graph holds the imports made inside functions (cli.unwrap imports its wing there)."""
    lazy = ast.parse(MODULES["sampeff.cli.unwrap"][0].read_text(encoding="utf-8"))
    top = {n.lineno for n in lazy.body if isinstance(n, ast.Import | ast.ImportFrom)}
    edges = GRAPH["sampeff.cli.unwrap"]
    assert any(target == "sampeff.unwrap" and line not in top for target, line in edges)


def test_wings_import_downward_only():
    """Every import goes to a lower wing or stays in its own: the pipeline imports no wing,
    two wings of one rank share code only through a module below both."""
    wrong = []
    for name, edges in GRAPH.items():
        if name == FACADE:
            continue
        source = _wing(name)
        for target, line in edges:
            if target == FACADE:  # __version__ and the public names
                continue
            wing = _wing(target)
            if wing != source and not RANKS[wing] < RANKS[source]:
                wrong.append(f"{MODULES[name][0].relative_to(ROOT)}:{line}: {source} -> {wing}"
                             f" ({target})")  # fmt: skip
    assert wrong == []


def test_no_import_cycles():
    cycles = _cycles()
    assert [sorted(c) for c in cycles if c not in KNOWN_CYCLES] == []
    assert set(KNOWN_CYCLES) <= set(cycles), "a known cycle is gone: take it off the list"


def _pipeline_modules():
    return [path for name, (path, _) in MODULES.items()
            if _wing(name) == "core" and name.startswith("sampeff")]  # fmt: skip


def test_pipeline_modules_are_readable():
    long = {}
    for path in _pipeline_modules():
        n = len(path.read_text(encoding="utf-8").splitlines())
        rel = path.relative_to(ROOT).as_posix()
        if n > MAX_MODULE_LINES and rel not in LONG_MODULES:
            long[rel] = n
    assert long == {}
    for rel in LONG_MODULES:
        assert len((ROOT / rel).read_text(encoding="utf-8").splitlines()) > MAX_MODULE_LINES, (
            f"{rel} is short now: take it off LONG_MODULES")


def _compiled(node):
    return any("njit" in ast.unparse(d) or "jit" in ast.unparse(d) for d in node.decorator_list)


def test_functions_are_readable():
    long = {}
    for path in sorted((ROOT / "sampeff").rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) or _compiled(node):
                continue
            start = min([node.lineno] + [d.lineno for d in node.decorator_list])
            n = node.end_lineno - start + 1
            key = f"{rel}:{node.name}"
            if n > MAX_FUNCTION_LINES and key not in LONG_FUNCTIONS:
                long[key] = n
    assert long == {}


def _public_api():
    for name in sampeff.__all__:
        obj = getattr(sampeff, name)
        if inspect.isfunction(obj) or inspect.isclass(obj):
            yield name, obj


@pytest.mark.parametrize("name", [name for name, _ in _public_api()])
def test_public_api_is_numpydoc_valid(name):
    obj = getattr(sampeff, name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # numpydoc's own deprecations, not sampeff's
        result = validate(f"{obj.__module__}.{obj.__qualname__}")
    checks = NUMPYDOC_CHECKS - ({"PR01", "RT01"} if inspect.isclass(obj) else set())
    if name in FIELDS_AS_ATTRIBUTES:
        checks -= {"PR01"}
    assert [f"{code}: {text}" for code, text in result["errors"] if code in checks] == []


@pytest.mark.parametrize("name", sorted(PAPER_DEFINED))
def test_paper_defined_quantities_cite_the_paper(name):
    doc = inspect.getdoc(getattr(sampeff, name, None) or getattr(sampeff.stretch, name))
    assert "References\n----------" in doc
    assert PAPER_DEFINED[name] in doc.split("References\n----------", 1)[1]


@pytest.mark.parametrize(("module", "name", "new"), [
    ("charts", "udim_tiles", "domain"), ("charts", "uv_coverage", "domain"),
    ("charts", "DOMAINS", "domain"), ("charts", "COMPILED_MIN", "_backend"),
])  # fmt: skip
def test_moved_names_are_importable_for_one_version_with_a_warning(module, name, new):
    import importlib

    old = importlib.import_module(f"sampeff.{module}")
    with pytest.warns(DeprecationWarning, match=f"sampeff.{new}"):
        value = getattr(old, name)
    target = importlib.import_module(f"sampeff.{new}")
    assert value is getattr(target, "COMPILED_MIN_FACES" if name == "COMPILED_MIN" else name)


#: the public names of the module sampeff.score (now sampeff.aggregate), with their new names
_FORMER_SCORE_MODULE = {
    "SCORE_NAMES": "SCORE_NAMES", "Scores": "Scores", "BelowDensity": "BelowDensity",
    "COMPILED_MIN_FACES": "COMPILED_MIN_FACES", "area_weighted_quantile": "area_weighted_quantile",
    "chart_optimal_requirements": "chart_optimal_requirements", "chart_table": "chart_figures",
    "domain_faces": "domain_faces", "domain_scores": "domain_scores",
    "face_subset": "face_subset", "faces_below_density": "faces_below_density",
    "required_texture_size": "required_texture_size", "scene_scores": "scene_scores",
    "texture_scores": "domain_and_scene_scores", "top_share": "top_share",
    "worst_faces": "worst_faces", "DENSITY_TOLERANCE": "DENSITY_TOLERANCE",
}  # fmt: skip
_RENAMED = [(f"score.{old}", f"aggregate.{new}") for old, new in _FORMER_SCORE_MODULE.items()]
_RENAMED += [("report.report_table", "report.score_table")]


@pytest.mark.parametrize(("old", "new"), _RENAMED)
def test_renamed_names_warn_for_one_version_and_are_the_new_objects(old, new):
    import importlib

    old_module, old_name = old.split(".")
    new_module, new_name = new.split(".")
    module = importlib.import_module(f"sampeff.{old_module}")
    with pytest.warns(DeprecationWarning, match=f"^sampeff.{old} is sampeff.{new}$"):
        value = getattr(module, old_name)
    assert value is getattr(importlib.import_module(f"sampeff.{new_module}"), new_name)


def test_the_former_score_module_forwards_only_the_aggregation_names():
    """``sampeff.score`` stays the function when its former module is imported; the module
    knows only the names it had (no private ones, no imports of the new module)."""
    import importlib

    module = importlib.import_module("sampeff.score")
    assert sampeff.score is importlib.import_module("sampeff.api").score
    for name in ("_scores_from_sums", "np", "math", "chart_figures", "nonsense"):
        with pytest.raises(AttributeError, match=f"no attribute '{name}'"):
            getattr(module, name)
