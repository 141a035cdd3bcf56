"""The registry of claim checks: what a spec's ``check = "..."`` can name.

A check is one module of ``suite.study.checks`` holding a study's claims and figures, registered
with ``register_check``: ``claims(rows)`` returns the records of ``claims.json``, ``figures(rows)``
the figures drawn from the rows (each a matplotlib figure and its file name), ``tables(rows)``
optional tables for the report, and ``kinds`` the spec kinds whose rows it reads.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import pandas as pd

#: a check's figures: (matplotlib figure, file name without suffix)
Drawn = list[tuple[Any, str]]


@dataclass(frozen=True)
class Check:
    """One claim check: its name, the spec kinds it reads, its claims, figures and tables."""

    name: str
    #: the spec kinds (how cells run: ``evaluate``, ``convergence``, ``scaling``) whose rows it reads
    kinds: tuple[str, ...]
    #: rows → the claim records of ``claims.json`` (``suite.study.claims.record``)
    claims: Callable[[pd.DataFrame], list[dict[str, Any]]]
    #: rows → the figures, each (figure, file name)
    figures: Callable[[pd.DataFrame], Drawn]
    #: rows → (title, table) pairs the report shows after the claims (none by default)
    tables: Callable[[pd.DataFrame], list[tuple[str, pd.DataFrame]]] | None = None


#: every registered check, by name
CHECKS: dict[str, Check] = {}


def register_check(check: Check) -> Check:
    """Add a check to ``CHECKS`` (a name may be registered once)."""
    if check.name in CHECKS and CHECKS[check.name] is not check:
        raise ValueError(f"check {check.name!r} is already registered")
    CHECKS[check.name] = check
    return check


def check_of(name: str) -> Check:
    """The registered check ``name``; ValueError naming the checks if it is not one."""
    if name not in CHECKS:
        raise ValueError(f"check must be one of {tuple(CHECKS)}, got {name!r}")
    return CHECKS[name]
