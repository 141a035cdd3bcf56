"""The record's policy (``policy.toml``): its studies, seeds, size limit and the tolerance a
rerun cell is compared to, as data that the study runner's ``all``, the tests, ``.gitignore``'s
allow-list and the pages read."""

from __future__ import annotations

import functools
import sys
from dataclasses import dataclass
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: the policy file, in the record's package (``suite.record``)
POLICY = Path(__file__).resolve().parents[1] / "record" / "policy.toml"


@dataclass(frozen=True)
class Policy:
    """What the committed record holds and what it must be."""

    studies: tuple[str, ...]
    kept: tuple[str, ...]
    min_seeds: int
    size_limit_mib: float
    float_tolerance: float
    timing_columns: tuple[str, ...]

    @property
    def size_limit(self) -> int:
        """The size limit in bytes."""
        return int(self.size_limit_mib * 2**20)


@functools.cache
def policy(path: Path = POLICY) -> Policy:
    """The record's policy, read from ``path``; ValueError naming the file and the key."""
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
        return Policy(
            studies=tuple(str(s) for s in data["studies"]),
            kept=tuple(str(s) for s in data.get("kept", [])),
            min_seeds=int(data["min_seeds"]),
            size_limit_mib=float(data["size_limit_mib"]),
            float_tolerance=float(data["float_tolerance"]),
            timing_columns=tuple(str(c) for c in data["timing_columns"]),
        )
    except (OSError, tomllib.TOMLDecodeError, KeyError, TypeError, ValueError) as err:
        raise ValueError(f"{path}: not a whole record policy: {err!r}") from err
