"""The command-line flags shared by ``suite.evaluate`` and ``suite.train``: one definition."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any, NoReturn

from suite.env import INPUTS, EnvConfig, obs_modes


def refuse(parser: argparse.ArgumentParser, err: Exception) -> NoReturn:
    """A bad input: one line naming what was wrong (no usage block), exit 2."""
    print(f"{parser.prog}: error: {err}", file=sys.stderr)
    raise SystemExit(2) from None


def os_error_line(err: OSError) -> str:
    """What the machine lacked, in one line: "No space left on device: /path"."""
    return f"{err.strerror or err}" + (f": {err.filename}" if err.filename else "")


def add_world_arguments(parser: argparse.ArgumentParser) -> None:
    """The world flags shared by suite.evaluate and suite.train."""
    d = EnvConfig()
    g = parser.add_argument_group("world (EnvConfig)")
    g.add_argument("--height", type=int, default=d.height, help="grid rows (default %(default)s)")
    g.add_argument("--width", type=int, default=d.width, help="grid columns (default %(default)s)")
    g.add_argument(
        "--robots", type=int, default=d.n_robots, help="number of robots (default %(default)s)"
    )
    b = g.add_mutually_exclusive_group()
    b.add_argument("--budget", type=int, help="moves per robot")
    b.add_argument(
        "--budget-pct",
        type=float,
        help="percent of the team budget that covers every cell (default 40)",
    )
    g.add_argument(
        "--lengthscale", type=float, default=d.lengthscale, help="kernel lengthscale in cells"
    )
    g.add_argument("--variance", type=float, default=d.variance, help="kernel variance")
    g.add_argument(
        "--nugget", type=float, default=d.nugget, help="prior nugget, relative to variance"
    )
    g.add_argument("--reward", default=d.reward, help="mi_gain | eq4 | diag (default %(default)s)")
    g.add_argument(
        "--starts",
        default="random",
        help='random | fixed | JSON list of [row, col], e.g. "[[0,0],[5,5]]"',
    )
    g.add_argument("--start-seed", type=int, default=d.start_seed, help="seed of fixed starts")
    g.add_argument(
        "--obs-mode",
        default=d.obs_mode,
        choices=obs_modes(),
        metavar="MODE",
        help="a learner's input: "
        + "; ".join(f"{m.name} ({m.holds})" for m in INPUTS.values())
        + " (default %(default)s)",
    )
    g.add_argument(
        "--patch-radius", type=int, default=d.patch_radius, help="k of the local patches"
    )


def config_from_args(args: argparse.Namespace) -> EnvConfig:
    """EnvConfig from the world flags; raises ValueError naming the bad field."""
    starts: Any = args.starts
    if isinstance(starts, str) and starts.strip().startswith("["):
        try:
            starts = json.loads(starts)
        except json.JSONDecodeError as err:
            raise ValueError(f"starts: not a JSON list of [row, col] cells: {err}") from None
    return EnvConfig(
        height=args.height,
        width=args.width,
        n_robots=args.robots,
        budget=args.budget,
        budget_pct=args.budget_pct,
        lengthscale=args.lengthscale,
        variance=args.variance,
        nugget=args.nugget,
        reward=args.reward,
        starts=starts,
        start_seed=args.start_seed,
        obs_mode=args.obs_mode,
        patch_radius=args.patch_radius,
    )


def method_list(learning: bool | None = None) -> str:
    """The registered methods with their one-line summaries, for a ``--help`` epilog."""
    from suite.methods import METHODS

    names = sorted(n for n, c in METHODS.items() if learning is None or c.learns == learning)
    width = max(len(n) for n in names)
    lines = [f"  {n:<{width}}  {METHODS[n].summary}" for n in names]
    return "methods:\n" + "\n".join(lines)
