"""Audit the record without rerunning a cell: every study's stored cells against today's sweep
and code, each finding named for what it is.

- ``ok``: stored whole, today's settings, today's fingerprint;
- ``damaged``: its files are not what was written (a checksum, a count, a file that does not
  parse): a rerun of its study remakes it;
- ``mismatched``: its record names other settings than its key's;
- ``stale``: made by other code than today's (a code change): its study's rerun remakes it, or
  ``python -m suite.record verify`` then ``rekey`` when the change computes the same;
- ``missing``: today's sweep has it and the record does not;
- ``foreign``: stored, but not a cell of today's sweep (a setting of the spec changed).
"""

from __future__ import annotations

from pathlib import Path

from suite.study.keys import cell_key
from suite.study.spec import expand, load_spec
from suite.study.store import CellStore, finding

#: the order findings are listed in
FINDINGS = ("damaged", "mismatched", "stale", "missing", "foreign", "ok")
#: how ``audit_study`` says a stored cell is not in today's sweep
FOREIGN = "foreign: not a cell of its study's sweep today"


def audit_study(results: Path, name: str, sweep: bool = True) -> dict[str, str | None]:
    """Key → None (ok) or why not, for every stored cell of study ``name`` in ``results``, and
    (``sweep``) every cell of today's sweep that is not stored ("missing")."""
    store = CellStore(results / name / "cells")
    found = store.audit()
    if sweep:
        keys = {cell_key(c) for c in expand(load_spec(name), quick=False)}
        for key in keys - set(found):
            found[key] = "missing"
        for key in set(found) - keys:
            if found[key] is None:
                found[key] = FOREIGN
    return dict(sorted(found.items()))


def kind_of(why: str | None) -> str:
    """The finding a reason names (``FINDINGS``)."""
    if why is not None and why.startswith("foreign"):
        return "foreign"
    return finding(why)


def summary(found: dict[str, dict[str, str | None]]) -> list[str]:
    """One line per study and finding that is not ok, with every cell it names; then a total."""
    lines = []
    total = {k: 0 for k in FINDINGS}
    for name, cells in found.items():
        by: dict[str, list[str]] = {}
        for key, why in cells.items():
            by.setdefault(kind_of(why), []).append(key)
        for kind in FINDINGS:
            keys = by.get(kind, [])
            total[kind] += len(keys)
            if keys and kind != "ok":
                reasons = sorted({str(cells[k]) for k in keys})
                lines.append(
                    f"{name}: {len(keys)} {kind}: {', '.join(keys)} ({'; '.join(reasons[:3])})"
                )
    counts = ", ".join(f"{total[k]:,} {k}" for k in FINDINGS if total[k] or k == "ok")
    lines.append(f"the record: {counts}")
    return lines
