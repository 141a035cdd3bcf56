"""Studies: one spec per paper figure, run as resumable sweeps of cells.

The names below load on first use, so that importing one part of the package (the report, the
tables) does not import the learners.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "run_study": "suite.study.runner",
    "StudySpec": "suite.study.spec",
    "available_studies": "suite.study.spec",
    "cell_key": "suite.study.keys",
    "expand": "suite.study.spec",
    "load_spec": "suite.study.spec",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'suite.study' has no attribute {name!r}")
    return getattr(importlib.import_module(_EXPORTS[name]), name)
