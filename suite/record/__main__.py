"""python -m suite.record audit | verify | rekey | promote | pages: the record's life, in one
place (see ``suite.record``)."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from suite.record.promote import ROOT

EPILOG = """examples:
  python -m suite.record audit                      # every study's cells, without rerunning
  python -m suite.record verify --sample 5          # rerun 5 cells drawn at random, compare
  python -m suite.record verify --study scaling --sample 3 --seed 7
  python -m suite.record verify --cell 0123456789abcdef --study comparison
  python -m suite.record rekey                      # today's keys and fingerprints, no rerun
  python -m suite.record pages --write              # docs/RECORD.md, README headline, .gitignore
"""


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m suite.record",
        description="The committed record: audit it, verify it by rerunning cells, re-key it, "
        "promote a remake over it, write its pages.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--results", default=str(ROOT / "results"), help="the results folder")
    sub = parser.add_subparsers(
        dest="command", required=True, metavar="{audit,verify,rekey,promote,pages,estimates}"
    )
    audit = sub.add_parser(
        "audit", help="check every stored cell without rerunning (exit 1 if any is not ok)"
    )
    audit.add_argument("--study", action="append", help="only this study (repeatable)")
    verify = sub.add_parser(
        "verify", help="rerun stored cells and compare their rows (exit 1 on a difference)"
    )
    verify.add_argument("--sample", type=int, default=5, help="how many cells to draw (default 5)")
    verify.add_argument("--study", action="append", help="draw from this study only (repeatable)")
    verify.add_argument("--cell", action="append", help="rerun this cell (a key; repeatable)")
    verify.add_argument("--seed", type=int, default=None, help="the draw's seed (default: printed)")
    verify.add_argument(
        "--max-cell-seconds",
        type=float,
        default=60.0,
        help="draw among cells whose recorded wall time is at most this (default 60; 0: any)",
    )
    rekey = sub.add_parser(
        "rekey", help="today's keys and fingerprints for every stored cell, without rerunning"
    )
    rekey.add_argument("--study", action="append", help="only this study (repeatable)")
    rekey.add_argument("--no-report", action="store_true", help="do not rebuild the reports")
    rekey.add_argument(
        "--why",
        default=REKEY_WHY,
        help="what changed, recorded in each study's meta.json (default: %(default)r)",
    )
    promote = sub.add_parser("promote", help="move a finished remake (remake/) over the record")
    promote.add_argument("--apply", action="store_true", help="move it (default: only say)")
    estimates = sub.add_parser(
        "estimates", help="a study's stored cells' wall time beside the dry run's estimate"
    )
    estimates.add_argument("study")
    estimates.add_argument("--by", default="n_robots", help="a field of the cells' world or cell")
    pages = sub.add_parser(
        "pages",
        help="print (or --write) docs/RECORD.md, the README's headline and .gitignore's allow-list",
    )
    pages.add_argument("--write", action="store_true", help="write them")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    results = Path(args.results)
    try:
        return COMMANDS[args.command](args, results)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1


def _studies(args: argparse.Namespace) -> list[str]:
    from suite.study.spec import record_studies

    names = args.study or record_studies()
    unknown = [n for n in names if n not in record_studies()]
    if unknown:
        raise ValueError(f"--study must be among the record's {record_studies()}, got {unknown}")
    return names


def _audit(args: argparse.Namespace, results: Path) -> int:
    from suite.record.audit import audit_study, summary

    found = {name: audit_study(results, name) for name in _studies(args)}
    lines = summary(found)
    print("\n".join(lines))
    return 0 if all(why is None for cells in found.values() for why in cells.values()) else 1


def _verify(args: argparse.Namespace, results: Path) -> int:
    import random

    from suite.record.verify import draw, rerun

    seed = args.seed if args.seed is not None else random.SystemRandom().randrange(10**6)
    limit = None if args.max_cell_seconds == 0 else args.max_cell_seconds
    if args.sample < 1:
        raise ValueError(f"--sample must be an integer ≥ 1, got {args.sample}")
    drawn = draw(results, args.sample, args.study and _studies(args), args.cell, limit, seed)
    how = "named" if args.cell else f"drawn with --seed {seed}"
    print(f"verify: {len(drawn)} cells {how}", flush=True)
    start, bad = time.perf_counter(), 0
    for d in drawn:
        diff, seconds = rerun(results, d)
        what = f"{d.cell.get('kind')} {d.cell.get('method')} seed {d.cell.get('seed')}"
        verdict = "same" if not diff else "DIFFERENT: " + "; ".join(diff[:5])
        print(f"{d.study} {d.key} ({what}): {verdict} ({seconds:.1f} s)", flush=True)
        bad += bool(diff)
    total = time.perf_counter() - start
    print(f"verify: {len(drawn) - bad} of {len(drawn)} the same ({total:.0f} s)")
    return 1 if bad else 0


#: what a re-key records by default
REKEY_WHY = "today's code computes the same rows (verified by rerunning a sample)"


def _rekey(args: argparse.Namespace, results: Path) -> int:
    from suite.record.rekey import rekey

    reports = None if args.no_report else results.parent / "reports"
    for done in rekey(results, _studies(args), reports, why=args.why):
        print(f"{done['study']}: {done['cells']} cells re-keyed")
    return 0


def _promote(args: argparse.Namespace, results: Path) -> int:
    from suite.record.promote import apply, expected_fingerprints, plan, problems

    root = results.parent
    expected = expected_fingerprints()
    if args.apply:
        moves = apply(root, expected)
        print(f"moved {len(moves)} paths; now: python -m suite.record pages --write")
        return 0
    found = problems(root, expected)
    for source, destination in plan(root):
        print(f"{source.relative_to(root)} -> {destination.relative_to(root)}")
    if found:
        print("not ready:\n  " + "\n  ".join(found))
        return 1
    print("ready: python -m suite.record promote --apply")
    return 0


def _pages(args: argparse.Namespace, results: Path) -> int:
    from suite.record import pages

    if args.write:
        for path in pages.write(results):
            print(f"wrote {path}")
        return 0
    print(f"{pages.record_page(results)}\n\n{pages.headline(results)}\n\n{pages.allow_list()}")
    return 0


def _estimates(args: argparse.Namespace, results: Path) -> int:
    from suite.record.estimates import report

    print(report(args.study, results, args.by))
    return 0


COMMANDS = {
    "estimates": _estimates,
    "audit": _audit,
    "verify": _verify,
    "rekey": _rekey,
    "promote": _promote,
    "pages": _pages,
}

if __name__ == "__main__":
    sys.exit(main())
