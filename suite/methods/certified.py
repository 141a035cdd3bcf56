"""A certified bound as a method of a study: the strip and walk bounds (``suite.strip_bound``)
of each episode's start cells, in their own cells, so that changing a bound reruns its cells only.

It plays no episode. A study that lists it among its methods gets one cell per world and seed
(kind ``certify``, ``suite.study.runners.certify``) whose rows hold, per episode, the strip bound
(``strip_bound``), the walk bound (``walk_bound``), the smaller of them (``certified_bound``), the
block bound (``upper_bound``, as every row) and the seconds they took; the checks divide every
method's objective of the same episode by the best of them.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np

from suite.env import EnvConfig, InfoSamplingEnv
from suite.looks import Style
from suite.methods.base import Method, register
from suite.strip_bound import certified_bound


@register
class StripBound(Method):
    """Each episode's certified bounds (the module's docstring); it does not act."""

    name = "certified_bound"
    display = "Certified bound (strips, walks)"
    style = Style("#555555", "|", (0, (3, 1)))  # a grey tick: a ceiling, not a competitor
    beyond_paper = True
    summary = (
        "a certified upper bound on every plan of an episode: the least of the strip bound (the "
        "chain rule along strips of 5 rows) and the walk bound (suite.strip_bound); not a player"
    )
    #: the study's cells of this method run ``suite.study.runners.certify``
    certifies: ClassVar[bool] = True

    @staticmethod
    def certify(config: EnvConfig, starts: Sequence[tuple[int, int]]) -> dict[str, float]:
        """The bounds of one episode's start cells, as row columns."""
        return certified_bound(config, starts)

    def act(self, env: InfoSamplingEnv, observations: dict[str, np.ndarray]) -> dict[str, int]:
        raise RuntimeError(
            f"{self.name} is a certified bound, not a player: list it in a study's methods and "
            "its cells hold each episode's bound"
        )
