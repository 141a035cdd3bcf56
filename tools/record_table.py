"""The README's record tables, made from the committed record (``results/NAME/meta.json`` and
``claims.json`` of every study ``python -m suite.study all`` runs).

    python tools/record_table.py            # print the tables
    python tools/record_table.py --write    # replace them in README.md, between the markers

``tests/test_record.py`` checks that the README holds exactly what this prints.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from suite.study.spec import load_spec, record_studies
from suite.study.tables import VERDICT_MARK
from suite.study.tables import number as _num  # the reports' numbers: 3 significant figures

ROOT = Path(__file__).resolve().parents[1]
START, END = "<!-- record:start -->", "<!-- record:end -->"
#: the Fig. 4 world's objectives, from the uncertainty study (fixed starts, trained checkpoints)
WORLD_START, WORLD_END = "<!-- fig4-world:start -->", "<!-- fig4-world:end -->"


def _duration(seconds: float) -> str:
    minutes, secs = divmod(round(seconds), 60)
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes:02d} min" if hours else f"{minutes} min {secs:02d} s"


def provenance(results: Path) -> str:
    """Which code made the record (the suite's source fingerprint and the commits the metas
    name), and whether it is this checkout's code."""
    from suite.study.store import code_fingerprint

    prints, commits = set(), []
    for name in record_studies():
        meta = results / name / "meta.json"
        if meta.is_file():
            data = json.loads(meta.read_text())
            prints.add(data["code_fingerprint"])
            if data["git_commit"][:7] not in commits:
                commits.append(data["git_commit"][:7])
    if not prints:
        return "*(no study of the record has finished)*"
    shown = ", ".join(f"`{p}`" for p in sorted(prints))
    line = (
        f"**Code.** The record was made by the suite source with fingerprint {shown} "
        f"(`suite.study.store.code_fingerprint`; commit{'s' if len(commits) > 1 else ''} "
        f"{', '.join(f'`{c}`' for c in commits)}, clean tree). "
    )
    if prints == {code_fingerprint()}:
        return line + "It is this checkout's code."
    return line + (
        "**This checkout's code has changed since**, so the record does not show what the code "
        "does now; `python -m suite.study all --workers 2` remakes it (stored cells made by other "
        "code run again)."
    )


def _summaries(claims: list[dict]) -> list[dict]:
    """The claims that sum up settings ("... in every setting", "... at every other robot
    count"): those whose detail counts the settings' verdicts."""
    return [c for c in claims if "refuted_settings" in c.get("detail", {})]


def _value(claim: dict) -> str:
    """A claim's value and interval; for a summary, how its settings came out."""
    detail = claim.get("detail", {})
    if "refuted_settings" in detail:
        return (
            f"{claim['value']:,} of {claim['threshold']:,} settings confirmed, "
            f"{detail['refuted_settings']:,} refuted, {detail['inconclusive_settings']:,} "
            "inconclusive"
        )
    interval = (
        f" [{_num(detail['ci_low'])}, {_num(detail['ci_high'])}]"
        if "ci_low" in detail and "ci_high" in detail
        else ""
    )
    return f"{_num(claim['value'])}{interval}"


def tables(results: Path) -> str:
    """The two markdown tables: the claims with their verdicts, then each study's cost; then
    which code made them. A study of a paper figure shows every claim; a study beyond the paper
    (no figure) shows its summary claims only, each with how its settings came out (every
    setting's claim is in its ``claims.json`` and report)."""
    claims_rows, cost_rows = [], []
    for name in record_studies():
        spec = load_spec(name)
        figure = spec.figure or "beyond the paper"
        folder = results / name
        command = f"`python -m suite.study {name} --workers 2`"
        if not (folder / "claims.json").is_file():
            cells = folder / "cells"
            done = len(list(cells.glob("*.json"))) if cells.is_dir() else 0
            cost_rows.append(
                f"| {figure} `{name}` | not finished: {done} cells stored | | {command} |"
            )
            continue
        meta = json.loads((folder / "meta.json").read_text())
        workers = meta["workers"]
        command = f"`python -m suite.study {name} --workers {workers}`"
        claims = json.loads((folder / "claims.json").read_text())
        if not spec.figure:
            claims = _summaries(claims)
        for i, claim in enumerate(claims):
            first = f"{figure} `{name}`" if not spec.figure else spec.figure
            claims_rows.append(
                f"| {first if i == 0 else ''} | {spec.claim if i == 0 else ''} | "
                f"{claim['claim']} (*{claim['statistic']}*) | {_value(claim)} | "
                f"{_num(claim['threshold'])} | {VERDICT_MARK.get(claim['verdict'], claim['verdict'])} |"
            )
        plural = "s" if workers != 1 else ""
        wall = f"{_duration(meta['wall_seconds_this_run'])} ({workers} worker{plural})"
        if meta["cells_run_now"] < meta["cells"]:  # resumed: earlier runs stored the other cells
            wall = (
                f"{_duration(meta['cell_wall_seconds_total'] / workers)} of cell time per worker "
                f"({workers} worker{plural}; made in several resumed runs, the last "
                f"{_duration(meta['wall_seconds_this_run'])} for {meta['cells_run_now']:,} cells)"
            )
        cost_rows.append(f"| {figure} `{name}` | {wall} | {meta['cells']:,} | {command} |")
    return "\n".join(
        [
            "| figure | the paper says | claim tested | the suite finds: value [95% interval] "
            "| threshold | verdict |",
            "|---|---|---|---|---:|---|",
            *claims_rows,
            "",
            "| study | wall time on this machine | cells | redo it |",
            "|---|---|---:|---|",
            *cost_rows,
            "",
            provenance(results),
        ]
    )


def world_table(results: Path) -> str:
    """Team objective on the Fig. 4 world (19×19, 7 robots, budget 40%, fixed starts) per method,
    input and training stage of the uncertainty study: seed means, the mean over seeds with its
    95% Hall interval, and the ratio to SSPG's mean."""
    import pandas as pd

    from suite.aggregate import label_of
    from suite.stats import mean_ci

    path = results / "uncertainty" / "rows.csv.gz"
    if not path.is_file():
        return "*(the uncertainty study has not finished)*"
    rows = pd.read_csv(path)
    rows["train_episodes"] = rows["train_episodes"].fillna(0).astype(int)
    keys = ["method", "obs_mode", "train_episodes", "seed"]
    seeds = rows.groupby(keys + ["episode"])["objective"].first().groupby(keys).mean()
    sspg = seeds.xs("sspg", level="method").mean()
    lines = [
        "| method | training | seeds 0–4 | mean [95% interval] | × SSPG |",
        "|---|---|---|---|---:|",
    ]
    order = {"sspg": 0, "mf_lstm_dqn": 1, "rw": 2}
    groups = sorted(
        seeds.groupby(level=["method", "obs_mode", "train_episodes"]),
        key=lambda item: (order.get(item[0][0], 9), item[0][1] != "paper", -item[0][2]),
    )
    for (method, mode, episodes), values in groups:
        mean, low, high = mean_ci(values.to_numpy())
        label = label_of(method, mode if method == "mf_lstm_dqn" else None)
        lines.append(
            f"| {label} | {f'{episodes:,} episodes' if episodes else '—'} | "
            f"{', '.join(_num(v) for v in values)} | {_num(mean)} [{_num(low)}, {_num(high)}] | "
            f"{mean / sspg:.2f} |"
        )
    return "\n".join(lines)


def _replace(body: str, start: str, end: str, text: str) -> str:
    if start not in body or end not in body:
        raise SystemExit(f"README.md: no {start} … {end} markers")
    head, rest = body.split(start, 1)
    _, tail = rest.split(end, 1)
    return f"{head}{start}\n{text}\n{end}{tail}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", default=str(ROOT / "results"))
    parser.add_argument("--write", action="store_true", help="replace the tables in README.md")
    args = parser.parse_args(argv)
    text, world = tables(Path(args.results)), world_table(Path(args.results))
    if not args.write:
        print(f"{text}\n\n{world}")
        return 0
    readme = ROOT / "README.md"
    body = _replace(readme.read_text(), START, END, text)
    readme.write_text(_replace(body, WORLD_START, WORLD_END, world))
    return 0


if __name__ == "__main__":
    sys.exit(main())
