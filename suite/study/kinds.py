"""The kinds of study: each one registered class that says what a spec of it must hold, how a
scale of it expands into cells, under which protocol its verdicts are reached, and what its
cells cost for the dry run. How its cells *run* is its runner (``suite.study.runners``, named by
``Kind.runner``), apart from this module, so that editing the spec side of a kind reruns nothing.

A new kind is a subclass decorated with ``@register_kind`` and a runner module with its line in
``suite.study.runners.RUNNERS``; ``tests/test_registries.py`` checks that the two agree.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

from suite.env import EnvConfig
from suite.meanfield import MeanFieldConfig
from suite.methods import METHODS
from suite.methods.base import PAPER_METHOD
from suite.methods.symmetry import DECODINGS, N_SYMMETRIES

#: a study's spec and one of its scales (``suite.study.spec.StudySpec`` and ``Scale``, which
#: import this module)
StudySpec = Any
Scale = Any

#: kind name → its registered kind, in registration order
KINDS: dict[str, Kind] = {}


def register_kind(cls: type[Kind]) -> type[Kind]:
    """Register a kind (a class decorator); its name must be new."""
    if not cls.name or cls.name in KINDS:
        raise ValueError(f"kind {cls.name!r}: a kind needs a name of its own, not {sorted(KINDS)}")
    KINDS[cls.name] = cls()
    return cls


def kind_of(name: Any) -> Kind:
    """The registered kind ``name``; ValueError naming every kind there is."""
    if name not in KINDS:
        raise ValueError(f"kind must be one of {tuple(KINDS)}, got {name!r}")
    return KINDS[str(name)]


@dataclass
class Steps:
    """What a cell computes, in robot-steps, for the dry run to price at the bench's rates."""

    train: int = 0
    #: (world, robot-steps evaluated there, one at a time)
    evaluated: list[tuple[EnvConfig, int]] = field(default_factory=list)
    #: (world, robot-steps a baseline plays many at once)
    played: list[tuple[EnvConfig, int]] = field(default_factory=list)
    #: (bound world, seed, episode) of each certified bound the cell computes
    bounds: list[tuple[EnvConfig, int, int]] = field(default_factory=list)


def resolved_hyperparameters(spec: StudySpec, method: str) -> dict[str, Any]:
    """A learner's full hyperparameters in this study: its defaults with the spec's overrides."""
    defaults = dict(getattr(METHODS[method], "hyperparameters", {}))
    return {**defaults, **spec.hyperparameters.get(method, {})}


def training(scale: Scale, method: str) -> dict[str, Any]:
    """How a learner's cell trains: episodes or robot-steps, and any checkpoints evaluated."""
    if scale.stages:  # the uncertainty study: checkpoints of one training run
        stages = sorted(set(scale.stages))
        return {"episodes": stages[-1], "checkpoints": stages}
    if scale.checkpoint_timesteps:  # one robot-step budget for every learner, and earlier points
        marks = sorted(set(scale.checkpoint_timesteps))
        return {"timesteps": scale.train_timesteps, "checkpoints": marks}
    if METHODS[method].trains_in == "episodes" or scale.train_timesteps is None:
        return {"episodes": scale.train_episodes}
    return {"timesteps": scale.train_timesteps}


def episodes_played(cell: dict[str, Any], episodes: int) -> int:
    """The team episodes a learner's budget of ``episodes`` plays (more where it trains in whole
    batches per round: ``distilled_rollout``'s ``episodes_played``)."""
    played = getattr(METHODS[cell["method"]], "episodes_played", None)
    return episodes if played is None else int(played(episodes, cell.get("hyperparameters")))


def decodes(cell: dict[str, Any]) -> int:
    """Episodes played per evaluation episode: 1, plus the 8 images where the cell also decodes
    the best of the symmetric starts."""
    decodings = cell.get("decodings") or ["single"]
    return sum(N_SYMMETRIES if d == "symmetric" else 1 for d in decodings)


def _reads(method: str, config: EnvConfig, scale: Scale, first: bool, swept: list[str]) -> bool:
    """Whether ``method`` gets a cell at ``config``'s input: a heuristic, which reads no
    observation, at the first input only; a learner at each input of the sweep or of its own
    ``inputs``."""
    if not METHODS[method].learns:
        return first
    return config.obs_mode in scale.inputs.get(method, swept)


#: the sweep keys every kind reads: seeds, team sizes, budgets, inputs, world variations
SWEEP = frozenset({"seeds", "robots", "budget_pct", "budget", "obs_mode", "lengthscale", "grid"})


def _starts(spec: StudySpec) -> str:
    """How a study's protocol names its start cells."""
    starts = spec.world.get("starts", "random")
    return "fixed starts (one world)" if starts == "fixed" else f"{starts} starts"


class Kind:
    """How one kind of study is checked, expanded, described and costed."""

    #: a spec's ``kind``
    name: ClassVar[str] = ""
    #: its typed settings: the keys of ``suite.study.spec.Scale`` a scale table of it may give
    #: (``SWEEP`` and its own)
    keys: ClassVar[frozenset[str]] = SWEEP
    #: the module whose ``run(cell)`` makes its cells' rows (``suite.study.runners.RUNNERS``)
    runner: ClassVar[str] = ""
    #: its cells play evaluation episodes (its protocol counts them; it needs methods)
    evaluates: ClassVar[bool] = False

    def check_keys(self, where: str, table: dict[str, Any]) -> None:
        """A scale table gives only this kind's keys (ValueError naming the others and the
        keys it reads)."""
        other = sorted(set(table) - self.keys)
        if other:
            raise ValueError(
                f"{where} has keys {other} that a {self.name} study does not read; it reads "
                f"{sorted(self.keys)}"
            )

    def check(self, where: str, scale: Scale) -> None:
        """What a scale of this kind must hold beyond the scale's own checks (ValueError)."""
        if self.evaluates and not scale.methods:
            raise ValueError(f"{where} methods must name at least one method (none given)")

    def cells(
        self,
        spec: StudySpec,
        scale: Scale,
        base: dict[str, Any],
        config: EnvConfig,
        first: bool,
        swept: list[str],
    ) -> list[dict[str, Any]]:
        """The cells of one world and seed (``base``: study, kind, world, seed); ``first``:
        ``config`` is the first input of the sweep; ``swept``: the inputs swept."""
        raise NotImplementedError

    def protocol(self, spec: StudySpec, scale: Scale, count: str, budget: bool) -> str:
        """Under which protocol its verdicts are reached (``count``: its seeds and episodes)."""
        return f"{_starts(spec)}; {count}"

    def steps(self, cell: dict[str, Any], config: EnvConfig) -> Steps:
        """What one of its cells computes, for the dry run."""
        raise NotImplementedError


@register_kind
class Evaluate(Kind):
    """Methods evaluated on a study's episodes (a learner trained first), each episode with its
    certified bound."""

    name = "evaluate"
    runner = "suite.study.runners.evaluate"
    evaluates = True
    keys = SWEEP | {
        "episodes",
        "methods",
        "inputs",
        "train_episodes",
        "train_timesteps",
        "checkpoint_timesteps",
        "stages",
        "symmetric_decoding",
        "transfer_from",
    }

    def cells(self, spec, scale, base, config, first, swept):
        out = []
        for method in scale.methods:
            if not _reads(method, config, scale, first, swept):
                continue
            if getattr(METHODS[method], "certifies", False):  # a bound: its own kind of cell
                out.append(Certify.cell_of(base, method, scale))
                continue
            learns = METHODS[method].learns
            cell = base | {"method": method, "episodes": scale.episodes}
            if method in scale.symmetric_decoding:  # a cell decoded once keeps its key
                cell["decodings"] = list(DECODINGS)
            cell["train"] = training(scale, method) if learns else None
            if learns:
                hyper = resolved_hyperparameters(spec, method)
                cell["hyperparameters"] = hyper
                if config.n_robots in scale.transfer_from:
                    sweep = sorted(scale.team_sizes(spec.world))
                    cell["transfer_to"] = [m for m in sweep if m != config.n_robots]
            out.append(cell)
            for name, params in spec.variants.get(method, {}).items() if learns else ():
                options = {k: v for k, v in params.items() if k != "meanfield"}
                variant = cell | {"hyperparameters": {**hyper, **options}, "variant": name}
                if "meanfield" in params:
                    variant["meanfield"] = MeanFieldConfig.from_dict(params["meanfield"]).to_dict()
                out.append(variant)
        return out

    def protocol(self, spec, scale, count, budget):
        judged = ""
        if any(METHODS[m].learns for m in scale.methods):
            same = budget and scale.checkpoint_timesteps and scale.train_timesteps
            after = f" after {scale.train_timesteps:,} robot-steps each" if same else ""
            judged = f"learners act greedily with their trained policy{after} (no best-of-N)"
        decoded = ""
        if scale.symmetric_decoding:
            names = ", ".join(METHODS[m].display for m in scale.symmetric_decoding)
            decoded = (
                f"{names} also as the best plan of the 8 symmetric images of each start, each "
                "against SSPG decoded alike"
            )
            judged = judged.replace(" (no best-of-N)", "")
        return "; ".join(p for p in (_starts(spec), judged, decoded, count) if p)

    def steps(self, cell, config):
        from suite.study.runners.bounds import bound_world

        per_episode = config.robot_steps_per_episode
        out = Steps()
        train = cell.get("train")
        stages = 1
        if train:
            if "timesteps" in train:
                out.train = int(train["timesteps"])
            else:
                out.train = episodes_played(cell, int(train["episodes"])) * per_episode
            budget = int(train.get("episodes", train.get("timesteps", 0)))
            stages += sum(int(e) < budget for e in train.get("checkpoints", []))
        episodes = int(cell["episodes"])
        stages *= decodes(cell)
        out.evaluated.append((config, stages * episodes * per_episode))
        out.bounds += [(bound_world(config), int(cell["seed"]), e) for e in range(episodes)]
        for m in cell.get("transfer_to", []):  # the trained policy with other team sizes
            there = config.replace(n_robots=int(m))
            out.evaluated.append((there, decodes(cell) * episodes * there.robot_steps_per_episode))
            out.bounds += [(bound_world(there), int(cell["seed"]), e) for e in range(episodes)]
        return out


@register_kind
class Optimality(Evaluate):
    """An ``evaluate`` study on worlds small enough for the exact optimum: the ``exact``
    method's cells add each episode's proof (proven, its bound, nodes and seconds) to its rows,
    and every other cell runs as an ``evaluate`` cell does."""

    name = "optimality"
    runner = "suite.study.runners.optimality"

    def check(self, where: str, scale: Scale) -> None:
        super().check(where, scale)
        if "exact" not in scale.methods:
            raise ValueError(
                f'{where} methods must include "exact": an optimality study divides every '
                "method by each episode's optimum"
            )

    def protocol(self, spec, scale, count, budget):
        found = super().protocol(spec, scale, count, budget)
        return f"each episode's optimum proven by branch and bound; {found}"


class _PaperLearner(Kind):
    """One run of the paper's learner per cell."""

    def run_settings(self, scale: Scale) -> dict[str, Any]:
        """What a cell of this kind adds to its learner's run."""
        raise NotImplementedError

    def cells(self, spec, scale, base, config, first, swept):
        run = {
            "method": PAPER_METHOD,
            "hyperparameters": resolved_hyperparameters(spec, PAPER_METHOD),
        }
        return [base | run | self.run_settings(scale)]


@register_kind
class Convergence(_PaperLearner):
    """The paper's learner trained, each training episode's returns recorded."""

    name = "convergence"
    runner = "suite.study.runners.convergence"
    keys = SWEEP | {"train_episodes"}

    def run_settings(self, scale: Scale) -> dict[str, Any]:
        return {"train_episodes": scale.train_episodes}

    def steps(self, cell, config):
        return Steps(train=int(cell["train_episodes"]) * config.robot_steps_per_episode)


@register_kind
class Scaling(_PaperLearner):
    """The paper's learner's training time per episode, timed after a warm-up."""

    name = "scaling"
    runner = "suite.study.runners.scaling"
    keys = SWEEP | {"warmup_episodes", "timed_episodes"}

    def run_settings(self, scale: Scale) -> dict[str, Any]:
        return {"warmup_episodes": scale.warmup_episodes, "timed_episodes": scale.timed_episodes}

    def steps(self, cell, config):
        episodes = int(cell["warmup_episodes"]) + int(cell["timed_episodes"])
        return Steps(train=episodes * config.robot_steps_per_episode)


@register_kind
class Protocol(Kind):
    """The paper's protocol: per start rule, the learner trains ``train_episodes`` episodes
    (keeping its best as the final solution) and every baseline plays as many episodes from the
    same start sets in the same order (a method that ``explores``, with the learner's ε
    schedule); each is also evaluated on ``episodes`` episodes."""

    name = "protocol"
    runner = "suite.study.runners.protocol"
    evaluates = True
    keys = SWEEP | {"episodes", "methods", "inputs", "train_episodes", "start_rules"}

    def check(self, where: str, scale: Scale) -> None:
        trained = sum(METHODS[m].learns for m in scale.methods)
        if trained != 1:
            raise ValueError(
                f"{where} a protocol study trains one learner"
                + (
                    " and needs a learner among its methods (its training episodes set the "
                    "start sets the baselines play)"
                    if trained == 0
                    else f", got {trained}"
                )
            )
        super().check(where, scale)

    def cells(self, spec, scale, base, config, first, swept):
        learner_name = next(m for m in scale.methods if METHODS[m].learns)
        hyper = resolved_hyperparameters(spec, learner_name)
        out = []
        for rule in scale.start_rules:
            world = dict(base["world"], starts=rule)
            if rule == "fixed":
                world["start_seed"] = int(base["seed"])  # one set of start cells per seed
            for method in scale.methods:
                if not _reads(method, config, scale, first, swept):
                    continue
                cell = base | {
                    "world": world,
                    "method": method,
                    "start_rule": rule,
                    "episodes": scale.episodes,
                    "train_episodes": scale.train_episodes,
                    # the learner's options: its training, and the ε schedule SSPG explores with
                    "learner": learner_name,
                    "hyperparameters": hyper,
                }
                out.append(cell)
        return out

    def protocol(self, spec, scale, count, budget):
        rules = " and ".join(
            {"fixed": "fixed starts per seed", "random": "random starts"}[r]
            for r in scale.start_rules
        )
        return (
            f"the paper's: {rules}; the learner's best of {scale.train_episodes:,} training "
            "episodes as its final solution, against SSPG's mean and the baselines' best of "
            f"as many episodes on the same start sets; and its greedy policy; {count}"
        )

    def steps(self, cell, config):
        per_episode = config.robot_steps_per_episode
        out = Steps(evaluated=[(config, int(cell["episodes"]) * per_episode)])
        if METHODS[cell["method"]].learns:
            out.train = int(cell["train_episodes"]) * per_episode
        else:  # its N training episodes many at once (play_baseline), then the evaluation
            out.played.append((config, int(cell["train_episodes"]) * per_episode))
        return out


@register_kind
class Certify(Kind):
    """A certified bound of each evaluation episode (a method that ``certifies``,
    ``suite.methods.certified``), one cell per world and seed, shared by every method of the
    study: an ``evaluate`` study that lists such a method gets these cells beside its others."""

    name = "certify"
    runner = "suite.study.runners.certify"
    evaluates = True
    keys = SWEEP | {"episodes", "methods"}

    @staticmethod
    def cell_of(base: dict[str, Any], method: str, scale: Scale) -> dict[str, Any]:
        """The cell of ``method``'s bound on ``base``'s world and seed."""
        return base | {"kind": "certify", "method": method, "episodes": scale.episodes}

    def check(self, where: str, scale: Scale) -> None:
        super().check(where, scale)
        plain = [m for m in scale.methods if not getattr(METHODS[m], "certifies", False)]
        if plain:
            raise ValueError(
                f"{where} methods of a certify study must each certify a bound "
                f"(such as certified_bound), got {plain}"
            )

    def cells(self, spec, scale, base, config, first, swept):
        return [self.cell_of(base, m, scale) for m in scale.methods] if first else []

    def protocol(self, spec, scale, count, budget):
        return "; ".join(
            p for p in (_starts(spec), "a certified bound of each episode", count) if p
        )

    def steps(self, cell, config):
        return Steps()  # the dry run does not price bounds yet
