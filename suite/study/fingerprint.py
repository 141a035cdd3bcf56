"""What a stored cell's rows depend on: the code in its import closure, docstrings and formatting
apart.

A cell runs ``suite.study.cells`` with one method. Its fingerprint is a hash of the canonical
syntax tree of every ``suite`` module that computation can reach by imports (function-level
imports included, and the packages above each module, whose ``__init__`` runs first), so

- editing figures, claims, reports, the spec loader, the README or docs leaves every stored cell
  valid: the cell runner does not import them;
- editing a docstring, a comment or the layout of any module leaves every cell valid: the
  canonical tree has no docstrings, comments or formatting in it;
- editing the GP, the env, the evaluator or the cell runner reruns every cell that reaches it,
  and editing one method reruns that method's cells (and those of the methods that import it).

The method registry (``suite.methods``) imports every method module by name so that they
register; those edges are not followed (``REGISTRY``): each cell adds its own method's module
instead. A method from another package (an entry-point plugin) adds its module's source.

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
#: the module every cell runs
RUNNER = "suite.study.cells"
#: the method registry: its ``from suite.methods import MODULE`` imports are not followed
REGISTRY = "suite.methods"
#: changes whenever the way fingerprints are computed changes (so old ones never match by chance)
SCHEME = "closure-ast-1"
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


@functools.cache
def imports_of(name: str) -> frozenset[str]:
    """The ``suite`` modules that module ``name`` imports anywhere in its file, each with the
    packages above it; a registry's imports of its method modules left out."""
    path = module_file(name)
    if path is None:
        return frozenset()
    package = name if _is_package(name) else name.rsplit(".", 1)[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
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
                    if name == REGISTRY and base == REGISTRY:
                        continue  # a registration import: each cell adds its own method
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


def canonical_source(source: str) -> str:
    """The canonical text of a module's source: what ``fingerprint`` hashes."""
    return _canon(_strip_docstrings(ast.parse(source)))


@functools.cache
def _module_text(path: Path) -> str:
    return canonical_source(path.read_text(encoding="utf-8"))


def fingerprint(roots: tuple[str, ...]) -> str:
    """SHA-256 (16 hex digits) of the canonical source of every module in ``closure(roots)``,
    by name; a root outside ``suite`` (a plugin's module) adds its own canonical source."""
    digest = hashlib.sha256(SCHEME.encode() + b"\0")
    for name in closure(tuple(r for r in roots if r.split(".")[0] == "suite")):
        path = module_file(name)
        assert path is not None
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


@functools.cache
def method_fingerprint(method: str) -> str:
    """The fingerprint of a cell of ``method``: the cell runner's closure and the method's."""
    return fingerprint((RUNNER, method_module(method)))


def cell_fingerprint(cell: dict) -> str:
    """The fingerprint of the code a stored cell's rows depend on (``method_fingerprint`` of its
    method)."""
    return method_fingerprint(str(cell.get("method", "mf_lstm_dqn")))


def study_fingerprints(cells: list[dict]) -> dict[str, Any]:
    """What a study's ``meta.json`` records of the code behind its cells: ``code_fingerprints``,
    each method's cell fingerprint, and ``code_fingerprint``, one digest of them all."""
    prints = {str(c.get("method", "mf_lstm_dqn")): cell_fingerprint(c) for c in cells}
    prints = dict(sorted(prints.items()))
    digest = hashlib.sha256(json.dumps(prints, sort_keys=True).encode()).hexdigest()[:16]
    return {"code_fingerprint": digest, "code_fingerprints": prints, "fingerprint_scheme": SCHEME}


def clear_cache() -> None:
    """Forget every file read (the tests edit sources and fingerprint them again)."""
    imports_of.cache_clear()
    _module_text.cache_clear()
    method_fingerprint.cache_clear()
