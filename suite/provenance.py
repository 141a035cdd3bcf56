"""What made a result: package versions, the suite's git commit (and whether it had uncommitted
changes), the command line and the wall time. Written into every run's ``config.json`` and every
study's ``meta.json``."""

from __future__ import annotations

import platform
import subprocess
import sys
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any

#: the packages whose versions a result records
PACKAGES = (
    "mfis-suite",
    "numpy",
    "scipy",
    "pandas",
    "torch",
    "stable-baselines3",
    "sb3-contrib",
    "gymnasium",
    "pettingzoo",
    "seaborn",
)
#: the folder holding the ``suite`` package (a git checkout in development, site-packages when
#: installed from a wheel)
SOURCE = Path(__file__).resolve().parent.parent
#: the source checkout the suite runs from (pyproject.toml beside ``suite/``), None when installed;
#: results and reports never go there by default but under the current folder
SOURCE_ROOT = SOURCE if (SOURCE / "pyproject.toml").is_file() else None


def versions() -> dict[str, str]:
    """Python's and each of ``PACKAGES``' version ("not installed" where absent)."""
    out = {"python": platform.python_version()}
    for package in PACKAGES:
        try:
            out[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            out[package] = "not installed"
    return out


def _git(*args: str) -> str | None:
    try:
        return subprocess.run(
            ["git", "-C", str(SOURCE), *args], capture_output=True, text=True, check=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


def git_state() -> dict[str, Any]:
    """The suite's commit and whether tracked files differ from it; ``"unknown (installed
    package)"`` when the suite runs from an installed wheel (a git repository around site-packages
    is not this code's), ``"unknown"`` when its checkout is not a git repository."""
    if SOURCE_ROOT is None:
        return {"git_commit": "unknown (installed package)", "git_dirty": None}
    commit = _git("rev-parse", "HEAD")
    if commit is None:
        return {"git_commit": "unknown", "git_dirty": None}
    status = _git("status", "--porcelain", "--untracked-files=no")
    return {"git_commit": commit, "git_dirty": bool(status)}


def command_line() -> list[str]:
    """The command that started this process, as it can be rerun: ``python -m suite.train …``
    for a module of the suite run with ``-m`` (its ``sys.argv[0]`` is the module's file)."""
    if not sys.argv:
        return []
    first = Path(sys.argv[0])
    package = Path(__file__).resolve().parent
    try:
        inside = first.resolve().relative_to(package.parent)
        if first.suffix != ".py" or inside.parts[0] != package.name or not first.is_file():
            raise ValueError(first)
    except (OSError, ValueError):
        return [first.name, *sys.argv[1:]]
    module = ".".join(inside.with_suffix("").parts).removesuffix(".__main__")
    return ["python", "-m", module, *sys.argv[1:]]


def now() -> str:
    """The current UTC time, ISO 8601 to the second."""
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def provenance(started: str, wall_seconds: float) -> dict[str, Any]:
    """The provenance record of a run that started at ``started`` and took ``wall_seconds``."""
    return {
        "versions": versions(),
        **git_state(),
        "command": command_line(),
        "started": started,
        "wall_seconds": round(float(wall_seconds), 3),
    }
