"""The record's pages, made from the committed record (``results/NAME/meta.json``, ``claims.json``,
the figures and the manifest ``cells.json`` of every study of the record's policy).

    python -m suite.record pages            # print docs/RECORD.md and the README's headline
    python -m suite.record pages --write    # write them, and .gitignore's allow-list

``docs/RECORD.md`` is written whole (the claims with their verdicts, each study's figure beside
its claims and its report, each study's cost, the Fig. 4 world, which code made the record); the
headline goes between the README's ``<!-- headline:start -->`` and ``<!-- headline:end -->``
markers: for each study, the claims its spec names in ``headline``, with their verdicts and the
protocol they were reached under; ``.gitignore``'s allow-list of the record's folders goes
between its ``# record:start`` and ``# record:end`` lines. ``tests/test_record.py`` checks that
all three hold exactly what this prints. No page is written from a record that does not verify
as stored (a damaged or mismatched cell): ``write`` refuses, naming them.
"""

from __future__ import annotations

import json
from pathlib import Path

from suite.record.audit import audit_study, kind_of
from suite.study.policy import policy
from suite.study.spec import StudySpec, load_spec, record_studies
from suite.study.tables import VERDICT_MARK, settings_count
from suite.study.tables import number as _num  # the reports' numbers: 3 significant figures

ROOT = Path(__file__).resolve().parents[2]
RECORD = ROOT / "docs" / "RECORD.md"
README = ROOT / "README.md"
GITIGNORE = ROOT / ".gitignore"
HEADLINE_START, HEADLINE_END = "<!-- headline:start -->", "<!-- headline:end -->"
ALLOW_START, ALLOW_END = "# record:start", "# record:end"
#: a results folder's declaration that its record awaits a remake by newer code: ``why`` (what
#: changed since the record was made), ``until`` (the last commit of the code that made it), ``by`` (the
#: issue that remakes it); tests/test_record.py then checks every cell against the code that made
#: it instead of today's, and the pages say so
PENDING = "remake_pending.json"


def pending(results: Path) -> dict | None:
    """The results folder's remake declaration (``PENDING``), or None."""
    path = results / PENDING
    return json.loads(path.read_text()) if path.is_file() else None


def _duration(seconds: float) -> str:
    minutes, secs = divmod(round(seconds), 60)
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes:02d} min" if hours else f"{minutes} min {secs:02d} s"


def audit(results: Path) -> dict[str, dict[str, str | None]]:
    """Study → stored cell → None if it verifies against this checkout's code (checksum, count,
    key and the cell's code fingerprint), else why not."""
    return {
        name: audit_study(results, name)
        for name in record_studies()
        if (results / name / "meta.json").is_file()
    }


def _made_by(made: dict[str, list[str]]) -> str:
    """``656fdd1`` alone, or ``656fdd1`` (ablation, …) and ``991dce7`` (beyond) where the record's
    studies were made at more than one commit."""
    if len(made) == 1:
        return f"`{next(iter(made))}`"
    parts = [f"`{c}` ({', '.join(f'`{n}`' for n in names)})" for c, names in made.items()]
    return ", ".join(parts[:-1]) + " and " + parts[-1]


def provenance(results: Path) -> str:
    """Which code made the record (the commits its metas name) and whether every stored cell
    verifies against this checkout's code."""
    made: dict[str, list[str]] = {}  # commit → the studies it made, in the record's order
    for name in record_studies():
        meta = results / name / "meta.json"
        if meta.is_file():
            made.setdefault(json.loads(meta.read_text())["git_commit"][:7], []).append(name)
    commits = list(made)
    if not commits:
        return "*(no study of the record has finished)*"
    found = audit(results)
    cells = sum(len(v) for v in found.values())
    by: dict[str, dict[str, list[str]]] = {}  # finding → study → keys
    for name, stored in found.items():
        for key, why in stored.items():
            if why is not None:
                by.setdefault(kind_of(why), {}).setdefault(name, []).append(key)
    line = (
        f"**Code.** The record's cells were made at commit{'s' if len(commits) > 1 else ''} "
        f"{_made_by(made)} (clean tree). "
    )
    if not by:
        return line + (
            f"All {cells:,} stored cells verify against this checkout's code: each cell's "
            "fingerprint, the canonical source of the modules its computation imports "
            "(`suite.study.fingerprint`), is the one today's code gives it."
        )

    def named(kinds: tuple[str, ...]) -> tuple[int, str]:
        studies: dict[str, list[str]] = {}
        for kind in kinds:
            for name, keys in by.get(kind, {}).items():
                studies.setdefault(name, []).extend(keys)
        total = sum(len(k) for k in studies.values())
        shown = "; ".join(
            f"{n} {len(k):,}: {', '.join(sorted(k)[:10])}{', …' if len(k) > 10 else ''}"
            for n, k in studies.items()
        )
        return total, shown

    parts = []
    damaged, shown = named(("damaged", "mismatched"))
    if damaged:
        parts.append(
            f"**{damaged:,} stored cell{'s are' if damaged != 1 else ' is'} damaged** ({shown}): "
            "the rows are not as stored "
            "(a checksum, a count or a key does not match), which is the files' fault, not the "
            "code's; restore them from git (`git checkout -- results/NAME`) or rerun their study."
        )
    missing, shown = named(("missing",))
    if missing:
        parts.append(
            f"**{missing:,} cell{'s' if missing != 1 else ''} of today's sweeps "
            f"{'are' if missing != 1 else 'is'} not stored** ({shown}): "
            "`python -m suite.study NAME --workers 2` runs them."
        )
    foreign, shown = named(("foreign",))
    if foreign:
        parts.append(f"{foreign:,} stored cells are in no sweep today ({shown}).")
    stale, shown = named(("stale",))
    if stale:
        declared = pending(results)
        if declared:
            parts.append(
                f"**A remake is pending.** {stale:,} of {cells:,} stored cells ({shown}) were "
                f"made by the code up to `{declared['until']}`, before {declared['why']}: each "
                "verifies against the fingerprint of the code that made it (its study's "
                "`meta.json`), not against this checkout's, and its verdicts are the last "
                f"record's. {declared['by']} remakes the record; `python -m suite.study all "
                "--workers 2` reruns those cells."
            )
        else:
            parts.append(
                f"**{stale:,} of {cells:,} stored cells do not verify against this checkout's "
                f"code** ({shown}): the record does not show what the code does now; "
                "`python -m suite.study all --workers 2` reruns those cells."
            )
    return line + " ".join(parts)


#: the claims whose values say how tight the best certified bound is
_BEST = "[beyond the paper] The best certified bound (the least of the three) is within"
_SHARE = "[beyond the paper] Rollout reaches 0.82 of the best certified bound on average (team"


def bounds_note(results: Path) -> str:
    """What the best certified bound is and how tight it proved, from the committed claims of
    ``optimality`` (bound over the optimum, per world) and ``comparison`` (the rollout's share of
    it on the paper's world, team budget); empty where either study has no such claims."""

    def claims_of(name: str) -> list[dict]:
        path = results / name / "claims.json"
        return json.loads(path.read_text()) if path.is_file() else []

    over = [
        float(c["detail"]["bound_over_optimum"])
        for c in claims_of("optimality")
        if c["claim"].startswith(_BEST) and "bound_over_optimum" in c.get("detail", {})
    ]
    share = [float(c["value"]) for c in claims_of("comparison") if c["claim"].startswith(_SHARE)]
    if not over or not share:
        return ""
    return (
        "**Bounds.** Each episode's best certified bound is the least of the block bound "
        "(`suite/bounds.py`), the strip bound and the walk bound (`suite/strip_bound.py`, the "
        "`certified_bound` cells); [what each is and why it is a bound]"
        "(optimum.md#the-certified-bound-items-4-and-5). Where the optimum is proven "
        f"(`optimality`, {len(over)} worlds) it is {_num(min(over))}–{_num(max(over))}× the "
        "optimum on average, world by world; on the paper's world (`comparison`, team budget) "
        f"the rollout reaches {_num(min(share))}–{_num(max(share))} of it at every robot count."
    )


def _summaries(claims: list[dict]) -> list[dict]:
    """The claims that sum up settings ("... in every setting", "... at every other robot
    count"): those whose detail counts the settings' verdicts."""
    return [c for c in claims if "refuted_settings" in c.get("detail", {})]


def _value(claim: dict) -> str:
    """A claim's value and interval; for a summary, how its settings came out."""
    count = settings_count(claim, "settings confirmed")
    if count:
        return count
    detail = claim.get("detail", {})
    interval = (
        f" [{_num(detail['ci_low'])}, {_num(detail['ci_high'])}]"
        if "ci_low" in detail and "ci_high" in detail
        else ""
    )
    return f"{_num(claim['value'])}{interval}"


def protocol(spec: StudySpec, claims: list[dict] | None = None, seeds: int | None = None) -> str:
    """Under which protocol a study's verdicts were reached: what its ``claims.json`` records,
    or, for a record made before claims recorded it, ``StudySpec.protocol`` without the budget
    (which today's spec may have changed) and with the record's ``seeds`` (its ``meta.json``'s)."""
    if claims and "protocol" in claims[0]:
        return str(claims[0]["protocol"])
    return spec.protocol(budget=claims is None, seeds=seeds)


def _seeds(folder: Path) -> int | None:
    """The seeds a finished study of the record ran (its ``meta.json``), or None."""
    path = folder / "meta.json"
    seeds = json.loads(path.read_text()).get("seeds") if path.is_file() else None
    return None if seeds is None else int(seeds)


def tables(results: Path) -> str:
    """The two markdown tables: the claims with their verdicts, then each study's cost. A study
    of a paper figure shows every claim; a study beyond the paper (no figure) shows its summary
    claims only, each with how its settings came out (every setting's claim is in its
    ``claims.json`` and report)."""
    claims_rows, cost_rows = [], []
    for name in record_studies():
        spec = load_spec(name)
        figure = spec.figure or "beyond the paper"
        folder = results / name
        command = f"`python -m suite.study {name} --workers 2`"
        if not (folder / "claims.json").is_file():
            done = len(audit_study(results, name, sweep=False))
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
        shown = None  # a row names its protocol where it differs from the row above's
        for i, claim in enumerate(claims):
            first = f"{figure} `{name}`" if not spec.figure else spec.figure
            this = protocol(spec, [claim], meta.get("seeds"))
            claims_rows.append(
                f"| {first if i == 0 else ''} | {spec.claim if i == 0 else ''} | "
                f"{this if this != shown else ''} | "
                f"{claim['claim']} (*{claim['statistic']}*) | {_value(claim)} | "
                f"{_num(claim['threshold'])} | {VERDICT_MARK.get(claim['verdict'], claim['verdict'])} |"
            )
            shown = this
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
            "| figure | the paper says | protocol | claim tested | the suite finds: value [95% "
            "interval] | threshold | verdict |",
            "|---|---|---|---|---|---:|---|",
            *claims_rows,
            "",
            "| study | wall time on the machine that made it | cells | redo it |",
            "|---|---|---:|---|",
            *cost_rows,
        ]
    )


def world_table(results: Path) -> str:
    """Team objective on the Fig. 4 world (19×19, 7 robots, budget 40%, fixed starts) per method,
    input and training stage of the uncertainty study: seed means, the mean over seeds with its
    95% Hall interval, and the ratio to SSPG's mean."""

    from suite.labels import label_of
    from suite.stats import mean_ci
    from suite.study.table import TABLE, load_rows

    if not (results / "uncertainty" / TABLE).is_file():
        return "*(the uncertainty study has not finished)*"
    rows = load_rows(results / "uncertainty")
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


def headline(results: Path) -> str:
    """The README's headline: per study of the record, the claims its spec names in
    ``headline``, each with its value, its verdict and the protocol behind it."""
    lines = [
        "| study | protocol | claim | the suite finds | verdict |",
        "|---|---|---|---|---|",
    ]
    declared = pending(results)
    if declared:
        lines[:0] = [
            f"> **Made by the code before {declared['why']}.** These verdicts are the last "
            f"record's; {declared['by']} remakes it. A claim the new code adds shows as *(in the "
            "remake)*.",
            "",
        ]
    for name in record_studies():
        spec = load_spec(name)
        path = results / name / "claims.json"
        first = f"{spec.figure} `{name}`" if spec.figure else f"`{name}` (beyond the paper)"
        if not path.is_file():
            lines.append(f"| {first} | {protocol(spec)} | *(not finished)* | | |")
            continue
        found = json.loads(path.read_text())
        by_text = {c["claim"]: c for c in found}
        seeds = _seeds(results / name)
        shown = None  # a row names its protocol where it differs from the row above's
        for i, text in enumerate(spec.headline):
            claim = by_text.get(text)
            if claim is None and not declared:
                raise ValueError(f"{name}: headline claim {text!r} is not in {path}")
            this = protocol(spec, [claim] if claim else found, seeds)
            cell = this if this != shown else ""
            shown = this
            if claim is None:
                lines.append(
                    f"| {first if i == 0 else ''} | {cell} | {text} | *(in the remake)* | |"
                )
                continue
            mark = VERDICT_MARK.get(claim["verdict"], claim["verdict"])
            lines.append(
                f"| {first if i == 0 else ''} | {cell} | {claim['claim']} | {_value(claim)} | {mark} |"
            )
    return "\n".join(lines)


def record_page(results: Path) -> str:
    """The whole of ``docs/RECORD.md``."""
    return "\n".join(
        [
            "# The paper-scale record",
            "",
            "<!-- Written by `python -m suite.record pages --write` from the committed record; "
            "tests/test_record.py checks it. Do not edit by hand. -->",
            "",
            "Every study `python -m suite.study all` runs is committed at its `[paper]` scale: "
            "`results/NAME/` holds its rows once (`rows.csv.xz`, one table), the manifest of its "
            "cells (`cells.json`: each cell's settings, key, code fingerprint and the checksum of "
            "its rows; a rerun resumes from them and reruns nothing that verifies), `meta.json`, "
            "`claims.json` and the figures (PNG and PDF), and `reports/NAME.ipynb` (rendered by "
            "code hosts) and `.html` are the executed report, with where the study departs from "
            "the paper. Verdicts: ✓ confirmed (the statistic's 95% "
            "interval lies on the claimed side of the threshold), ✗ refuted (wholly on the other "
            "side), ? inconclusive (it straddles it); see [studies](studies.md#claims-as-data).",
            "",
            provenance(results),
            "",
            *([bounds_note(results), ""] if bounds_note(results) else []),
            "## Each study: its figure beside its claims",
            "",
            figures(results),
            "",
            "## Every claim, and what each study cost",
            "",
            tables(results),
            "",
            "## The Fig. 4 world",
            "",
            "Team objective (nats) on the world of the paper's Fig. 2 and 4 (19×19, 7 robots, "
            "budget 40%, fixed starts), from the `uncertainty` study: each seed's objective, the "
            "mean over seeds with its 95% Hall interval, and the mean over SSPG's.",
            "",
            world_table(results),
            "",
        ]
    )


def figures(results: Path) -> str:
    """Per study of the record: its figure (the PNG its check draws first), its claims with
    their verdicts, and links to its report (the notebook, which code hosts render, and the
    HTML)."""
    out = []
    for name in record_studies():
        spec = load_spec(name)
        folder = results / name
        title = f"{spec.figure} `{name}`" if spec.figure else f"`{name}` (beyond the paper)"
        out += [f"### {title}", ""]
        claims_path = folder / "claims.json"
        if not claims_path.is_file():
            out += ["*(not finished)*", ""]
            continue
        pngs = [folder / f"{spec.check}.png"] + sorted(
            p for p in folder.glob("*.png") if p.name != f"{spec.check}.png"
        )
        for png in (p for p in pngs if p.is_file()):
            out.append(f"![{name}: {png.stem}](../results/{name}/{png.name})")
        out += [
            "",
            f"{spec.claim}" if spec.claim else "",
            "",
            "| claim tested | value [95% interval] | threshold | verdict |",
            "|---|---|---:|---|",
        ]
        claims = json.loads(claims_path.read_text())
        if not spec.figure:  # beyond the paper: the claims that sum up its settings
            claims = _summaries(claims) or claims
        for claim in claims:
            mark = VERDICT_MARK.get(claim["verdict"], claim["verdict"])
            out.append(
                f"| {claim['claim']} (*{claim['statistic']}*) | {_value(claim)} | "
                f"{_num(claim['threshold'])} | {mark} |"
            )
        out += [
            "",
            f"Report: [notebook](../reports/{name}.ipynb) · [HTML](../reports/{name}.html)",
            "",
        ]
    return "\n".join(out).rstrip()


def allow_list() -> str:
    """``.gitignore``'s allow-list of the record (between ``ALLOW_START`` and ``ALLOW_END``):
    every results folder ignored but the record's studies and the kept folders; their quick runs
    and working areas ignored."""
    rules = policy()
    lines = [
        "# the committed record: results/NAME/ and reports/NAME.{ipynb,html} of the record's "
        "studies",
        "# (suite/record/policy.toml), at paper scale; quick runs, working areas and side "
        "studies stay out",
        "results/*/",
        *(f"!results/{name}/" for name in (*rules.kept, *rules.studies)),
        "results/*/quick/",
        "results/*/cells/",
        "reports/*.ipynb_checkpoints",
        "reports/quick/",
    ]
    return "\n".join(lines)


def held(text: str, start: str, end: str) -> str:
    """What ``text`` holds between the markers ``start`` and ``end``."""
    if start not in text or end not in text:
        raise ValueError(f"no {start} … {end} markers")
    return text.split(start, 1)[1].split(end, 1)[0].strip()


def _replace(body: str, start: str, end: str, text: str) -> str:
    if start not in body or end not in body:
        raise ValueError(f"no {start} … {end} markers")
    head, rest = body.split(start, 1)
    _, tail = rest.split(end, 1)
    return f"{head}{start}\n{text}\n{end}{tail}"


def held_headline(readme: str) -> str:
    """What the README holds between the headline markers."""
    return held(readme, HEADLINE_START, HEADLINE_END)


def broken_cells(found: dict[str, dict[str, str | None]]) -> list[tuple[str, str, str]]:
    """(study, key, why) of each audited cell that is damaged or mismatched: the files' fault,
    from which no page may be written."""
    return [
        (name, key, str(why))
        for name, cells in found.items()
        for key, why in cells.items()
        if kind_of(why) in ("damaged", "mismatched")
    ]


def write(results: Path) -> list[Path]:
    """Write docs/RECORD.md, the README's headline and .gitignore's allow-list; refused
    (ValueError naming the cells) when a stored cell is damaged or mismatched: a page is never
    written from a damaged store."""
    broken = [f"{name} {key} ({why})" for name, key, why in broken_cells(audit(results))]
    if broken:
        raise ValueError(
            f"{len(broken)} stored cells are damaged or mismatched, so no page is written: "
            + "; ".join(broken[:20])
            + ("; …" if len(broken) > 20 else "")
            + " (python -m suite.record audit lists them; a rerun of their study remakes them)"
        )
    page, head = record_page(results), headline(results)
    RECORD.write_text(page)
    README.write_text(_replace(README.read_text(), HEADLINE_START, HEADLINE_END, head))
    GITIGNORE.write_text(_replace(GITIGNORE.read_text(), ALLOW_START, ALLOW_END, allow_list()))
    return [RECORD, README, GITIGNORE]
