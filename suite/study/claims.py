"""The machinery every claim check shares: records, verdicts and the tests they are built from.

A check (``suite.study.checks``) returns a list of records, each

    {"claim": text, "statistic": what was computed, "value": its value, "threshold": the line it
     is judged against, "verdict": "confirmed" | "refuted" | "inconclusive", "detail": {numbers}}

A verdict is ``confirmed`` when the statistic's 95% interval lies on the claimed side of the
threshold, ``refuted`` when it lies wholly on the other side and ``inconclusive`` when it straddles
it. Claims about the paper's method are tested on the learner with the paper's own input first; the
learner with our uncertainty patches follows, its records saying so. Intervals over seeds are
Hall's t-intervals (``suite.stats``). ``check_claim`` (``suite.study.checks``) runs a study's check.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pandas as pd

from suite.labels import beyond_paper_methods, input_modes, label_of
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


def record(
    claim: str, statistic: str, value: float, threshold: float, verdict: str, **detail: Any
) -> dict[str, Any]:
    """One claim record (numpy numbers become floats; inf and nan stay floats here, and the
    study's writer stores them as standard JSON: null, "inf"). A missing interval is explained
    in ``no_interval``."""
    if verdict not in VERDICTS:
        raise ValueError(f"verdict must be one of {VERDICTS}, got {verdict!r}")
    bounds = [detail.get("ci_low"), detail.get("ci_high")]
    if "ci_low" in detail and any(b is None or not np.isfinite(float(b)) for b in bounds):
        # claims.json holds null there (standard JSON): say why there is no interval
        detail.setdefault(
            "no_interval",
            "no interval: too few seeds for one (at least 2), or none spread among them",
        )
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


def learner_modes(rows: pd.DataFrame) -> list[str]:
    return input_modes(rows[rows["method"] == "mf_lstm_dqn"])


def ci_detail(values: Any) -> tuple[float, dict[str, Any]]:
    """(mean over seeds, its interval for a record's detail); a non-finite value (a max/min over
    a robot that earned nothing) gives (inf, no interval)."""
    x = np.asarray(values, float)
    if not np.isfinite(x).all():
        return float("inf"), {"ci_low": float("nan"), "ci_high": float("nan"), "interval": CI_LABEL}
    point, low, high = mean_ci(x)
    return point, {"ci_low": low, "ci_high": high, "interval": CI_LABEL}


def per_seed(teams: pd.DataFrame) -> pd.Series:
    return teams.groupby("seed")["objective"].mean()


#: how a record of a claim beyond the paper begins
BEYOND_PREFIX = "[beyond the paper] "


def beats(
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


def everywhere(claim: str, statistic: str, verdicts: list[str], **detail: Any) -> dict[str, Any]:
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


def outperforms(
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
    prefix = BEYOND_PREFIX if method in beyond_paper_methods() else ""
    name = label_of(method)
    out: list[dict[str, Any]] = []
    for (scenario, n), group in teams.groupby(["scenario", "n_robots"]):
        ours = group[group["method"] == method]
        if mode is not None:
            ours = ours[ours["obs_mode"] == mode]
        mine, base = per_seed(ours), per_seed(group[group["method"] == baseline])
        if n <= more_than or mine.empty or base.empty:
            continue
        out.append(
            beats(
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
            everywhere(
                f"{prefix}{label} outperforms {label_of(baseline)} {where}in every setting",
                f"settings (scenario × robots > {more_than}) where the difference's interval lies "
                "above 0",
                [r["verdict"] for r in out],
                input=mode,
            )
        )
    return out
