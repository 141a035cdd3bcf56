"""What a stored cell's rows depend on: the code in its import closure, docstrings, declarations
and registrations apart.

A cell of kind K runs ``suite.study.cells`` with K's runner (``suite.study.runners.RUNNERS``) and
one method. Its fingerprint is a hash of the canonical syntax tree of every ``suite`` module that
computation can reach by imports (function-level imports included, ``if TYPE_CHECKING`` ones not,
and the packages above each module, whose ``__init__`` runs first), and of the registry entries it
uses (its input's feature blocks), so

- editing figures, claims, reports, the spec loader, the README or docs leaves every stored cell
  valid: the cell runner does not import them;
- editing a docstring, a comment or the layout of any module leaves every cell valid: the
  canonical tree has no docstrings, comments or formatting in it;
- adding a method, an input, a study, an ``EnvConfig`` field or a learner option leaves every
  cell valid: a registry's text is not hashed (``REGISTRIES``: each cell adds its own method's
  module and its own input's entry), module-level registration calls are dropped
  (``REGISTRATIONS``), and so are the field declarations of the settings classes (``SETTINGS``)
  and the class-body declarations that only describe a method (``DECLARATIONS``: its name,
  look, summary and option defaults). Defaults are not lost: a cell's settings are stored
  whole, and the store reruns a cell whose recorded settings today's defaults no longer give;
- editing the GP, the env, the evaluator, the cell runner or a kind's runner reruns every cell
  that reaches it, and editing one method reruns that method's cells (and those of the methods
  that import it).

A method from another package (an entry-point plugin) adds its module's source.

The canonical tree is independent of the Python version (3.10–3.13 give the same text for the
same source): node names and their non-empty fields only, no positions, no ``ctx`` or
``type_comment``, no empty parts of an f-string (3.12 adds some); every bare string statement (a
docstring, an attribute's docstring) dropped.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib
import json
import sys
from pathlib import Path
from typing import Any

#: the folder of the ``suite`` package
PACKAGE = Path(__file__).resolve().parents[1]
#: the module every cell runs (with its kind's runner)
RUNNER = "suite.study.cells"
#: registries and export lists: their text is not hashed; of their imports only these are followed
#: (a cell adds its own method's module, and its input's entry, instead)
REGISTRIES: dict[str, tuple[str, ...]] = {
    "suite.methods": ("suite.methods.base",),
    "suite.study": (),
    "suite.study.runners": (),
    "suite.study.checks": ("suite.study.checks.registry", "suite.study.figures"),
}
#: module-level calls that register an entry (a registry's row, not code a cell runs)
REGISTRATIONS = frozenset({"register_input", "unregister_input", "register_check"})
#: settings classes whose field declarations are dropped: a new field comes with a default, which
#: the cell's stored settings check (``suite.study.keys.holds``)
SETTINGS = frozenset({"EnvConfig", "MeanFieldConfig"})
#: class-body assignments that only describe a method (its name, look, summary, option
#: defaults and the dry run's cost traits): the stored settings hold the options a cell used
DECLARATIONS = frozenset(
    {
        "display",
        "style",
        "summary",
        "beyond_paper",
        "hyperparameters",
        "plans_ahead",
        "costed_like",
        "bench_env",
    }
)
#: changes whenever the way fingerprints are computed changes (so old ones never match by chance)
SCHEME = "closure-ast-2"
#: fields of a syntax node that do not change what the code computes
_IGNORED_FIELDS = frozenset({"ctx", "type_comment", "kind"})


def module_file(name: str) -> Path | None:
    """The source file of ``suite`` module ``name`` (a package's ``__init__.py``), or None."""
    parts = name.split(".")
    if parts[0] != "suite":
        return None
    base = PACKAGE.joinpath(*parts[1:])
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


def _is_package(name: str) -> bool:
    path = module_file(name)
    return path is not None and path.name == "__init__.py"


def _parents(name: str) -> list[str]:
    """The packages above ``name``, whose ``__init__`` runs before it: ``suite.a.b`` → suite,
    suite.a."""
    parts = name.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts))]


def _type_checking_only(tree: ast.Module) -> set[int]:
    """The ids of the statements under ``if TYPE_CHECKING:`` (imports for the type checker
    only, which never run)."""
    out: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            out |= {id(n) for stmt in node.body for n in ast.walk(stmt)}
    return out


@functools.cache
def imports_of(name: str) -> frozenset[str]:
    """The ``suite`` modules that module ``name`` imports anywhere in its file (not under ``if
    TYPE_CHECKING``), each with the packages above it; of a registry's (``REGISTRIES``), only
    those it names."""
    path = module_file(name)
    if path is None:
        return frozenset()
    if name in REGISTRIES:
        follow = set(REGISTRIES[name])
        follow |= {p for m in follow for p in _parents(m)}
        return frozenset(m for m in follow if module_file(m) is not None) - {name}
    package = name if _is_package(name) else name.rsplit(".", 1)[0]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skipped = _type_checking_only(tree)
    found: set[str] = set()
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            found.add(base)
            for alias in node.names:  # `from suite.methods import dqn` imports a module
                sub = f"{base}.{alias.name}"
                if module_file(sub) is not None:
                    found.add(sub)
    out = {m for m in found if m == "suite" or m.startswith("suite.")}
    out |= {p for m in out for p in _parents(m)}
    return frozenset(m for m in out if module_file(m) is not None) - {name}


def closure(roots: tuple[str, ...]) -> tuple[str, ...]:
    """Every ``suite`` module the ``roots`` reach by imports (the roots and their packages
    included), sorted."""
    seen: set[str] = set()
    todo = [m for r in roots for m in (*_parents(r), r) if module_file(m) is not None]
    while todo:
        name = todo.pop()
        if name not in seen:
            seen.add(name)
            todo.extend(imports_of(name) - seen)
    return tuple(sorted(seen))


def _strip_docstrings(tree: ast.AST) -> ast.AST:
    """Drop every statement that is a bare string (docstrings, attribute docstrings): it
    computes nothing."""
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(body, list):
            kept = [
                s
                for s in body
                if not (
                    isinstance(s, ast.Expr)
                    and isinstance(s.value, ast.Constant)
                    and isinstance(s.value.value, str)
                )
            ]
            node.body = kept or [ast.Pass()]  # type: ignore[attr-defined]
    return tree


def _canon(node: object) -> str:
    """A text of the syntax tree that the Python version does not change: node names and their
    non-empty fields, no positions."""
    if isinstance(node, ast.AST):
        fields = []
        for field in node._fields:
            if field in _IGNORED_FIELDS:
                continue
            value = getattr(node, field, None)
            if isinstance(node, ast.JoinedStr) and field == "values":  # 3.12 adds empty parts
                value = [
                    v for v in node.values if not (isinstance(v, ast.Constant) and v.value == "")
                ]
            if value is None or (isinstance(value, list) and not value):
                continue
            fields.append(f"{field}={_canon(value)}")
        return f"{type(node).__name__}({','.join(fields)})"
    if isinstance(node, list):
        return "[" + ",".join(_canon(v) for v in node) + "]"
    return repr(node)


def _is_registration(stmt: ast.stmt) -> bool:
    """A module-level call of a registration function (``REGISTRATIONS``)."""
    if not (isinstance(stmt, ast.Expr) and isinstance(stmt.value, ast.Call)):
        return False
    func = stmt.value.func
    called = func.id if isinstance(func, ast.Name) else getattr(func, "attr", "")
    return called in REGISTRATIONS


def _is_declaration(stmt: ast.stmt, cls: ast.ClassDef) -> bool:
    """A field declaration of a settings class (``SETTINGS``), or a class-body assignment that
    only describes a method (``DECLARATIONS``)."""
    if cls.name in SETTINGS and isinstance(stmt, ast.AnnAssign):
        return True
    targets: list[ast.expr] = []
    if isinstance(stmt, ast.Assign):
        targets = list(stmt.targets)
    elif isinstance(stmt, ast.AnnAssign):
        targets = [stmt.target]
    names = [t.id for t in targets if isinstance(t, ast.Name)]
    return bool(names) and all(n in DECLARATIONS for n in names)


def _strip_entries(tree: ast.Module) -> ast.Module:
    """Drop registrations and declarations (``_is_registration``, ``_is_declaration``)."""
    tree.body = [s for s in tree.body if not _is_registration(s)] or [ast.Pass()]
    for node in ast.walk(tree):
        if isinstance(node, ast.ClassDef):
            node.body = [s for s in node.body if not _is_declaration(s, node)] or [ast.Pass()]
    return tree


def canonical_source(source: str) -> str:
    """The canonical text of a module's source: what ``fingerprint`` hashes."""
    return _canon(_strip_docstrings(_strip_entries(ast.parse(source))))


@functools.cache
def _module_text(path: Path) -> str:
    return canonical_source(path.read_text(encoding="utf-8"))


def fingerprint(roots: tuple[str, ...], entries: tuple[str, ...] = ()) -> str:
    """SHA-256 (16 hex digits) of the canonical source of every module in ``closure(roots)``,
    by name (a registry's apart); a root outside ``suite`` (a plugin's module) adds its own
    canonical source; ``entries`` are the registry entries the cell uses, as text."""
    digest = hashlib.sha256(SCHEME.encode() + b"\0")
    for entry in entries:
        digest.update(b"entry:" + entry.encode() + b"\0")
    for name in closure(tuple(r for r in roots if r.split(".")[0] == "suite")):
        path = module_file(name)
        assert path is not None
        if name in REGISTRIES:
            continue  # a registry's text: each cell adds its own entries
        digest.update(name.encode() + b"\0" + _module_text(path).encode() + b"\0")
    for root in sorted(r for r in roots if r.split(".")[0] != "suite"):
        module = sys.modules.get(root) or importlib.import_module(root)
        file = getattr(module, "__file__", None)
        text = _module_text(Path(file)) if file and file.endswith(".py") else "?"
        digest.update(b"external:" + root.encode() + b"\0" + text.encode() + b"\0")
    return digest.hexdigest()[:16]


def method_module(method: str) -> str:
    """The module that defines registered method ``method`` (its package's, for a package)."""
    from suite.methods import METHODS

    if method not in METHODS:
        raise ValueError(f"method must be one of {sorted(METHODS)}, got {method!r}")
    return METHODS[method].__module__


def input_entry(obs_mode: str) -> str:
    """The part of input ``obs_mode``'s registry entry that its observations are computed from
    (its feature blocks; its label, look and sentence apart)."""
    from suite.env.inputs import INPUTS

    mode = INPUTS.get(obs_mode)
    if mode is None:
        return f"input {obs_mode}: not registered"
    return (
        f"input {obs_mode}: patches={mode.patches} global_map={mode.global_map} gains={mode.gains}"
    )


@functools.cache
def _cell_fingerprint(kind: str, method: str, obs_mode: str) -> str:
    from suite.study.cells import runner_of

    roots = (RUNNER, runner_of({"kind": kind}), method_module(method))
    return fingerprint(roots, (input_entry(obs_mode),))


def method_fingerprint(method: str) -> str:
    """The fingerprint of an evaluate cell of ``method`` on the paper's input."""
    return _cell_fingerprint("evaluate", method, "paper")


def cell_fingerprint(cell: dict) -> str:
    """The fingerprint of the code a stored cell's rows depend on: the cell runner, its kind's
    runner and its method's module, what they import, and its input's entry."""
    method = str(cell.get("method", "mf_lstm_dqn"))
    obs_mode = str(cell.get("world", {}).get("obs_mode", "paper"))
    return _cell_fingerprint(str(cell.get("kind", "evaluate")), method, obs_mode)


def study_fingerprints(cells: list[dict]) -> dict[str, Any]:
    """What a study's ``meta.json`` records of the code behind its cells: ``code_fingerprints``,
    the fingerprints of each method's cells (one, or several when its cells differ by kind or
    input), and ``code_fingerprint``, one digest of them all."""
    found: dict[str, set[str]] = {}
    for c in cells:
        found.setdefault(str(c.get("method", "mf_lstm_dqn")), set()).add(cell_fingerprint(c))
    prints = {m: sorted(v)[0] if len(v) == 1 else sorted(v) for m, v in sorted(found.items())}
    digest = hashlib.sha256(json.dumps(prints, sort_keys=True).encode()).hexdigest()[:16]
    return {"code_fingerprint": digest, "code_fingerprints": prints, "fingerprint_scheme": SCHEME}


#: the modules a study's outputs (claims, figures, report) are made by, with its own check's
OUTPUT_ROOTS = (
    "suite.study.checks",
    "suite.study.claims",
    "suite.study.figures",
    "suite.study.report",
    "suite.study.tables",
)


def _registry_text(name: str, path: Path) -> str:
    """A registry's canonical text without its registration imports (``from PKG import a, b``
    of its own submodules): what it computes besides the list of its entries."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    tree.body = [
        s
        for s in tree.body
        if not (
            isinstance(s, ast.ImportFrom)
            and s.module == name
            and all(module_file(f"{name}.{a.name}") is not None for a in s.names)
        )
    ] or [ast.Pass()]
    return _canon(_strip_docstrings(_strip_entries(tree)))


def outputs_fingerprint(spec: Any, cells: list[dict]) -> str:
    """A digest of what a study's outputs are made of besides its rows: the code of its claims,
    figures and report (canonical, as ``fingerprint`` reads it: a registry's text and its
    registrations apart), the name and look of every method and input its cells use, and the
    spec file's text. A run whose cells and rows are unchanged rewrites its outputs only when
    this changed: adding a method or an input rewrites no study's outputs."""
    from suite.env.inputs import INPUTS
    from suite.methods import METHODS
    from suite.study.checks import CHECKS

    digest = hashlib.sha256(b"outputs-1\0")
    check = CHECKS.get(str(getattr(spec, "check", "")))
    own = (check.claims.__module__,) if check is not None else ()
    for name in closure((*OUTPUT_ROOTS, *own)):
        path = module_file(name)
        assert path is not None
        text = _registry_text(name, path) if name in REGISTRIES else _module_text(path)
        digest.update(name.encode() + b"\0" + text.encode() + b"\0")
    methods = {str(c.get("method", "mf_lstm_dqn")) for c in cells}
    modes = {str(c.get("world", {}).get("obs_mode", "paper")) for c in cells}
    for name, cls in sorted((m, METHODS[m]) for m in methods if m in METHODS):
        looks = (cls.display, repr(getattr(cls, "style", None)), cls.beyond_paper, cls.summary)
        digest.update(f"method {name}: {looks}".encode() + b"\0")
    for mode in (INPUTS[m] for m in sorted(modes) if m in INPUTS):
        digest.update(f"input {mode!r}".encode() + b"\0")
    path = getattr(spec, "path", None)
    if path is not None and Path(path).is_file():
        digest.update(Path(path).read_bytes())
    return digest.hexdigest()[:16]


def clear_cache() -> None:
    """Forget every file read (the tests edit sources and fingerprint them again)."""
    imports_of.cache_clear()
    _module_text.cache_clear()
    _cell_fingerprint.cache_clear()
