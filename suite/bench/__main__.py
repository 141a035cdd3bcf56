"""python -m suite.bench {env,learners,costs} [--quick] [--out-dir results/bench]"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m suite.bench",
        description="Throughput benchmarks, each against a reference run in the same process, on one core.",
    )
    parser.add_argument(
        "what",
        choices=["env", "learners", "costs"],
        help="env: world throughput vs the naive reference; learners: training throughput; "
        "costs: the parts of a cell and a study the dry run estimates (bounds, evaluation, "
        "training set-up, worker start, report)",
    )
    parser.add_argument(
        "--quick", action="store_true", help="small worlds and few steps (a smoke run)"
    )
    parser.add_argument(
        "--out-dir", default="results/bench", help="where the CSV goes (default %(default)s)"
    )
    args = parser.parse_args(argv)
    from suite.threads import limit_threads

    limit_threads()
    if args.what == "env":
        from suite.bench import env as bench
    elif args.what == "learners":
        from suite.bench import learners as bench  # type: ignore[no-redef]
    else:
        from suite.bench import costs as bench  # type: ignore[no-redef]
    table = bench.run(quick=args.quick, out_dir=args.out_dir)
    print(bench.format_table(table))
    return 0


if __name__ == "__main__":
    sys.exit(main())
