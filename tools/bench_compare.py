"""Time the roofline's workloads in another checkout and in this one, alternating, on one machine.

    git worktree add /tmp/before <commit>
    python tools/bench_compare.py /tmp/before --repeats 3

Each repeat runs every workload of ``suite.bench.roofline`` (the VecEnv step, SSPG's and the
rollout's evaluation on the paper's world) in a fresh process with the other checkout first on
``PYTHONPATH``, then in a fresh process of this checkout, so that a machine that speeds up or slows
down during the run touches both alike. It prints, per workload, the median rate of each side and
their ratio, and for this checkout the roofline of ``python -m suite.bench env`` (the other
checkout's roofline is its rate over this one's, times this one's roofline: the products of the
VecEnv step have the same shapes in both; SSPG and the rollout may compute differently there).
``distill_scoring`` is one round's scoring of the distilled rollout (16 worlds, every robot-step's 8
moves scored by completions of a fresh network): its played robot-steps per second. The workloads
are written out here, not imported, so that a checkout from before the roofline existed runs them
too.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]

#: one workload in a fresh process: prints {"count": ..., "seconds": ...}
SCRIPT = r"""
import json, sys, time
import numpy as np
from suite.threads import limit_threads
limit_threads()
from suite.env import EnvConfig
from suite.episodes import evaluate
config = EnvConfig(height=19, width=19, n_robots=7, budget_pct=40.0)
name = sys.argv[1]
def vecenv():
    from suite.vecenv import MeanFieldVecEnv
    venv = MeanFieldVecEnv(config.replace(obs_mode="paper"), 16)
    venv.seed(0)
    venv.reset()
    rng = np.random.default_rng(0)
    steps = 16 * config.budget_moves  # 16 episodes: a shorter run is too noisy to compare
    for _ in range(steps):
        masks = venv.action_masks()
        venv.step(np.argmax(np.where(masks, rng.random(masks.shape), -1.0), axis=1))
    return steps * venv.num_envs
def played(method, n):
    evaluate(config, method, n, seed=0)
    return n * config.budget_moves * config.n_robots
def scoring():
    # one round's scoring of the distilled rollout: 16 worlds, every robot-step's 8 moves scored
    # by completions of a fresh network (its default horizon, 2 timesteps)
    import torch
    from stable_baselines3 import PPO
    from suite.methods.distill import policy_scores
    from suite.vecenv import MeanFieldVecEnv
    torch.manual_seed(0)
    world = config.replace(obs_mode="team_gains")
    venv = MeanFieldVecEnv(world, n_worlds=16, vectorised=True)
    venv.seed(0)
    steps = world.budget_moves
    model = PPO("MlpPolicy", venv, n_steps=steps, batch_size=steps * venv.num_envs, seed=0,
                device="cpu", policy_kwargs={"net_arch": [256, 256]})
    policy_scores(venv, model.policy, 2, "rollout")
    return 16 * steps * world.n_robots
run = {
    "vecenv_step": vecenv,
    "sspg_evaluation": lambda: played("sspg", 32),
    "rollout_evaluation": lambda: played("rollout", 8),
    "distill_scoring": scoring,
}[name]
if name != "distill_scoring":  # warm (the scoring is long enough to warm itself)
    run()
start = time.perf_counter()
count = run()
print(json.dumps({"count": count, "seconds": time.perf_counter() - start}))
"""

WORKLOADS = ("vecenv_step", "sspg_evaluation", "rollout_evaluation", "distill_scoring")


def timed(checkout: Path | None, name: str) -> float:
    """Units per second of one workload in a fresh process (``checkout`` first on the path)."""
    env = dict(os.environ)
    if checkout is not None:
        env["PYTHONPATH"] = str(checkout)
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT, name],
        env=env,
        cwd=checkout or HERE,
        check=True,
        capture_output=True,
        text=True,
    )
    result = json.loads(out.stdout.strip().splitlines()[-1])
    return result["count"] / result["seconds"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("before", type=Path, help="the other checkout (its root folder)")
    parser.add_argument("--repeats", type=int, default=3, help="alternations (default 3)")
    parser.add_argument(
        "--workloads", nargs="+", choices=WORKLOADS, default=list(WORKLOADS), help="(default: all)"
    )
    args = parser.parse_args()
    if not (args.before / "suite" / "__init__.py").is_file():
        parser.error(f"before: {str(args.before)!r} is not a checkout of the suite")
    chosen = [w for w in WORKLOADS if w in args.workloads]
    rates: dict[str, dict[str, list[float]]] = {w: {"before": [], "after": []} for w in chosen}
    for repeat in range(args.repeats):
        for name in chosen:
            rates[name]["before"].append(timed(args.before.resolve(), name))
            rates[name]["after"].append(timed(None, name))
            print(
                f"repeat {repeat + 1}: {name}: before {rates[name]['before'][-1]:.1f}/s, "
                f"after {rates[name]['after'][-1]:.1f}/s",
                flush=True,
            )
    sys.path.insert(0, str(HERE))
    from suite.bench import roofline
    from suite.threads import limit_threads

    limit_threads()
    table = roofline.run().set_index("benchmark")
    print(
        f"\n{'workload':<20} {'before /s':>10} {'after /s':>10} {'ratio':>7} "
        f"{'roofline before':>16} {'after':>6}"
    )
    for name in chosen:
        before = statistics.median(rates[name]["before"])
        after = statistics.median(rates[name]["after"])
        if name in table.index:
            roof = float(table.loc[name, "roofline"])
            roofs = f"{roof * before / after:>15.0%} {roof:>6.0%}"
        else:  # the scoring has no roofline row: its products are the VecEnv step's
            roofs = f"{'':>15} {'':>6}"
        print(f"{name:<20} {before:>10.1f} {after:>10.1f} {after / before:>6.2f}× {roofs}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
