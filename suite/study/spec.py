"""Study specs (``NAME.toml``) and their expansion into cells.

A spec is looked up in ``./studies/`` of the current folder first (a user's own study, or a
changed copy of a shipped one), then among the specs shipped with the package (``suite/studies/``);
``--studies FOLDER`` looks in that folder only.

A spec names its ``kind`` (how a cell runs), its ``check`` (which claim test of
``suite.study.claims`` its rows get), a base ``[world]`` (EnvConfig fields), two scales, ``[paper]``
and ``[quick]``, each a table of sweep axes, ``[hyperparameters.METHOD]`` tables of keyword
arguments for a learner, and ``[variants.METHOD]`` tables of named variants of a learner
(``NAME = { option = value }`` over its hyperparameters; ``meanfield = { zeroed = true }`` sets
its ``MeanFieldConfig``), each trained and evaluated beside the learner itself, its cells and rows
carrying ``variant`` (an ablation). The sweep axes: ``obs_mode``, a list (the paper's input and
ours side by side); ``inputs``, a table of learner → list, which gives a learner its own inputs
instead; ``robots``; ``budget_pct`` and ``budget``; ``lengthscale``, a list of kernel
lengthscales, and ``grid``, a list of square grid sides, which vary the world one at a time
around ``[world]``, as ``budget_pct`` and ``budget`` do; and ``transfer_from``, robot counts of
the sweep whose learners are also evaluated with every other robot count of it (their cells carry
``transfer_to``, their rows ``train_robots``). A cell is one run: a full EnvConfig, a
method, its full resolved hyperparameters (learners), a seed and what to do; its key is a hash of
all of it, so a finished cell is recognised whatever else changes in the sweep, and changing one
hyperparameter reruns that learner's cells only.
"""

from __future__ import annotations

import hashlib
import json
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from suite.env import EnvConfig
from suite.env.config import LENGTHSCALE_RANGE, OBS_MODES, require_int
from suite.meanfield import MeanFieldConfig
from suite.methods import METHODS

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: the specs shipped with the package (package data)
STUDIES_DIR = Path(__file__).resolve().parents[1] / "studies"
#: where a user's own specs are looked up first, relative to the current folder
LOCAL_STUDIES = Path("studies")
KINDS = ("evaluate", "convergence", "scaling")
#: the claim checks of ``suite.study.claims`` a spec can name with ``check = "..."``
CHECKS = (
    "uncertainty",
    "scaling",
    "convergence",
    "comparison",
    "distribution",
    "objectives",
    "sensitivity",
    "ablation",
    "transfer",
)
TOP_KEYS = {
    "kind",
    "check",
    "figure",
    "claim",
    "record",
    "deviations",
    "world",
    "paper",
    "quick",
    "hyperparameters",
    "variants",
}
SCALE_KEYS = {
    "seeds",
    "episodes",
    "methods",
    "robots",
    "budget_pct",
    "budget",
    "obs_mode",
    "inputs",
    "train_episodes",
    "train_timesteps",
    "stages",
    "warmup_episodes",
    "timed_episodes",
    "lengthscale",
    "grid",
    "transfer_from",
}
#: what a study name may be: it becomes a folder and a file name
NAME = re.compile(r"[A-Za-z0-9_]+")
#: the counts of a sweep, each an integer ≥ 1
COUNT_KEYS = (
    "seeds",
    "episodes",
    "train_episodes",
    "train_timesteps",
    "warmup_episodes",
    "timed_episodes",
)
#: seeds below which a paper-scale run warns (intervals over fewer seeds are very wide)
MIN_PAPER_SEEDS = 5


@dataclass(frozen=True)
class StudySpec:
    """A parsed, validated study spec."""

    name: str
    kind: str
    check: str
    figure: str
    claim: str
    world: dict[str, Any]
    scales: dict[str, dict[str, Any]]
    path: Path
    hyperparameters: dict[str, dict[str, Any]] = field(default_factory=dict)
    #: part of the committed record, run by ``all`` (``record = false``: a side study)
    record: bool = True
    #: where this study departs from the paper (stated in its report)
    deviations: tuple[str, ...] = ()
    #: learner → variant name → hyperparameters over the learner's in this study
    variants: dict[str, dict[str, dict[str, Any]]] = field(default_factory=dict)

    def scale(self, quick: bool) -> dict[str, Any]:
        return self.scales["quick" if quick else "paper"]

    def warnings(self, quick: bool, seeds: int | None = None) -> list[str]:
        """What a reader of this run's numbers must be told (fewer than 5 seeds at paper scale)."""
        n = int(seeds if seeds is not None else self.scale(quick).get("seeds", 1))
        if not quick and n < MIN_PAPER_SEEDS:
            return [
                f"{self.name}: {n} seed{'s' if n != 1 else ''} at paper scale (fewer than "
                f"{MIN_PAPER_SEEDS}): intervals over seeds are wide and most verdicts will be "
                "inconclusive"
            ]
        return []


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


def available_studies(directory: Path | None = None) -> list[str]:
    """Names of the studies with a spec file (see ``study_dirs``)."""
    return sorted({p.stem for folder in study_dirs(directory) for p in folder.glob("*.toml")})


def record_studies(directory: Path | None = None) -> list[str]:
    """What ``all`` runs: the studies of the record (``record`` not false), in the order of their
    paper figures (Fig. 2 to Fig. 6), then by name."""
    specs = [load_spec(name, directory) for name in available_studies(directory)]
    numbers = [re.findall(r"\d+", spec.figure) for spec in specs]
    order = sorted(
        (int(n[0]) if n else 99, spec.name) for spec, n in zip(specs, numbers) if spec.record
    )
    return [name for _, name in order]


def _as_list(value: Any) -> list[Any]:
    return list(value) if isinstance(value, (list, tuple)) else [value]


def load_spec(name: str, directory: Path | None = None) -> StudySpec:
    """Read and validate ``NAME.toml`` (found as ``study_dirs`` says); ValueError naming what is
    wrong."""
    if not isinstance(name, str) or not NAME.fullmatch(name):
        raise ValueError(
            f"study must be a name of letters, digits and underscores (a spec in the studies "
            f"folder, one of {available_studies(directory)}) or 'all', got {name!r}"
        )
    path = spec_path(name, directory)
    if path is None:
        raise ValueError(
            f"study must be one of {available_studies(directory)} or 'all', got {name!r}"
        )
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as err:
        raise ValueError(f"{path}: not valid TOML ({err})") from None
    unknown_top = set(data) - TOP_KEYS
    if unknown_top:
        raise ValueError(
            f"{path.name}: unknown keys {sorted(unknown_top)}; allowed: {sorted(TOP_KEYS)}"
        )
    kind = data.get("kind")
    if kind not in KINDS:
        raise ValueError(f"{path.name}: kind must be one of {KINDS}, got {kind!r}")
    check = data.get("check")
    if check not in CHECKS:
        raise ValueError(f"{path.name}: check must be one of {CHECKS}, got {check!r}")
    world = dict(data.get("world", {}))
    try:
        EnvConfig(**world)  # validates the base world
    except TypeError as err:
        raise ValueError(f"{path.name}: [world] {err}") from None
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
        for mode in _as_list(table.get("obs_mode", [])):
            if mode not in OBS_MODES:
                raise ValueError(
                    f"{path.name}: [{scale}] obs_mode must be a list of {OBS_MODES}, got {mode!r}"
                )
        _check_inputs(f"{path.name}: [{scale}]", table)
        for key in COUNT_KEYS:
            if key in table:
                _require_count(f"{path.name}: [{scale}] {key}", table[key])
        for key in ("robots", "stages", "budget"):
            for value in _as_list(table.get(key, [])):
                _require_count(f"{path.name}: [{scale}] {key}", value, each=True)
        for value in _as_list(table.get("budget_pct", [])):
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not 0 < value <= 100
            ):
                raise ValueError(
                    f"{path.name}: [{scale}] budget_pct must be numbers in (0, 100], got {value!r}"
                )
        low, high = LENGTHSCALE_RANGE
        for value in _as_list(table.get("lengthscale", [])):
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not low <= value <= high
            ):
                raise ValueError(
                    f"{path.name}: [{scale}] lengthscale must be a list of numbers in "
                    f"[{low:g}, {high:g}], got {value!r}"
                )
        for value in _as_list(table.get("grid", [])):
            if isinstance(value, bool) or not isinstance(value, int) or value < 2:
                raise ValueError(
                    f"{path.name}: [{scale}] grid must be a list of integers ≥ 2 (the side of a "
                    f"square grid), got {value!r}"
                )
        robots = _as_list(table.get("robots", [world.get("n_robots", EnvConfig().n_robots)]))
        for value in _as_list(table.get("transfer_from", [])):
            if isinstance(value, bool) or value not in robots:
                raise ValueError(
                    f"{path.name}: [{scale}] transfer_from must be a list of robot counts of the "
                    f"sweep's robots {robots}, got {value!r}"
                )
        if "stages" in table:
            learners = [m for m in table.get("methods", []) if METHODS[m].learns]
            if not learners:
                raise ValueError(
                    f"{path.name}: [{scale}] stages (checkpoints of each learner's training run) "
                    "need a learner among the methods"
                )
        scales[scale] = table
    record = data.get("record", True)
    if not isinstance(record, bool):
        raise ValueError(f"{path.name}: record must be true or false, got {record!r}")
    deviations = data.get("deviations", [])
    if not isinstance(deviations, list) or not all(
        isinstance(d, str) and d.strip() for d in deviations
    ):
        raise ValueError(
            f"{path.name}: deviations must be a list of non-empty strings, got {deviations!r}"
        )
    hyper = dict(data.get("hyperparameters", {}))
    for method, params in hyper.items():
        if method not in METHODS or not METHODS[method].learns:
            learners = sorted(m for m, c in METHODS.items() if c.learns)
            raise ValueError(
                f"{path.name}: [hyperparameters.{method}]: method must be a learner, one of {learners}"
            )
        allowed = getattr(METHODS[method], "hyperparameters", {})
        if not isinstance(params, dict) or set(params) - set(allowed):
            bad = sorted(set(params) - set(allowed)) if isinstance(params, dict) else params
            raise ValueError(
                f"{path.name}: [hyperparameters.{method}] has unknown keys {bad}; "
                f"allowed: {sorted(allowed)}"
            )
    variants = _check_variants(path.name, data.get("variants", {}), hyper)
    return StudySpec(
        name=name,
        kind=kind,
        check=check,
        figure=str(data.get("figure", "")),
        claim=str(data.get("claim", "")),
        world=world,
        scales=scales,
        path=path,
        hyperparameters=hyper,
        record=record,
        deviations=tuple(deviations),
        variants=variants,
    )


def _check_variants(
    where: str, table: Any, hyper: dict[str, dict[str, Any]]
) -> dict[str, dict[str, dict[str, Any]]]:
    """``[variants.METHOD]``: a learner → a table of variant name → its hyperparameters (options
    of that learner), each name letters, digits and underscores."""
    if not isinstance(table, dict):
        raise ValueError(f"{where}: variants must be tables [variants.METHOD], got {table!r}")
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for method, named in table.items():
        if method not in METHODS or not METHODS[method].learns:
            learners = sorted(m for m, c in METHODS.items() if c.learns)
            raise ValueError(
                f"{where}: [variants.{method}]: method must be a learner, one of {learners}"
            )
        if not isinstance(named, dict) or not named:
            raise ValueError(
                f"{where}: [variants.{method}] must be a non-empty table of NAME = {{ option = "
                f"value }}, got {named!r}"
            )
        allowed = [*getattr(METHODS[method], "hyperparameters", {}), "meanfield"]
        for name, params in named.items():
            if not NAME.fullmatch(name):
                raise ValueError(
                    f"{where}: [variants.{method}] variant name must be letters, digits and "
                    f"underscores, got {name!r}"
                )
            if not isinstance(params, dict) or not params or set(params) - set(allowed):
                bad = sorted(set(params) - set(allowed)) if isinstance(params, dict) else params
                raise ValueError(
                    f"{where}: [variants.{method}] {name} must be a non-empty table of options "
                    f"of {method!r}; unknown: {bad}; allowed: {sorted(allowed)}"
                )
            if "meanfield" in params:
                try:
                    MeanFieldConfig.from_dict(dict(params["meanfield"]))
                except (TypeError, ValueError) as err:
                    raise ValueError(
                        f"{where}: [variants.{method}] {name}: meanfield: {err}"
                    ) from None
        out[method] = {name: dict(params) for name, params in named.items()}
    return out


def _check_inputs(where: str, table: dict[str, Any]) -> None:
    """``inputs``: a table of learner (one of the scale's methods) → a non-empty list of
    ``OBS_MODES``."""
    inputs = table.get("inputs", {})
    if not isinstance(inputs, dict):
        raise ValueError(
            f"{where} inputs must be a table of learner → list of inputs, got {inputs!r}"
        )
    methods = table.get("methods", [])
    swept = _as_list(table.get("obs_mode", []))
    for method in methods:  # a learner that trains on some inputs only must get those
        allowed = METHODS[method].obs_modes
        own = inputs.get(method, swept)
        if allowed is not None and set(own) - set(allowed):
            raise ValueError(
                f"{where} {method!r} trains on obs_mode in {list(allowed)} only; give it "
                f'inputs = {{ {method} = ["{allowed[0]}"] }}, got {own!r}'
            )
    for method, modes in inputs.items():
        if method not in methods or not METHODS[method].learns:
            learners = [m for m in methods if METHODS[m].learns]
            raise ValueError(
                f"{where} inputs: {method!r} must be a learner among the methods, one of {learners}"
            )
        if (
            not isinstance(modes, list)
            or not modes
            or any(m not in OBS_MODES for m in modes)
            or len(set(modes)) != len(modes)
        ):
            raise ValueError(
                f"{where} inputs.{method} must be a non-empty list of distinct inputs from "
                f"{OBS_MODES}, got {modes!r}"
            )


def _require_count(name: str, value: Any, each: bool = False) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        what = "a list of integers ≥ 1" if each else "an integer ≥ 1"
        raise ValueError(f"{name} must be {what}, got {value!r}")


def cell_key(cell: dict[str, Any]) -> str:
    """A stable hash of a cell's full configuration."""
    return hashlib.sha256(json.dumps(cell, sort_keys=True).encode()).hexdigest()[:16]


def resolved_hyperparameters(spec: StudySpec, method: str) -> dict[str, Any]:
    """A learner's full hyperparameters in this study: its defaults with the spec's overrides."""
    defaults = dict(getattr(METHODS[method], "hyperparameters", {}))
    return {**defaults, **spec.hyperparameters.get(method, {})}


def _settings(spec: StudySpec, scale: dict[str, Any]) -> list[dict[str, Any]]:
    """The budget settings: each ``budget_pct`` (a team budget) and each ``budget`` (moves per
    robot), or the base world's budget when neither is swept."""
    out: list[dict[str, Any]] = []
    for pct in _as_list(scale.get("budget_pct", [])):
        out.append({"budget_pct": float(pct), "budget": None})
    for moves in _as_list(scale.get("budget", [])):
        if isinstance(moves, bool) or not isinstance(moves, int):
            raise ValueError(f"budget must be a list of integers ≥ 1, got {moves!r}")
        out.append({"budget": int(moves), "budget_pct": None})
    return out or [{}]


def _variations(spec: StudySpec, scale: dict[str, Any]) -> list[dict[str, Any]]:
    """The world variations, one factor at a time around ``[world]``: each ``lengthscale`` at
    the base grid, then each ``grid`` side (a square grid) at the base lengthscale, a world in
    both lists once; ``[{}]`` (the base world) when neither is swept."""
    base = EnvConfig(**spec.world)
    worlds = [(float(v), base.height, base.width) for v in _as_list(scale.get("lengthscale", []))]
    worlds += [(base.lengthscale, int(s), int(s)) for s in _as_list(scale.get("grid", []))]
    return [
        {"lengthscale": ell, "height": h, "width": w} for ell, h, w in dict.fromkeys(worlds)
    ] or [{}]


def expand(spec: StudySpec, quick: bool, seeds: int | None = None) -> list[dict[str, Any]]:
    """The cells of a study at one scale (``seeds`` overrides the spec's seed count).

    Learners get one cell per ``obs_mode`` of the sweep (the paper's input and ours side by side),
    or per input of their own ``inputs`` entry; heuristics, which read no observation, one cell at
    the first ``obs_mode``.
    """
    scale = spec.scale(quick)
    n_seeds = seeds if seeds is not None else scale.get("seeds", 1)
    require_int("seeds", n_seeds, 1)
    robots = _as_list(scale.get("robots", [spec.world.get("n_robots", EnvConfig().n_robots)]))
    modes = _as_list(scale.get("obs_mode", [spec.world.get("obs_mode", EnvConfig().obs_mode)]))
    inputs = {m: list(v) for m, v in scale.get("inputs", {}).items()}
    swept = list(modes)  # every learner's inputs, but those with their own
    modes = swept + [m for own in inputs.values() for m in own if m not in swept]
    cells = []
    for variation in _variations(spec, scale):
        cells += _expand_world(
            spec, scale, {**spec.world, **variation}, robots, modes, n_seeds, inputs, swept
        )
    return cells


def _expand_world(
    spec: StudySpec,
    scale: dict[str, Any],
    base: dict[str, Any],
    robots: list[Any],
    modes: list[str],
    n_seeds: int,
    inputs: dict[str, list[str]],
    swept: list[str],
) -> list[dict[str, Any]]:
    cells = []
    for n in robots:
        for setting in _settings(spec, scale):
            worlds = []
            for mode in modes:
                world = dict(base, n_robots=n, obs_mode=mode, **setting)
                try:
                    worlds.append(EnvConfig(**world))  # validates every expanded world
                except TypeError as err:
                    raise ValueError(f"{spec.path.name}: {err}") from None
            for seed in range(int(n_seeds)):
                for config in worlds:
                    cells += _cells_of(
                        spec, scale, config, seed, config is worlds[0], inputs, swept
                    )
    return cells


def _cells_of(
    spec: StudySpec,
    scale: dict[str, Any],
    config: EnvConfig,
    seed: int,
    first: bool,
    inputs: dict[str, list[str]] | None = None,
    swept: list[str] | None = None,
) -> list[dict[str, Any]]:
    base = {"study": spec.name, "kind": spec.kind, "world": config.to_dict(), "seed": seed}
    if spec.kind in ("scaling", "convergence"):  # one MF-LSTM-DQN run per cell
        run: dict[str, Any] = {
            "method": "mf_lstm_dqn",
            "hyperparameters": resolved_hyperparameters(spec, "mf_lstm_dqn"),
        }
        if spec.kind == "scaling":
            run["warmup_episodes"] = int(scale.get("warmup_episodes", 32))
            run["timed_episodes"] = int(scale.get("timed_episodes", 64))
        else:
            run["train_episodes"] = int(scale["train_episodes"])
        return [base | run]
    cells = []
    for method in scale.get("methods", []):
        learns = METHODS[method].learns
        if not learns and not first:
            continue  # a heuristic reads no observation: one cell, whatever the input
        if learns:
            own = (inputs or {}).get(method, swept)
            if own is not None and config.obs_mode not in own:
                continue  # an input of another learner's own ``inputs``
        cell = base | {"method": method, "episodes": int(scale.get("episodes", 10))}
        cell["train"] = _training(scale, method) if learns else None
        if learns:
            hyper = resolved_hyperparameters(spec, method)
            cell["hyperparameters"] = hyper
            if config.n_robots in _as_list(scale.get("transfer_from", [])):
                sweep = sorted(int(m) for m in _as_list(scale.get("robots", [config.n_robots])))
                cell["transfer_to"] = [m for m in sweep if m != config.n_robots]
        cells.append(cell)
        for name, params in spec.variants.get(method, {}).items() if learns else ():
            options = {k: v for k, v in params.items() if k != "meanfield"}
            variant = cell | {"hyperparameters": {**hyper, **options}, "variant": name}
            if "meanfield" in params:
                variant["meanfield"] = MeanFieldConfig.from_dict(params["meanfield"]).to_dict()
            cells.append(variant)
    return cells


def _training(scale: dict[str, Any], method: str) -> dict[str, Any]:
    """How a learner's cell trains: episodes or robot-steps, and any checkpoints evaluated."""
    if "stages" in scale:  # the uncertainty study: checkpoints of one training run
        stages = sorted({int(e) for e in _as_list(scale["stages"])})
        if stages[0] < 1:
            raise ValueError(f"stages must be integers ≥ 1, got {scale['stages']!r}")
        return {"episodes": stages[-1], "checkpoints": stages}
    if method == "mf_lstm_dqn" or "train_timesteps" not in scale:
        return {"episodes": int(scale.get("train_episodes", 200))}
    return {"timesteps": int(scale["train_timesteps"])}
