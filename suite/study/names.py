"""Where study specs are found and what they are called, without reading one: light enough for
``python -m suite.study --help`` to list the studies without importing the learners."""

from __future__ import annotations

import re
import sys
from pathlib import Path

#: the specs shipped with the package (package data)
STUDIES_DIR = Path(__file__).resolve().parents[1] / "studies"
#: where a user's own specs are looked up first, relative to the current folder
LOCAL_STUDIES = Path("studies")
#: what a study name may be: it becomes a folder and a file name
NAME = re.compile(r"[A-Za-z0-9_]+")


def study_dirs(directory: Path | None = None) -> list[Path]:
    """The folders a spec is looked up in, first match wins: ``directory`` alone if given, else
    ``./studies`` of the current folder and then the shipped specs."""
    if directory is not None:
        return [Path(directory)]
    return [Path.cwd() / LOCAL_STUDIES, STUDIES_DIR]


def spec_path(name: str, directory: Path | None = None) -> Path | None:
    """The file of study ``name`` (see ``study_dirs``), or None if there is none."""
    for folder in study_dirs(directory):
        if (folder / f"{name}.toml").is_file():
            return folder / f"{name}.toml"
    return None


#: the left-out specs already named in this process (each is named once per command)
_SAID: set[str] = set()


def _left_out(why: str) -> None:
    """A spec that listing cannot use: named on stderr in one line, once per process (one
    command), and left out; only the spec a run asks for can stop it."""
    if why not in _SAID:
        _SAID.add(why)
        print(f"note: study spec left out: {why}", file=sys.stderr)


def available_studies(directory: Path | None = None) -> list[str]:
    """Names of the studies with a spec file (see ``study_dirs``). A file whose name is not a
    study name (letters, digits and underscores) is named in a warning and left out."""
    names = set()
    for folder in study_dirs(directory):
        for path in sorted(folder.glob("*.toml")):
            if NAME.fullmatch(path.stem):
                names.add(path.stem)
            else:
                _left_out(f"{path}: a study's name is letters, digits and underscores")
    return sorted(names)


def record_names() -> list[str]:
    """The studies of the committed record as its policy lists them (``suite/record/policy.toml``),
    those with a spec."""
    from suite.study.policy import policy

    names = set(available_studies())
    return [name for name in policy().studies if name in names]
