"""The method interface and the registry every study and test reads."""

from __future__ import annotations

from abc import ABC, abstractmethod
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
    #: one-line description for ``--help`` and reports
    summary: ClassVar[str] = ""
    #: trains before it acts (and then needs ``--model``)
    learns: ClassVar[bool] = False
    #: keeps a recurrent state across timesteps
    supports_recurrent: ClassVar[bool] = False
    #: reads the Gaussian process at decision time (SSPG does; a learned policy does not)
    uses_gp: ClassVar[bool] = False
    #: keeps a stored solution (the best training episode) that can be replayed
    stores_solution: ClassVar[bool] = False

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


METHODS: dict[str, type[Method]] = {}


def register(cls: type[Method]) -> type[Method]:
    """Class decorator: add a method to ``METHODS`` under ``cls.name``."""
    if not cls.name:
        raise ValueError(f"{cls.__qualname__} has no name")
    if cls.name in METHODS and METHODS[cls.name] is not cls:
        raise ValueError(f"method name {cls.name!r} is already registered")
    METHODS[cls.name] = cls
    return cls


def make(name: str, config: EnvConfig, **kwargs: Any) -> Method:
    """Build the registered method ``name`` for ``config``."""
    if name not in METHODS:
        raise ValueError(f"method must be one of {sorted(METHODS)}, got {name!r}")
    return METHODS[name](config, **kwargs)
