"""The certified bound as a study's own cells (``certified_bound``, kind ``certify``): the same start
cells as every method's episode, never below any method's objective or the proven optimum, no
play; and the checks that divide by it, tested both ways on synthetic rows."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from suite.env import EnvConfig, InfoSamplingEnv
from suite.episodes import evaluate
from suite.exact import solve
from suite.methods import make
from suite.study.cells import run_cell
from suite.study.checks.certified import over_best, ratio_table, share_claims, split
from suite.study.fingerprint import cell_fingerprint


def _certify_cell(config: EnvConfig, seed: int, episodes: int) -> dict:
    return {
        "study": "t",
        "kind": "certify",
        "world": config.to_dict(),
        "seed": seed,
        "method": "certified_bound",
        "episodes": episodes,
    }


def test_certify_cells_share_the_methods_start_cells_and_bound_every_plan():
    config = EnvConfig(height=5, width=5, n_robots=2, budget=3)
    _, bounds, _ = run_cell(_certify_cell(config, seed=1, episodes=4))
    assert bounds["objective"].isna().all()
    by_episode = bounds.groupby("episode")
    starts = by_episode["path"].apply(list)
    best = bounds[["certified_bound", "upper_bound"]].min(axis=1).groupby(bounds["episode"]).first()
    assert (bounds["certified_bound"] <= bounds[["strip_bound", "walk_bound"]].min(axis=1)).all()
    for method in ("rw", "sspg", "rollout"):
        rows = evaluate(config, method, 4, 1)
        for episode, team in rows.groupby("episode"):
            played = [p[: p.index("]") + 1] + "]" for p in team["path"]]
            assert played == starts[episode], method  # the same start cells
            assert team["objective"].iloc[0] <= best[episode] + 1e-9
    for _, team in by_episode:  # and never below the proven optimum
        cells = [tuple(int(x) for x in p.strip("[]").split(",")) for p in team["path"]]
        optimum = solve(config, cells).value
        assert optimum <= team["certified_bound"].iloc[0] + 1e-9


def test_certify_cells_are_their_own_code():
    """A certify cell's fingerprint is not an evaluate cell's: changing the bound stales its own
    cells, and changing a method stales none of them."""
    config = EnvConfig(height=5, width=5, n_robots=2, budget=3)
    cell = _certify_cell(config, 0, 2)
    assert cell_fingerprint(cell) != cell_fingerprint(
        {**cell, "kind": "evaluate", "method": "sspg"}
    )


def test_the_bound_does_not_play_and_a_certify_study_holds_bounds_only(tmp_path, capsys):
    config = EnvConfig(height=4, width=4, n_robots=1, budget=2)
    env = InfoSamplingEnv(config)
    observations, _ = env.reset(seed=0)
    with pytest.raises(RuntimeError, match="is a certified bound, not a player"):
        make("certified_bound", config).act(env, observations)
    from suite.evaluate import main

    out = tmp_path / "rows.csv"
    with pytest.raises(SystemExit) as stop:
        main(["--method", "certified_bound", "--episodes", "1", "--out", str(out)])
    assert stop.value.code == 2
    assert not out.exists()  # refused before any work
    assert "is a certified bound, not a player" in capsys.readouterr().err
    from suite.study.kinds import kind_of

    class Scale:
        methods = ["certified_bound", "sspg"]

    with pytest.raises(ValueError, match="must each certify a bound"):
        kind_of("certify").check("x.toml: [paper]", Scale())


def _world(**extra) -> dict:
    return {
        "height": 19, "width": 19, "n_robots": 3, "budget_moves": 49, "budget_pct": 40.0,
        "lengthscale": 1.0, "nugget": 1e-6, **extra,
    }  # fmt: skip


def _synthetic(share: list[float]) -> pd.DataFrame:
    """The rollout at ``share`` of a bound of 100 nats (the strip bound; block 110, walk 120) on
    4 seeds × 3 episodes, and the bounds' rows."""
    out = []
    for seed in range(4):
        for episode in range(3):
            ratio = share[(seed * 3 + episode) % len(share)]
            base = _world(seed=seed, episode=episode, obs_mode="paper", robot=0, upper_bound=110.0)
            out.append({**base, "method": "rollout", "objective": 100.0 * ratio})
            out.append(
                {
                    **base,
                    "method": "certified_bound",
                    "objective": np.nan,
                    "strip_bound": 100.0,
                    "walk_bound": 120.0,
                    "certified_bound": 100.0,
                    "bound_seconds": 0.5,
                }
            )
    return pd.DataFrame(out)


def _verdict(rows: pd.DataFrame) -> str:
    played, bounds = split(rows)
    claims = share_claims(over_best(played, bounds), "rollout", 0.82)
    (setting,) = [c for c in claims if "3 robots" in c["claim"]]
    return setting["verdict"]


def test_share_of_the_best_bound_claim_both_ways():
    assert _verdict(_synthetic([0.90, 0.88, 0.92])) == "confirmed"
    assert _verdict(_synthetic([0.70, 0.72, 0.68])) == "refuted"
    assert _verdict(_synthetic([0.60, 1.05, 0.82, 0.90])) == "inconclusive"
    played, _ = split(_synthetic([0.9]))
    assert share_claims(over_best(played, played.iloc[0:0]), "rollout", 0.82) == []  # no bounds
    played, bounds = split(_synthetic([0.9]))
    table = ratio_table(over_best(played, bounds))
    assert table["over_best"].iloc[0] == pytest.approx(0.9)  # the least bound: the strip's 100
    assert table["over_block"].iloc[0] == pytest.approx(90 / 110)


def test_optimality_check_says_a_bound_below_the_optimum():
    from test_exact import _rows

    from suite.study.checks.optimality import claims

    rows = _rows({"sspg": [0.9]})  # the optimum 10 nats in every episode
    exact = rows[rows["method"] == "exact"]

    def verdict(strip: float) -> str:
        bounds = exact.assign(
            method="certified_bound", objective=np.nan, strip_bound=strip, walk_bound=12.0,
            certified_bound=min(strip, 12.0), bound_seconds=0.1,
        )  # fmt: skip
        found = claims(pd.concat([rows, bounds], ignore_index=True))
        return next(
            c["verdict"] for c in found if "strip bound" in c["claim"] and "never" in c["claim"]
        )

    assert verdict(10.5) == "confirmed"
    assert verdict(9.5) == "refuted"


def test_the_record_page_says_what_the_bound_is_and_how_tight_it_proved(tmp_path):
    import json

    from suite.record.pages import _BEST, _SHARE, bounds_note

    assert bounds_note(tmp_path) == ""  # no claims: no note
    (tmp_path / "optimality").mkdir()
    (tmp_path / "comparison").mkdir()
    over = [{"claim": f"{_BEST} 1.10× (w{i})", "value": 0.9, "detail": {"bound_over_optimum": v}}
            for i, v in enumerate([1.02, 1.07])]  # fmt: skip
    (tmp_path / "optimality" / "claims.json").write_text(json.dumps(over))
    assert bounds_note(tmp_path) == ""  # one study alone says nothing
    share = [{"claim": f"{_SHARE} budget 40%, {n} robots)", "value": v, "detail": {}}
             for n, v in [(3, 0.85), (4, 0.87)]]  # fmt: skip
    (tmp_path / "comparison" / "claims.json").write_text(json.dumps(share))
    note = bounds_note(tmp_path)
    assert "1.02–1.07× the optimum" in note and "reaches 0.85–0.87 of it" in note
