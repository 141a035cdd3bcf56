"""Move a finished remake of the record (``remake/results``, ``remake/reports``) over the record
(``results/``, ``reports/``), once every study of the record is finished there by this checkout's
code (each study's ``code_fingerprint`` in its ``meta.json`` is the one today's code gives its
cells, ``suite.study.fingerprint.study_fingerprints``).

    python -m suite.record promote            # say whether the remake is ready, what would move
    python -m suite.record promote --apply    # move it (refused, changing nothing, if not ready)

Moved: for each study ``python -m suite.study all`` runs, ``results/NAME/`` (replaced whole, cells
and all) and ``reports/NAME.ipynb`` and ``.html``; and the bench's files (``results/bench/``).
Kept: what the remake does not make. Afterwards ``remake/`` is removed; then run
``python -m suite.record pages --write`` (``docs/RECORD.md`` and the README's headline), the
record's tests (``pytest tests/test_record.py``) and commit ``results reports remake README.md
docs/RECORD.md`` together.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from suite.bench import FILES  # the bench's files, made into results/bench
from suite.study.fingerprint import study_fingerprints
from suite.study.spec import expand, load_spec, record_studies

ROOT = Path(__file__).resolve().parents[2]


def expected_fingerprints() -> dict[str, str]:
    """Study → the ``code_fingerprint`` this checkout's code gives its paper-scale cells."""
    return {
        name: study_fingerprints(expand(load_spec(name), quick=False))["code_fingerprint"]
        for name in record_studies()
    }


def problems(root: Path, expected: dict[str, str]) -> list[str]:
    """Why the remake under ``root / "remake"`` cannot move yet (empty when it can); ``expected``:
    study → the fingerprint today's code gives it (``expected_fingerprints``)."""
    results, reports = root / "remake" / "results", root / "remake" / "reports"
    if not results.is_dir():
        return [f"no remake: {results} does not exist"]
    found = []
    prints = set()
    for name in record_studies():
        meta_path = results / name / "meta.json"
        if not (results / name / "claims.json").is_file() or not meta_path.is_file():
            from suite.record.audit import audit_study

            cells = len(audit_study(results, name, sweep=False))
            found.append(f"{name}: not finished ({cells} cells stored, no claims.json/meta.json)")
            continue
        meta = json.loads(meta_path.read_text())
        if meta.get("scale") != "paper":
            found.append(f"{name}: scale {meta.get('scale')!r}, the record is 'paper'")
        if meta.get("git_dirty") is not False:
            found.append(f"{name}: made from a checkout with uncommitted changes")
        if meta.get("code_fingerprint") != expected.get(name):
            prints.add(name)
        for suffix in (".ipynb", ".html"):
            if not (reports / f"{name}{suffix}").is_file():
                found.append(f"{name}: no report {reports / (name + suffix)}")
    for file in FILES:
        if not (results / "bench" / file).is_file():
            found.append(f"bench: no {results / 'bench' / file} (run python -m suite.bench)")
    if prints:
        found.append(
            f"made by other code than this checkout's (their code_fingerprint is not the one "
            f"today's code gives their cells): {sorted(prints)}"
        )
    return found


def plan(root: Path) -> list[tuple[Path, Path]]:
    """(source, destination) of every move, in order."""
    remake = root / "remake"
    moves = []
    for name in record_studies():
        moves.append((remake / "results" / name, root / "results" / name))
        for suffix in (".ipynb", ".html"):
            moves.append(
                (remake / "reports" / f"{name}{suffix}", root / "reports" / f"{name}{suffix}")
            )
    moves += [(remake / "results" / "bench" / f, root / "results" / "bench" / f) for f in FILES]
    return moves


def apply(root: Path, expected: dict[str, str]) -> list[tuple[Path, Path]]:
    """Move the remake over the record; refuse (``ValueError``, nothing changed) if not ready."""
    found = problems(root, expected)
    if found:
        raise ValueError("the remake cannot move yet:\n  " + "\n  ".join(found))
    moves = plan(root)
    for source, destination in moves:
        destination.parent.mkdir(parents=True, exist_ok=True)
        if destination.is_dir():
            shutil.rmtree(destination)
        elif destination.exists():
            destination.unlink()
        shutil.move(source, destination)
    shutil.rmtree(root / "remake")
    return moves
