"""Claim checks as plugins: one module per check, one registry (``CHECKS``).

Each module holds one study's claims and figures and registers them (``register_check``); the
spec loader, ``check_claim`` and ``make_figures`` read the registry. Adding a check is one module
here and one line below (or a module of your own that calls ``register_check`` before the study
runs).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from suite.study.checks import (  # noqa: F401  (each registers its check)
    ablation,
    comparison,
    convergence,
    distribution,
    objectives,
    optimality,
    protocol,
    scaling,
    sensitivity,
    transfer,
    uncertainty,
    versus_sspg,
)
from suite.study.checks.registry import CHECKS, Check, check_of, register_check
from suite.study.figures import write_figures

__all__ = ["CHECKS", "Check", "check_claim", "check_of", "make_figures", "register_check"]


def check_claim(check: str, rows: pd.DataFrame) -> list[dict[str, Any]]:
    """The claim records of a study's rows; ``check`` is its spec's ``check``."""
    found = check_of(check)
    if rows.empty:
        return []
    return found.claims(rows)


def make_figures(check: str, rows: pd.DataFrame, out: Path) -> list[Path]:
    """Draw the figures of a study's ``check`` into ``out``, each as PNG (``suite.style.DPI``) and
    PDF; returns the PNG paths."""
    found = check_of(check)
    if rows.empty:
        return []
    return write_figures(found.figures(rows), out)
