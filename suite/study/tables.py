"""What a report shows in its tables: numbers rounded, missing values as such, claims and
provenance as small tables (the report notebook calls these; the data files keep full precision).

A missing value (``None``, NaN) reads ``—``; an infinite one ``∞`` (in the studies, a max/min
ratio over robots where one robot earned nothing: its denominator is ≤ 0). Every function returns plain strings or
DataFrames of strings, so a table never prints ``nan`` or ``inf``.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
import pandas as pd

MISSING = "—"
INFINITE = "∞"
#: what the two marks mean, for the note under a table that holds either
INFINITE_NOTE = (
    f"{INFINITE}: unbounded: a max/min ratio of robots' rewards in an episode where one robot "
    "earned nothing (its reward ≤ 0); a mean over seeds that includes one is ∞ too"
)
MISSING_NOTE = (
    f"{MISSING}: no value: not defined (an interval around ∞, a percentile of values that "
    "include ∞)"
)
#: the same mark in a configuration table
UNSET_NOTE = (
    f"{MISSING}: not set (`budget` reads {MISSING} when the budget is given as `budget_pct`; "
    "`budget_moves` is the budget it resolves to)"
)
#: verdicts, marked so they can be told apart at a glance
VERDICT_MARK = {
    "confirmed": "✓ confirmed",
    "refuted": "✗ refuted",
    "inconclusive": "? inconclusive",
}
#: detail keys the claims table already shows
_SHOWN = ("ci_low", "ci_high", "interval")


def number(x: Any, digits: int = 3) -> str:
    """A number for a reader: ``digits`` significant figures (integers whole, no trailing zeros,
    no exponent between 0.001 and 10**digits), ``—`` when missing, ``∞`` when infinite."""
    if x is None:
        return MISSING
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "no"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    x = float(x)
    if math.isnan(x):
        return MISSING
    if math.isinf(x):
        return INFINITE if x > 0 else f"−{INFINITE}"
    if x == 0:
        return "0"
    if abs(x) < 1e-3:
        mantissa, exponent = f"{x:.{digits - 1}e}".split("e")
        if "." in mantissa:
            mantissa = mantissa.rstrip("0").rstrip(".")
        return f"{mantissa}e{int(exponent)}"
    text = f"{x:.{digits}g}"
    if "e" in text:  # |x| ≥ 10**digits after rounding: whole
        text = f"{x:.0f}"
    return text


def value(x: Any, digits: int = 3) -> str:
    """Any cell value as text: numbers by :func:`number`, lists as ``a, b, c``, mappings as
    ``key: value; …``, text as it is (a missing one as ``—``)."""
    if isinstance(x, str):
        return x if x.strip() else MISSING
    if isinstance(x, Mapping):
        return "; ".join(f"{k}: {value(v, digits)}" for k, v in x.items()) or MISSING
    if isinstance(x, (list, tuple, np.ndarray)):
        return ", ".join(value(v, digits) for v in x) or MISSING
    if x is None or isinstance(x, (int, float, np.number, np.bool_)):
        return number(x, digits)
    return str(x)


def interval(detail: Mapping[str, Any]) -> str:
    """A record's interval ``[low, high]``; ``—`` when it has none (or its ends are missing)."""
    low, high = detail.get("ci_low"), detail.get("ci_high")
    if low is None and high is None:
        return MISSING
    low_text, high_text = number(low), number(high)
    if low_text == MISSING and high_text == MISSING:
        return MISSING
    return f"[{low_text}, {high_text}]"


def verdict_counts(records: list[dict[str, Any]]) -> str:
    """``5 claim records: 1 confirmed, 4 inconclusive``."""
    counts = Counter(r["verdict"] for r in records)
    parts = ", ".join(f"{n} {v}" for v, n in sorted(counts.items(), key=lambda kv: -kv[1]))
    return f"{len(records)} claim record{'s' if len(records) != 1 else ''}" + (
        f": {parts}" if parts else ""
    )


def claims_frame(records: list[dict[str, Any]]) -> pd.DataFrame:
    """One row a claim record: verdict, claim, value, its interval and the threshold, as text;
    and each record's protocol where the records do not all share one (the study's, shown above
    the table)."""
    columns = ["verdict", "claim", "value", "interval", "threshold"]
    if len({r.get("protocol") for r in records}) > 1:
        columns.append("protocol")
    rows = []
    for r in records:
        count = settings_count(r)
        rows.append(
            {
                "verdict": VERDICT_MARK.get(r["verdict"], r["verdict"]),
                "claim": r["claim"],
                "value": count or number(r["value"]),
                "interval": interval(r["detail"]),
                "threshold": f"all {number(r['threshold'])}" if count else number(r["threshold"]),
                "protocol": r.get("protocol", ""),
            }
        )
    return pd.DataFrame(rows, columns=columns)


def settings_count(record: Mapping[str, Any], confirmed: str = "confirmed") -> str:
    """A record that summarises a claim over its settings (``value`` of ``threshold`` settings
    confirmed, ``refuted_settings`` and ``inconclusive_settings`` in its detail) as text: ``2 of 6
    confirmed, 1 refuted, 3 inconclusive`` (``confirmed`` names the first count: docs/RECORD.md
    writes "settings confirmed"); ``""`` for any other record."""
    detail = record.get("detail", {})
    if "refuted_settings" not in detail or "inconclusive_settings" not in detail:
        return ""
    return (
        f"{number(record['value'])} of {number(record['threshold'])} {confirmed}, "
        f"{number(detail['refuted_settings'])} refuted, "
        f"{number(detail['inconclusive_settings'])} inconclusive"
    )


def detail_frame(record: Mapping[str, Any]) -> pd.DataFrame:
    """A claim record's numbers as a two-column table (what was computed, then its detail)."""
    detail = record["detail"]
    items = [
        ("statistic", record["statistic"]),
        ("value", number(record["value"])),
        (str(detail.get("interval", "interval")), interval(detail)),
        ("threshold", number(record["threshold"])),
    ]
    if record.get("protocol"):
        items.append(("protocol", str(record["protocol"])))
    items += [(k.replace("_", " "), value(v)) for k, v in detail.items() if k not in _SHOWN]
    return pd.DataFrame(items, columns=["", "value"])


def config_frames(rows: pd.DataFrame, columns: Iterable[str]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """A study's configuration: (the settings every row shares, as setting | value; the
    settings that vary, one row per distinct combination), values as text."""
    present = [c for c in columns if c in rows]
    config = rows[present].drop_duplicates().reset_index(drop=True)
    shared = [c for c in present if config[c].nunique(dropna=False) <= 1]
    varying = [c for c in present if c not in shared]
    same = pd.DataFrame(
        [(c, value(config[c].iloc[0], 6) if len(config) else MISSING) for c in shared],
        columns=["setting", "value"],
    )
    differ = config[varying].drop_duplicates().reset_index(drop=True)
    differ = (
        differ.apply(lambda col: col.map(lambda v: value(_scalar(v), 6))) if varying else differ
    )
    return same, differ


def provenance_frame(meta: Mapping[str, Any]) -> pd.DataFrame:
    """Where a run comes from, as item | value: scale, seeds, cells, time, inputs, commit,
    code fingerprint, hardware and package versions."""
    hardware = meta.get("hardware", {})
    versions = meta.get("versions", {})
    items = [
        ("scale", meta.get("scale")),
        ("seeds", meta.get("seeds")),
        (
            "cells",
            f"{number(meta.get('cells'))} ({number(meta.get('cells_run_now'))} run now)"
            if "cells_run_now" in meta
            else number(meta.get("cells")),
        ),
        ("executor", f"{meta.get('executor', MISSING)}, {number(meta.get('workers'))} workers"),
        (
            "time",
            f"{_seconds(meta.get('wall_seconds_this_run'))} this run, "
            f"{_seconds(meta.get('cell_wall_seconds_total'))} of cell time",
        ),
        ("learner inputs", ", ".join(meta.get("inputs", [])) or MISSING),
        ("git commit", meta.get("git_commit")),
        ("code fingerprint", meta.get("code_fingerprint")),
        (
            "hardware",
            ", ".join(
                part
                for part in (
                    hardware.get("machine"),
                    hardware.get("processor"),
                    f"{hardware['cores']} cores" if hardware.get("cores") else "",
                    f"Python {hardware['python']}" if hardware.get("python") else "",
                )
                if part
            ),
        ),
        ("packages", ", ".join(f"{k} {v}" for k, v in versions.items())),
    ]
    if meta.get("stale_cells_reused"):
        items.append(("stale cells reused", ", ".join(meta["stale_cells_reused"])))
    return pd.DataFrame([(k, value(v)) for k, v in items], columns=["", "value"])


def legend(*frames: pd.DataFrame, missing: str = MISSING_NOTE) -> str:
    """The note that says what ``∞`` and ``—`` mean, for the marks these tables hold ('' if
    none); ``missing`` is what ``—`` means there."""
    text = " ".join(" ".join(map(str, f.to_numpy().ravel())) for f in frames)
    notes = [note for mark, note in ((INFINITE, INFINITE_NOTE), (MISSING, missing)) if mark in text]
    return "; ".join(notes)


def html(frame: pd.DataFrame, left: Iterable[str] = ()) -> str:
    """A table of text as HTML: no index, text columns ``left`` aligned left, numbers right."""
    styler = frame.style.hide(axis="index")
    left = [c for c in left if c in frame]
    if left:
        styler = styler.set_properties(subset=left, **{"text-align": "left"})
        styler = styler.set_table_styles(
            [
                {"selector": f"th.col{frame.columns.get_loc(c)}", "props": "text-align: left"}
                for c in left
            ],
            overwrite=False,
        )
    return styler.to_html()


def _scalar(v: Any) -> Any:
    return v.item() if isinstance(v, np.generic) else v


def _seconds(x: Any) -> str:
    if x is None or not math.isfinite(float(x)):
        return MISSING
    x = float(x)
    if x < 120:
        return f"{number(x)} s"
    if x < 7200:
        return f"{x / 60:.1f} min"
    return f"{x / 3600:.1f} h"
