"""Re-key the record: each stored cell to today's key and fingerprint, without rerunning it.

After a change that does not change what cells compute (a refactor, a new way of keying), every
stored cell's key (``suite.study.keys.cell_key`` of its recorded settings) and fingerprint
(``suite.study.fingerprint.cell_fingerprint``) are recomputed; its rows keep every value but the
``cell`` column, which names the new key. Run ``python -m suite.record verify`` first: a re-key
says the rows are still today's, which only a rerun shows.

A study still in the layout before issue 47 (one ``cells/KEY.csv.gz`` and ``KEY.json`` per cell,
the rows again in ``rows.csv.gz``) is read from its cell files and written as its table and
manifest; its rows, claims and verdicts are checked to be identical to the committed ones before
anything is written, and the old files are removed.
"""

from __future__ import annotations

import gzip
import io
import json
import math
from pathlib import Path
from typing import Any

import pandas as pd

from suite.io import json_text, write_json_atomic
from suite.provenance import git_state
from suite.study.fingerprint import cell_fingerprint, outputs_fingerprint, study_fingerprints
from suite.study.keys import cell_key
from suite.study.spec import expand, load_spec
from suite.study.store import MANIFEST, TEXT_COLUMNS, CellStore
from suite.study.table import load_rows

#: the rows file of the layout before issue 47
LEGACY_ROWS = "rows.csv.gz"
#: what issue 47's re-key recorded
LEGACY_WHY = "keys without defaults, per-kind fingerprints, one table per study"


def _legacy_cells(folder: Path) -> dict[str, dict[str, Any]]:
    """Old key → marker of each cell in a legacy ``cells/`` folder."""
    out = {}
    for marker in sorted(folder.glob("*.json")):
        record = json.loads(marker.read_text())
        out[str(record["key"])] = record
    return out


def _read_legacy(folder: Path, key: str) -> pd.DataFrame:
    data = (folder / f"{key}.csv.gz").read_bytes()
    return pd.read_csv(io.BytesIO(gzip.decompress(data)), dtype=TEXT_COLUMNS)


def same_claims(a: Any, b: Any, where: str = "claims") -> str:
    """Where two claims' records differ ("" when they are the same: every text and verdict
    exactly, every number to the policy's ``float_tolerance``, relative, as the same rows give
    on another CPU)."""
    from suite.study.policy import policy

    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            return f"{where}: keys {sorted(set(a) ^ set(b))}"
        return next((w for k in a if (w := same_claims(a[k], b[k], f"{where}.{k}"))), "")
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return f"{where}: {len(a)} != {len(b)} items"
        return next(
            (w for i, (x, y) in enumerate(zip(a, b)) if (w := same_claims(x, y, f"{where}[{i}]"))),
            "",
        )
    numbers = (int, float)
    if isinstance(a, numbers) and isinstance(b, numbers) and not isinstance(a, bool):
        tol = policy().float_tolerance
        return "" if math.isclose(a, b, rel_tol=tol, abs_tol=tol) else f"{where}: {a!r} != {b!r}"
    return "" if a == b else f"{where}: {a!r} != {b!r}"


def rekey_study(
    results: Path, name: str, reports: Path | None = None, why: str = LEGACY_WHY
) -> dict[str, Any]:
    """Re-key one study of ``results`` (converting a legacy layout); returns what was done,
    ``why`` recorded in its meta.json. ValueError, before anything is written, if its rows or
    claims would change."""
    home = results / name
    spec = load_spec(name)
    cells = expand(spec, quick=False)
    keys = [cell_key(c) for c in cells]
    store = CellStore(home / "cells")
    legacy = _legacy_cells(home / "cells") if not (home / MANIFEST).is_file() else {}
    meta = json.loads((home / "meta.json").read_text())
    commit = str(meta.get("git_commit", ""))
    frames, records = [], []
    if legacy:
        by_new = {cell_key(r["cell"]): r for r in legacy.values()}
        if sorted(by_new) != sorted(keys):
            raise ValueError(f"{name}: its stored cells are not its sweep's")
        for key in keys:
            record = by_new[key]
            rows = _read_legacy(home / "cells", record["key"])
            rows["cell"] = key
            frames.append(rows)
            records.append((key, record["cell"], record, commit))
        old = pd.read_csv(home / LEGACY_ROWS, dtype=TEXT_COLUMNS)
    else:
        manifest = store.manifest()
        by_new = {cell_key(e["cell"]): e for e in manifest.values()}
        if sorted(by_new) != sorted(keys):
            raise ValueError(f"{name}: its stored cells are not its sweep's")
        old = load_rows(home)
        for key in keys:
            entry = by_new[key]
            rows = store.read(entry["key"])[0].copy()
            rows["cell"] = key
            frames.append(rows)
            records.append((key, entry["cell"], entry, entry.get("commit", commit)))
    renamed = {str(r.get("key")): k for k, _, r, _ in records}
    new_rows = pd.concat(frames, ignore_index=True)
    old = old.assign(cell=old["cell"].map(renamed))
    pd.testing.assert_frame_equal(
        new_rows.sort_values(["cell"], kind="stable").reset_index(drop=True),
        old.sort_values(["cell"], kind="stable").reset_index(drop=True),
        check_exact=True,
    )
    from suite.study.checks import check_claim

    claims = json.loads(json_text(check_claim(spec.check, new_rows)))
    committed = json.loads((home / "claims.json").read_text())
    strip = [{k: v for k, v in c.items() if k != "protocol"} for c in committed]
    claims = [{k: v for k, v in c.items() if k != "protocol"} for c in claims]
    where = same_claims(claims, strip)
    if where:
        raise ValueError(f"{name}: its claims would change: {where}")
    # write: the table and manifest of the re-keyed cells, each stamped with today's fingerprint
    stamped = {
        key: {
            "cell": cell,
            "rows": len(frame),
            "code": cell_fingerprint(cell),
            "wall_seconds": float(record["wall_seconds"]),
            "commit": made,
        }
        for (key, cell, record, made), frame in zip(records, frames)
    }
    store.pack(keys, frames, [cell for _, cell, _, _ in records], stamped).write()
    for marker in (home / "cells").glob("*.json"):
        marker.unlink()
    for rows_file in (home / "cells").glob("*.csv.gz"):
        rows_file.unlink()
    if (home / "cells").is_dir() and not any((home / "cells").iterdir()):
        (home / "cells").rmdir()
    (home / LEGACY_ROWS).unlink(missing_ok=True)
    state = git_state()
    walls = meta.get("cell_wall_seconds", {})
    meta["cell_wall_seconds"] = {renamed.get(k, k): v for k, v in walls.items()}
    meta["cells_redone"] = {renamed.get(k, k): v for k, v in meta.get("cells_redone", {}).items()}
    meta.update(study_fingerprints(cells))
    meta["outputs_fingerprint"] = outputs_fingerprint(spec, cells)
    if "runs" not in meta:
        meta["runs"] = [
            {
                "git_commit": meta.get("git_commit"),
                "git_dirty": meta.get("git_dirty"),
                "cells_run": meta.get("cells_run_now"),
                "executor": meta.get("executor"),
                "workers": meta.get("workers"),
                "wall_seconds": meta.get("wall_seconds_this_run"),
            }
        ]
    meta.setdefault("rekeyed", []).append(
        {
            "git_commit": state["git_commit"],
            "cells": len(keys),
            "what": why,
        }
    )
    write_json_atomic(home / "meta.json", meta, default=str)
    if reports is not None:
        from suite.study.report import build_report

        build_report(spec, home, reports)
    return {"study": name, "cells": len(keys), "legacy": bool(legacy)}


def rekey(
    results: Path, studies: list[str], reports: Path | None = None, why: str = LEGACY_WHY
) -> list[dict]:
    """Re-key each study (see ``rekey_study``)."""
    return [rekey_study(results, name, reports, why) for name in studies]
