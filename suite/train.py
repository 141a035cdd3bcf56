"""Train a learning method on a world; write DIR/model.zip, DIR/config.json and TensorBoard logs.

    python -m suite.train --method ppo --robots 7 --budget-pct 40 --starts fixed --episodes 500 \\
        --seed 0 --out runs/ppo

``--timesteps`` counts robot-steps (SB3's count: one step of one robot); ``--episodes E`` is E team
episodes, i.e. E × robots × budget robot-steps.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from suite.cli import add_world_arguments, config_from_args, method_list, os_error_line, refuse
from suite.meanfield import MeanFieldConfig
from suite.methods import METHODS, Budget, learner


def build_parser() -> argparse.ArgumentParser:
    learners = sorted(name for name, cls in METHODS.items() if cls.learns)
    parser = argparse.ArgumentParser(
        prog="python -m suite.train",
        description="Train a learning method (parameter-shared over the robots) and save it.",
        epilog=method_list(learning=True),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--method", required=True, help=f"one of {learners}")
    add_world_arguments(parser)
    length = parser.add_mutually_exclusive_group(required=True)
    length.add_argument(
        "--timesteps", type=int, help="robot-steps to train for (SB3's count: one robot, one step)"
    )
    length.add_argument(
        "--episodes",
        type=int,
        help="team episodes to train for (= episodes × robots × budget robot-steps)",
    )
    parser.add_argument("--seed", type=int, default=0, help="training seed (default %(default)s)")
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument(
        "--worlds", type=int, help="worlds stepped together (default: the method's)"
    )
    parser.add_argument(
        "--include-self",
        action="store_true",
        help="mean action over the whole group, self included",
    )
    parser.add_argument("--radius", type=float, help="mean action over robots within this distance")
    parser.add_argument(
        "--zero-mean-action",
        action="store_true",
        help="the mean action is zeros throughout (the ablation of the mean field)",
    )
    parser.add_argument("--overwrite", action="store_true", help="replace a run already in --out")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        config = config_from_args(args)
        if args.method not in METHODS or not METHODS[args.method].learns:
            learners = sorted(name for name, cls in METHODS.items() if cls.learns)
            raise ValueError(
                f"method must be a learning method, one of {learners}; got {args.method!r}"
            )
        learner(args.method).check_input(config, flag="--obs-mode")
        if args.timesteps is not None and args.timesteps < 1:
            raise ValueError(f"timesteps must be an integer ≥ 1, got {args.timesteps}")
        if args.episodes is not None and args.episodes < 1:
            raise ValueError(f"episodes must be an integer ≥ 1, got {args.episodes}")
        if args.seed < 0:
            raise ValueError(f"seed must be an integer ≥ 0, got {args.seed}")
        if args.worlds is not None and args.worlds < 1:
            raise ValueError(f"worlds must be an integer ≥ 1, got {args.worlds}")
        meanfield = MeanFieldConfig(
            include_self=args.include_self, radius=args.radius, zeroed=args.zero_mean_action
        )
        out = Path(args.out)
        if out.exists() and not out.is_dir():
            raise ValueError(f"out: {args.out!r} exists and is not a directory")
        if out.is_dir() and any(out.iterdir()) and not args.overwrite:
            holds = (out / "model.zip").exists() or (out / "config.json").exists()
            raise ValueError(
                f"out: {args.out!r} already holds a run; give a new folder, or --overwrite"
                if holds
                else f"out: {args.out!r} is not empty (it holds no run); give a new or empty "
                "folder, or --overwrite"
            )
    except ValueError as err:
        refuse(parser, err)
    from suite.threads import limit_threads

    limit_threads()
    budget = Budget(episodes=args.episodes) if args.episodes else Budget(robot_steps=args.timesteps)
    timesteps = budget.to_robot_steps(config)
    cls = learner(args.method)
    if args.overwrite and (out / "tensorboard").is_dir():  # the old run's curves go with it
        import shutil

        shutil.rmtree(out / "tensorboard")
    start = time.perf_counter()
    try:
        trained = cls.train(
            config,
            budget,
            seed=args.seed,
            out_dir=out,
            progress_bar=not args.no_progress,
            meanfield=meanfield,
            n_worlds=args.worlds,
        )
    except KeyboardInterrupt:  # exit 130: nothing half-written (the model is saved atomically)
        print(f"\ninterrupted: no model saved in {out}", file=sys.stderr)
        return 130
    except OSError as err:  # exit 1: the environment (a full disk, a read-only folder)
        print(f"error: {os_error_line(err)}", file=sys.stderr)
        return 1
    seconds = time.perf_counter() - start
    done = int(trained.info.get("timesteps", timesteps))
    if done != timesteps:
        print(
            f"note: {args.method} trains in whole rollouts or episodes: asked for {timesteps} "
            f"robot-steps, trained {done} (config.json records both)",
            file=sys.stderr,
        )
    print(
        f"{args.method}: {done} robot-steps in {seconds:.1f} s "
        f"({done / seconds:.0f} robot-steps/s); model: {out / 'model.zip'}"
    )
    del trained
    return 0


if __name__ == "__main__":
    sys.exit(main())
