"""Studies: one spec per paper figure, run as resumable sweeps of cells."""

from suite.study.runner import run_study
from suite.study.spec import StudySpec, available_studies, cell_key, expand, load_spec

__all__ = ["StudySpec", "available_studies", "cell_key", "expand", "load_spec", "run_study"]
