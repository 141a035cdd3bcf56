"""A cell's key: a stable hash of its full configuration (what the cell store files it under)."""

from __future__ import annotations

import hashlib
import json
from typing import Any


def cell_key(cell: dict[str, Any]) -> str:
    """A stable hash (16 hex digits) of a cell's full configuration."""
    return hashlib.sha256(json.dumps(cell, sort_keys=True).encode()).hexdigest()[:16]
