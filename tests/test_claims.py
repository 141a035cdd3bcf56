"""Claim checks and figures on synthetic rows where the answer is known: each claim confirmed on
data that satisfies it and refuted on data that violates it."""

import json

import numpy as np
import pandas as pd
import pytest

from suite.aggregate import (
    plateau_episode,
    quadratic_share,
    scenario_of,
    seed_table,
    team_table,
)
from suite.env import EnvConfig
from suite.labels import label_order, labels
from suite.schema import config_columns
from suite.study.checks import check_claim, make_figures
from suite.study.checks.scaling import QUADRATIC_LIMIT, curve_shape, scaling_verdict
from suite.study.claims import VERDICTS, claims_table
from suite.study.spec import load_spec

RNG = np.random.default_rng(0)


def _verdicts(records, text):
    got = [r["verdict"] for r in records if text in r["claim"]]
    assert got, f"no record for {text!r}: {[r['claim'] for r in records]}"
    return got


def _check_records(records):
    for r in records:
        assert set(r) == {"claim", "statistic", "value", "threshold", "verdict", "detail"}
        assert r["verdict"] in VERDICTS
        json.dumps(r)  # JSON-ready
    assert len(claims_table(records)) == len(records)


# ---------------------------------------------------------------------------------- Fig. 2
SMALL = EnvConfig(height=6, width=6, n_robots=2, budget=8, starts="fixed")


def _walk(start, moves):
    path = [list(start)]
    for dr, dc in moves:
        r, c = path[-1]
        path.append([min(max(r + dr, 0), 5), min(max(c + dc, 0), 5)])
    return path


STAY = [[(0, 0)] * 8, [(0, 0)] * 8]  # two robots that never leave their start cells
SWEEP = [[(0, 1)] * 5 + [(1, 0)] * 3, [(0, -1)] * 5 + [(-1, 0)] * 3]
STARTS = [(0, 0), (5, 5)]


def _uncertainty_rows(early_moves, trained_moves, mf_objective, sspg_objective, seeds=3):
    rows = []
    for mode in ("paper", "local"):
        for seed in range(seeds):
            for stage, moves in ((50, early_moves), (1500, trained_moves)):
                for robot in range(2):
                    rows.append(
                        dict(
                            method="mf_lstm_dqn",
                            seed=seed,
                            episode=0,
                            robot=robot,
                            train_episodes=stage,
                            objective=mf_objective + 0.1 * seed if stage == 1500 else 1.0,
                            team_return=0.0,
                            robot_return=0.0,
                            path=json.dumps(_walk(STARTS[robot], moves[robot])),
                            **config_columns(SMALL.replace(obs_mode=mode)),
                        )
                    )
    for seed in range(seeds):
        for robot in range(2):
            rows.append(
                dict(
                    method="sspg",
                    seed=seed,
                    episode=0,
                    robot=robot,
                    train_episodes=None,
                    objective=sspg_objective + 0.2 * seed,
                    team_return=0.0,
                    robot_return=0.0,
                    path=json.dumps(_walk(STARTS[robot], SWEEP[robot])),
                    **config_columns(SMALL),
                )
            )
    return pd.DataFrame(rows)


def test_uncertainty_orders_stages_by_episodes_not_label_text():
    # "after 1500 episodes" sorts before "after 50 episodes" as text: the check must not care
    good = check_claim("uncertainty", _uncertainty_rows(STAY, SWEEP, 20.0, 20.0))
    _check_records(good)
    assert _verdicts(good, "leaves less residual uncertainty") == ["confirmed", "confirmed"]
    first = good[0]
    assert first["detail"]["input"] == "paper" and "(paper input)" in first["claim"]
    assert first["detail"]["early_episodes"] == 50
    assert first["detail"]["trained_episodes"] == 1500
    assert first["detail"]["early_residual"] > first["detail"]["trained_residual"]
    assert _verdicts(good, "comparable to SSPG") == ["confirmed", "confirmed"]
    bad = check_claim("uncertainty", _uncertainty_rows(SWEEP, STAY, 5.0, 20.0))
    assert _verdicts(bad, "leaves less residual uncertainty") == ["refuted", "refuted"]
    assert _verdicts(bad, "comparable to SSPG") == ["refuted", "refuted"]


# ---------------------------------------------------------------------------------- Fig. 3
def _scaling_rows(f, seeds=3, noise=0.02, rng=None):
    rng = RNG if rng is None else rng
    rows = []
    for mode in ("paper", "local"):
        for n in (1, 2, 3, 5, 7, 10):
            for seed in range(seeds):
                y = f(n) * (1 + noise * rng.standard_normal())
                rows.append(
                    dict(
                        method="mf_lstm_dqn",
                        obs_mode=mode,
                        n_robots=n,
                        seed=seed,
                        seconds_per_episode=y,
                    )
                )
    return pd.DataFrame(rows)


def test_scaling_tells_a_line_from_a_parabola():
    line = check_claim("scaling", _scaling_rows(lambda n: 0.004 + 0.0015 * n))
    _check_records(line)
    assert _verdicts(line, "grows linearly") == ["confirmed", "confirmed"]
    parabola_rows = _scaling_rows(lambda n: 0.001 * n**2)
    parabola = check_claim("scaling", parabola_rows)
    assert _verdicts(parabola, "grows linearly") == ["refuted", "refuted"]
    # the old test (R² of a line ≥ 0.95) passes this parabola: it could not tell
    assert (
        quadratic_share(parabola_rows["n_robots"], parabola_rows["seconds_per_episode"])["r2"]
        > 0.94
    )
    few = check_claim("scaling", _scaling_rows(lambda n: 0.004 + 0.0015 * n, seeds=2))
    assert _verdicts(few, "grows linearly") == ["inconclusive", "inconclusive"]
    assert "no bend" in line[0]["detail"]["shape"]
    assert "above a line" in parabola[0]["detail"]["shape"]


def test_scaling_is_one_sided_a_curve_below_a_line_meets_it_one_above_does_not():
    """Fig. 3's claim is one of scalability (no faster than a line): a curve that bends below a
    line (a robot costs less in a larger team) is confirmed and says it bends below; one that
    bends above by more than the limit's share of the rise is refuted; an interval across the
    limit decides nothing."""
    rng = np.random.default_rng(5)  # its own draws: the module's RNG feeds later tests
    concave = check_claim("scaling", _scaling_rows(lambda n: 0.004 + 0.004 * np.sqrt(n), rng=rng))
    assert _verdicts(concave, "grows linearly") == ["confirmed", "confirmed"]
    assert concave[0]["value"] < -0.2 and "below a line" in concave[0]["detail"]["shape"]
    convex_rows = _scaling_rows(lambda n: 0.004 + 0.001 * n + 0.0004 * n**2, rng=rng)
    convex = check_claim("scaling", convex_rows)
    assert _verdicts(convex, "grows linearly") == ["refuted", "refuted"]
    assert convex[0]["detail"]["ci_low"] > QUADRATIC_LIMIT
    assert scaling_verdict(-0.9, 0.19, 3) == "confirmed"
    assert scaling_verdict(0.21, 0.9, 3) == "refuted"
    assert scaling_verdict(0.1, 0.3, 3) == "inconclusive"
    assert scaling_verdict(-0.5, 0.1, 2) == "inconclusive"
    assert scaling_verdict(float("nan"), float("nan"), 8) == "inconclusive"
    assert "no bend" in curve_shape(-0.1, 0.1)


def _design_verdicts(robots, seeds, cv, shape, sims, rng):
    """Verdicts of the scaling check on ``sims`` simulated runs of a design: seconds per episode
    5 ms + 4 ms per robot (the record's measured level), or a parabola a + c·n² of the same rise
    over the design's robot counts, each seed's time off by a factor 1 + cv·N(0, 1)."""
    x = np.repeat(np.asarray(robots, float), seeds)
    lo, hi = min(robots), max(robots)
    if shape == "line":
        mu = 0.005 + 0.004 * x
    else:
        c = 0.004 * (hi - lo) / (hi**2 - lo**2)
        mu = 0.005 + 0.004 * lo + c * (x**2 - lo**2)
    found = []
    for _ in range(sims):
        y = mu * (1 + cv * rng.standard_normal(len(x)))
        rows = pd.DataFrame(
            {"method": "mf_lstm_dqn", "obs_mode": "paper", "n_robots": x.astype(int)}
            | {"seed": np.tile(np.arange(seeds), len(robots)), "seconds_per_episode": y}
        )
        found.append(check_claim("scaling", rows)[0]["verdict"])
    return {v: found.count(v) / sims for v in ("confirmed", "refuted", "inconclusive")}


def test_the_scaling_design_decides_at_the_noise_a_seed_has_alone():
    """Fig. 3's design (the spec's robot counts and seeds), with each seed's time off by 5% (the
    most a seed varies alone on the machine; 3–5% measured): a line is confirmed in most runs and
    never refuted, a parabola of the same rise always refuted. The last record's design at the
    noise it had (15%, timed beside other work) decides neither: why it was inconclusive."""
    rng = np.random.default_rng(3)
    scale = load_spec("scaling").scale(False)
    robots, seeds = scale.robots, scale.seeds
    line = _design_verdicts(robots, seeds, 0.05, "line", 200, rng)
    assert line["confirmed"] >= 0.9 and line["refuted"] == 0
    parabola = _design_verdicts(robots, seeds, 0.05, "parabola", 200, rng)
    assert parabola["refuted"] == 1.0
    old = _design_verdicts([1, 2, 3, 5, 7, 10], 5, 0.15, "line", 200, rng)
    assert old["inconclusive"] >= 0.8 and old["confirmed"] <= 0.2


def test_quadratic_share_is_zero_for_a_line_and_one_for_a_parabola():
    x = np.repeat([1.0, 2, 3, 5, 7, 10], 3)
    assert quadratic_share(x, 2 + 3 * x + 1e-9 * RNG.standard_normal(len(x)))["q"] == pytest.approx(
        0, abs=1e-6
    )
    assert quadratic_share(x, 5 + x**2 + 1e-9 * RNG.standard_normal(len(x)))["q"] == pytest.approx(
        1, abs=1e-6
    )


# ---------------------------------------------------------------------------------- Fig. 4
def _convergence_rows(plateau_at, total=3000, shares=(1.0, 1.1, 1.2), seeds=3):
    rows = []
    for mode in ("paper", "local"):
        for seed in range(seeds):
            for e in range(1, total + 1):
                level = 100.0 * min(1.0, 0.3 + 0.7 * e / plateau_at)
                team = level * (1 + 0.02 * RNG.standard_normal())
                for robot, share in enumerate(shares):
                    rows.append(
                        dict(
                            method="mf_lstm_dqn",
                            obs_mode=mode,
                            seed=seed,
                            episode=e,
                            robot=robot,
                            team_return=team,
                            robot_return=team * share / sum(shares),
                            epsilon=max(0.05, 1 - e / (0.3 * total)),
                            n_robots=len(shares),
                            budget_pct=40.0,
                        )
                    )
    return pd.DataFrame(rows)


def test_plateau_episode_locates_the_knee():
    x = np.r_[np.linspace(0, 100, 800), np.full(2200, 100.0)]
    assert 700 <= plateau_episode(x, 100) <= 850
    assert plateau_episode(np.full(100, 3.0), 5) == 1


def test_plateau_episode_is_not_pushed_late_by_noise():
    """20% episode-to-episode noise on a curve flat from episode 900: a fixed ±5% band around the
    final level would put the plateau past 2,000 in most runs; the band widened to the noise does
    not, and a late plateau is still seen as late."""
    rng = np.random.default_rng(1)
    ramp = lambda knee: np.minimum(1, 0.3 + 0.7 * np.arange(1, 3001) / knee) * 100  # noqa: E731
    early = [
        plateau_episode(ramp(900) * (1 + 0.2 * rng.standard_normal(3000)), 100) for _ in range(40)
    ]
    assert np.median(early) < 1100 and np.mean(np.array(early) > 2000) <= 0.1
    late = [
        plateau_episode(ramp(2600) * (1 + 0.2 * rng.standard_normal(3000)), 100) for _ in range(10)
    ]
    assert min(late) > 2000


def test_convergence_with_a_constant_epsilon_does_not_crash():
    rows = _convergence_rows(plateau_at=300, total=600, seeds=2).assign(epsilon=0.05)
    records = check_claim("convergence", rows)
    assert all(
        r["detail"].get("exploration_ends_at_episode", 0) == 0
        for r in records
        if "plateau by" in r["claim"]
    )


def test_convergence_confirms_an_early_plateau_and_refutes_a_late_one():
    good = check_claim("convergence", _convergence_rows(plateau_at=1000))
    _check_records(good)
    assert _verdicts(good, "reaches a plateau by") == ["confirmed", "confirmed"]
    assert _verdicts(good, "differ by up to 50%") == ["confirmed", "confirmed"]
    late = check_claim("convergence", _convergence_rows(plateau_at=2600, shares=(1.0, 1.5, 2.5)))
    assert _verdicts(late, "reaches a plateau by") == ["refuted", "refuted"]
    assert _verdicts(late, "differ by up to 50%") == ["refuted", "refuted"]
    short = check_claim("convergence", _convergence_rows(plateau_at=150, total=400))
    assert _verdicts(short, "reaches a plateau by") == ["inconclusive", "inconclusive"]


# ---------------------------------------------------------------------------------- Fig. 5
PAPER_METHODS = (
    ("rw", "paper"),
    ("sspg", "paper"),
    ("mf_lstm_dqn", "paper"),
    ("mf_lstm_dqn", "local"),
)


def _team_rows(objective, seeds=5, robots=(3, 5, 7), methods=PAPER_METHODS):
    """objective(method, mode, scenario, n, seed) → one team per (…, episode)."""
    rows = []
    for scenario in ("pct", "moves"):
        for n in robots:
            for method, mode in methods:
                for seed in range(seeds):
                    for episode in range(2):
                        value = objective(method, mode, scenario, n) + RNG.normal(0, 1.0)
                        rows.append(
                            dict(
                                method=method,
                                obs_mode=mode,
                                n_robots=n,
                                budget_pct=40.0 if scenario == "pct" else np.nan,
                                budget_moves=15,
                                seed=seed,
                                episode=episode,
                                robot=0,
                                objective=value,
                                team_return=value,
                                upper_bound=500.0,
                                train_episodes=200 if method == "mf_lstm_dqn" else None,
                            )
                        )
    return pd.DataFrame(rows)


def test_comparison_both_ways():
    def winning(method, mode, scenario, n):
        base = {"rw": 50.0, "sspg": 90.0, "mf_lstm_dqn": 110.0}[method]
        return base + (10 * n if scenario == "moves" else -2 * n)

    good = check_claim("comparison", _team_rows(winning))
    _check_records(good)
    assert set(_verdicts(good, "outperforms RW (")) == {"confirmed"}
    assert set(_verdicts(good, "outperforms SSPG (")) == {"confirmed"}
    assert _verdicts(good, "outperforms SSPG for more than three robots") == ["confirmed"] * 2
    assert all(r["detail"]["n_robots"] > 3 for r in good if "robots)" in r["claim"])
    assert good[0]["detail"]["input"] == "paper"  # the paper's input first
    assert set(_verdicts(good, "more team reward (15 moves per robot)")) == {"confirmed"}
    assert set(_verdicts(good, "more team reward (team budget 40%)")) == {"refuted"}
    pois = [
        r["detail"]["probability_of_improvement"] for r in good if "outperforms RW (" in r["claim"]
    ]
    assert min(pois) > 0.9

    def losing(method, mode, scenario, n):
        return {"rw": 100.0, "sspg": 120.0, "mf_lstm_dqn": 60.0}[method]

    bad = check_claim("comparison", _team_rows(losing))
    assert set(_verdicts(bad, "outperforms RW (")) == {"refuted"}
    assert _verdicts(bad, "outperforms SSPG for more than three robots") == ["refuted"] * 2

    def tied(method, mode, scenario, n):
        return 80.0

    even = check_claim("comparison", _team_rows(tied, seeds=3))
    assert "inconclusive" in _verdicts(even, "outperforms SSPG (")
    assert not [r for r in good + bad + even if r["claim"].startswith("[beyond the paper]")]


def test_comparison_tests_the_methods_beyond_the_paper_against_sspg_both_ways():
    methods = PAPER_METHODS + (("rollout", "paper"), ("ppo_residual", "gains"))

    def objective(rollout, residual):
        return lambda method, mode, scenario, n: {
            "rw": 50.0,
            "sspg": 100.0,
            "mf_lstm_dqn": 80.0,
            "rollout": rollout,
            "ppo_residual": residual,
        }[method]

    ahead = check_claim("comparison", _team_rows(objective(112.0, 95.0), methods=methods))
    _check_records(ahead)
    beyond = [r for r in ahead if r["claim"].startswith("[beyond the paper] ")]
    # every robot count, 3 included (the paper's claim starts above three), both scenarios
    assert len(_verdicts(beyond, "Rollout outperforms SSPG (")) == 6
    assert set(_verdicts(beyond, "Rollout outperforms SSPG (")) == {"confirmed"}
    assert _verdicts(beyond, "Rollout outperforms SSPG in every setting") == ["confirmed"]
    label = "PPO-residual (with patches and one-step gains) outperforms SSPG"
    assert set(_verdicts(beyond, label + " (")) == {"refuted"}
    assert _verdicts(beyond, label + " in every setting") == ["refuted"]
    r = next(r for r in beyond if r["claim"].startswith("[beyond the paper] Rollout"))
    assert r["detail"]["ratio"] == pytest.approx(1.12, abs=0.02)
    assert r["detail"]["input"] is None  # a planner reads no input
    flipped = check_claim("comparison", _team_rows(objective(90.0, 108.0), methods=methods))
    assert _verdicts(flipped, "Rollout outperforms SSPG in every setting") == ["refuted"]
    assert _verdicts(flipped, label + " in every setting") == ["confirmed"]


# ------------------------------------------------------------------ beyond: versus SSPG
BEYOND_METHODS = (("sspg", "paper"), ("rollout", "paper"), ("ppo_residual", "team_gains"))
RESIDUAL = "PPO-residual (with patches and SSPG-sequential gains) beats SSPG episode by episode"


def test_versus_sspg_judges_each_method_against_sspg_both_ways():
    def objective(rollout, residual):
        return lambda method, mode, scenario, n: {
            "sspg": 100.0,
            "rollout": rollout,
            "ppo_residual": residual,
        }[method]

    ahead = check_claim("versus_sspg", _team_rows(objective(112.0, 95.0), methods=BEYOND_METHODS))
    _check_records(ahead)
    assert all(r["claim"].startswith("[beyond the paper] ") for r in ahead)
    # both scenarios × 3 robot counts, each method against SSPG, then "in every setting"
    assert len(_verdicts(ahead, "Rollout beats SSPG episode by episode (")) == 6
    assert set(_verdicts(ahead, "Rollout beats SSPG episode by episode (")) == {"confirmed"}
    assert _verdicts(ahead, "Rollout beats SSPG episode by episode in every") == ["confirmed"]
    assert set(_verdicts(ahead, RESIDUAL + " (")) == {"refuted"}
    assert _verdicts(ahead, RESIDUAL + " in every setting") == ["refuted"]
    rollout = next(r for r in ahead if "Rollout beats SSPG episode by episode (" in r["claim"])
    assert rollout["value"] == pytest.approx(1.12, abs=0.02) and rollout["threshold"] == 1.0
    assert rollout["detail"]["input"] is None  # a planner reads no input
    flipped = check_claim("versus_sspg", _team_rows(objective(90.0, 108.0), methods=BEYOND_METHODS))
    assert _verdicts(flipped, "Rollout beats SSPG episode by episode in every") == ["refuted"]
    assert _verdicts(flipped, RESIDUAL + " in every setting") == ["confirmed"]
    even = check_claim(
        "versus_sspg", _team_rows(objective(100.0, 100.0), seeds=3, methods=BEYOND_METHODS)
    )
    assert "inconclusive" in _verdicts(even, "Rollout beats SSPG episode by episode (")
    assert "confirmed" not in _verdicts(even, "episode by episode in every setting")


def test_versus_sspg_divides_each_episode_by_sspgs_on_the_same_episode():
    """SSPG's episodes differ widely (60 to 240 nats), and rollout earns 1.05× SSPG's on each:
    every ratio is 1.05, so the interval is a point. Matched by episode, not by mean."""
    rows = _team_rows(lambda *a: 0.0, seeds=4, robots=(5,), methods=BEYOND_METHODS[:2])
    sspg = 60.0 + 30.0 * rows["seed"] + 60.0 * rows["episode"]
    rows["objective"] = np.where(rows["method"] == "rollout", 1.05 * sspg, sspg)
    records = check_claim("versus_sspg", rows)
    r = next(r for r in records if "(team budget 40%" in r["claim"])
    assert r["verdict"] == "confirmed" and r["value"] == pytest.approx(1.05, rel=1e-12)
    assert r["detail"]["worst_episode_ratio"] == pytest.approx(1.05, rel=1e-12)
    assert r["detail"]["episodes"] == 8 and r["detail"]["seeds"] == 4
    # the same objectives with SSPG's episodes shuffled against rollout's: no longer a point
    swapped = rows.copy()
    sspg_rows = swapped["method"] == "sspg"
    swapped.loc[sspg_rows, "objective"] = swapped.loc[sspg_rows, "objective"].to_numpy()[::-1]
    shuffled = next(
        r for r in check_claim("versus_sspg", swapped) if "(team budget 40%" in r["claim"]
    )
    assert shuffled["detail"]["worst_episode_ratio"] < 1.0


def test_a_planner_aiming_past_the_search_is_judged_against_it_both_ways():
    """``learned_rollout`` declares ``targets_search``: it is also divided by the search's
    episode, and the claim follows which of the two earns more; a method without the
    declaration gets no such claim."""
    methods = (*BEYOND_METHODS, ("search", "paper"), ("learned_rollout", "chosen_gains"))

    def objective(planner, search):
        return lambda method, mode, scenario, n: {
            "sspg": 100.0,
            "rollout": 110.0,
            "ppo_residual": 101.0,
            "search": search,
            "learned_rollout": planner,
        }[method]

    name = "Rollout on the learned base (with patches and gains after the team's chosen moves)"
    claim = f"{name} beats Search (8 symmetric rollouts) episode by episode"
    ahead = check_claim("versus_sspg", _team_rows(objective(120.0, 112.0), methods=methods))
    _check_records(ahead)
    assert set(_verdicts(ahead, claim + " (")) == {"confirmed"}
    assert _verdicts(ahead, claim + " in every setting") == ["confirmed"]
    r = next(r for r in ahead if r["claim"].startswith(f"[beyond the paper] {claim} ("))
    assert r["value"] == pytest.approx(120.0 / 112.0, abs=0.02)
    behind = check_claim("versus_sspg", _team_rows(objective(105.0, 112.0), methods=methods))
    assert set(_verdicts(behind, claim + " (")) == {"refuted"}
    assert _verdicts(behind, claim + " in every setting") == ["refuted"]
    assert not [r for r in ahead if "PPO-residual" in r["claim"] and "beats Search" in r["claim"]]
    without = check_claim("versus_sspg", _team_rows(objective(120.0, 112.0), methods=methods[:-1]))
    assert not [r for r in without if "beats Search" in r["claim"]]


# ---------------------------------------------------------------------------------- Fig. 6
def _distribution_rows(mf_spread, sspg_spread, seeds=5, episodes=6, n=7):
    rows = []
    for method, mode, spread in (
        ("mf_lstm_dqn", "paper", mf_spread),
        ("mf_lstm_dqn", "local", mf_spread),
        ("sspg", "paper", sspg_spread),
        ("rw", "paper", 3.0),
    ):
        for seed in range(seeds):
            for episode in range(episodes):
                jitter = 1 + 0.05 * RNG.standard_normal()
                values = np.linspace(1.0, spread * jitter, n)
                for robot, value in enumerate(RNG.permutation(values)):
                    rows.append(
                        dict(
                            method=method,
                            obs_mode=mode,
                            seed=seed,
                            episode=episode,
                            robot=robot,
                            robot_return=value,
                            n_robots=n,
                            budget_pct=50.0,
                            train_episodes=200 if method == "mf_lstm_dqn" else None,
                        )
                    )
    return pd.DataFrame(rows)


def test_distribution_both_ways():
    good = check_claim("distribution", _distribution_rows(mf_spread=1.8, sspg_spread=4.0))
    _check_records(good)
    assert _verdicts(good, "vary by at most 2.5×") == ["confirmed", "confirmed"]
    assert _verdicts(good, "more evenly") == ["confirmed", "confirmed"]
    assert _verdicts(good, "up to 6×") == ["confirmed"]
    assert good[0]["value"] == pytest.approx(1.8, rel=0.05)
    bad = check_claim("distribution", _distribution_rows(mf_spread=5.0, sspg_spread=9.0))
    assert _verdicts(bad, "vary by at most 2.5×") == ["refuted", "refuted"]
    assert _verdicts(bad, "up to 6×") == ["refuted"]
    worse = check_claim("distribution", _distribution_rows(mf_spread=5.0, sspg_spread=2.0))
    assert _verdicts(worse, "more evenly") == ["refuted", "refuted"]


# --------------------------------------------------------------------------- other studies
def test_objectives_learners_against_rw():
    def f(method, mode, scenario, n):
        return {"rw": 50.0, "sspg": 90.0}.get(method, 70.0 if mode == "paper" else 40.0)

    rows = _team_rows(f, robots=(3,))
    rows = rows[rows["budget_pct"].notna()]
    records = check_claim("objectives", rows)
    _check_records(records)
    assert _verdicts(records, "SSPG collects more than RW") == ["confirmed"]
    assert _verdicts(records, "(paper input) collects more") == ["confirmed"]
    assert _verdicts(records, "(with uncertainty patches) collects more") == ["refuted"]
    with pytest.raises(ValueError, match="check must be one of"):
        check_claim("nope", rows)


# ---------------------------------------------------------------------------------- figures
def test_labels_name_the_input_and_order_paper_first():
    rows = pd.DataFrame(
        dict(
            method=["mf_lstm_dqn", "mf_lstm_dqn", "sspg", "ppo", "mf_lstm_dqn"],
            obs_mode=["local", "paper", "paper", "paper", "paper"],
            train_episodes=[200, 200, None, None, 50],
        )
    )
    got = list(labels(rows))
    assert got[0] == "MF-LSTM-DQN (with uncertainty patches)"
    assert got[1] == "MF-LSTM-DQN (paper input) after 200 episodes"
    assert got[2] == "SSPG" and got[3] == "PPO (paper input)"
    assert got[4] == "MF-LSTM-DQN (paper input) after 50 episodes"
    order = label_order(got)
    assert order.index("PPO (paper input)") < order.index("MF-LSTM-DQN (with uncertainty patches)")
    assert order[-1] == "SSPG"
    assert scenario_of(pd.Series(dict(budget_pct=40.0, budget_moves=21))) == "team budget 40%"
    assert scenario_of(pd.Series(dict(budget_pct=np.nan, budget_moves=20))) == "20 moves per robot"


def test_seed_table_is_the_mean_over_seed_means_with_halls_interval():
    from suite.stats import mean_ci

    teams = team_table(_team_rows(lambda *a: 10.0, seeds=4, robots=(3,)))
    table = seed_table(teams, ["label", "scenario", "n_robots"])
    row = table[(table["label"] == "SSPG") & (table["scenario"] == "team budget 40%")].iloc[0]
    sub = teams[(teams["label"] == "SSPG") & (teams["scenario"] == "team budget 40%")]
    want = mean_ci(sub.groupby("seed")["objective"].mean().to_numpy())
    assert (row["objective"], row["ci_low"], row["ci_high"]) == pytest.approx(want)
    assert row["seeds"] == 4
    assert teams.loc[teams["method"] == "sspg", "obs_mode"].isna().all()  # a heuristic has no input


@pytest.mark.parametrize(
    "check, rows",
    [
        ("uncertainty", lambda: _uncertainty_rows(STAY, SWEEP, 20.0, 20.0)),
        ("scaling", lambda: _scaling_rows(lambda n: 0.004 + 0.0015 * n)),
        ("convergence", lambda: _convergence_rows(plateau_at=300, total=600, seeds=2)),
        ("comparison", lambda: _team_rows(lambda *a: 10.0, seeds=3)),
        ("distribution", lambda: _distribution_rows(1.8, 4.0, seeds=2)),
        ("objectives", lambda: _team_rows(lambda *a: 10.0, seeds=3, robots=(3,))),
        ("sensitivity", lambda: _sensitivity_rows(lambda m, ell, side, seed: 10.0 + seed, seeds=3)),
        ("ablation", lambda: _ablation_rows(lambda v, mode, n, seed: 10.0 + seed, seeds=3)),
        ("transfer", lambda: _transfer_rows(lambda n, m, seed: 10.0 + seed, seeds=3)),
        ("versus_sspg", lambda: _team_rows(lambda *a: 10.0, seeds=3, methods=BEYOND_METHODS)),
    ],
)
def test_every_figure_is_drawn_as_png_and_pdf(check, rows, tmp_path):
    from PIL import Image

    paths = make_figures(check, rows(), tmp_path)
    want = {"comparison": 3}.get(check, 1)
    assert len(paths) == want and sorted(tmp_path.glob("*.png")) == sorted(paths)
    for png in paths:
        assert png.stat().st_size > 10_000
        with Image.open(png) as image:
            assert image.format == "PNG" and min(image.info["dpi"]) >= 149.5
        pdf = png.with_suffix(".pdf")
        assert pdf.read_bytes()[:5] == b"%PDF-" and pdf.stat().st_size > 5_000


def marker_clashes() -> list[str]:
    """Each marker that two registered methods declare, named with its owners (``marker "v" is
    qrdqn's and mine's``): a figure must tell every method apart without colour. A method whose
    ``style`` is left out gets a fallback look and is not counted."""
    from suite.methods import METHODS
    from suite.style import Family, Style

    owners: dict[str, list[str]] = {}
    for name, cls in METHODS.items():
        style = getattr(cls, "style", None)
        if isinstance(style, (Family, Style)):
            owners.setdefault(style.marker, []).append(name)
    return [
        f'marker "{marker}" is '
        + " and ".join(f"{n}'s" for n in names)
        + " (give one a marker no other method uses)"
        for marker, names in owners.items()
        if len(names) > 1
    ]


def test_every_label_has_its_own_colour_marker_and_line_style():
    from suite.labels import every_label, style_of
    from suite.methods import METHODS
    from suite.style import Family, Style

    families = {m: c.style for m, c in METHODS.items() if isinstance(c.style, Family)}
    looks = {m: c.style for m, c in METHODS.items() if isinstance(c.style, Style)}

    names = every_label()
    assert len(names) == len(set(names)) >= 13
    triples = {(s.color, s.marker, str(s.linestyle)) for s in map(style_of, names)}
    assert len(triples) == len(names)
    # a learner's two inputs: one colour family and marker, another shade and line style
    paper = style_of("MF-LSTM-DQN (paper input)")
    ours = style_of("MF-LSTM-DQN (with uncertainty patches)")
    mf = families["mf_lstm_dqn"]
    assert paper.marker == ours.marker == mf.marker and paper.color == mf.dark
    assert ours.color == mf.light and paper.color != ours.color
    assert paper.linestyle != ours.linestyle and paper.fill != ours.fill
    # no two methods share a marker, so none is told apart by colour alone
    markers = [f.marker for f in families.values()] + [h.marker for h in looks.values()]
    assert not marker_clashes(), "; ".join(marker_clashes())
    assert len(markers) == len(set(markers))
    # the uncertainty study's checkpoints keep their learner's style
    assert style_of("MF-LSTM-DQN (paper input) after 400 episodes") == paper
    assert style_of("SSPG") == looks["sspg"]


def test_a_marker_clash_is_named_with_its_owners():
    """A new method that takes qrdqn's marker fails the style test with a message naming both."""
    from suite.methods import METHODS, Method, register
    from suite.style import Style

    taken = METHODS["qrdqn"].style.marker

    class Clash(Method):
        name = "clash_test"
        summary = "a method whose marker is taken"
        style = Style("#123456", taken, "-")

        def act(self, env, observations):
            return {agent: 0 for agent in env.agents}

    assert marker_clashes() == []
    register(Clash)
    try:
        assert marker_clashes() == [
            f"marker \"{taken}\" is qrdqn's and clash_test's (give one a marker no other "
            "method uses)"
        ]
    finally:
        METHODS.pop("clash_test")
    assert marker_clashes() == []


def test_the_comparison_draws_interval_and_improvement_figures(tmp_path):
    paths = make_figures("comparison", _team_rows(lambda *a: 10.0, seeds=3), tmp_path)
    names = [p.stem for p in paths]
    assert names == ["comparison", "comparison_intervals", "comparison_poi"]
    assert all(p.with_suffix(".pdf").exists() for p in paths)
    no_sspg = _team_rows(lambda *a: 10.0, seeds=3).query("method != 'sspg'")
    assert [p.stem for p in make_figures("comparison", no_sspg, tmp_path / "x")] == ["comparison"]


def _ranked_rows(seeds=4):
    """In every setting the learner (paper input) scores 100 and beats SSPG, the learner (with
    patches) scores 20 and loses to it, and RW ties it seed for seed: 50 + seed / 2."""
    rows = _team_rows(lambda *a: 0.0, seeds=seeds)
    heuristic = rows["method"] != "mf_lstm_dqn"
    learner = rows["obs_mode"].map({"paper": 100.0, "local": 20.0})
    rows["objective"] = np.where(heuristic, 50.0 + 0.5 * rows["seed"], learner)
    rows["team_return"] = rows["objective"]
    return rows


def test_probability_of_improvement_figure_numbers_are_known_where_the_answer_is():
    from suite.study.checks.comparison import interval_table, poi_table

    teams = team_table(_ranked_rows())
    poi = poi_table(teams)
    assert set(poi["scenario"]) == {"team budget 40%", "15 moves per robot"}
    assert "SSPG" not in set(poi["label"])
    assert set(poi["robots"]) == {"all", 3, 5, 7}
    by = poi.groupby("label")
    win, lose, tie = (
        by.get_group("MF-LSTM-DQN (paper input)"),
        by.get_group("MF-LSTM-DQN (with uncertainty patches)"),
        by.get_group("RW"),
    )
    assert (win[["poi", "low", "high"]] == 1.0).all().all()  # always better: 1, interval [1, 1]
    assert (lose[["poi", "low", "high"]] == 0.0).all().all()  # always worse: 0
    assert np.allclose(tie["poi"], 0.5) and (tie["low"] <= 0.5).all() and (tie["high"] >= 0.5).all()
    table = interval_table(teams)
    twice = table[(table["label"] == "MF-LSTM-DQN (paper input)")]
    # SSPG's mean is 50 + the mean seed offset (0.75 with 4 seeds): the learner scores 100 / 50.75
    assert np.allclose(twice["value"], 100 / 50.75) and np.allclose(twice["low"], twice["high"])
    sspg = table[(table["label"] == "SSPG")]
    assert np.allclose(sspg[sspg["aggregate"] == "mean"]["value"], 1.0)
    assert (sspg["low"] < 1.0).all() and (sspg["high"] > 1.0).all()


# ------------------------------------------------------------------- beyond: sensitivity
def _one_team(method, mode, n, seed, episode, value, **columns):
    """A synthetic team row of a study beyond the paper (team budget 40%, one robot row)."""
    return dict(
        method=method,
        obs_mode=mode,
        n_robots=n,
        budget_pct=40.0,
        seed=seed,
        episode=episode,
        robot=0,
        objective=value,
        team_return=value,
        upper_bound=500.0,
        **columns,
    )


#: (lengthscale, side) of a one-at-a-time sweep around ℓ = 1 on 19×19
WORLDS = [(0.5, 19), (1.0, 19), (1.5, 19), (1.0, 10), (1.0, 32)]


def _sensitivity_rows(objective, seeds=5):
    """objective(method, lengthscale, side, seed) → one team per (world, method, seed,
    episode); SSPG's objective depends on the seed, so a ratio to it is paired per seed."""
    from suite.env.env import prior_of

    rows = []
    for ell, side in WORLDS:
        cond = prior_of(EnvConfig(height=side, width=side, lengthscale=ell)).condition_number
        for method, mode in (
            ("sspg", "paper"),
            ("rollout", "paper"),
            ("ppo_residual", "team_gains"),
        ):
            for seed in range(seeds):
                for episode in range(2):
                    value = objective(method, ell, side, seed) + RNG.normal(0, 0.2)
                    rows.append(
                        _one_team(
                            method,
                            mode,
                            7,
                            seed,
                            episode,
                            value,
                            lengthscale=ell,
                            height=side,
                            width=side,
                            prior_cond=cond,
                            budget_moves=side * side * 4 // 70,
                        )
                    )
    return pd.DataFrame(rows)


def test_sensitivity_tests_every_world_against_sspg_both_ways(tmp_path):
    from suite.study.checks.sensitivity import sensitivity_ratios, sensitivity_teams

    def objective(rollout, residual_where_worse):
        def f(method, ell, side, seed):
            sspg = 100.0 + seed + side
            if method == "sspg":
                return sspg
            if method == "rollout":
                return rollout * sspg
            return (0.9 if (ell, side) == residual_where_worse else 1.05) * sspg

        return f

    rows = _sensitivity_rows(objective(1.1, (1.0, 32)))
    records = check_claim("sensitivity", rows)
    _check_records(records)
    assert all(r["claim"].startswith("[beyond the paper] ") for r in records)
    per_world = [r for r in records if "robots)" in r["claim"]]
    assert len(per_world) == 2 * len(WORLDS)  # rollout and the learner in every world
    assert set(_verdicts(records, "Rollout outperforms SSPG (ℓ =")) == {"confirmed"}
    assert _verdicts(records, "Rollout outperforms SSPG in every setting") == ["confirmed"]
    learner = "PPO-residual (with patches and SSPG-sequential gains) outperforms SSPG"
    assert _verdicts(records, learner + " (ℓ = 1, 32×32") == ["refuted"]
    assert _verdicts(records, learner + " (ℓ = 0.5, 19×19") == ["confirmed"]
    assert _verdicts(records, learner + " in every setting") == ["refuted"]
    r = next(r for r in records if "Rollout outperforms SSPG (ℓ = 1.5, 19×19" in r["claim"])
    assert r["detail"]["lengthscale"] == 1.5 and r["detail"]["grid"] == "19×19"
    assert r["detail"]["prior_cond"] > 1e6  # ℓ = 1.5: nearly singular, set by the nugget
    assert r["detail"]["ratio"] == pytest.approx(1.1, abs=0.01)
    flipped = check_claim("sensitivity", _sensitivity_rows(objective(0.95, None)))
    assert _verdicts(flipped, "Rollout outperforms SSPG in every setting") == ["refuted"]
    assert _verdicts(flipped, learner + " in every setting") == ["confirmed"]
    # the figure's ratios are paired per seed: exactly 1.1 for rollout, noise aside
    ratios = sensitivity_ratios(sensitivity_teams(rows))
    roll = ratios[ratios["label"] == "Rollout"]
    assert len(roll) == len(WORLDS) and np.allclose(roll["ratio"], 1.1, atol=0.01)
    assert (roll["ci_low"] < roll["ratio"]).all() and (roll["ratio"] < roll["ci_high"]).all()
    pngs = make_figures("sensitivity", rows, tmp_path)
    assert [p.name for p in pngs] == ["sensitivity.png"] and (
        tmp_path / "sensitivity.pdf"
    ).is_file()


# ------------------------------------------------------------------------ beyond: ablation
def _ablation_rows(objective, seeds=5, robots=(3, 5, 7)):
    """objective(variant or None, mode, n, seed) → a team per (…, episode); SSPG beside."""
    rows = []
    for n in robots:
        cases = [("sspg", "paper", None)] + [
            ("mf_lstm_dqn", mode, v)
            for mode in ("paper", "local")
            for v in (None, "no_mean_action", "per_robot_networks")
        ]
        for method, mode, variant in cases:
            for seed in range(seeds):
                for episode in range(2):
                    base = 120.0 if method == "sspg" else objective(variant, mode, n, seed)
                    value = base + RNG.normal(0, 0.5)
                    rows.append(
                        _one_team(
                            method,
                            mode,
                            n,
                            seed,
                            episode,
                            value,
                            variant=variant,
                            budget_moves=361 * 4 // (10 * n),
                            train_episodes=1500 if method == "mf_lstm_dqn" else None,
                        )
                    )
    return pd.DataFrame(rows)


def test_ablation_tests_the_learner_against_each_variant_both_ways():
    def objective(helps):
        def f(variant, mode, n, seed):
            full = 80.0 + seed
            if variant == "no_mean_action":
                return full - 8.0 if helps else full + 8.0
            if variant == "per_robot_networks":  # as good as the shared network
                return full + (0.3 if n == 5 else -0.3)
            return full

        return f

    records = check_claim("ablation", _ablation_rows(objective(helps=True)))
    _check_records(records)
    assert all(r["claim"].startswith("[beyond the paper] ") for r in records)
    for label in ("MF-LSTM-DQN (paper input)", "MF-LSTM-DQN (with uncertainty patches)"):
        helps = _verdicts(records, f"The mean action helps {label} (team budget 40%,")
        assert helps == ["confirmed"] * 3
        assert _verdicts(records, f"The mean action helps {label} in every setting") == [
            "confirmed"
        ]
        same = _verdicts(records, f"{label} outperforms its variant per robot networks (")
        assert "confirmed" not in same
    paper = [r for r in records if "paper input" in r["claim"]]
    assert records.index(paper[0]) == 0  # the paper's input first
    r = next(r for r in records if r["claim"].startswith("[beyond the paper] The mean action"))
    assert r["detail"]["variant"] == "no_mean_action" and r["value"] == pytest.approx(8.0, abs=0.5)
    assert r["detail"]["probability_of_improvement"] == 1.0 and r["detail"]["poi_low"] > 0.5
    hurts = check_claim("ablation", _ablation_rows(objective(helps=False)))
    assert set(_verdicts(hurts, "The mean action helps MF-LSTM-DQN (paper input) (")) == {"refuted"}
    assert _verdicts(hurts, "The mean action helps MF-LSTM-DQN (paper input) in every setting") == [
        "refuted"
    ]
    # no variant in the rows: nothing to claim
    plain = _ablation_rows(objective(helps=True))
    assert check_claim("ablation", plain[plain["variant"].isna()].drop(columns="variant")) == []


# ------------------------------------------------------------------------ beyond: transfer
def _transfer_rows(objective, seeds=5, counts=(2, 3, 5, 7), sources=(3, 5)):
    """objective(train n or None, m, seed) → a team per (…, episode); SSPG with every team."""
    rows = []
    for m in counts:
        cases = [("sspg", "paper", None), ("mf_lstm_dqn", "paper", None)]
        cases += [("mf_lstm_dqn", "paper", n) for n in sources if n != m]
        for method, mode, n in cases:
            for seed in range(seeds):
                for episode in range(2):
                    base = 100.0 + 2 * m if method == "sspg" else objective(n, m, seed)
                    value = base + RNG.normal(0, 0.3)
                    native = m if m in sources and method != "sspg" else np.nan
                    rows.append(
                        _one_team(
                            method,
                            mode,
                            m,
                            seed,
                            episode,
                            value,
                            train_robots=n if n is not None else native,
                            budget_moves=361 * 4 // (10 * m),
                            train_episodes=1500 if method == "mf_lstm_dqn" else None,
                        )
                    )
    return pd.DataFrame(rows)


def test_transfer_tests_a_moved_policy_against_one_trained_there_both_ways():
    from suite.study.checks.transfer import transfer_teams
    from suite.study.figures import ratios_to_baseline

    def objective(cost):
        return lambda n, m, seed: (80.0 + 2 * m + seed) * (1.0 if n is None else 1.0 - cost)

    records = check_claim("transfer", _transfer_rows(objective(0.1)))
    _check_records(records)
    label = "[beyond the paper] MF-LSTM-DQN (paper input) trained with 3 robots earns less with"
    assert _verdicts(records, label + " 2 robots than one trained with 2") == ["confirmed"]
    assert _verdicts(records, label + " 7 robots than one trained with 7") == ["confirmed"]
    assert not [
        r for r in records if "trained with 3 robots earns less with 3 robots" in r["claim"]
    ]
    every = "MF-LSTM-DQN (paper input) trained with 5 robots earns less at every other robot count"
    assert _verdicts(records, every) == ["confirmed"]
    r = next(r for r in records if r["claim"].startswith(label + " 7"))
    assert r["detail"]["ratio"] == pytest.approx(0.9, abs=0.01) and r["detail"]["train_robots"] == 3
    free = check_claim("transfer", _transfer_rows(objective(-0.1)))  # moved does better
    assert _verdicts(free, every) == ["refuted"]
    # the heat map's ratios: moved over SSPG with the same team, seed by seed
    table = ratios_to_baseline(
        transfer_teams(_transfer_rows(objective(0.1))), ["scenario", "n_robots"], ("train_robots",)
    )
    cell = table[
        (table["label"] != "SSPG") & (table["train_robots"] == 3) & (table["n_robots"] == 7)
    ]
    want = np.mean([(80 + 14 + s) * 0.9 / (100 + 14) for s in range(5)])
    assert cell["ratio"].item() == pytest.approx(want, abs=0.01)


def test_comparison_judges_the_paper_claim_at_each_checkpoint_of_the_same_runs_both_ways():
    """Rows of one training run evaluated at 200,000 and at 450,000 robot-steps: the claims without
    a suffix read the full budget only, those "(after 200,000 robot-steps …)" the checkpoint."""

    def rows_at(steps, mf):
        def objective(method, mode, scenario, n):
            return {"rw": 50.0, "sspg": 90.0, "mf_lstm_dqn": mf}[method]

        rows = _team_rows(objective)
        learner = rows["method"] == "mf_lstm_dqn"
        rows["train_timesteps"] = np.where(learner, steps, np.nan)
        keys = rows[["method", "obs_mode", "n_robots", "budget_pct", "seed"]]
        rows["cell"] = keys.apply(lambda r: "/".join(map(str, r)), axis=1)
        return rows[learner] if steps == 200000 else rows

    # better than SSPG after the full budget, worse at the checkpoint
    both = pd.concat([rows_at(200000, 60.0), rows_at(450000, 120.0)], ignore_index=True)
    found = check_claim("comparison", both)
    summary = "outperforms SSPG for more than three robots, in every setting"
    assert _verdicts(found, summary + " (after 200,000 robot-steps")[0] == "refuted"
    full = [r["verdict"] for r in found if r["claim"].endswith(summary)]
    assert full and set(full) == {"confirmed"}
    # the other way round
    both = pd.concat([rows_at(200000, 120.0), rows_at(450000, 60.0)], ignore_index=True)
    found = check_claim("comparison", both)
    assert _verdicts(found, summary + " (after 200,000 robot-steps")[0] == "confirmed"
    assert {r["verdict"] for r in found if r["claim"].endswith(summary)} == {"refuted"}


def _decoded_rows(objective, seeds=5):
    """Beyond-study rows with both decodings: objective(method, decoding) per episode, the
    search decoded once (it is its own search)."""
    methods = (("sspg", "paper"), ("pomo_residual", "team_gains"), ("search", "paper"))
    frames = []
    for decoding in ("single", "symmetric"):
        part = _team_rows(
            lambda m, mode, s, n, d=decoding: objective(m, "single" if m == "search" else d),
            seeds=seeds,
            robots=(5, 7),
            methods=methods,
        )
        part["decoding"] = decoding
        frames.append(part[(part["method"] != "search") | (decoding == "single")])
    return pd.concat(frames, ignore_index=True)


POMO = "POMO-residual (with patches and SSPG-sequential gains)"


def test_versus_sspg_divides_a_decoded_method_by_sspg_decoded_alike_both_ways():
    table = {
        ("sspg", "single"): 100.0,
        ("sspg", "symmetric"): 103.0,
        ("pomo_residual", "single"): 104.0,
        ("pomo_residual", "symmetric"): 108.0,
        ("search", "single"): 120.0,
    }
    records = check_claim("versus_sspg", _decoded_rows(lambda m, d: table[(m, d)]))
    _check_records(records)
    best8 = f"{POMO}, best of 8 symmetric starts beats SSPG, best of 8 symmetric starts episode"
    r = next(r for r in records if r["claim"].startswith(f"[beyond the paper] {best8}"))
    assert r["value"] == pytest.approx(108 / 103, abs=0.01)  # not 108 / 100: the same selection
    assert r["verdict"] == "confirmed" and r["detail"]["decoding"] == "symmetric"
    assert r["detail"]["gap_closed"] == pytest.approx(0.4, abs=0.05)  # (108 − 100) / (120 − 100)
    assert r["detail"]["best_known"] == pytest.approx(120.0, abs=1.5)
    single = next(r for r in records if f"{POMO} beats SSPG episode by episode (" in r["claim"])
    assert single["value"] == pytest.approx(1.04, abs=0.01)
    assert single["detail"]["gap_closed"] == pytest.approx(0.2, abs=0.05)
    own = next(
        r for r in records if "SSPG, best of 8 symmetric starts beats SSPG episode" in r["claim"]
    )
    assert own["value"] == pytest.approx(1.03, abs=0.01)  # SSPG's best of 8 against the single
    # the target 1.10×: 108 / 103 lies below it; a learner only (no target claim for SSPG)
    assert set(_verdicts(records, f"{best8.replace('beats', 'reaches 1.10×')} by episode (")) == {
        "refuted"
    }
    assert not [r for r in records if "SSPG, best of 8 symmetric starts reaches" in r["claim"]]
    # the other way: best of 8 below SSPG's best of 8, and far above it
    worse = check_claim(
        "versus_sspg",
        _decoded_rows(lambda m, d: {**table, ("pomo_residual", "symmetric"): 100.0}[(m, d)]),
    )
    assert _verdicts(worse, f"{best8} by episode in every setting") == ["refuted"]
    assert _verdicts(worse, f"{POMO} beats SSPG episode by episode in every setting") == [
        "confirmed"
    ]
    far = check_claim(
        "versus_sspg",
        _decoded_rows(lambda m, d: {**table, ("pomo_residual", "symmetric"): 125.0}[(m, d)]),
    )
    target = best8.replace("beats", "reaches 1.10×")
    assert _verdicts(far, f"{target} by episode in every setting") == ["confirmed"]
    top = next(r for r in far if r["claim"].startswith(f"[beyond the paper] {target} by episode ("))
    assert top["detail"]["gap_closed"] == pytest.approx(1.0)  # it is the best known
