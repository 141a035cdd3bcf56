"""The method interface and the registry every study and test reads."""

from __future__ import annotations

import math
import os
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from suite.env import EnvConfig, InfoSamplingEnv
from suite.looks import Family, Style
from suite.meanfield import MeanFieldConfig
from suite.seeding import unseeded_rng

#: the episodes a baseline's ``act_worlds`` plays at once in an evaluation (SSPG's, RW's)
WORLDS_TOGETHER = 32


class Method(ABC):
    """A way for a whole team to act, one timestep at a time.

    Subclasses set the capability flags and implement ``act``. ``reset`` is called at the start of
    every episode with the episode's generator, the only source of randomness a method may use.

    :param config: the world the method will act in.
    """

    #: registry name (``suite.evaluate --method NAME``)
    name: ClassVar[str] = ""
    #: one-line description, listed by ``--help`` of ``suite.evaluate`` and ``suite.train``
    summary: ClassVar[str] = ""
    #: how figures, tables and claims name it ("SSPG"; a learner's label adds its input)
    display: ClassVar[str] = ""
    #: its look in every figure: a ``Style`` (a heuristic) or a ``Family`` (a learner, whose
    #: inputs pick a shade, line style and fill); None: a stable fallback
    style: ClassVar[Style | Family | None] = None
    #: one of our extensions, not a method of the paper (its claims say "[beyond the paper]")
    beyond_paper: ClassVar[bool] = False
    #: trains before it acts (and then needs ``--model``): set by ``Learner``
    learns: ClassVar[bool] = False
    #: the unit a learner trains in (``Learner.trains_in``); None for a method that does not learn
    trains_in: ClassVar[str | None] = None
    #: keeps a stored solution (the best training episode) that can be replayed
    stores_solution: ClassVar[bool] = False
    #: the inputs (``obs_mode``) a learner can train on; None: any
    obs_modes: ClassVar[tuple[str, ...] | None] = None
    #: plays the protocol study's training episodes ε-greedily, with the learner's ε schedule
    #: (SSPG, whose random ties and ε are the paper's); the others play them as they act
    explores: ClassVar[bool] = False

    # How the dry run costs its evaluation (``suite.study.rates``); presentation and cost traits
    # like these and ``display`` are declarations, which no cell's code fingerprint holds.
    #: its decisions complete the episode for the whole team over the whole grid (the rollout
    #: planner): its bench rate scales by robots × moves per robot × grid cells
    plans_ahead: ClassVar[bool] = False
    #: costed as another method's evaluation rate times a share where the bench has no figure
    #: of its own (the search: the rollout's, an eighth: it plays 8 rollouts an episode)
    costed_like: ClassVar[tuple[str, float] | None] = None
    #: the figure of ``env.csv`` that stands for its evaluation where ``costs.csv`` has none:
    #: ``"rollout"`` (random rollout robot-steps), ``"sspg"`` (SSPG decisions) or ``"planner"``
    #: (the rollout planner's decisions)
    bench_env: ClassVar[str] = "rollout"

    def __init__(self, config: EnvConfig, **kwargs: Any) -> None:
        if kwargs:
            raise ValueError(f"method {self.name!r} takes no options, got {sorted(kwargs)}")
        self.config = config
        self.rng = unseeded_rng()

    def reset(self, env: InfoSamplingEnv, rng: np.random.Generator) -> None:
        """Start an episode of ``env`` (already reset) with the episode's generator."""
        self.rng = rng

    @classmethod
    def load(cls, path: str | os.PathLike, config: EnvConfig, solution: str = "policy") -> Method:
        """A trained method from ``path`` (learners override this)."""
        raise ValueError(f"method {cls.name!r} does not learn and has no model to load")

    @abstractmethod
    def act(self, env: InfoSamplingEnv, observations: dict[str, np.ndarray]) -> dict[str, int]:
        """One action per live agent, in ``env.agents`` order."""

    def episodes_together(self, config: EnvConfig) -> int:
        """How many episodes of ``config`` ``act_worlds`` plays at once (1: it has no
        ``act_worlds``, and an evaluation plays every episode alone through ``act``)."""
        return 1

    def act_worlds(self, worlds: Any, rngs: Sequence[np.random.Generator]) -> np.ndarray:
        """The team's moves (E, n) in every world of a ``suite.env.batch.VectorisedWorlds``,
        world w's episode drawing from ``rngs[w]`` exactly as ``act`` draws from the episode's
        generator: the episodes ``act`` plays one at a time, move for move, played together."""
        raise NotImplementedError(f"method {self.name!r} plays one episode at a time (act)")


class Learner(Method):
    """A method that trains before it acts: the one surface of every learner, SB3's.

    ``train`` (a classmethod: a new trained learner), ``save`` and ``load`` (``model.zip`` and the
    ``config.json`` beside it), ``at_checkpoint`` (the same run's policy as it was at a point of
    its budget) and ``moved_to`` (the trained policy acting in another world of the same input).
    ``suite.methods.sb3_common.SB3Learner`` implements it over Stable-Baselines3 algorithms, and
    ``mf_lstm_dqn`` over its own.
    """

    learns: ClassVar[bool] = True
    #: the defaults of every option ``train``'s ``hyperparameters`` may set
    hyperparameters: ClassVar[dict[str, Any]] = {}
    #: the unit it trains in: ``"robot_steps"`` (SB3's) or ``"episodes"`` (whole team episodes;
    #: a study gives it ``train_episodes``, the others ``train_timesteps``)
    trains_in: ClassVar[str] = "robot_steps"
    #: what ``config.json`` records of the training run (world, options, budget, provenance)
    info: dict[str, Any]

    @classmethod
    def check_input(cls, config: EnvConfig, flag: str | None = None) -> None:
        """ValueError if this learner does not train on ``config``'s input (``obs_modes``);
        ``flag`` (a command's option, ``--obs-mode``) is named with the input to give it."""
        if cls.obs_modes is not None and config.obs_mode not in cls.obs_modes:
            hint = f"; add {flag} {cls.obs_modes[0]}" if flag else ""
            raise ValueError(
                f"method {cls.name!r} trains on obs_mode in {list(cls.obs_modes)}, got "
                f"obs_mode={config.obs_mode!r}{hint}"
            )

    @classmethod
    def moves_to_other_teams(cls, hyperparameters: dict[str, Any]) -> str | None:
        """None if a model trained with these (resolved) hyperparameters can act for another
        team size (``moved_to``), else why not."""
        return None

    @classmethod
    def row_columns(cls, hyperparameters: dict[str, Any]) -> dict[str, Any]:
        """Columns every evaluation row of a run with these (resolved) hyperparameters carries,
        naming a form of the learner that labels must tell apart (none here)."""
        return {}

    @classmethod
    @abstractmethod
    def train(
        cls,
        config: EnvConfig,
        budget: BudgetLike,
        seed: int,
        out_dir: str | os.PathLike | None = None,
        progress_bar: bool = False,
        hyperparameters: dict[str, Any] | None = None,
        meanfield: MeanFieldConfig | None = None,
        n_worlds: int | None = None,
        callback: Any = None,
        checkpoints: Sequence[int] = (),
    ) -> Learner:
        """Train a new policy in ``config``'s world for ``budget`` (robot-steps or episodes) and,
        with ``out_dir``, save it there; ``callback``: SB3 callbacks; ``checkpoints``: points of
        the budget (in its unit) at which to keep the policy (``at_checkpoint``)."""

    @classmethod
    @abstractmethod
    def load(cls, path: str | os.PathLike, config: EnvConfig, solution: str = "policy") -> Learner:
        """A trained learner from ``path`` (``model.zip``), to act in ``config``'s world;
        ``solution="best_episode"`` replays the stored best training episode where the learner
        keeps one (``stores_solution``)."""

    @abstractmethod
    def save(self, out_dir: str | os.PathLike) -> Path:
        """Write ``out_dir/model.zip`` and ``out_dir/config.json``; returns the model's path."""

    @abstractmethod
    def at_checkpoint(self, point: int) -> Learner:
        """This run's policy as it was at checkpoint ``point`` (one of ``train``'s)."""

    @abstractmethod
    def moved_to(self, config: EnvConfig) -> Learner:
        """This trained policy acting in ``config`` (another team size, say)."""

    @classmethod
    def seconds_per_episode(
        cls,
        config: EnvConfig,
        warmup_episodes: int,
        timed_episodes: int,
        seed: int = 0,
        hyperparameters: dict[str, Any] | None = None,
    ) -> float:
        """Wall seconds per training episode once training runs (the scaling study's measure);
        a learner that trains in whole episodes implements it."""
        raise ValueError(f"method {cls.name!r} does not time its training per episode")


@dataclass(frozen=True)
class Budget:
    """How long a learner trains: robot-steps (SB3's count: one step of one robot) or team episodes
    (each ``n_robots × budget_moves`` robot-steps). Every learner's ``train`` takes one; a learner
    that trains in whole episodes or rollouts rounds up, and records what it did.

    ``Budget.of(40_000)`` (an int is robot-steps), ``Budget(episodes=1500)``,
    ``Budget.of({"episodes": 1500})`` or ``Budget.of({"timesteps": 40_000})`` (a study's ``train``).
    """

    robot_steps: int | None = None
    episodes: int | None = None

    def __post_init__(self) -> None:
        given = {k: v for k, v in (("robot_steps", self.robot_steps), ("episodes", self.episodes))}
        set_ = [k for k, v in given.items() if v is not None]
        if len(set_) != 1:
            raise ValueError(f"budget: give exactly one of robot_steps or episodes, got {given}")
        value = given[set_[0]]
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"budget: {set_[0]} must be an integer ≥ 1, got {value!r}")

    @classmethod
    def of(cls, value: BudgetLike) -> Budget:
        """A Budget from a Budget, an int (robot-steps) or a mapping with ``timesteps`` (or
        ``robot_steps``) or ``episodes``."""
        if isinstance(value, Budget):
            return value
        if isinstance(value, Mapping):
            keys = {"timesteps", "robot_steps", "episodes"} & set(value)
            if len(keys) != 1:
                raise ValueError(
                    f"budget: give exactly one of timesteps or episodes, got {dict(value)}"
                )
            (key,) = keys
            if key == "episodes":
                return cls(episodes=value[key])
            return cls(robot_steps=value[key])
        return cls(robot_steps=value)  # type: ignore[arg-type]

    @property
    def unit(self) -> str:
        """``"episodes"`` or ``"robot_steps"``: the unit of this budget and of its checkpoints."""
        return "episodes" if self.episodes is not None else "robot_steps"

    @property
    def value(self) -> int:
        """The budget in its own unit."""
        return int(self.episodes if self.episodes is not None else self.robot_steps)  # type: ignore[arg-type]

    def to_robot_steps(self, config: EnvConfig, value: int | None = None) -> int:
        """``value`` (default: the budget) of this budget's unit, in robot-steps."""
        value = self.value if value is None else int(value)
        return value * config.robot_steps_per_episode if self.unit == "episodes" else value

    def to_episodes(self, config: EnvConfig, value: int | None = None) -> int:
        """``value`` (default: the budget) of this budget's unit, in whole team episodes (rounded
        up)."""
        value = self.value if value is None else int(value)
        if self.unit == "episodes":
            return value
        return math.ceil(value / config.robot_steps_per_episode)

    def to_dict(self) -> dict[str, int]:
        return {self.unit: self.value}


#: what ``train`` accepts as a budget
BudgetLike = Budget | int | Mapping[str, int]


METHODS: dict[str, type[Method]] = {}
#: the method every figure and claim measures the others against: the paper's strongest baseline
REFERENCE = "sspg"
#: the paper's own learner: what the convergence and scaling studies train
PAPER_METHOD = "mf_lstm_dqn"


def register(cls: type[Method]) -> type[Method]:
    """Class decorator: add a method to ``METHODS`` under ``cls.name``."""
    if not cls.name:
        raise ValueError(f"{cls.__qualname__} has no name")
    if not cls.summary:
        raise ValueError(f"method {cls.name!r} has no summary (one line for --help and reports)")
    if cls.name in METHODS and METHODS[cls.name] is not cls:
        raise ValueError(f"method name {cls.name!r} is already registered")
    if cls.learns and not issubclass(cls, Learner):
        raise ValueError(
            f"method {cls.name!r} learns: it must subclass suite.methods.Learner (train, load, "
            "save, at_checkpoint, moved_to)"
        )
    # a look is the class's own: one inherited from a registered parent would be that method's
    if not vars(cls).get("display"):
        cls.display = cls.name
    if "style" not in vars(cls):
        cls.style = None
    for other in METHODS.values():
        if other is cls:
            continue
        if other.display == cls.display:
            raise ValueError(f"method {cls.name!r}: display {cls.display!r} is {other.name!r}'s")
        if cls.style is not None and other.style == cls.style:
            raise ValueError(f"method {cls.name!r}: its style is {other.name!r}'s")
    METHODS[cls.name] = cls
    return cls


def learner(name: str) -> type[Learner]:
    """The registered learner ``name``; ValueError naming the learners if it is not one."""
    cls = METHODS.get(name)
    if cls is None or not issubclass(cls, Learner):
        known = sorted(m for m, c in METHODS.items() if issubclass(c, Learner))
        raise ValueError(f"method must be a learner, one of {known}, got {name!r}")
    return cls


def exploration_rate(params: dict[str, Any], progress: float) -> float:
    """ε at ``progress`` (0 to 1) of a run: linear from ``exploration_initial_eps`` to
    ``exploration_final_eps`` over ``exploration_fraction`` of it, then flat (MF-LSTM-DQN's
    schedule, and the one the protocol study's SSPG explores with)."""
    fraction = params["exploration_fraction"]
    frac = min(1.0, progress / fraction) if fraction > 0 else 1.0
    start = params["exploration_initial_eps"]
    return start + frac * (params["exploration_final_eps"] - start)


def make(name: str, config: EnvConfig, **kwargs: Any) -> Method:
    """Build the registered method ``name`` for ``config``."""
    if name not in METHODS:
        raise ValueError(f"method must be one of {sorted(METHODS)}, got {name!r}")
    return METHODS[name](config, **kwargs)
