"""python -m suite.study NAME|all [--quick] [--seeds K] [--workers W] [--dry-run] [--executor local|ray] ..."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from suite.study.names import STUDIES_DIR, available_studies, record_names

#: where a study's cells run (``suite.study.executors.EXECUTORS``, which imports more)
EXECUTORS = ("local", "ray")

EPILOG = f"""\
where studies are found: NAME.toml in ./studies of the current folder first (your own study, or a
changed copy of a shipped one), then the studies shipped with the package ({STUDIES_DIR});
--studies FOLDER looks in that folder only.

where results go: ./results/NAME (./results/NAME/quick with --quick) and ./reports under the
current folder, or the folders --results and --reports name; never into the installed package.

--dry-run writes nothing. It lists the cells, how many are stored and usable in the cell store, and
estimates the wall time from the bench figures (learners.csv, env.csv and costs.csv in
./results/bench, or in the bench folder of --results, where present, else the copy shipped with
the package): each learner's training (a fixed cost and its rate), every method's evaluation at
its own rate (a learner acting with its policy), the certified bounds (once per world, seed and
episode in each worker), the cells' total divided by --workers but never less than the longest
cell, then the workers' start-up and the claims, figures and report. It is an estimate, not a
bound (python -m suite.bench costs remakes its figures on your machine). A method with no bench
figure is named and left out of the estimate.
"""


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m suite.study",
        description="Run a study (a paper figure): rows.csv.xz and cells.json, meta.json, figures and an executed report. "
        "Finished cells are kept: a killed study resumes where it stopped.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "name",
        help=f"a study, one of {available_studies()}, or 'all' (the record: {record_names()})",
    )
    parser.add_argument(
        "--quick", action="store_true", help="the small sweep (minutes on two cores)"
    )
    parser.add_argument("--seeds", type=int, help="number of seeds (default: the spec's)")
    parser.add_argument("--workers", type=int, default=1, help="worker processes (default 1)")
    parser.add_argument(
        "--executor", default="local", choices=EXECUTORS, help="where cells run (default local)"
    )
    parser.add_argument("--address", help="Ray cluster address (with --executor ray)")
    parser.add_argument(
        "--studies",
        help="folder of study specs (NAME.toml); default ./studies, then the shipped ones",
    )
    parser.add_argument("--results", default="results", help="results folder (default ./results)")
    parser.add_argument("--reports", default="reports", help="reports folder (default ./reports)")
    parser.add_argument(
        "--dry-run",
        action="store_true",
        help="print the cells, how many are stored, and an estimated wall time; write nothing",
    )
    parser.add_argument("--no-report", action="store_true", help="skip building the report")
    parser.add_argument(
        "--update-baseline",
        action="store_true",
        help="regression only, in a source checkout: write the shipped baseline "
        "(suite/data/regression/baseline.json) from this run (prints the diff); runs 10 seeds",
    )
    parser.add_argument(
        "--reuse-stale",
        action="store_true",
        help="reuse finished cells made by other code (default: run them again); meta.json lists them",
    )
    parser.add_argument("--no-progress", action="store_true", help="hide progress bars")
    args = parser.parse_args(argv)
    # the heavy imports (the learners, torch) only once the arguments are read: --help is quick
    from suite.cli import os_error_line, refuse
    from suite.provenance import SOURCE_ROOT
    from suite.study.runner import CellFailed, FolderInUse, report_folder, result_folder, run_study
    from suite.study.spec import expand, load_spec, record_studies, world_line

    studies = None if args.studies is None else Path(args.studies)
    try:
        if studies is not None and not studies.is_dir():
            raise ValueError(f"studies: no such folder {args.studies!r}")
        names = record_studies(studies) if args.name == "all" else [args.name]
        specs = [load_spec(n, studies) for n in names]
        for spec in specs:
            expand(spec, args.quick, args.seeds)  # every cell's world validated before any work
        if args.workers < 1:
            raise ValueError(f"workers must be an integer ≥ 1, got {args.workers}")
        if args.executor not in EXECUTORS:
            raise ValueError(f"executor must be one of {EXECUTORS}, got {args.executor!r}")
        if args.update_baseline and names != ["regression"]:
            raise ValueError("update-baseline: only with the regression study")
        if args.update_baseline:
            from suite.study.baseline import BASELINE_SEEDS

            if specs[0].path.resolve() != (STUDIES_DIR / "regression.toml").resolve():
                raise ValueError(
                    f"update-baseline: only for the shipped regression study in {STUDIES_DIR}, "
                    f"not {str(specs[0].path)!r}"
                )
            if SOURCE_ROOT is None:
                raise ValueError(
                    "update-baseline: rewrites the baseline shipped in the package, so only in a "
                    "source checkout (this package is installed)"
                )
            if args.quick or args.reuse_stale:
                raise ValueError("update-baseline: not with --quick or --reuse-stale")
            args.seeds = BASELINE_SEEDS if args.seeds is None else args.seeds
            if args.seeds != BASELINE_SEEDS:
                raise ValueError(
                    f"seeds: the baseline is recorded from {BASELINE_SEEDS} seeds, got {args.seeds}"
                )
        if args.address and args.executor != "ray":
            raise ValueError("address: only with --executor ray")
        for folder in (args.results, args.reports):
            if Path(folder).exists() and not Path(folder).is_dir():
                raise ValueError(f"{folder!r} exists and is not a directory")
    except ValueError as err:
        refuse(parser, err)
    if not args.dry_run:  # what the machine lacks, before any work: exit 1
        lacking = _environment(args)
        if lacking:
            print(f"{parser.prog}: error: {lacking}", file=sys.stderr)
            return 1
    if args.dry_run:
        from suite.study.dryrun import dry_run

        for spec in specs:
            for warning in spec.warnings(args.quick, args.seeds):
                print(f"warning: {warning}", file=sys.stderr)
        print(dry_run(specs, args.quick, args.seeds, args.workers, args.results, args.reuse_stale))
        return 0
    from suite.threads import limit_threads

    limit_threads()
    for spec in specs:
        for warning in spec.warnings(args.quick, args.seeds):
            print(f"warning: {warning}", file=sys.stderr)
        print(f"{spec.name}:{world_line(spec, args.quick).removeprefix(' ')}")
        try:
            out = run_study(
                spec.name,
                quick=args.quick,
                seeds=args.seeds,
                workers=args.workers,
                executor=args.executor,
                address=args.address,
                results_dir=args.results,
                reports_dir=None if args.no_report else args.reports,
                progress=not args.no_progress,
                spec=spec,
                reuse_stale=args.reuse_stale,
            )
        except (CellFailed, FolderInUse) as err:
            print(f"error: {err}", file=sys.stderr)
            return 1
        except KeyboardInterrupt:  # exit 130: what is kept, and that a rerun resumes
            cells = result_folder(args.results, spec.name, args.quick) / "cells"
            stored = len(list(cells.glob("*.json"))) if cells.is_dir() else 0
            print(
                f"\ninterrupted: {spec.name}: {stored} finished cell{'s' if stored != 1 else ''} "
                f"stored in {cells}; a rerun resumes from them",
                file=sys.stderr,
            )
            return 130
        except OSError as err:  # exit 1: the environment (a full disk, a read-only folder)
            folder = result_folder(args.results, spec.name, args.quick)
            cells = folder / "cells"
            stored = len(list(cells.glob("*.json"))) if cells.is_dir() else 0
            where = "" if err.filename else f" (writing under {folder})"
            print(
                f"error: {spec.name}: {os_error_line(err)}{where}; kept: {stored} finished "
                f"cell{'s' if stored != 1 else ''} in {cells}, which a rerun resumes from",
                file=sys.stderr,
            )
            return 1
        except ImportError as err:  # exit 1: an optional dependency is missing
            print(f"error: {spec.name}: {err}", file=sys.stderr)
            return 1
        report = report_folder(args.reports, args.quick) / f"{spec.name}.html"
        print(f"{spec.name}: {out}" + ("" if args.no_report else f" (report: {report})"))
        for line in verdict_lines(out / "claims.json", list(getattr(spec, "headline", []))):
            print(line)
        if args.update_baseline:
            from suite.study.baseline import update_baseline
            from suite.study.table import load_rows

            for line in update_baseline(load_rows(out)):
                print(f"baseline: {line}")
    return 0


#: a study with at most this many claims has each printed; a larger one its headline's
MAX_PRINTED = 8
#: how each verdict reads on the terminal
MARKS = {"confirmed": "✓ confirmed", "refuted": "✗ refuted", "inconclusive": "? inconclusive"}


def verdict_lines(claims_path: Path, headline: list[str]) -> list[str]:
    """What a finished run concluded: the count of each verdict, then each claim (a study with
    more than ``MAX_PRINTED`` claims: its headline's only), so that a reader sees the verdicts
    without opening a file; nothing when the run wrote no claims."""
    if not claims_path.is_file():
        return []
    claims = json.loads(claims_path.read_text())
    if not claims:
        return []
    counts = {v: sum(c["verdict"] == v for c in claims) for v in MARKS}
    lines = [
        f"verdicts: {len(claims)} claim{'s' if len(claims) != 1 else ''}, "
        + ", ".join(f"{k} {v}" for v, k in counts.items())
        + f" ({claims_path})"
    ]
    shown = claims if len(claims) <= MAX_PRINTED else [c for c in claims if c["claim"] in headline]
    lines += [f"  {MARKS.get(c['verdict'], c['verdict'])}: {c['claim']}" for c in shown]
    return lines


def _environment(args: argparse.Namespace) -> str | None:
    """What this machine lacks for the run, or None: a results or reports folder it cannot
    write (a read-only file system), or Ray for ``--executor ray``."""
    import importlib.util
    import os

    folders = [args.results] + ([] if args.no_report else [args.reports])
    for folder in folders:
        existing = Path(folder).resolve()
        while not existing.exists():  # the nearest folder that exists is where it is made
            existing = existing.parent
        if not os.access(existing, os.W_OK):
            return f"{folder!r}: {existing} is not writable (a read-only file system?)"
    if args.executor == "ray" and importlib.util.find_spec("ray") is None:
        return "executor: 'ray' needs Ray installed: pip install -e '.[ray]'"
    return None


if __name__ == "__main__":
    sys.exit(main())
