"""Study specs (``studies/NAME.toml``) and their expansion into cells.

A spec names its ``kind`` (how a cell runs), a base ``[world]`` (EnvConfig fields) and two scales,
``[paper]`` and ``[quick]``, each a table of sweep axes. A cell is one run: a full EnvConfig, a
method, a seed and what to do; its key is a hash of all of it, so a finished cell is recognised
whatever else changes in the sweep.
"""

from __future__ import annotations

import hashlib
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from suite.env import EnvConfig
from suite.methods import METHODS

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

STUDIES_DIR = Path(__file__).resolve().parents[2] / "studies"
KINDS = ("evaluate", "convergence", "scaling")
SCALE_KEYS = {
    "seeds",
    "episodes",
    "methods",
    "robots",
    "budget_pct",
    "train_episodes",
    "train_timesteps",
    "stages",
    "warmup_episodes",
    "timed_episodes",
    "budget",
}


@dataclass(frozen=True)
class StudySpec:
    """A parsed, validated study spec."""

    name: str
    kind: str
    figure: str
    claim: str
    world: dict[str, Any]
    scales: dict[str, dict[str, Any]]
    path: Path

    def scale(self, quick: bool) -> dict[str, Any]:
        return self.scales["quick" if quick else "paper"]


def available_studies(directory: Path = STUDIES_DIR) -> list[str]:
    """Names of the studies with a spec file."""
    return sorted(p.stem for p in directory.glob("*.toml"))


def load_spec(name: str, directory: Path = STUDIES_DIR) -> StudySpec:
    """Read and validate ``studies/NAME.toml``; ValueError naming what is wrong."""
    path = directory / f"{name}.toml"
    if not path.is_file():
        raise ValueError(
            f"study must be one of {available_studies(directory)} or 'all', got {name!r}"
        )
    data = tomllib.loads(path.read_text())
    kind = data.get("kind")
    if kind not in KINDS:
        raise ValueError(f"{path.name}: kind must be one of {KINDS}, got {kind!r}")
    world = dict(data.get("world", {}))
    EnvConfig(**{k: v for k, v in world.items()})  # validates the base world
    scales = {}
    for scale in ("paper", "quick"):
        table = dict(data.get(scale, {}))
        unknown = set(table) - SCALE_KEYS
        if unknown:
            raise ValueError(
                f"{path.name}: [{scale}] has unknown keys {sorted(unknown)}; allowed: {sorted(SCALE_KEYS)}"
            )
        for method in table.get("methods", []):
            if method not in METHODS:
                raise ValueError(
                    f"{path.name}: [{scale}] method must be one of {sorted(METHODS)}, got {method!r}"
                )
        scales[scale] = table
    return StudySpec(
        name=name,
        kind=kind,
        figure=str(data.get("figure", "")),
        claim=str(data.get("claim", "")),
        world=world,
        scales=scales,
        path=path,
    )


def cell_key(cell: dict[str, Any]) -> str:
    """A stable hash of a cell's full configuration."""
    return hashlib.sha256(json.dumps(cell, sort_keys=True).encode()).hexdigest()[:16]


def expand(spec: StudySpec, quick: bool, seeds: int | None = None) -> list[dict[str, Any]]:
    """The cells of a study at one scale (``seeds`` overrides the spec's seed count)."""
    scale = spec.scale(quick)
    n_seeds = int(seeds if seeds is not None else scale.get("seeds", 1))
    if n_seeds < 1:
        raise ValueError(f"seeds must be an integer ≥ 1, got {n_seeds}")
    robots = scale.get("robots", [spec.world.get("n_robots", EnvConfig().n_robots)])
    budgets = scale.get("budget_pct", [None])
    cells = []
    for n in robots:
        for pct in budgets:
            world = dict(spec.world, n_robots=int(n))
            if pct is not None:
                world["budget_pct"], world["budget"] = float(pct), None
            elif "budget" in scale:
                world["budget"], world["budget_pct"] = int(scale["budget"]), None
            config = EnvConfig(**world)  # validates every expanded world
            for seed in range(n_seeds):
                base = {
                    "study": spec.name,
                    "kind": spec.kind,
                    "world": config.to_dict(),
                    "seed": seed,
                }
                if spec.kind == "scaling":
                    cells.append(
                        base
                        | {
                            "method": "mf_lstm_dqn",
                            "warmup_episodes": int(scale.get("warmup_episodes", 32)),
                            "timed_episodes": int(scale.get("timed_episodes", 64)),
                        }
                    )
                elif spec.kind == "convergence":
                    cells.append(
                        base
                        | {"method": "mf_lstm_dqn", "train_episodes": int(scale["train_episodes"])}
                    )
                else:
                    for method in scale.get("methods", []):
                        for stage in _stages(scale, method):
                            cells.append(
                                base
                                | {
                                    "method": method,
                                    "episodes": int(scale.get("episodes", 10)),
                                    "train": stage,
                                }
                            )
    return cells


def _stages(scale: dict[str, Any], method: str) -> list[dict[str, Any] | None]:
    """Training settings of a method's cells: None for heuristics, one per stage for learners."""
    if not METHODS[method].learns:
        return [None]
    if "stages" in scale:  # e.g. the uncertainty study: early in training, and trained
        return [{"episodes": int(e)} for e in scale["stages"]]
    if method == "mf_lstm_dqn" or "train_timesteps" not in scale:
        return [{"episodes": int(scale.get("train_episodes", 200))}]
    return [{"timesteps": int(scale["train_timesteps"])}]
