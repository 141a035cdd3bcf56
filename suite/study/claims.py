"""The paper's claims, tested on a study's rows: verdicts as data.

``check_claim(kind, rows)`` returns a list of records, each

    {"claim": text, "statistic": what was computed, "value": its value, "threshold": the line it
     is judged against, "verdict": "confirmed" | "refuted" | "inconclusive", "detail": {numbers}}

``kind`` is the ``check = "..."`` field of the study's TOML. A verdict is ``confirmed`` when the
statistic's 95% interval lies on the claimed side of the threshold, ``refuted`` when it lies wholly
on the other side and ``inconclusive`` when it straddles it. Claims about the paper's method are
tested on the learner with the paper's own input first; the learner with our uncertainty patches
follows, its records saying so. Intervals over seeds are Hall's t-intervals (``suite.stats``).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

import numpy as np
import pandas as pd

from suite.aggregate import (
    INPUTS,
    input_modes,
    label_of,
    label_order,
    learns,
    plateau_band,
    plateau_episode,
    quadratic_share,
    residual_variance,
    seed_table,
    smoothing_window,
    team_table,
    within_episode_ratio,
)
from suite.schema import config_from_row
from suite.stats import CI_LABEL, diff_ci, mean_ci, probability_of_improvement, verdict_of

VERDICTS = ("confirmed", "refuted", "inconclusive")
#: the paper's numbers the checks are judged against
PAPER = {
    "trained_episodes": 4253,  # Fig. 2
    "plateau_episode": 1500,  # Fig. 4
    "plateau_spread": 1.5,  # Fig. 4: rewards vary "with as much as 50%"
    "mf_ratio": 2.5,  # Fig. 6
    "sspg_ratio": 6.0,  # Fig. 6
}
#: "about 1,500 episodes": a plateau no later than a third past it
PLATEAU_LIMIT = PAPER["plateau_episode"] * 4 / 3
#: trained at least this many episodes, a plateau before PLATEAU_LIMIT can be seen to hold
PLATEAU_MIN_TRAINING = 3000
#: Fig. 3's "approximately linear": the quadratic term makes at most this share of the rise
QUADRATIC_LIMIT = 0.2
#: Fig. 2's "comparable to SSPG's": at least this fraction of SSPG's objective
COMPARABLE = 0.9


def record(
    claim: str, statistic: str, value: float, threshold: float, verdict: str, **detail: Any
) -> dict[str, Any]:
    """One claim record (JSON-ready: numpy numbers become floats, inf/nan stay floats)."""
    if verdict not in VERDICTS:
        raise ValueError(f"verdict must be one of {VERDICTS}, got {verdict!r}")
    return {
        "claim": claim,
        "statistic": statistic,
        "value": _plain(value),
        "threshold": _plain(threshold),
        "verdict": verdict,
        "detail": {k: _plain(v) for k, v in detail.items()},
    }


def _plain(v: Any) -> Any:
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple, np.ndarray)):
        return [_plain(x) for x in v]
    return v


def check_claim(kind: str, rows: pd.DataFrame) -> list[dict[str, Any]]:
    """The claim records of a study's rows; ``kind`` is its spec's ``check``."""
    checks = {
        "uncertainty": _uncertainty,
        "scaling": _scaling,
        "convergence": _convergence,
        "comparison": _comparison,
        "distribution": _distribution,
        "objectives": _objectives,
        "sensitivity": _sensitivity,
        "ablation": _ablation,
        "transfer": _transfer,
    }
    if kind not in checks:
        raise ValueError(f"check must be one of {tuple(checks)}, got {kind!r}")
    if rows.empty:
        return []
    return checks[kind](rows)


def claims_table(records: list[dict[str, Any]]) -> pd.DataFrame:
    """The records as a table (claim, statistic, value, threshold, verdict, interval)."""
    return pd.DataFrame(
        [
            {
                "claim": r["claim"],
                "statistic": r["statistic"],
                "value": r["value"],
                "interval": (
                    f"[{r['detail']['ci_low']:.3g}, {r['detail']['ci_high']:.3g}]"
                    if "ci_low" in r["detail"]
                    else ""
                ),
                "threshold": r["threshold"],
                "verdict": r["verdict"],
            }
            for r in records
        ]
    )


def _learner_modes(rows: pd.DataFrame) -> list[str]:
    return input_modes(rows[rows["method"] == "mf_lstm_dqn"])


def _ci(values: Any) -> tuple[float, dict[str, Any]]:
    """(mean over seeds, its interval for a record's detail); a non-finite value (a max/min over
    a robot that earned nothing) gives (inf, no interval)."""
    x = np.asarray(values, float)
    if not np.isfinite(x).all():
        return float("inf"), {"ci_low": float("nan"), "ci_high": float("nan"), "interval": CI_LABEL}
    point, low, high = mean_ci(x)
    return point, {"ci_low": low, "ci_high": high, "interval": CI_LABEL}


# ------------------------------------------------------------------------------------ Fig. 2
def _uncertainty(rows: pd.DataFrame) -> list[dict[str, Any]]:
    out = []
    variance: dict[tuple, float] = {}
    for key, team in rows.groupby(
        ["method", "obs_mode", "train_episodes", "seed", "episode"], dropna=False
    ):
        team = team.sort_values("robot")
        config = config_from_row(team.iloc[0])
        variance[key] = float(
            residual_variance(config, [json.loads(p) for p in team["path"]]).mean()
        )
    res = pd.Series(variance).rename_axis(
        ["method", "obs_mode", "train_episodes", "seed", "episode"]
    )
    res = res.rename("residual").reset_index()
    teams = team_table(rows)
    sspg = teams[teams["method"] == "sspg"].groupby("seed")["objective"].mean()
    for mode in _learner_modes(rows):
        mf = res[(res["method"] == "mf_lstm_dqn") & (res["obs_mode"] == mode)]
        stages = sorted(mf["train_episodes"].dropna().astype(int).unique())
        label = label_of("mf_lstm_dqn", mode)
        if len(stages) < 2:
            continue
        early, trained = stages[0], stages[-1]
        per_seed = mf.groupby(["train_episodes", "seed"])["residual"].mean()
        e, t = per_seed.loc[early], per_seed.loc[trained]
        seeds = sorted(set(e.index) & set(t.index))
        diff = (t.loc[seeds] - e.loc[seeds]).to_numpy()
        mean, ci = _ci(diff)
        out.append(
            record(
                f"After training, {label} leaves less residual uncertainty than early in training",
                "mean residual posterior variance, trained − early (mean over seeds)",
                mean,
                0.0,
                verdict_of(ci["ci_low"], ci["ci_high"], 0.0, above=False),
                input=mode,
                early_episodes=int(early),
                trained_episodes=int(trained),
                paper_trained_episodes=PAPER["trained_episodes"],
                early_residual=float(e.loc[seeds].mean()),
                trained_residual=float(t.loc[seeds].mean()),
                seeds=len(seeds),
                **ci,
            )
        )
        mf_obj = (
            teams[
                (teams["method"] == "mf_lstm_dqn")
                & (teams["obs_mode"] == mode)
                & (teams["train_episodes"] == trained)
            ]
            .groupby("seed")["objective"]
            .mean()
        )
        common = sorted(set(mf_obj.index) & set(sspg.index))
        if common:
            ratio = (mf_obj.loc[common] / sspg.loc[common]).to_numpy()
            mean, ci = _ci(ratio)
            out.append(
                record(
                    f"Trained {label} collects an objective comparable to SSPG's "
                    f"(at least {COMPARABLE:.0%} of it)",
                    "objective of trained MF-LSTM-DQN / SSPG's, per seed (mean over seeds)",
                    mean,
                    COMPARABLE,
                    verdict_of(ci["ci_low"], ci["ci_high"], COMPARABLE),
                    input=mode,
                    trained_episodes=int(trained),
                    mf_objective=float(mf_obj.loc[common].mean()),
                    sspg_objective=float(sspg.loc[common].mean()),
                    seeds=len(common),
                    **ci,
                )
            )
    return out


# ------------------------------------------------------------------------------------ Fig. 3
def _scaling(rows: pd.DataFrame) -> list[dict[str, Any]]:
    out = []
    for mode in _learner_modes(rows):
        sub = rows[rows["obs_mode"] == mode]
        x = sub["n_robots"].to_numpy(float)
        y = sub["seconds_per_episode"].to_numpy(float)
        fit = quadratic_share(x, y)
        fewest = int(sub.groupby("n_robots")["seed"].nunique().min())
        if fewest < 3:
            verdict = "inconclusive"
        elif fit["q_low"] > -QUADRATIC_LIMIT and fit["q_high"] < QUADRATIC_LIMIT:
            verdict = "confirmed"
        elif fit["q_low"] > QUADRATIC_LIMIT or fit["q_high"] < -QUADRATIC_LIMIT:
            verdict = "refuted"
        else:
            verdict = "inconclusive"
        out.append(
            record(
                f"Training time per episode of {label_of('mf_lstm_dqn', mode)} grows linearly "
                "with the number of robots",
                "share of the fitted rise made by the quadratic term of a least-squares "
                "a + b·n + c·n² over seed-level points (0: a line, 1: a parabola)",
                fit["q"],
                QUADRATIC_LIMIT,
                verdict,
                input=mode,
                ci_low=fit["q_low"],
                ci_high=fit["q_high"],
                interval="95% t-interval (delta method, n − 3 dof)",
                rule=f"confirmed if the interval lies within ±{QUADRATIC_LIMIT}, refuted if it "
                f"lies wholly outside, with ≥ 3 seeds per robot count",
                seeds_per_robot_count=fewest,
                slope_s_per_robot=fit["slope"],
                intercept_s=fit["intercept"],
                r2_of_line=fit["r2"],
                robots=sorted(int(n) for n in set(x)),
            )
        )
    return out


# ------------------------------------------------------------------------------------ Fig. 4
def _convergence(rows: pd.DataFrame) -> list[dict[str, Any]]:
    out = []
    total = int(rows["episode"].max())
    window = smoothing_window(total)
    for mode in _learner_modes(rows):
        sub = rows[rows["obs_mode"] == mode]
        label = label_of("mf_lstm_dqn", mode)
        plateaus, spreads, bands = [], [], []
        for _, seed_rows in sub.groupby("seed"):
            teams = seed_rows.groupby("episode")["team_return"].first().sort_index()
            p = plateau_episode(teams.to_numpy(), window)
            plateaus.append(p)
            final = teams.to_numpy()[len(teams) - max(1, len(teams) // 10) :].mean()
            bands.append(plateau_band(teams.to_numpy(), window) / abs(final))
            after = seed_rows[seed_rows["episode"] >= p]
            robots = after.groupby("robot")["robot_return"].mean()
            spreads.append(robots.max() / robots.min() if robots.min() > 0 else np.inf)
        mean, ci = _ci(np.array(plateaus, float))
        if ci["ci_low"] > PLATEAU_LIMIT:
            verdict = "refuted"
        elif ci["ci_high"] <= PLATEAU_LIMIT and total >= PLATEAU_MIN_TRAINING:
            verdict = "confirmed"
        else:
            verdict = "inconclusive"
        eps = sub["epsilon"].to_numpy() if "epsilon" in sub else np.array([])
        exploring = (
            sub.loc[sub["epsilon"] > eps.min(), "episode"] if len(eps) else sub["episode"][:0]
        )
        explored = int(exploring.max()) if len(exploring) else 0  # 0: ε never decayed
        out.append(
            record(
                f"{label}'s team reward reaches a plateau by about "
                f"{PAPER['plateau_episode']:,} episodes",
                f"plateau episode: the first after which the {window}-episode mean team return "
                "stays within 5% of its final level (or 4 standard errors of that mean, if wider; "
                "mean over seeds)",
                mean,
                PLATEAU_LIMIT,
                verdict,
                input=mode,
                plateau_by_seed=plateaus,
                band_by_seed=bands,
                trained_episodes=total,
                exploration_ends_at_episode=explored,
                window=window,
                rule=f"confirmed if the interval lies at or below {PLATEAU_LIMIT:.0f} (a third "
                f"past 1,500) and training ran ≥ {PLATEAU_MIN_TRAINING} episodes; refuted if "
                "it lies above",
                **ci,
            )
        )
        mean, ci = _ci(spreads)
        out.append(
            record(
                f"At the plateau, {label}'s robots' rewards differ by up to 50% (fixed starts)",
                "max / min of the robots' mean rewards after the plateau (mean over seeds)",
                mean,
                PAPER["plateau_spread"],
                verdict_of(ci["ci_low"], ci["ci_high"], PAPER["plateau_spread"], above=False),
                input=mode,
                spread_by_seed=[float(s) for s in spreads],
                **ci,
            )
        )
    return out


# ------------------------------------------------------------------------------------ Fig. 5
def _per_seed(teams: pd.DataFrame) -> pd.Series:
    return teams.groupby("seed")["objective"].mean()


#: methods beyond the paper whose "outperforms SSPG" the comparison tests (each record says so)
BEYOND = ("rollout", "ppo_residual", "ppo_imitation")
#: how a record of a claim beyond the paper begins
BEYOND_PREFIX = "[beyond the paper] "


def _beats(
    claim: str, statistic: str, ours: np.ndarray, other: np.ndarray, **detail: Any
) -> dict[str, Any]:
    """The record of "``ours`` beats ``other``" from two samples of seed means: their
    difference with its Welch interval (the verdict against 0) and the probability that a seed
    of ``ours`` beats one of ``other``, with its bootstrap interval; ``detail`` goes first."""
    d, lo, hi = diff_ci(ours, other)
    p, plo, phi = probability_of_improvement(ours, other)
    return record(
        claim,
        statistic,
        d,
        0.0,
        verdict_of(lo, hi, 0.0),
        **detail,
        seeds=[len(ours), len(other)],
        ci_low=lo,
        ci_high=hi,
        interval="95% Welch t-interval over seeds",
        probability_of_improvement=p,
        poi_low=plo,
        poi_high=phi,
        poi_interval="95% percentile bootstrap over seeds (undercovers at few seeds)",
    )


def _everywhere(claim: str, statistic: str, verdicts: list[str], **detail: Any) -> dict[str, Any]:
    """The record of "it holds in every setting" from the settings' verdicts: confirmed when
    all are, refuted when any is."""
    wins = verdicts.count("confirmed")
    verdict = (
        "confirmed"
        if wins == len(verdicts)
        else "refuted"
        if "refuted" in verdicts
        else "inconclusive"
    )
    return record(
        claim,
        statistic,
        wins,
        len(verdicts),
        verdict,
        **detail,
        refuted_settings=verdicts.count("refuted"),
        inconclusive_settings=verdicts.count("inconclusive"),
    )


def _outperforms(
    teams: pd.DataFrame,
    method: str,
    mode: str | None,
    baseline: str,
    more_than: int,
    world: Callable[[pd.DataFrame], dict[str, Any]] | None = None,
) -> list[dict[str, Any]]:
    """ "METHOD outperforms BASELINE" in each setting (scenario × robots > ``more_than``): the
    difference of the seed means with its Welch interval and the probability of improvement;
    then whether it holds in every setting. A method beyond the paper's says so in its text.
    ``world`` adds entries to each setting's detail from its rows (the world it varies)."""
    label = label_of(method, mode)
    prefix = BEYOND_PREFIX if method in BEYOND else ""
    name = label_of(method)
    out: list[dict[str, Any]] = []
    for (scenario, n), group in teams.groupby(["scenario", "n_robots"]):
        ours = group[group["method"] == method]
        if mode is not None:
            ours = ours[ours["obs_mode"] == mode]
        mine, base = _per_seed(ours), _per_seed(group[group["method"] == baseline])
        if n <= more_than or mine.empty or base.empty:
            continue
        out.append(
            _beats(
                f"{prefix}{label} outperforms {label_of(baseline)} ({scenario}, {n} robots)",
                f"mean team objective over seeds, {name} − {label_of(baseline)} (nats)",
                mine.to_numpy(),
                base.to_numpy(),
                input=mode,
                scenario=scenario,
                n_robots=int(n),
                method=float(mine.mean()),
                baseline=float(base.mean()),
                ratio=float(mine.mean() / base.mean()),
                **(world(group) if world is not None else {}),
            )
        )
    if out:
        where = "for more than three robots, " if more_than == 3 else ""
        out.append(
            _everywhere(
                f"{prefix}{label} outperforms {label_of(baseline)} {where}in every setting",
                f"settings (scenario × robots > {more_than}) where the difference's interval lies "
                "above 0",
                [r["verdict"] for r in out],
                input=mode,
            )
        )
    return out


def _comparison(rows: pd.DataFrame) -> list[dict[str, Any]]:
    teams = team_table(rows)
    out: list[dict[str, Any]] = []
    for mode in _learner_modes(rows):
        for baseline in ("rw", "sspg"):
            out += _outperforms(teams, "mf_lstm_dqn", mode, baseline, more_than=3)
    # our extensions against the paper's strongest baseline, at every robot count
    for method in BEYOND:
        present = teams[teams["method"] == method]
        modes: list[str | None] = list(input_modes(present)) if learns(method) else [None]
        for own in modes if not present.empty else []:
            out += _outperforms(teams, method, own, "sspg", more_than=0)
    # "a larger number of robots leads to a larger reward for all algorithms", per scenario
    for scenario, group in teams.groupby("scenario"):
        for lab in label_order(group["label"]):
            sub = group[group["label"] == lab]
            per_seed = sub.groupby(["n_robots", "seed"])["objective"].mean().reset_index()
            if per_seed["n_robots"].nunique() < 2 or len(per_seed) < 3:
                continue
            slope, lo, hi = _slope_ci(
                per_seed["n_robots"].to_numpy(float), per_seed["objective"].to_numpy(float)
            )
            out.append(
                record(
                    f"More robots give {lab} more team reward ({scenario})",
                    "least-squares slope of the seed-level team objective on the number of robots "
                    "(nats per robot)",
                    slope,
                    0.0,
                    verdict_of(lo, hi, 0.0),
                    scenario=scenario,
                    input=sub["obs_mode"].dropna().iloc[0]
                    if sub["obs_mode"].notna().any()
                    else None,
                    ci_low=lo,
                    ci_high=hi,
                    interval="95% t-interval of the OLS slope",
                    robots=sorted(int(n) for n in per_seed["n_robots"].unique()),
                )
            )
    return out


# ------------------------------------------------------------------- beyond: sensitivity
#: the world columns the sensitivity study varies (one at a time) and records
SENSITIVITY_WORLD = ("lengthscale", "height", "width", "prior_cond")


def sensitivity_teams(rows: pd.DataFrame) -> pd.DataFrame:
    """``team_table`` per world of the sensitivity study, its scenario naming the world:
    "ℓ = 0.5, 19×19, team budget 40%"."""
    teams = team_table(rows, SENSITIVITY_WORLD)
    teams["scenario"] = [
        f"ℓ = {ell:g}, {int(h)}×{int(w)}, {s}"
        for ell, h, w, s in zip(
            teams["lengthscale"], teams["height"], teams["width"], teams["scenario"]
        )
    ]
    return teams


def _world_detail(group: pd.DataFrame) -> dict[str, Any]:
    first = group.iloc[0]
    return {
        "lengthscale": float(first["lengthscale"]),
        "grid": f"{int(first['height'])}×{int(first['width'])}",
        "prior_cond": float(first["prior_cond"]),
    }


def _sensitivity(rows: pd.DataFrame) -> list[dict[str, Any]]:
    """Every method against SSPG in each world of the sweep (lengthscale, grid side), with the
    prior's conditioning in each record's detail, then "in every world"."""
    teams = sensitivity_teams(rows)
    out: list[dict[str, Any]] = []
    for method in dict.fromkeys(teams["method"]):
        if method == "sspg":
            continue
        present = teams[teams["method"] == method]
        modes: list[str | None] = list(input_modes(present)) if learns(method) else [None]
        for own in modes:
            out += _outperforms(teams, method, own, "sspg", more_than=0, world=_world_detail)
    return out


# ------------------------------------------------------------------------ beyond: ablation
#: how a variant's claim reads where the name says what it removes ("the mean action helps")
ABLATION_CLAIMS = {"no_mean_action": "The mean action helps {label}"}


def _ablation(rows: pd.DataFrame) -> list[dict[str, Any]]:
    """Each learner (each input, the paper's first) against each of its variants in the study
    (``[variants.METHOD]``), per scenario × robots: the difference of the seed means, the
    learner's minus the variant's, with its Welch interval, and the probability that a seed of
    the learner beats a seed of the variant, with its bootstrap interval; then "in every
    setting". A variant named ``no_mean_action`` reads "The mean action helps ..."."""
    teams = team_table(rows)
    if "variant" not in teams:
        return []
    out: list[dict[str, Any]] = []
    for method in [m for m in dict.fromkeys(teams["method"]) if learns(m)]:
        ours = teams[teams["method"] == method]
        for mode in input_modes(ours):
            mine = ours[ours["obs_mode"] == mode]
            label = label_of(method, mode)
            for variant in dict.fromkeys(mine["variant"].dropna()):
                text = ABLATION_CLAIMS.get(
                    variant, "{label} outperforms its variant " + variant.replace("_", " ")
                ).format(label=label)
                settings = []
                for (scenario, n), group in mine.groupby(["scenario", "n_robots"]):
                    full = _per_seed(group[group["variant"].isna()]).to_numpy()
                    other = _per_seed(group[group["variant"] == variant]).to_numpy()
                    if not len(full) or not len(other):
                        continue
                    settings.append(
                        _beats(
                            f"{BEYOND_PREFIX}{text} ({scenario}, {n} robots)",
                            f"mean team objective over seeds, {label_of(method)} − its variant "
                            f"{variant} (nats)",
                            full,
                            other,
                            input=mode,
                            variant=variant,
                            scenario=scenario,
                            n_robots=int(n),
                            method=float(full.mean()),
                            variant_mean=float(other.mean()),
                        )
                    )
                if settings:
                    settings.append(
                        _everywhere(
                            f"{BEYOND_PREFIX}{text} in every setting",
                            "settings (scenario × robots) where the difference's interval lies "
                            "above 0",
                            [r["verdict"] for r in settings],
                            input=mode,
                            variant=variant,
                        )
                    )
                out += settings
    return out


# ------------------------------------------------------------------------ beyond: transfer
def transfer_teams(rows: pd.DataFrame) -> pd.DataFrame:
    """``team_table`` with ``train_robots``, the team size a learner was trained with (its own
    robot count where it was not moved, and for the heuristics)."""
    trained = rows["train_robots"] if "train_robots" in rows else pd.Series(np.nan, rows.index)
    return team_table(rows.assign(train_robots=trained.fillna(rows["n_robots"])), ("train_robots",))


def _transfer(rows: pd.DataFrame) -> list[dict[str, Any]]:
    """Each learner trained with n robots and evaluated with m ≠ n against the same learner
    trained with m, per scenario: "the move costs reward", the difference of the seed means
    (trained with m − moved from n) with its Welch interval and the probability that a seed
    trained with m beats a moved seed; then whether it holds at every m, per n."""
    teams = transfer_teams(rows)
    out: list[dict[str, Any]] = []
    for method in [m for m in dict.fromkeys(teams["method"]) if learns(m)]:
        ours = teams[teams["method"] == method]
        for mode in input_modes(ours):
            mine = ours[ours["obs_mode"] == mode]
            label = label_of(method, mode)
            moved_from = mine.loc[mine["train_robots"] != mine["n_robots"], "train_robots"]
            for n in sorted(int(v) for v in moved_from.unique()):
                settings = []
                for (scenario, m), group in mine.groupby(["scenario", "n_robots"]):
                    if m == n:
                        continue
                    native = _per_seed(group[group["train_robots"] == m]).to_numpy()
                    moved = _per_seed(group[group["train_robots"] == n]).to_numpy()
                    if not len(native) or not len(moved):
                        continue
                    settings.append(
                        _beats(
                            f"{BEYOND_PREFIX}{label} trained with {n} robots earns less with {m} "
                            f"robots than one trained with {m} ({scenario})",
                            f"mean team objective over seeds, trained with {m} − trained with {n} "
                            "(nats)",
                            native,
                            moved,
                            input=mode,
                            scenario=scenario,
                            train_robots=n,
                            n_robots=int(m),
                            trained_there=float(native.mean()),
                            moved=float(moved.mean()),
                            ratio=float(moved.mean() / native.mean()),
                        )
                    )
                if settings:
                    settings.append(
                        _everywhere(
                            f"{BEYOND_PREFIX}{label} trained with {n} robots earns less at every "
                            "other robot count than one trained there",
                            "robot counts where the difference's interval lies above 0",
                            [r["verdict"] for r in settings],
                            input=mode,
                            train_robots=n,
                        )
                    )
                out += settings
    return out


def _slope_ci(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    from scipy import stats as sps

    fit = sps.linregress(x, y)
    dof = len(x) - 2
    if dof < 1 or not np.isfinite(fit.stderr):
        return float(fit.slope), float("nan"), float("nan")
    half = float(sps.t.ppf(0.975, dof)) * fit.stderr
    return float(fit.slope), float(fit.slope - half), float(fit.slope + half)


# ------------------------------------------------------------------------------------ Fig. 6
def _distribution(rows: pd.DataFrame) -> list[dict[str, Any]]:
    ratios = within_episode_ratio(rows)
    by_seed = ratios.groupby(["label", "method", "obs_mode", "seed"], dropna=False)["max_over_min"]
    p90 = by_seed.quantile(0.9)
    medians = by_seed.median()
    medians = medians.reset_index()
    out = []

    sspg = medians[medians["method"] == "sspg"].set_index("seed")["max_over_min"]
    statistic = (
        "median over episodes of the within-episode max/min of robots' rewards (mean over seeds)"
    )
    for mode in _learner_modes(rows):
        sub = medians[(medians["method"] == "mf_lstm_dqn") & (medians["obs_mode"] == mode)]
        label = label_of("mf_lstm_dqn", mode)
        mean, ci = _ci(sub["max_over_min"])
        out.append(
            record(
                f"Under {label} robots' rewards in an episode vary by at most 2.5×",
                statistic,
                mean,
                PAPER["mf_ratio"],
                verdict_of(ci["ci_low"], ci["ci_high"], PAPER["mf_ratio"], above=False),
                input=mode,
                by_seed=sub["max_over_min"].tolist(),
                p90_by_seed=[
                    float(p90[k]) for k in p90.index if k[1] == "mf_lstm_dqn" and k[2] == mode
                ],
                **ci,
            )
        )
        if len(sspg):
            d, lo, hi = diff_ci(sspg.to_numpy(float), sub["max_over_min"].to_numpy(float))
            out.append(
                record(
                    f"{label} spreads reward more evenly among robots than SSPG",
                    "SSPG's statistic − MF-LSTM-DQN's (median within-episode max/min, mean over seeds)",
                    d,
                    0.0,
                    verdict_of(lo, hi, 0.0),
                    input=mode,
                    ci_low=lo,
                    ci_high=hi,
                    interval="95% Welch t-interval over seeds",
                )
            )
    if len(sspg):
        mean, ci = _ci(sspg)
        out.append(
            record(
                "Under SSPG robots' rewards in an episode vary by up to 6×",
                statistic,
                mean,
                PAPER["sspg_ratio"],
                verdict_of(ci["ci_low"], ci["ci_high"], PAPER["sspg_ratio"], above=False),
                by_seed=sspg.tolist(),
                p90_by_seed=[float(p90[k]) for k in p90.index if k[1] == "sspg"],
                **ci,
            )
        )
    return out


# ----------------------------------------------------------------------------- other studies
def _objectives(rows: pd.DataFrame) -> list[dict[str, Any]]:
    teams = team_table(rows)
    rw = _per_seed(teams[teams["method"] == "rw"])
    out = []
    table = seed_table(teams, ["label", "method", "obs_mode"])
    for r in table.itertuples():
        if r.method == "rw" or rw.empty:
            continue
        mine = _per_seed(teams[teams["label"] == r.label])
        d, lo, hi = diff_ci(mine.to_numpy(), rw.to_numpy())
        out.append(
            record(
                f"{r.label} collects more than RW",
                f"mean team objective over seeds, {r.label} − RW (nats)",
                d,
                0.0,
                verdict_of(lo, hi, 0.0),
                input=r.obs_mode if learns(r.method) else None,
                objective=r.objective,
                objective_ci=[r.ci_low, r.ci_high],
                rw=float(rw.mean()),
                ci_low=lo,
                ci_high=hi,
                interval="95% Welch t-interval over seeds",
            )
        )
    return out


__all__ = ["INPUTS", "PAPER", "check_claim", "claims_table", "plateau_episode", "record"]
