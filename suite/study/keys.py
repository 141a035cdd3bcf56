"""A cell's key: a stable hash of what it computes, its settings without their defaults.

A cell is a dict of settings (``suite.study.spec.expand``), every default resolved: its ``world``
holds every ``EnvConfig`` field, its ``hyperparameters`` every option of its learner, its
``meanfield`` every ``MeanFieldConfig`` option. The key hashes ``minimal(cell)``, the settings
with every value at its default left out (those three tables key by key), with ``SCHEMA``. So a
new ``EnvConfig`` field, a new learner option or a new cell setting with a default keeps every
key. What a default *was* when a cell ran is kept in the store beside the key (the whole cell):
the store reuses a cell only if every setting it recorded equals today's resolved value, so a
changed default reruns the cells that used it.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

#: changes when the way keys are computed changes (so an old key never matches by chance)
SCHEMA = 2
#: the settings that are tables of their own defaults, compared key by key
NESTED = ("world", "hyperparameters", "meanfield")


def options_of(cell: dict[str, Any]) -> str:
    """The learner whose options a cell's ``hyperparameters`` holds: its method's, or in a
    protocol cell the study's ``learner`` (SSPG explores with the learner's schedule)."""
    return str(cell.get("learner") or cell.get("method", "mf_lstm_dqn"))


def defaults_of(cell: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The defaults of a cell's tables: every ``EnvConfig`` field, the options of its learner
    (``Learner.hyperparameters``; none for a method that does not learn) and every
    ``MeanFieldConfig`` option, as plain JSON types."""
    from suite.env import EnvConfig
    from suite.meanfield import MeanFieldConfig
    from suite.methods import METHODS

    cls = METHODS.get(options_of(cell))
    out = {
        "world": EnvConfig().to_dict(),
        "hyperparameters": dict(getattr(cls, "hyperparameters", {}) or {}),
        "meanfield": MeanFieldConfig().to_dict(),
    }
    return json.loads(json.dumps(out))


def minimal(cell: dict[str, Any], defaults: dict[str, dict[str, Any]] | None = None) -> dict:
    """``cell`` without the values of its tables (``NESTED``) equal to their defaults, and
    without a table that then holds nothing."""
    defaults = defaults_of(cell) if defaults is None else defaults
    out: dict[str, Any] = {}
    for name, value in cell.items():
        if name in NESTED and isinstance(value, dict):
            base = defaults.get(name, {})
            kept = {k: v for k, v in value.items() if k not in base or base[k] != v}
            if kept:
                out[name] = kept
        else:
            out[name] = value
    return out


def settings_key(settings: dict[str, Any]) -> str:
    """The key of a cell whose settings without defaults are ``settings``."""
    text = json.dumps({"schema": SCHEMA, **settings}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def cell_key(cell: dict[str, Any]) -> str:
    """A stable hash (16 hex digits) of a cell's settings without their defaults."""
    return settings_key(minimal(json.loads(json.dumps(cell))))


def holds(today: Any, recorded: Any) -> bool:
    """Whether every setting ``recorded`` (a stored cell) has today's value in ``today`` (the
    cell as today's code resolves it): settings added since, with their defaults, may be new."""
    if isinstance(recorded, dict) and isinstance(today, dict):
        return all(k in today and holds(today[k], v) for k, v in recorded.items())
    return bool(today == recorded)
