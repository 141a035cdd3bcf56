"""Run a study: expand, skip finished cells, run the rest, write rows, meta, figures and report."""

from __future__ import annotations

import os
import platform
import sys
import time
from pathlib import Path

import pandas as pd

from suite.io import write_csv_atomic, write_json_atomic
from suite.provenance import git_state, versions
from suite.study.cells import run_cell
from suite.study.executors import ItemFailed, WorkerDied, execute
from suite.study.fingerprint import study_fingerprints
from suite.study.keys import cell_key
from suite.study.spec import StudySpec, expand, load_spec
from suite.study.store import CellStore


class CellFailed(RuntimeError):
    """A cell of a study raised; the message names it (the finished cells are kept)."""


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
    store = CellStore(out / "cells", reuse_stale=reuse_stale)
    keys = [cell_key(c) for c in cells]
    todo = store.todo(cells, keys)
    for key, why in store.redone.items():
        print(f"{spec.name}: cell {key} {why}: running it again", file=sys.stderr)
    start = time.perf_counter()
    try:
        for key, rows, wall in execute(
            run_cell, todo, workers, executor, address, progress, spec.name
        ):
            store.write(key, next(c for c, k in zip(cells, keys) if k == key), rows, wall)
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
    rows = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    write_csv_atomic(rows, out / "rows.csv.gz")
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
        "stale_cells_reused": store.stale_reused,
        "warnings": spec.warnings(quick, seeds),
        "inputs": sorted(
            {c["world"]["obs_mode"] for c in cells if c.get("train") or c["kind"] != "evaluate"}
        ),
        "executor": executor,
        "workers": workers,
        "wall_seconds_this_run": time.perf_counter() - start,
        "cell_wall_seconds_total": sum(walls.values()),
        "cell_wall_seconds": walls,
        "lengthscale_note": "with lengthscale ≥ 1.5 the MI values are set mostly by the nugget "
        "(cond(Σ) ≈ λ_max/nugget); lengthscale and nugget are columns of every row, cond Σ "
        "(prior_cond) of every evaluation row",
        "versions": versions(),
        **git_state(),
        "hardware": {
            "machine": platform.machine(),
            "processor": platform.processor(),
            "cores": os.cpu_count(),
            "python": platform.python_version(),
        },
    }
    write_json_atomic(out / "meta.json", meta, default=str)
    write_outputs(spec, rows, out, reports_dir, quick)
    return out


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
    claims = [{**claim, "protocol": protocol} for claim in claims]
    write_json_atomic(out / "claims.json", claims)
    make_figures(spec.check, rows, out)
    if reports_dir is not None:
        from suite.study.report import build_report

        build_report(spec, out, Path(reports_dir) / "quick" if quick else Path(reports_dir))
    return claims


def result_folder(results_dir: str | os.PathLike, name: str, quick: bool) -> Path:
    """Where a study's results go: quick runs apart from paper-scale ones."""
    out = Path(results_dir) / name
    return out / "quick" if quick else out
