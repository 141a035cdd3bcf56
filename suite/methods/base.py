"""The method interface and the registry every study and test reads."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from suite.env import EnvConfig, InfoSamplingEnv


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
    #: trains before it acts (and then needs ``--model``)
    learns: ClassVar[bool] = False
    #: keeps a stored solution (the best training episode) that can be replayed
    stores_solution: ClassVar[bool] = False
    #: the inputs (``obs_mode``) a learner can train on; None: any
    obs_modes: ClassVar[tuple[str, ...] | None] = None

    def __init__(self, config: EnvConfig, **kwargs: Any) -> None:
        if kwargs:
            raise ValueError(f"method {self.name!r} takes no options, got {sorted(kwargs)}")
        self.config = config
        self.rng = np.random.default_rng(0)

    def reset(self, env: InfoSamplingEnv, rng: np.random.Generator) -> None:
        """Start an episode of ``env`` (already reset) with the episode's generator."""
        self.rng = rng

    @classmethod
    def load(cls, path: str, config: EnvConfig) -> Method:
        """A trained method from ``path`` (learning methods override this)."""
        raise ValueError(f"method {cls.name!r} does not learn and has no model to load")

    @abstractmethod
    def act(self, env: InfoSamplingEnv, observations: dict[str, np.ndarray]) -> dict[str, int]:
        """One action per live agent, in ``env.agents`` order."""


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

    def steps_per_episode(self, config: EnvConfig) -> int:
        return config.n_robots * config.budget_moves

    def to_robot_steps(self, config: EnvConfig, value: int | None = None) -> int:
        """``value`` (default: the budget) of this budget's unit, in robot-steps."""
        value = self.value if value is None else int(value)
        return value * self.steps_per_episode(config) if self.unit == "episodes" else value

    def to_episodes(self, config: EnvConfig, value: int | None = None) -> int:
        """``value`` (default: the budget) of this budget's unit, in whole team episodes (rounded
        up)."""
        value = self.value if value is None else int(value)
        if self.unit == "episodes":
            return value
        return math.ceil(value / self.steps_per_episode(config))

    def to_dict(self) -> dict[str, int]:
        return {self.unit: self.value}


#: what ``train`` accepts as a budget
BudgetLike = Budget | int | Mapping[str, int]


METHODS: dict[str, type[Method]] = {}


def register(cls: type[Method]) -> type[Method]:
    """Class decorator: add a method to ``METHODS`` under ``cls.name``."""
    if not cls.name:
        raise ValueError(f"{cls.__qualname__} has no name")
    if not cls.summary:
        raise ValueError(f"method {cls.name!r} has no summary (one line for --help and reports)")
    if cls.name in METHODS and METHODS[cls.name] is not cls:
        raise ValueError(f"method name {cls.name!r} is already registered")
    METHODS[cls.name] = cls
    return cls


def make(name: str, config: EnvConfig, **kwargs: Any) -> Method:
    """Build the registered method ``name`` for ``config``."""
    if name not in METHODS:
        raise ValueError(f"method must be one of {sorted(METHODS)}, got {name!r}")
    return METHODS[name](config, **kwargs)
