"""Whole-team evaluation on a fixed seed list shared by every method; tidy rows.

    python -m suite.evaluate --method sspg --robots 7 --budget-pct 40 --episodes 20 --seed 0 \\
        --out results/sspg.csv

One row per episode × robot, with the full EnvConfig in columns. The evaluation seeds are derived
from ``--seed`` alone, so every method sees the same start cells episode by episode.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from suite.cli import add_world_arguments, config_from_args, method_list, refuse
from suite.env.env import prior_of
from suite.episodes import evaluate, evaluation_seeds, method_rng, run_episode
from suite.gp import ConditioningError
from suite.io import write_csv_atomic
from suite.methods import METHODS, make
from suite.stats import bootstrap_ci

__all__ = ["evaluate", "evaluation_seeds", "main", "method_rng", "run_episode", "summarize"]


def summarize(rows: pd.DataFrame) -> pd.DataFrame:
    """Per method: team objective mean with a 95% bootstrap interval, and the per-robot spread."""
    out = []
    for method, group in rows.groupby("method", sort=False):
        teams = group.groupby("episode").agg(
            objective=("objective", "first"),
            team_return=("team_return", "first"),
            robot_min=("robot_return", "min"),
            robot_max=("robot_return", "max"),
            robot_sd=("robot_return", "std"),
        )
        mean, low, high = bootstrap_ci(teams["objective"].to_numpy())
        out.append(
            {
                "method": method,
                "episodes": len(teams),
                "objective": mean,
                "ci_low": low,
                "ci_high": high,
                "team_return": teams["team_return"].mean(),
                "robot_mean": group["robot_return"].mean(),
                "robot_sd": teams["robot_sd"].fillna(0.0).mean(),
                "robot_min": teams["robot_min"].mean(),
                "robot_max": teams["robot_max"].mean(),
            }
        )
    return pd.DataFrame(out)


def format_summary(summary: pd.DataFrame) -> str:
    """The summary as a plain text table (nats)."""
    lines = [
        f"{'method':<12} {'episodes':>8}  {'objective [95% CI] (nats)':<30} "
        f"{'robot mean ± sd':<18} {'robot min–max':<16}"
    ]
    for r in summary.itertuples():
        ci = f"{r.objective:.3f} [{r.ci_low:.3f}, {r.ci_high:.3f}]"
        spread = f"{r.robot_mean:.3f} ± {r.robot_sd:.3f}"
        lines.append(
            f"{r.method:<12} {r.episodes:>8}  {ci:<30} {spread:<18} "
            f"{r.robot_min:.3f}–{r.robot_max:.3f}"
        )
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m suite.evaluate",
        description="Evaluate a method as a team on a fixed list of episode seeds; write tidy rows.",
        epilog=method_list(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--method", required=True, help=f"one of {sorted(METHODS)}")
    parser.add_argument("--model", help="trained model file (learning methods only)")
    parser.add_argument(
        "--solution",
        choices=["policy", "best_episode"],
        help="for methods that store one: act with the trained policy (default) or replay the "
        "best training episode (needs fixed or explicit starts)",
    )
    add_world_arguments(parser)
    parser.add_argument("--episodes", type=int, default=10, help="episodes (default %(default)s)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the episode seed list")
    parser.add_argument("--out", required=True, help="CSV file for the rows")
    parser.add_argument("--figure", help="PNG of the first episode's residual uncertainty")
    parser.add_argument(
        "--overwrite", action="store_true", help="replace --out and --figure if they exist"
    )
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        config = config_from_args(args)
        if args.method not in METHODS:
            raise ValueError(f"method must be one of {sorted(METHODS)}, got {args.method!r}")
        cls = METHODS[args.method]
        if getattr(cls, "certifies", False):
            raise ValueError(
                f"method: {args.method!r} is a certified bound, not a player; list it in a "
                "study's methods (its cells hold each episode's bound)"
            )
        if args.model is not None and not cls.learns:
            raise ValueError(f"model: method {args.method!r} does not learn and takes no --model")
        if cls.learns and args.model is None:
            raise ValueError(f"model: method {args.method!r} learns; give --model PATH")
        if args.model is not None and Path(args.model).is_dir():
            raise ValueError(
                f"model: {args.model!r} is a folder; give the model file in it "
                f"({str(Path(args.model) / 'model.zip')!r})"
            )
        if args.model is not None and not Path(args.model).is_file():
            raise ValueError(f"model: no such file {args.model!r}")
        if args.solution is not None and not cls.stores_solution:
            raise ValueError(f"solution: method {args.method!r} stores no solution to replay")
        evaluation_seeds(args.seed, args.episodes)
        for name in ("out", "figure"):
            value = getattr(args, name)
            if value is not None and Path(value).is_dir():
                raise ValueError(f"{name}: {value!r} is a directory; give a file path")
            # the figure is written as given and as PNG and PDF beside it: none is replaced unasked
            files = [Path(value)] if value is not None else []
            if name == "figure" and value is not None:
                from suite.plotting import figure_files

                files = figure_files(value)
            for file in files:
                if file.exists() and not args.overwrite:
                    raise ValueError(
                        f"{name}: {str(file)!r} exists; give another path, or --overwrite to "
                        "replace it"
                    )
        if args.figure is not None and Path(args.figure).resolve() == Path(args.out).resolve():
            raise ValueError(f"figure: {args.figure!r} is also --out; give two different files")
        if args.figure is not None and Path(args.figure).suffix.lower() not in (".png", ".pdf"):
            raise ValueError(
                f"figure: {args.figure!r} must end in .png or .pdf (the figure is written as PNG "
                "and PDF)"
            )
        from suite.threads import limit_threads

        limit_threads()
        try:  # a prior too singular to factor is refused before any episode
            prior_of(config)
        except ConditioningError as err:
            raise ValueError(f"world: {err}") from None
        # loading checks the model against this world (input, grid, stored episode)
        if args.model is None:
            policy = make(args.method, config)
        elif args.solution is not None:
            policy = cls.load(args.model, config, solution=args.solution)
        else:
            policy = cls.load(args.model, config)
    except ValueError as err:
        refuse(parser, err)
    extra = (
        {"model": str(args.model), "solution": args.solution or "policy"} if args.model else None
    )
    try:
        rows = evaluate(
            config, policy, args.episodes, args.seed, progress=not args.no_progress, extra=extra
        )
    except ConditioningError as err:  # the posterior lost precision mid-episode: the world's fault
        print(f"{parser.prog}: error: world: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"\ninterrupted: nothing written to {args.out}", file=sys.stderr)
        return 130
    write_csv_atomic(rows, args.out)
    print(format_summary(summarize(rows)))
    print(f"rows: {args.out}")
    if args.figure:
        from suite.plotting import save_residual_uncertainty

        save_residual_uncertainty(rows, args.figure)
        print(f"figure: {args.figure}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
