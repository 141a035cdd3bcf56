"""A learner against SSPG, episode by episode, on the comparison's world (19×19, 40%, random starts).

    python tools/learner_vs_sspg.py --variant dagger --robots 5 7 10 --seeds 0 1 2 3 4 \\
        --out /tmp/learners.csv
    python tools/learner_vs_sspg.py --summary /tmp/learners.csv

Each (variant, robots, seed) trains the variant's learner with that seed, then evaluates it and the
registered SSPG on the same 20 episodes (``suite.evaluate``, evaluation seed = training seed). The
rows (one per episode) are appended to ``--out``, and a (variant, robots, seed) already there is
skipped, so a stopped run resumes. ``--summary`` prints, per variant and robot count: the IQM of
each method's team objective over all episodes with a 95% interval that resamples seeds (a trained
policy is one run; its episodes are not independent), the ratio of the two IQMs and the IQM of the
per-episode ratio learner / SSPG with the same kind of interval, whether the two IQMs' intervals
are apart, and the training seconds with the warm start's share.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd

from suite.env import EnvConfig
from suite.evaluate import evaluate
from suite.methods import METHODS
from suite.stats import iqm
from suite.threads import limit_threads

#: variant → (method, obs_mode, robot-steps of RL, hyperparameters); the rows under
#: results/beyond/ are these variants
VARIANTS = {
    # PPO with the one-step gains (independent of teammates' moves) in its input
    "ppo_gains": ("ppo", "gains", 200_000, {}),
    # behaviour cloning of 64 rollout episodes, then PPO
    "bc": ("ppo_imitation", "gains", 200_000, {}),
    # the same, then 2 DAgger rounds of 32 episodes, then PPO
    "dagger": (
        "ppo_imitation",
        "gains",
        200_000,
        {"imitation": {"expert": "rollout", "episodes": 64, "dagger_rounds": 2}},
    ),
    # the residual policy on the gains blind to teammates (it starts 0.92× SSPG)
    "residual": ("ppo_residual", "gains", 200_000, {"gain_scale": 30.0}),
    # the residual policy on team_gains: it starts as deterministic SSPG
    "team_residual": ("ppo_residual", "team_gains", 200_000, {"gain_scale": 100.0}),
    # the same, trained 3× longer
    "team_residual_long": ("ppo_residual", "team_gains", 600_000, {}),
    # the same, 3× longer at a third of the learning rate and no entropy bonus (fine-tuning)
    "team_residual_fine": (
        "ppo_residual",
        "team_gains",
        600_000,
        {"learning_rate": 3e-4, "ent_coef": 0.0},
    ),
    # 6× longer
    "team_residual_longer": ("ppo_residual", "team_gains", 1_200_000, {}),
    # 3× longer, exploring more: a softer start (gain_scale 30) or a larger entropy bonus
    "team_residual_soft": ("ppo_residual", "team_gains", 600_000, {"gain_scale": 30.0}),
    "team_residual_explore": ("ppo_residual", "team_gains", 600_000, {"ent_coef": 0.03}),
}


def world(robots: int, obs_mode: str) -> EnvConfig:
    return EnvConfig(
        height=19, width=19, n_robots=robots, budget_pct=40.0, starts="random", obs_mode=obs_mode
    )


def run(variant: str, robots: int, seed: int, episodes: int) -> pd.DataFrame:
    method, obs_mode, steps, params = VARIANTS[variant]
    config = world(robots, obs_mode)
    start = time.perf_counter()
    learner = METHODS[method].train(config, steps, seed, hyperparameters=params, checkpoints=[1])
    seconds = time.perf_counter() - start
    warm = learner.info.get("imitation", {})
    ours = evaluate(config, learner, episodes, seed).groupby("episode")["objective"].first()
    cloned = (
        evaluate(config, learner.at_checkpoint(1), episodes, seed)
        .groupby("episode")["objective"]
        .first()
        if warm
        else ours * np.nan
    )
    sspg = evaluate(config, "sspg", episodes, seed).groupby("episode")["objective"].first()
    return pd.DataFrame(
        {
            "variant": variant,
            "robots": robots,
            "seed": seed,
            "episode": ours.index,
            "learner": ours.to_numpy(),
            "warm_start_only": cloned.to_numpy(),
            "sspg": sspg.to_numpy(),
            "train_seconds": seconds,
            "warm_start_seconds": warm.get("demonstration_seconds", 0.0)
            + warm.get("cloning_seconds", 0.0),
            "bc_agreement": warm.get("bc_agreement", np.nan),
        }
    )


def seed_bootstrap(table: pd.DataFrame, column: str, n_boot: int = 2000) -> tuple[float, ...]:
    """IQM of ``column`` over all episodes, and a 95% interval resampling whole seeds."""
    groups = [g[column].to_numpy() for _, g in table.groupby("seed")]
    rng = np.random.default_rng(0)
    boots = [
        iqm(np.concatenate([groups[i] for i in rng.integers(0, len(groups), len(groups))]))
        for _ in range(n_boot)
    ]
    low, high = np.quantile(boots, [0.025, 0.975])
    return iqm(table[column].to_numpy()), float(low), float(high)


def iqm_ratio(table: pd.DataFrame, n_boot: int = 2000) -> tuple[float, float, float]:
    """IQM of the learner's objective over SSPG's (the issue's criterion), with a 95% interval
    that resamples whole seeds, the same seeds for both."""
    groups = [g for _, g in table.groupby("seed")]
    rng = np.random.default_rng(0)
    boots = []
    for _ in range(n_boot):
        pick = pd.concat([groups[i] for i in rng.integers(0, len(groups), len(groups))])
        boots.append(iqm(pick["learner"].to_numpy()) / iqm(pick["sspg"].to_numpy()))
    low, high = np.quantile(boots, [0.025, 0.975])
    return iqm(table["learner"].to_numpy()) / iqm(table["sspg"].to_numpy()), float(low), float(high)


def summary(path: Path) -> pd.DataFrame:
    table = pd.read_csv(path)
    table["ratio"] = table["learner"] / table["sspg"]
    table["warm_ratio"] = table["warm_start_only"] / table["sspg"]
    rows = []
    for (variant, robots), t in table.groupby(["variant", "robots"]):
        row = {"variant": variant, "robots": robots, "seeds": t["seed"].nunique()}
        for col in ("learner", "sspg", "ratio", "warm_ratio"):
            if t[col].notna().all():
                point, low, high = seed_bootstrap(t, col)
                row[col] = f"{point:.3f} [{low:.3f}, {high:.3f}]"
        point, low, high = iqm_ratio(t)
        row["IQM / SSPG's IQM"] = f"{point:.3f} [{low:.3f}, {high:.3f}]"
        learner, sspg = seed_bootstrap(t, "learner"), seed_bootstrap(t, "sspg")
        apart = learner[1] > sspg[2] or learner[2] < sspg[1]
        row["intervals apart"] = apart if t["seed"].nunique() > 1 else "one seed"
        per_seed = t.groupby("seed").first()
        row["train s"] = round(float(per_seed["train_seconds"].mean()), 1)
        row["warm start s"] = round(float(per_seed["warm_start_seconds"].mean()), 1)
        row["agreement"] = round(float(per_seed["bc_agreement"].mean()), 3)
        rows.append(row)
    return pd.DataFrame(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--variant", choices=sorted(VARIANTS), nargs="+")
    parser.add_argument("--robots", type=int, nargs="+", default=[5, 7, 10])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--out", type=Path)
    parser.add_argument("--summary", type=Path, help="print the summary of this CSV and stop")
    args = parser.parse_args()
    limit_threads()
    if args.summary is not None:
        with pd.option_context("display.width", 200, "display.max_columns", 20):
            print(summary(args.summary).to_string(index=False))
        return
    if not args.variant or args.out is None:
        parser.error("--variant and --out are needed (or --summary FILE)")
    done = set()
    if args.out.exists():
        old = pd.read_csv(args.out)
        done = set(zip(old["variant"], old["robots"], old["seed"]))
    for robots in args.robots:
        for variant in args.variant:
            for seed in args.seeds:
                if (variant, robots, seed) in done:
                    continue
                rows = run(variant, robots, seed, args.episodes)
                rows.to_csv(args.out, mode="a", header=not args.out.exists(), index=False)
                print(
                    f"{variant} robots={robots} seed={seed}: "
                    f"{rows['learner'].mean():.2f} vs SSPG {rows['sspg'].mean():.2f} "
                    f"({rows['train_seconds'].iloc[0]:.0f} s)",
                    flush=True,
                )


if __name__ == "__main__":
    main()
