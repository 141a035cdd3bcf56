"""The layers run one way: a module imports only from its own layer or the ones below, and no two
modules import each other. The README's layer diagram is this table."""

import ast
from pathlib import Path

import pytest

SUITE = Path(__file__).resolve().parent.parent / "suite"

#: bottom to top; a module belongs to the first entry that is its name or a package above it
LAYERS: list[tuple[str, ...]] = [
    (
        "suite.io",
        "suite.threads",
        "suite.stats",
        "suite.provenance",
        "suite.seeding",
        "suite.looks",
        "suite.style",
        "suite.gp",
    ),
    ("suite.env", "suite.meanfield"),
    ("suite.schema", "suite.bounds", "suite.strip_bound", "suite.exact", "suite.vecenv"),
    ("suite.methods",),
    (
        "suite.labels",
        "suite.aggregate",
        "suite.cli",
        "suite.episodes",
        "suite.evaluate",
        "suite.plotting",
        "suite.train",
    ),
    ("suite.bench", "suite.study"),
    ("suite.record",),
]


def layer_of(module: str) -> int:
    for i, names in enumerate(LAYERS):
        if any(module == n or module.startswith(n + ".") for n in names):
            return i
    raise AssertionError(f"{module} is in no layer: add it to LAYERS (and the README diagram)")


def modules() -> dict[str, Path]:
    out = {}
    for path in SUITE.rglob("*.py"):
        parts = path.relative_to(SUITE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


MODULES = modules()


def imports_of(name: str, path: Path) -> set[str]:
    """The suite modules ``name`` imports, anywhere in its file (function-level imports too)."""
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[: len(anchor) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            for alias in node.names:  # `from suite.methods import dqn` imports a module
                sub = f"{base}.{alias.name}"
                found.add(sub if sub in MODULES else base)
    return {m for m in found if m == "suite" or m.startswith("suite.")} - {name}


GRAPH = {name: imports_of(name, path) for name, path in MODULES.items() if name != "suite"}


def test_every_module_has_a_layer():
    for name in GRAPH:
        layer_of(name)


def upward(graph: dict[str, set[str]]) -> list[tuple[str, str]]:
    """(module, what it imports from a layer above)."""
    return sorted(
        (a, b) for a, targets in graph.items() for b in targets if layer_of(b) > layer_of(a)
    )


def mutual(graph: dict[str, set[str]]) -> list[tuple[str, str]]:
    """Pairs of modules that import each other."""
    return sorted(
        (a, b) for a, targets in graph.items() for b in targets if a < b and a in graph.get(b, ())
    )


def test_no_module_imports_one_above_it():
    assert upward(GRAPH) == [], "modules importing from a layer above them"


def test_no_two_modules_import_each_other():
    assert mutual(GRAPH) == [], "modules importing each other"


def test_the_checks_fail_where_they_should():
    """Both checks on graphs where the answer is known, both ways."""
    assert layer_of("suite.gp.prior") == 0 and layer_of("suite.record.pages") == len(LAYERS) - 1
    assert layer_of("suite.study.report") == len(LAYERS) - 2
    with pytest.raises(AssertionError, match="in no layer"):
        layer_of("suite.nowhere")
    clean = {"suite.study.report": {"suite.io"}, "suite.env.env": {"suite.gp.prior"}}
    assert upward(clean) == [] and mutual(clean) == []
    assert upward({"suite.gp.prior": {"suite.study.spec"}}) == [
        ("suite.gp.prior", "suite.study.spec")
    ]
    cycle = {"suite.env.env": {"suite.env.batch"}, "suite.env.batch": {"suite.env.env"}}
    assert mutual(cycle) == [("suite.env.batch", "suite.env.env")]


def test_imports_are_read_from_the_source(tmp_path):
    fake = tmp_path / "bad.py"
    fake.write_text(
        "from suite.study.spec import StudySpec\n\ndef f():\n    import suite.methods\n"
        "from . import prior\n"
    )
    found = imports_of("suite.gp.bad", fake)
    assert {"suite.study.spec", "suite.methods", "suite.gp.prior"} <= found


def test_the_mean_action_and_the_world_import_without_learning_libraries():
    import subprocess
    import sys

    code = (
        "import sys, suite.meanfield, suite.env, suite.schema, suite.stats\n"
        "heavy = [m for m in ('torch', 'stable_baselines3', 'sb3_contrib') if m in sys.modules]\n"
        "assert not heavy, heavy\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_the_report_module_imports_no_learning_library():
    import subprocess
    import sys

    code = (
        "import sys, suite.study.report, suite.study.tables\n"
        "heavy = [m for m in ('torch', 'stable_baselines3', 'sb3_contrib') if m in sys.modules]\n"
        "assert not heavy, heavy\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
