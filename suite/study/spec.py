"""Study specs (``NAME.toml``), parsed into typed dataclasses, and their expansion into cells.

A spec is looked up in ``./studies/`` of the current folder first (a user's own study, or a
changed copy of a shipped one), then among the specs shipped with the package (``suite/studies/``);
``--studies FOLDER`` looks in that folder only.

A spec names its ``kind`` (how a cell runs), its ``check`` (which claim check of
``suite.study.checks`` its rows get), a base ``[world]`` (EnvConfig fields), two scales, ``[paper]``
and ``[quick]``, each a table of sweep axes (``Scale``: every key, its type and default),
``[hyperparameters.METHOD]`` tables of keyword arguments for a learner, and ``[variants.METHOD]``
tables of named variants of a learner (``NAME = { option = value }`` over its hyperparameters;
``meanfield = { zeroed = true }`` sets its ``MeanFieldConfig``), each trained and evaluated beside
the learner itself, its cells and rows carrying ``variant`` (an ablation). A cell is one run: a
full EnvConfig, a method, its full resolved hyperparameters (learners), a seed and what to do; its
key is a hash of all of it (``suite.study.keys``), so a finished cell is recognised whatever else
changes in the sweep, and changing one hyperparameter reruns that learner's cells only.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    StrictBool,
    StrictFloat,
    StrictInt,
    StrictStr,
    ValidationError,
    ValidationInfo,
    create_model,
    model_validator,
)

from suite.env import EnvConfig
from suite.env.config import LENGTHSCALE_RANGE, require_int
from suite.env.inputs import obs_modes
from suite.meanfield import MeanFieldConfig
from suite.methods import METHODS, learner
from suite.study.keys import cell_key
from suite.study.kinds import KINDS, kind_of, resolved_hyperparameters  # noqa: F401
from suite.study.names import (  # noqa: F401  (re-exported: where specs are found)
    _SAID,
    LOCAL_STUDIES,
    NAME,
    STUDIES_DIR,
    _left_out,
    available_studies,
    record_names,
    spec_path,
    study_dirs,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "KINDS",
    "Scale",
    "StudySpec",
    "available_studies",
    "cell_key",
    "expand",
    "load_spec",
    "record_studies",
    "resolved_hyperparameters",
]

#: the protocol study's two readings of the paper's start rule
START_RULES = ("random", "fixed")
#: seeds below which a paper-scale run warns (intervals over fewer seeds are very wide)
MIN_PAPER_SEEDS = 5


def _checked(kind: str) -> Any:
    """How a sweep key of ``Scale`` is checked before pydantic types it: the parser ``kind``
    (``_PARSERS``), whose ValueError names the file, the table, the key, what it must be and
    what it was (from the validation context's ``where``)."""

    def check(value: Any, info: ValidationInfo) -> Any:
        where = (info.context or {}).get("where", "")
        return _PARSERS[kind](f"{where} {info.field_name}".strip(), value)

    return BeforeValidator(check)


class Scale(BaseModel):
    """One scale of a study, ``[paper]`` or ``[quick]``: every key a spec may give, its type and
    its default, as a pydantic model (frozen, no other key allowed). Lists may be given as one
    value. Each key's check names the file, the table, the key, what it must be and what it was;
    the checks that tie keys together run after them (``_check``)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    seeds: Annotated[int, _checked("count")] = Field(
        1, description="seeds, each a training and evaluation seed of every cell"
    )
    episodes: Annotated[int, _checked("count")] = Field(
        10, description="evaluation episodes per cell"
    )
    methods: Annotated[tuple[str, ...], _checked("methods")] = Field(
        (), description="registered methods (``suite.methods.METHODS``)"
    )
    robots: Annotated[tuple[int, ...] | None, _checked("counts")] = Field(
        None, description="team sizes (default: the world's ``n_robots``)"
    )
    budget_pct: Annotated[tuple[float, ...], _checked("pcts")] = Field(
        (), description="team budgets in percent of the cells, (0, 100]"
    )
    budget: Annotated[tuple[int, ...], _checked("counts")] = Field(
        (), description="moves per robot (a per-robot budget)"
    )
    obs_mode: Annotated[tuple[str, ...] | None, _checked("modes")] = Field(
        None, description="the learners' inputs, swept (default: the world's ``obs_mode``)"
    )
    inputs: Annotated[dict[str, tuple[str, ...]], _checked("inputs")] = Field(
        default_factory=dict,
        description="learner → its own inputs, instead of the ``obs_mode`` sweep",
    )
    train_episodes: Annotated[int, _checked("count")] = Field(
        200,
        description="training episodes of a learner that trains in episodes (or with no "
        "train_timesteps)",
    )
    train_timesteps: Annotated[int | None, _checked("count")] = Field(
        None, description="training robot-steps of the other learners"
    )
    checkpoint_timesteps: Annotated[tuple[int, ...], _checked("counts")] = Field(
        (),
        description="robot-steps at which every learner's one training run is also evaluated; "
        "every learner, MF-LSTM-DQN included, then trains ``train_timesteps`` robot-steps",
    )
    stages: Annotated[tuple[int, ...], _checked("counts")] = Field(
        (),
        description="checkpoints (episodes) of one training run, each evaluated (the last is "
        "the budget)",
    )
    warmup_episodes: Annotated[int, _checked("count")] = Field(
        32, description="a scaling cell's episodes before timing"
    )
    timed_episodes: Annotated[int, _checked("count")] = Field(
        64, description="a scaling cell's timed episodes"
    )
    lengthscale: Annotated[tuple[float, ...], _checked("lengthscales")] = Field(
        (), description="kernel lengthscales, each at the base grid (one factor at a time)"
    )
    grid: Annotated[tuple[int, ...], _checked("grid")] = Field(
        (), description="sides of square grids, each at the base lengthscale (one factor at a time)"
    )
    start_rules: Annotated[tuple[str, ...], _checked("rules")] = Field(
        ("random",),
        description="a protocol cell's start rule: a random start for every training episode "
        "(Sec. V), or fixed start cells per seed (Fig. 4)",
    )
    symmetric_decoding: Annotated[tuple[str, ...], _checked("methods")] = Field(
        (),
        description="methods of the sweep an evaluate cell also decodes as the best plan of the "
        "8 symmetric images of each start (``suite.methods.symmetry``), beside the episode as "
        "played",
    )
    transfer_from: Annotated[tuple[int, ...], _checked("counts")] = Field(
        (),
        description="robot counts of the sweep whose learners are also evaluated with every "
        "other count",
    )

    @classmethod
    def keys(cls) -> tuple[str, ...]:
        """Every key a scale table may hold."""
        return tuple(cls.model_fields)

    @classmethod
    def parse(cls, where: str, table: Any, world: dict[str, Any]) -> Scale:
        """A scale from its TOML table; ValueError naming the key, what it must be and what it
        was (the first failing key in the order the keys are declared)."""
        if not isinstance(table, dict):
            raise ValueError(f"{where} must be a table of sweep keys, got {table!r}")
        try:
            return cls.model_validate(table, context={"where": where, "world": world})
        except ValidationError as err:
            raise _refusal(where, err, cls.keys()) from None

    @model_validator(mode="after")
    def _tied(self, info: ValidationInfo) -> Scale:
        context = info.context or {}
        self._check(context.get("where", ""), context.get("world", {}))
        return self

    def _check(self, where: str, world: dict[str, Any]) -> None:
        """What ties the keys together: each learner's inputs, transfer counts, stages."""
        swept = self.obs_mode or ()
        for method in self.methods:  # a learner that trains on some inputs only must get those
            allowed = METHODS[method].obs_modes
            own = self.inputs.get(method, swept)
            if allowed is not None and set(own) - set(allowed):
                raise ValueError(
                    f"{where} {method!r} trains on obs_mode in {list(allowed)} only; give it "
                    f'inputs = {{ {method} = ["{allowed[0]}"] }}, got {list(own)!r}'
                )
        for method in self.inputs:
            if method not in self.methods or not METHODS[method].learns:
                learners = [m for m in self.methods if METHODS[m].learns]
                raise ValueError(
                    f"{where} inputs: {method!r} must be a learner among the methods, one of "
                    f"{learners}"
                )
        robots = self.robots or (world.get("n_robots", EnvConfig().n_robots),)
        for value in self.transfer_from:
            if value not in robots:
                raise ValueError(
                    f"{where} transfer_from must be a list of robot counts of the sweep's robots "
                    f"{list(robots)}, got {value!r}"
                )
        if self.checkpoint_timesteps:
            top = self.train_timesteps
            if top is None or any(c >= top for c in self.checkpoint_timesteps):
                raise ValueError(
                    f"{where} checkpoint_timesteps must lie below train_timesteps (every "
                    f"learner's budget in robot-steps), got {list(self.checkpoint_timesteps)} "
                    f"with train_timesteps = {top}"
                )
            if self.stages:
                raise ValueError(f"{where} give stages or checkpoint_timesteps, not both")
        if self.symmetric_decoding:
            outside = [m for m in self.symmetric_decoding if m not in self.methods]
            if outside:
                raise ValueError(
                    f"{where} symmetric_decoding must list methods of the sweep "
                    f"{list(self.methods)}, got {outside}"
                )
            height = world.get("height", EnvConfig().height)
            width = world.get("width", EnvConfig().width)
            if (self.lengthscale or not self.grid) and height != width:  # grid sweeps are square
                raise ValueError(
                    f"{where} symmetric_decoding: the 8 symmetric starts need a square grid, the "
                    f"world is {height}×{width}"
                )
        if self.stages and not any(METHODS[m].learns for m in self.methods):
            raise ValueError(
                f"{where} stages (checkpoints of each learner's training run) need a learner "
                "among the methods"
            )

    def team_sizes(self, world: dict[str, Any]) -> tuple[int, ...]:
        """The swept team sizes (the world's ``n_robots`` when none is given)."""
        return self.robots or (world.get("n_robots", EnvConfig().n_robots),)

    def inputs_swept(self, world: dict[str, Any]) -> tuple[str, ...]:
        """The swept inputs (the world's ``obs_mode`` when none is given)."""
        return self.obs_mode or (world.get("obs_mode", EnvConfig().obs_mode),)


def _refusal(where: str, err: ValidationError, allowed: tuple[str, ...]) -> ValueError:
    """One line of a scale's validation error: its unknown keys with the keys allowed, else the
    first failing check's own message (which names the file, table and key)."""
    errors = err.errors()
    unknown = [str(e["loc"][0]) for e in errors if e["type"] == "extra_forbidden"]
    if unknown:
        return ValueError(f"{where} has unknown keys {sorted(unknown)}; allowed: {sorted(allowed)}")
    first = errors[0]
    cause = (first.get("ctx") or {}).get("error")
    if cause is not None:
        return ValueError(str(cause))
    key = " ".join(str(p) for p in first["loc"])
    return ValueError(f"{where} {key}: {first['msg']}, got {first.get('input')!r}")


def _listed(value: Any) -> list[Any]:
    return list(value) if isinstance(value, (list, tuple)) else [value]


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _count(where: str, value: Any) -> int:
    if not _is_int(value) or value < 1:
        raise ValueError(f"{where} must be an integer ≥ 1, got {value!r}")
    return int(value)


def _counts(where: str, value: Any) -> tuple[int, ...]:
    values = _listed(value)
    if not all(_is_int(v) and v >= 1 for v in values):
        raise ValueError(f"{where} must be a list of integers ≥ 1, got {value!r}")
    return tuple(int(v) for v in values)


def _methods(where: str, value: Any) -> tuple[str, ...]:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ValueError(
            f"{where} must be a list of method names, one of {sorted(METHODS)}, got {value!r}"
        )
    for method in value:
        if method not in METHODS:
            raise ValueError(
                f"{where.removesuffix(' methods')} method must be one of {sorted(METHODS)}, got "
                f"{method!r}"
            )
    _distinct(where, "method", value)
    return tuple(value)


def _distinct(where: str, what: str, values: list[Any]) -> None:
    """A list of a spec must not be empty nor name one entry twice (cells would be counted and
    run twice)."""
    if not values:
        raise ValueError(f"{where} must name at least one {what}, got []")
    twice = sorted({v for v in values if values.count(v) > 1}, key=str)
    if twice:
        raise ValueError(f"{where} must name each {what} once, got {twice} more than once")


def _modes(where: str, value: Any) -> tuple[str, ...]:
    values = _listed(value)
    for mode in values:
        if mode not in obs_modes():
            raise ValueError(f"{where} must be a list of {obs_modes()}, got {mode!r}")
    _distinct(where, "input", values)
    return tuple(values)


def _rules(where: str, value: Any) -> tuple[str, ...]:
    values = _listed(value)
    for rule in values:
        if rule not in START_RULES:
            raise ValueError(f"{where} must be a list of {list(START_RULES)}, got {rule!r}")
    _distinct(where, "start rule", values)
    return tuple(values)


def _pcts(where: str, value: Any) -> tuple[float, ...]:
    values = _listed(value)
    if not all(_is_number(v) and 0 < v <= 100 for v in values):
        raise ValueError(f"{where} must be numbers in (0, 100], got {value!r}")
    return tuple(float(v) for v in values)


def _lengthscales(where: str, value: Any) -> tuple[float, ...]:
    low, high = LENGTHSCALE_RANGE
    values = _listed(value)
    for v in values:
        if not _is_number(v) or not low <= v <= high:
            raise ValueError(f"{where} must be a list of numbers in [{low:g}, {high:g}], got {v!r}")
    return tuple(float(v) for v in values)


def _grid(where: str, value: Any) -> tuple[int, ...]:
    values = _listed(value)
    for v in values:
        if not _is_int(v) or v < 2:
            raise ValueError(
                f"{where} must be a list of integers ≥ 2 (the side of a square grid), got {v!r}"
            )
    return tuple(int(v) for v in values)


def _inputs(where: str, value: Any) -> dict[str, tuple[str, ...]]:
    if not isinstance(value, dict):
        raise ValueError(f"{where} must be a table of learner → list of inputs, got {value!r}")
    out = {}
    for method, modes in value.items():
        if (
            not isinstance(modes, list)
            or not modes
            or any(m not in obs_modes() for m in modes)
            or len(set(modes)) != len(modes)
        ):
            raise ValueError(
                f"{where}.{method} must be a non-empty list of distinct inputs from "
                f"{obs_modes()}, got {modes!r}"
            )
        out[method] = tuple(modes)
    return out


_PARSERS = {
    "count": _count,
    "counts": _counts,
    "methods": _methods,
    "modes": _modes,
    "pcts": _pcts,
    "lengthscales": _lengthscales,
    "grid": _grid,
    "inputs": _inputs,
    "rules": _rules,
}


@dataclass(frozen=True)
class StudySpec:
    """A parsed, validated study spec: every top-level key of the TOML, with its default."""

    name: str
    """The study's name (its file name, a folder of the results)."""
    kind: str
    """How a cell runs: ``evaluate``, ``convergence`` or ``scaling``."""
    check: str
    """The claim check its rows get (``suite.study.checks.CHECKS``)."""
    path: Path
    """The spec file."""
    world: dict[str, Any] = field(default_factory=dict)
    """The base world (``EnvConfig`` fields)."""
    scales: dict[str, Scale] = field(default_factory=dict)
    """``paper`` and ``quick``."""
    figure: str = ""
    """The paper's figure it redraws ("" for a study beyond the paper)."""
    claim: str = ""
    """The paper's claim it tests, in words."""
    hyperparameters: dict[str, dict[str, Any]] = field(default_factory=dict)
    """Learner → its options over its defaults in this study."""
    record: bool = True
    """Part of the committed record, run by ``all`` (``record = false``: a side study)."""
    deviations: tuple[str, ...] = ()
    """Where this study departs from the paper (stated in its report)."""
    variants: dict[str, dict[str, dict[str, Any]]] = field(default_factory=dict)
    """Learner → variant name → its options over the learner's in this study."""
    headline: tuple[str, ...] = ()
    """The claims (their text in ``claims.json``) the README's headline shows."""

    def scale(self, quick: bool) -> Scale:
        """The ``[quick]`` or ``[paper]`` scale; ValueError if the spec has no such table."""
        which = "quick" if quick else "paper"
        if which not in self.scales:
            hint = " (run it without --quick)" if quick else " (run it with --quick)"
            raise ValueError(f"{self.path.name} has no [{which}] table{hint}")
        return self.scales[which]

    def protocol(self, quick: bool = False, budget: bool = True, seeds: int | None = None) -> str:
        """Under which protocol this study's verdicts are reached: its start cells, how a
        learner is judged (its greedy policy at an equal budget, or the paper's best training
        episode against the baselines' matching best-of-N), and its seeds and episodes. Every
        claim of ``claims.json``, the report and the README's headline carry it. ``budget``:
        name the learners' robot-step budget where all of them share one. ``seeds``: the run's
        seed count where it overrides the spec's."""
        scale = self.scale(quick)
        kind = kind_of(self.kind)
        n = int(seeds if seeds is not None else scale.seeds)
        count = f"{n} seed{'s' if n != 1 else ''}"
        if kind.evaluates:
            count += f" × {scale.episodes} episode{'s' if scale.episodes != 1 else ''}"
        return kind.protocol(self, scale, count, budget)

    def warnings(self, quick: bool, seeds: int | None = None) -> list[str]:
        """What a reader of this run's numbers must be told (fewer than 5 seeds at paper scale)."""
        n = int(seeds if seeds is not None else self.scale(quick).seeds)
        if not quick and n < MIN_PAPER_SEEDS:
            return [
                f"{self.name}: {n} seed{'s' if n != 1 else ''} at paper scale (fewer than "
                f"{MIN_PAPER_SEEDS}): intervals over seeds are wide and most verdicts will be "
                "inconclusive"
            ]
        return []


#: the top-level keys of a spec
TOP_KEYS = {f.name for f in dataclasses.fields(StudySpec)} - {"name", "path", "scales"}
TOP_KEYS |= {"paper", "quick"}


def record_studies(directory: Path | None = None) -> list[str]:
    """What ``all`` runs: the studies of the committed record as its policy lists them
    (``suite/record/policy.toml``), those with a spec; with a ``directory`` of one's own specs,
    its studies whose ``record`` is not false, in the order of their paper figures (Fig. 2 to
    Fig. 6), then by name (a spec that cannot be read is named in a warning and left out)."""
    if directory is None:
        return record_names()
    return flagged_studies(directory)


def flagged_studies(directory: Path | None = None) -> list[str]:
    """The studies whose ``record`` is not false (see ``study_dirs``), in the order of their
    paper figures (Fig. 2 to Fig. 6), then by name. A spec that cannot be read is named in a
    warning and left out."""
    specs = []
    for name in available_studies(directory):
        try:
            specs.append(load_spec(name, directory))
        except ValueError as err:
            _left_out(str(err))
    numbers = [re.findall(r"\d+", spec.figure) for spec in specs]
    order = sorted(
        (int(n[0]) if n else 99, spec.name) for spec, n in zip(specs, numbers) if spec.record
    )
    return [name for _, name in order]


def load_spec(name: str, directory: Path | None = None) -> StudySpec:
    """Read and validate ``NAME.toml`` (found as ``study_dirs`` says); ValueError naming what is
    wrong."""
    from suite.study.checks import CHECKS  # the check modules draw: loaded when a spec is read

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
    text = path.read_text()
    if not text.strip():
        raise ValueError(
            f"{path}: the file is empty; a spec gives kind, check, figure, claim and a [paper] "
            'or [quick] table (docs/studies.md, "The spec format")'
        )
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ValueError(f"{path}: not valid TOML ({err})") from None
    where = path.name
    unknown = set(data) - TOP_KEYS
    if unknown:
        raise ValueError(f"{where}: unknown keys {sorted(unknown)}; allowed: {sorted(TOP_KEYS)}")
    kind, check = data.get("kind"), data.get("check")
    if kind not in KINDS:
        raise ValueError(f"{where}: kind must be one of {tuple(KINDS)}, got {kind!r}")
    if check not in CHECKS:
        raise ValueError(f"{where}: check must be one of {tuple(CHECKS)}, got {check!r}")
    if kind not in CHECKS[check].kinds:
        raise ValueError(
            f"{where}: check {check!r} reads the rows of kind {CHECKS[check].kinds}, got kind "
            f"{kind!r}"
        )
    world = dict(data.get("world", {}))
    try:
        EnvConfig(**world)  # validates the base world
    except (TypeError, ValueError) as err:
        raise ValueError(f"{where}: [world] {err}") from None
    given = [s for s in ("paper", "quick") if s in data]
    if not given:
        raise ValueError(f"{where}: a spec needs a [paper] or a [quick] table, or both")
    scales: dict[str, Scale] = {}
    for s in given:
        scales[s] = Scale.parse(f"{where}: [{s}]", data[s], world)
        kind_of(kind).check_keys(f"{where}: [{s}]", data[s])  # this kind's typed settings
    for which, scale in scales.items():
        kind_of(kind).check(f"{where}: [{which}]", scale)
    for key in ("figure", "claim"):
        if not isinstance(data.get(key, ""), str):
            raise ValueError(f"{where}: {key} must be a string, got {data[key]!r}")
    record = data.get("record", True)
    if not isinstance(record, bool):
        raise ValueError(f"{where}: record must be true or false, got {record!r}")
    texts = {}
    for key in ("deviations", "headline"):
        value = data.get(key, [])
        if not isinstance(value, list) or not all(isinstance(d, str) and d.strip() for d in value):
            raise ValueError(f"{where}: {key} must be a list of non-empty strings, got {value!r}")
        texts[key] = tuple(value)
    hyper = _check_hyperparameters(where, data.get("hyperparameters", {}))
    for which, scale in scales.items():  # a moved learner must be able to act for other teams
        for method in scale.methods if scale.transfer_from else ():
            if METHODS[method].learns:
                cls = learner(method)
                why = cls.moves_to_other_teams({**cls.hyperparameters, **hyper.get(method, {})})
                if why:
                    raise ValueError(
                        f"{where}: [{which}] transfer_from moves {method!r} to other team sizes, "
                        f"but {why}"
                    )
    return StudySpec(
        name=name,
        kind=kind,
        check=check,
        path=path,
        world=world,
        scales=scales,
        figure=str(data.get("figure", "")),
        claim=str(data.get("claim", "")),
        hyperparameters=hyper,
        record=record,
        deviations=texts["deviations"],
        variants=_check_variants(where, data.get("variants", {})),
        headline=texts["headline"],
    )


def _learner_names() -> list[str]:
    return sorted(m for m, c in METHODS.items() if c.learns)


def _check_hyperparameters(where: str, table: Any) -> dict[str, dict[str, Any]]:
    """``[hyperparameters.METHOD]``: a learner → its options (names among its defaults)."""
    if not isinstance(table, dict):
        raise ValueError(f"{where}: hyperparameters must be tables [hyperparameters.METHOD]")
    for method, params in table.items():
        if method not in METHODS or not METHODS[method].learns:
            raise ValueError(
                f"{where}: [hyperparameters.{method}]: method must be a learner, one of "
                f"{_learner_names()}"
            )
        allowed = getattr(METHODS[method], "hyperparameters", {})
        if not isinstance(params, dict) or set(params) - set(allowed):
            bad = sorted(set(params) - set(allowed)) if isinstance(params, dict) else params
            raise ValueError(
                f"{where}: [hyperparameters.{method}] has unknown keys {bad}; "
                f"allowed: {sorted(allowed)}"
            )
        _check_options(f"{where}: [hyperparameters.{method}]", method, params)
    return {method: dict(params) for method, params in table.items()}


#: options that are probabilities or fractions, in [0, 1]
_UNIT = {
    "gamma",
    "gae_lambda",
    "exploration_fraction",
    "exploration_initial_eps",
    "exploration_final_eps",
    "prioritized_alpha",
    "prioritized_beta0",
}
#: integer options that may be 0 (the rest of the integers are ≥ 1)
_MAY_BE_ZERO = {"learning_starts"}


def _option_rule(key: str, default: Any) -> tuple[Any, str] | None:
    """The pydantic type of a learner option, from its default's type and its range, and how a
    refusal says what it must be; None for an option of any value."""

    def within(ok: Any) -> Any:
        def check(value: Any) -> Any:
            if not ok(value):
                raise ValueError("out of range")
            return value

        return AfterValidator(check)

    if isinstance(default, bool):
        return StrictBool, "true or false"
    if isinstance(default, int):
        low = 0 if key in _MAY_BE_ZERO else 1
        # SB3's gradient_steps = -1: as many gradient steps as environment steps
        ok = lambda v: v >= low or (key == "gradient_steps" and v == -1)  # noqa: E731
        return Annotated[StrictInt, within(ok)], f"an integer ≥ {low}"
    if isinstance(default, float):
        if key in _UNIT:
            ok, what = (lambda v: 0 <= v <= 1), "a number in [0, 1]"
        elif key == "ent_coef":
            ok, what = (lambda v: v >= 0), "a number ≥ 0"
        else:
            ok, what = (lambda v: v > 0), "a number > 0"
        finite = lambda v: math.isfinite(v) and ok(v)  # noqa: E731
        return Annotated[StrictInt | StrictFloat, within(finite)], what
    if isinstance(default, str):
        return StrictStr, "a string"
    if isinstance(default, dict):
        return dict, "a table"
    return None


@functools.cache
def options_model(method: str) -> type[BaseModel]:
    """A learner's options as a pydantic model: each option typed by its default (``_option_rule``),
    no other key allowed."""
    defaults = dict(getattr(METHODS[method], "hyperparameters", {}))
    fields: dict[str, Any] = {}
    for key, default in defaults.items():
        rule = _option_rule(key, default)
        fields[key] = (rule[0] if rule else Any, None)
    return create_model(
        f"{METHODS[method].__name__}Options", __config__=ConfigDict(extra="forbid"), **fields
    )


def _check_options(where: str, method: str, params: dict[str, Any]) -> None:
    """A learner's options (known keys) against their types and ranges, before any cell runs:
    ValueError naming the option, what it must be and what it was (the first that fails)."""
    try:
        options_model(method).model_validate(params)
    except ValidationError as err:
        key = str(err.errors()[0]["loc"][0])
        defaults = getattr(METHODS[method], "hyperparameters", {})
        default, value = defaults.get(key), params.get(key)
        rule = _option_rule(key, default)
        what = rule[1] if rule else "one of its options"
        finite = _is_number(value) and math.isfinite(float(value))  # type: ignore[arg-type]
        if isinstance(default, float) and not isinstance(default, bool) and not finite:
            what = "a number"  # not a number at all: its range is the next thing to say
        raise ValueError(f"{where} {key} must be {what}, got {value!r}") from None


def _check_variants(where: str, table: Any) -> dict[str, dict[str, dict[str, Any]]]:
    """``[variants.METHOD]``: a learner → a table of variant name → its hyperparameters (options
    of that learner), each name letters, digits and underscores."""
    if not isinstance(table, dict):
        raise ValueError(f"{where}: variants must be tables [variants.METHOD], got {table!r}")
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for method, named in table.items():
        if method not in METHODS or not METHODS[method].learns:
            raise ValueError(
                f"{where}: [variants.{method}]: method must be a learner, one of {_learner_names()}"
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
            options = {k: v for k, v in params.items() if k != "meanfield"}
            _check_options(f"{where}: [variants.{method}] {name}", method, options)
            if "meanfield" in params:
                try:
                    MeanFieldConfig.from_dict(dict(params["meanfield"]))
                except (TypeError, ValueError) as err:
                    raise ValueError(
                        f"{where}: [variants.{method}] {name}: meanfield: {err}"
                    ) from None
        out[method] = {name: dict(params) for name, params in named.items()}
    return out


# ------------------------------------------------------------------------------- expansion
def _settings(scale: Scale) -> list[dict[str, Any]]:
    """The budget settings: each ``budget_pct`` (a team budget) and each ``budget`` (moves per
    robot), or the base world's budget when neither is swept."""
    out: list[dict[str, Any]] = [{"budget_pct": pct, "budget": None} for pct in scale.budget_pct]
    out += [{"budget": moves, "budget_pct": None} for moves in scale.budget]
    return out or [{}]


def _variations(spec: StudySpec, scale: Scale) -> list[dict[str, Any]]:
    """The world variations, one factor at a time around ``[world]``: each ``lengthscale`` at
    the base grid, then each ``grid`` side (a square grid) at the base lengthscale, a world in
    both lists once; ``[{}]`` (the base world) when neither is swept."""
    base = EnvConfig(**spec.world)
    worlds = [(ell, base.height, base.width) for ell in scale.lengthscale]
    worlds += [(base.lengthscale, side, side) for side in scale.grid]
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
    n_seeds = seeds if seeds is not None else scale.seeds
    require_int("seeds", n_seeds, 1)
    swept = list(scale.inputs_swept(spec.world))  # every learner's inputs, but those with their own
    # every input once, though two learners share their own (PPO- and POMO-residual's)
    modes = list(dict.fromkeys(swept + [m for own in scale.inputs.values() for m in own]))
    cells = []
    for variation in _variations(spec, scale):
        base = {**spec.world, **variation}
        for n in scale.team_sizes(spec.world):
            for setting in _settings(scale):
                worlds = []
                for mode in modes:
                    world: dict[str, Any] = dict(base, n_robots=n, obs_mode=mode, **setting)
                    try:
                        worlds.append(EnvConfig(**world))  # validates every expanded world
                    except (TypeError, ValueError) as err:
                        table = "quick" if quick else "paper"
                        raise ValueError(
                            f"{spec.path.name}: [{table}] with [world]: {err}"
                        ) from None
                for seed in range(int(n_seeds)):
                    for config in worlds:
                        cells += _cells_of(spec, scale, config, seed, config is worlds[0], swept)
    return cells


def world_line(spec: StudySpec, quick: bool) -> str:
    """Which world a study runs on, and where each part comes from: the ``[world]`` table's
    values, then what the scale sweeps, the rest ``EnvConfig``'s defaults (a spec without a
    ``[world]`` table runs on the default world, and says so)."""
    scale = spec.scale(quick)
    table = "quick" if quick else "paper"
    base = EnvConfig(**spec.world)
    given = ", ".join(f"{k} {v}" for k, v in spec.world.items()) or "none"
    swept = [k for k in ("grid", "robots", "budget", "budget_pct", "lengthscale")
             if getattr(scale, k, None)]  # fmt: skip
    grid = (
        f"{'/'.join(f'{g}×{g}' for g in scale.grid)} grids"
        if scale.grid
        else f"{base.height}×{base.width} grid"
    )
    team = f"robots {list(scale.robots)}" if scale.robots else f"{base.n_robots} robots"
    default = (
        f"{grid}, {team}, lengthscale {base.lengthscale:g}, nugget {base.nugget:g}, "
        f"starts {base.starts}"
    )
    return (
        f"  world: {default} ([world] gives {given}, the rest are EnvConfig's defaults; "
        f"[{table}] sweeps {', '.join(swept) or 'nothing'})"
    )


def _cells_of(
    spec: StudySpec, scale: Scale, config: EnvConfig, seed: int, first: bool, swept: list[str]
) -> list[dict[str, Any]]:
    base = {"study": spec.name, "kind": spec.kind, "world": config.to_dict(), "seed": seed}
    return kind_of(spec.kind).cells(spec, scale, base, config, first, swept)
