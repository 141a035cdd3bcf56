"""Re-key stored cells of the committed record to today's code after a change that does not
change what they compute (a refactor), without rerunning them all.

    python tools/rekey_record.py --verify [--out FILE]   # rerun a sample of the stale cells
    python tools/rekey_record.py --apply [--verified FILE]  # verify (or read FILE), then re-key

A cell is stale when its marker's fingerprint is not the one today's code gives it
(``suite.study.fingerprint.cell_fingerprint``). ``--verify`` reruns, for every study of the
record, the cheapest stale cell of each kind × method × input × variant with today's code and
compares its rows with the stored ones, column by column and exactly (floating-point columns to
``FLOAT_TOLERANCE``, relative or absolute: the same code on another CPU can differ in the last bits
of a BLAS reduction), but for the columns that measure time (``episode_seconds``,
``train_seconds``, and a scaling cell's ``seconds_per_episode`` and ``robot_steps_per_s``). A
difference anywhere stops the tool: then the change did alter what the cells compute, and they
must be run again (``python -m suite.study NAME``), not re-keyed.

``--apply`` then writes each stale cell's new fingerprint into its marker (the rows, their
checksums and keys are untouched) and each study's ``code_fingerprint``, ``code_fingerprints`` and
``fingerprint_scheme`` into its ``meta.json``, appending to ``rekeyed`` what was done: the old
fingerprints, the cells rerun and compared, the commit and the time; then it remakes each study's
claims (which must come out exactly as committed), figures and report from its committed rows, so
that what a reader sees names the code that verifies the cells. The first re-key moved the
record made by commit ``656fdd1`` (``356af009df8dcf27``, a hash of every byte of ``suite/``) to
the per-cell fingerprints (issue 29).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from suite.io import json_text, write_json_atomic, write_text_atomic
from suite.provenance import git_state, now
from suite.study.cells import run_cell
from suite.study.fingerprint import SCHEME, cell_fingerprint, study_fingerprints
from suite.study.spec import expand, load_spec, record_studies
from suite.study.store import TEXT_COLUMNS

ROOT = Path(__file__).resolve().parents[1]
#: columns that measure time, not what the cell computes
TIMING = ("episode_seconds", "train_seconds", "seconds_per_episode", "robot_steps_per_s")
#: how far two floats may differ and be the same: a rounding in the last bits (about 1e-16
#: relative), not a change of what is computed (the tests' 1e-9 nats is found)
FLOAT_TOLERANCE = 1e-12


def stale(results: Path, name: str) -> list[dict]:
    """The markers of a study's stored cells whose fingerprint is not today's."""
    out = []
    for path in sorted((results / name / "cells").glob("*.json")):
        record = json.loads(path.read_text())
        if record.get("code") != cell_fingerprint(record["cell"]):
            out.append(record)
    return out


def sample(records: list[dict]) -> list[dict]:
    """The cheapest stored cell of each method × input × variant × kind."""
    best: dict[tuple, dict] = {}
    for r in records:
        c = r["cell"]
        kind = (c["kind"], c["method"], c["world"]["obs_mode"], c.get("variant"))
        if kind not in best or r["wall_seconds"] < best[kind]["wall_seconds"]:
            best[kind] = r
    return sorted(best.values(), key=lambda r: r["wall_seconds"])


def compare(stored: pd.DataFrame, fresh: pd.DataFrame) -> list[str]:
    """Where two cells' rows differ (empty when they are the same but for timing columns)."""
    if list(stored.columns) != list(fresh.columns):
        return [f"columns {list(stored.columns)} != {list(fresh.columns)}"]
    if len(stored) != len(fresh):
        return [f"{len(stored)} rows != {len(fresh)}"]
    out = []
    for column in stored.columns:
        if column in TIMING:
            continue
        a, b = stored[column].reset_index(drop=True), fresh[column].reset_index(drop=True)
        same = (a == b) | (a.isna() & b.isna())
        if pd.api.types.is_float_dtype(a) and pd.api.types.is_float_dtype(b):
            near = np.isclose(a, b, rtol=FLOAT_TOLERANCE, atol=FLOAT_TOLERANCE)
            same = same | pd.Series(near, index=a.index)
        if not bool(same.all()):
            i = int((~same).to_numpy().argmax())
            out.append(f"{column}: row {i}: {a.iloc[i]!r} != {b.iloc[i]!r}")
    return out


def verify(results: Path, studies: list[str]) -> dict[str, list[str]]:
    """Rerun the sample of each study; study → keys rerun and found the same. Exits on a
    difference."""
    done: dict[str, list[str]] = {}
    for name in studies:
        done[name] = []
        for r in sample(stale(results, name)):
            key, cell = r["key"], r["cell"]
            stored = pd.read_csv(
                results / name / "cells" / f"{key}.csv.gz", dtype=TEXT_COLUMNS, compression="gzip"
            )
            start = time.perf_counter()
            _, rows, _ = run_cell(cell)
            fresh = pd.read_csv(
                __import__("io").StringIO(rows.to_csv(index=False)), dtype=TEXT_COLUMNS
            )  # through CSV, as the store keeps them
            diff = compare(stored, fresh)
            what = f"{cell['method']}/{cell['world']['obs_mode']}/{cell.get('variant') or '-'}"
            print(
                f"{name} {key} {what}: {'same' if not diff else 'DIFFERENT'} "
                f"({time.perf_counter() - start:.0f} s, stored {r['wall_seconds']:.0f} s)",
                flush=True,
            )
            if diff:
                raise SystemExit(f"{name} {key}: " + "; ".join(diff[:5]))
            done[name].append(key)
    return done


def apply(results: Path, verified: dict[str, list[str]]) -> int:
    """Write today's fingerprints into the stale markers of the ``verified`` studies; returns how
    many markers changed."""
    changed = 0
    for name in verified:
        folder = results / name / "cells"
        if not folder.is_dir():
            continue
        old: set[str] = set()
        for path in sorted(folder.glob("*.json")):
            record = json.loads(path.read_text())
            new = cell_fingerprint(record["cell"])
            if record.get("code") != new:
                old.add(str(record.get("code")))
                record["code"] = new
                write_text_atomic(path, json.dumps(record))
                changed += 1
        meta_path = results / name / "meta.json"
        if meta_path.is_file():
            meta = json.loads(meta_path.read_text())
            prints = study_fingerprints(expand(load_spec(name), quick=False))
            if meta.get("code_fingerprint") != prints["code_fingerprint"]:
                history = meta.get("rekeyed", [])
                history = [history] if isinstance(history, dict) else list(history)
                history.append(
                    {
                        "from": sorted(old | {str(meta.get("code_fingerprint"))}),
                        "scheme": SCHEME,
                        "at": now(),
                        "by_commit": git_state()["git_commit"],
                        "cells_rerun_and_compared": verified.get(name, []),
                    }
                )
                meta.update(prints)
                meta["rekeyed"] = history
                write_json_atomic(meta_path, meta, default=str)
    return changed


def rebuild(results: Path, reports: Path, names: list[str]) -> None:
    """Remake the claims, figures and report of each study from its committed rows with today's
    code, so that the reports name the new fingerprints; the claims must come out exactly as
    committed (a re-key changes no verdict)."""
    from suite.study.runner import write_outputs
    from suite.study.store import TEXT_COLUMNS as TEXT

    for name in names:
        folder = results / name
        if not (folder / "claims.json").is_file():
            continue
        before = (folder / "claims.json").read_text()
        rows = pd.read_csv(folder / "rows.csv.gz", dtype=TEXT)
        claims = write_outputs(load_spec(name), rows, folder, reports, quick=False)
        if json_text(claims) != before:
            (folder / "claims.json").write_text(before)
            raise SystemExit(f"{name}: today's claim check gives other claims than committed")
        print(f"{name}: claims the same, figures and report remade", flush=True)


def _prints() -> dict[str, str]:
    from suite.methods import METHODS
    from suite.study.fingerprint import method_fingerprint

    return {m: method_fingerprint(m) for m in sorted(METHODS)}


def load_verified(path: Path, results: Path) -> dict[str, list[str]]:
    """A verification written by ``--verify --out``: refused unless today's code gives every
    method the fingerprints it was made with, and it covers every stale group of cells."""
    data = json.loads(path.read_text())
    if data.get("fingerprints") != _prints():
        raise SystemExit(f"{path}: made by other code than this checkout's; verify again")
    verified: dict[str, list[str]] = data["studies"]
    for name in verified:
        groups = {_group(r["cell"]) for r in stale(results, name)}
        done = set()
        for key in verified[name]:
            marker = json.loads((results / name / "cells" / f"{key}.json").read_text())
            done.add(_group(marker["cell"]))
        if groups - done:
            raise SystemExit(f"{path}: {name}: stale cells of {sorted(groups - done)} not verified")
    return verified


def _group(cell: dict) -> tuple:
    return (cell["kind"], cell["method"], cell["world"]["obs_mode"], cell.get("variant"))


def main(argv: list[str] | None = None) -> int:
    from suite.threads import limit_threads

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", default=str(ROOT / "results"))
    parser.add_argument("--reports", default=str(ROOT / "reports"))
    parser.add_argument("--verify", action="store_true", help="rerun a sample and compare")
    parser.add_argument("--apply", action="store_true", help="verify, then re-key")
    parser.add_argument("--studies", nargs="*", help="verify these studies only")
    parser.add_argument("--out", type=Path, help="--verify: write what was verified to this file")
    parser.add_argument(
        "--verified",
        type=Path,
        help="--apply: use this --verify --out file (made by this code) instead of verifying again",
    )
    args = parser.parse_args(argv)
    limit_threads()
    results = Path(args.results)
    studies = args.studies or [n for n in record_studies() if (results / n / "cells").is_dir()]
    if args.apply and args.verified is not None:
        verified = load_verified(args.verified, results)
    else:
        verified = verify(results, studies)
        if args.out is not None:
            payload = {"studies": verified, "fingerprints": _prints(), "at": now()}
            write_text_atomic(args.out, json.dumps(payload, indent=1))
    if args.apply:
        print(f"re-keyed {apply(results, verified)} cells")
        rebuild(results, Path(args.reports), list(verified))
    return 0


if __name__ == "__main__":
    sys.exit(main())
