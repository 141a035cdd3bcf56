"""Run a study: expand, skip finished cells, run the rest, write rows, meta, figures and report."""

from __future__ import annotations

import json
import os
import platform
import shutil
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pandas as pd

from suite.io import write_json_atomic
from suite.provenance import git_state, versions
from suite.study.cells import run_cell
from suite.study.executors import ItemFailed, WorkerDied, execute
from suite.study.fingerprint import outputs_fingerprint, study_fingerprints
from suite.study.keys import cell_key
from suite.study.spec import StudySpec, expand, load_spec
from suite.study.store import MANIFEST, CellStore
from suite.study.table import TABLE


class CellFailed(RuntimeError):
    """A cell of a study raised; the message names it (the finished cells are kept)."""


class FolderInUse(ValueError):
    """Another run holds the results folder's lock; the message names it."""


LOCK = ".lock"


@contextmanager
def folder_lock(out: Path, name: str) -> Iterator[None]:
    """Hold ``out/.lock`` (filelock's, released by the system when its process dies) while a run
    writes ``out``: a second run into the same folder is refused, naming the holder (its
    process, machine and start, kept in ``out/.lock.holder``), instead of computing every cell
    twice."""
    from filelock import FileLock, Timeout

    out.mkdir(parents=True, exist_ok=True)
    lock, holder_file = FileLock(str(out / LOCK)), out / f"{LOCK}.holder"
    try:
        lock.acquire(timeout=0)
    except Timeout:
        try:
            holder = json.loads(holder_file.read_text())
        except (OSError, ValueError):
            holder = {}
        raise FolderInUse(
            f"{name}: {out} is in use by run {holder.get('pid', '?')} on "
            f"{holder.get('host', '?')} (since {holder.get('since', '?')}); wait for it to finish, "
            f"or stop it"
        ) from None
    try:
        me = {"pid": os.getpid(), "host": platform.node()}
        me["since"] = time.strftime("%Y-%m-%d %H:%M:%S")
        holder_file.write_text(json.dumps(me))
        yield
    finally:
        holder_file.unlink(missing_ok=True)
        lock.release()
        (out / LOCK).unlink(missing_ok=True)


#: what a study writes from its rows, beside the cell store (figures are every PNG and PDF)
OUTPUTS = (TABLE, MANIFEST, "meta.json", "claims.json")


@contextmanager
def outputs_as_one(
    out: Path, reports_dir: str | os.PathLike | None, name: str, quick: bool
) -> Iterator[None]:
    """Write a study's outputs (rows, meta, claims, figures, report) as one: if the block is
    interrupted or fails (Ctrl-C while the report builds, a full disk), every one of them is put
    back as it was, so the previous report and its meta.json still belong together; the cells
    stay stored and a rerun remakes the outputs."""
    keep = out / ".previous"
    shutil.rmtree(keep, ignore_errors=True)
    keep.mkdir()
    report = []
    if reports_dir is not None:
        folder = report_folder(reports_dir, quick)
        report = [folder / f"{name}.ipynb", folder / f"{name}.html"]

    def outputs() -> list[Path]:
        return [out / f for f in OUTPUTS] + sorted(out.glob("*.png")) + sorted(out.glob("*.pdf"))

    held = {}
    for i, path in enumerate(outputs() + report):
        if path.is_file():
            held[path] = keep / f"{i}{path.suffix}"
            shutil.copy2(path, held[path])
    try:
        yield
    except BaseException:
        for path in outputs() + report:
            if path not in held and path.is_file():
                path.unlink()  # new, with no previous version: removed
        for path, copy in held.items():
            os.replace(copy, path)
        raise
    finally:
        shutil.rmtree(keep, ignore_errors=True)


def run_study(
    name: str,
    quick: bool = False,
    seeds: int | None = None,
    workers: int = 1,
    executor: str = "local",
    address: str | None = None,
    results_dir: str | os.PathLike = "results",
    reports_dir: str | os.PathLike | None = "reports",
    progress: bool = True,
    spec: StudySpec | None = None,
    reuse_stale: bool = False,
) -> Path:
    """Run (or resume) a study; returns its folder: ``results_dir/NAME`` at paper scale,
    ``results_dir/NAME/quick`` for ``--quick`` (its report goes to ``reports_dir/quick/``), so a
    quick run never replaces a paper-scale record. Relative folders (the defaults ``results`` and
    ``reports``) are under the current folder."""
    spec = spec or load_spec(name)
    cells = expand(spec, quick, seeds)
    out = result_folder(results_dir, spec.name, quick)
    with folder_lock(out, spec.name):  # one run at a time writes a results folder
        store = CellStore(out / "cells", reuse_stale=reuse_stale)
        keys = [cell_key(c) for c in cells]
        todo = store.todo(cells, keys)
        for key, why in store.redone.items():
            print(f"{spec.name}: cell {key} {why}: running it again", file=sys.stderr)
        start = time.perf_counter()
        commit = str(git_state()["git_commit"]) if todo else ""
        by_key = dict(zip(keys, cells))
        try:
            for key, rows, wall in execute(
                run_cell, todo, workers, executor, address, progress, spec.name
            ):
                store.write(key, by_key[key], rows, wall, commit)
        except WorkerDied as died:
            done = store.finished(cells, keys)
            raise CellFailed(
                f"{spec.name}: a worker process died (killed, or out of memory) while "
                f"{len(died.unfinished)} cells were unfinished; the {done} finished cells are kept, "
                "and a rerun resumes from them (with fewer --workers if memory ran out)."
            ) from died
        except ItemFailed as failed:
            cell = todo[failed.index]
            done = store.finished(cells, keys)
            raise CellFailed(
                f"{spec.name}: cell {cell_key(cell)} ({cell['method']}, seed {cell['seed']}, "
                f"{cell['world']['n_robots']} robots, obs_mode {cell['world']['obs_mode']!r}) failed: "
                f"{type(failed.error).__name__}: {failed.error}. The other cells were stopped; the "
                f"{done} finished cells are kept, and a rerun resumes from them."
            ) from failed.error
        stored = {k: store.read(k) for k in keys}
        walls = {k: wall for k, (_, wall) in stored.items()}
        frames = [frame for frame, _ in stored.values()]
        packed = store.pack(keys, frames, cells)
        made = outputs_fingerprint(spec, cells)
        previous = _meta(out)
        quiet = packed.same and not (todo or store.redone or store.stale_reused)
        if (
            quiet
            and previous.get("outputs_fingerprint") == made
            and _outputs_whole(out, spec, reports_dir, quick)
        ):  # nothing ran and nothing the outputs are made of changed: nothing is written
            store.clear(keys)
            print(
                f"{spec.name}: all {len(cells)} cells stored and today's, the outputs up to "
                "date: nothing written"
            )
            return out
        rows = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
        state = git_state()
        run = {
            "git_commit": state["git_commit"],
            "git_dirty": state["git_dirty"],
            "finished": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
            "cells_run": len(todo),
            "cells_redone": len(store.redone),
            "executor": executor,
            "workers": workers,
            "wall_seconds": round(time.perf_counter() - start, 2),
        }
        meta = {
            "study": spec.name,
            "check": spec.check,
            "figure": spec.figure,
            "claim": spec.claim,
            "scale": "quick" if quick else "paper",
            "seeds": seeds if seeds is not None else spec.scale(quick).seeds,
            "cells": len(cells),
            "cells_run_now": len(todo),
            "cells_redone": store.redone,
            **study_fingerprints(cells),
            "outputs_fingerprint": made,
            "stale_cells_reused": store.stale_reused,
            "warnings": spec.warnings(quick, seeds),
            "inputs": sorted(
                {c["world"]["obs_mode"] for c in cells if c.get("train") or c["kind"] != "evaluate"}
            ),
            "executor": executor,
            "workers": workers,
            "wall_seconds_this_run": run["wall_seconds"],
            "cell_wall_seconds_total": sum(walls.values()),
            "cell_wall_seconds": walls,
            "lengthscale_note": "with lengthscale ≥ 1.5 the MI values are set mostly by the nugget "
            "(cond(Σ) ≈ λ_max/nugget); lengthscale and nugget are columns of every row, cond Σ "
            "(prior_cond) of every evaluation row",
            "versions": versions(),
            **state,
            "runs": [*previous.get("runs", []), run],
            "hardware": {
                "machine": platform.machine(),
                "processor": platform.processor(),
                "cores": os.cpu_count(),
                "python": platform.python_version(),
            },
        }
        with outputs_as_one(out, reports_dir, spec.name, quick):  # all new, or all as before
            packed.write()
            write_json_atomic(out / "meta.json", meta, default=str)
            write_outputs(spec, rows, out, reports_dir, quick)
        store.clear(keys)  # the table holds them now
        return out


def _meta(out: Path) -> dict[str, Any]:
    """A results folder's meta.json, or {} where there is none that parses."""
    try:
        meta = json.loads((out / "meta.json").read_text())
    except (OSError, ValueError):
        return {}
    return meta if isinstance(meta, dict) else {}


def _outputs_whole(
    out: Path, spec: StudySpec, reports_dir: str | os.PathLike | None, quick: bool
) -> bool:
    """Whether a study's outputs are all there: meta, claims, its figure and (when a report is
    asked for) its report."""
    files = [out / "meta.json", out / "claims.json", out / f"{spec.check}.png"]
    if reports_dir is not None:
        folder = report_folder(reports_dir, quick)
        files += [folder / f"{spec.name}.ipynb", folder / f"{spec.name}.html"]
    return all(f.is_file() for f in files)


def write_outputs(
    spec: StudySpec,
    rows: pd.DataFrame,
    out: Path,
    reports_dir: str | os.PathLike | None,
    quick: bool,
) -> list[dict]:
    """What a study makes of its rows (``out/meta.json`` written): ``claims.json``, the figures
    and the executed report; returns the claims."""
    from suite.study.checks import check_claim, make_figures

    claims = check_claim(spec.check, rows)
    seeds = int(rows["seed"].nunique()) if "seed" in rows else None
    protocol = spec.protocol(quick, seeds=seeds)  # every verdict says what was tested
    # a check may name a claim's own protocol (the protocol study's best-of-N and greedy claims)
    claims = [{**claim, "protocol": claim.get("protocol") or protocol} for claim in claims]
    write_json_atomic(out / "claims.json", claims)
    make_figures(spec.check, rows, out)
    if reports_dir is not None:
        from suite.study.report import build_report

        build_report(spec, out, report_folder(reports_dir, quick))
    return claims


def report_folder(reports_dir: str | os.PathLike, quick: bool) -> Path:
    """Where a study's report goes: quick runs' under ``quick/``."""
    return Path(reports_dir) / "quick" if quick else Path(reports_dir)


def result_folder(results_dir: str | os.PathLike, name: str, quick: bool) -> Path:
    """Where a study's results go: quick runs apart from paper-scale ones."""
    out = Path(results_dir) / name
    return out / "quick" if quick else out
