"""The learner inputs (``obs_mode``): one table that everything else reads.

Each entry says what the input holds and how it is shown: its label in every row, figure and
report, the report's sentence on it, its look (shade, line style and marker fill of its
learner's colour family), and the feature blocks one robot's observation is made of, from which
its dimension follows. ``EnvConfig`` validates ``obs_mode`` against it, the worlds build
observations from its blocks, ``suite.cli`` offers its names, ``suite.labels`` names and styles
learners by it and the reports explain it. A new input that combines the existing blocks is one
``register_input`` call; a new block also needs its features in ``suite.env.rules.observations``.

Every observation starts with the robot's own cell (row, col scaled to [0, 1]) and the fraction of
budget left; the mean action of the other robots is appended by the mean-field layer. Then, in
this order, the blocks of the input:

- ``patches``: (2k+1)² patches (k = ``patch_radius``) of the posterior standard deviation over
  the prior's and of the visited mask around the robot, 0 off the grid;
- ``global_map``: the whole posterior standard deviation map;
- ``gains``: the 8 moves' one-step gains, ``"plain"`` (given the visited cells) or ``"team"``
  (also given deterministic SSPG's moves of the robots before it in the timestep).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from suite.looks import InputLook


class _World(Protocol):
    """What ``ObsMode.dim`` reads of a world (an ``EnvConfig``)."""

    @property
    def patch_radius(self) -> int: ...

    @property
    def n_cells(self) -> int: ...


#: the kinds of gain block (``ObsMode.gains``)
GAIN_KINDS = ("plain", "team")
#: the moves whose gains a gain block holds
N_MOVES = 8


@dataclass(frozen=True)
class ObsMode:
    """One learner input: what it holds, how it is named, shown and explained."""

    name: str
    """``obs_mode`` value (a CLI choice and a row column)."""
    label: str
    """How a learner with it is named: "MF-LSTM-DQN (LABEL)"."""
    holds: str
    """What it holds, in a few words (the CLI's help)."""
    note: str
    """The report's sentence on it, after "A learner labelled *(LABEL)*"."""
    look: InputLook
    """Its look within its learner's colour family."""
    patches: bool = False
    """Holds the patches of posterior standard deviation and visited cells."""
    global_map: bool = False
    """Holds the whole posterior standard deviation map."""
    gains: str | None = None
    """Holds the 8 moves' one-step gains: ``"plain"`` or ``"team"`` (None: no gains)."""
    paper: bool = False
    """The paper's own input (claims about the paper's method are judged on it first)."""

    def __post_init__(self) -> None:
        if self.gains is not None and self.gains not in GAIN_KINDS:
            raise ValueError(f"gains must be None or one of {GAIN_KINDS}, got {self.gains!r}")

    @property
    def reads_gp(self) -> bool:
        """Whether it carries any feature of the GP's state (then the worlds compute the
        posterior standard deviation and the visited mask)."""
        return self.patches or self.global_map or self.gains is not None

    def dim(self, config: _World) -> int:
        """Length of one robot's observation in ``config``'s world (before the mean action)."""
        n = 3
        if self.patches:
            n += 2 * (2 * config.patch_radius + 1) ** 2
        if self.global_map:
            n += config.n_cells
        if self.gains is not None:
            n += N_MOVES
        return n


#: every input, the paper's first: the order rows, figures and reports follow
INPUTS: dict[str, ObsMode] = {}


def register_input(mode: ObsMode) -> ObsMode:
    """Add an input to ``INPUTS`` (a name may be registered once)."""
    if not mode.name.isidentifier():
        raise ValueError(f"input name must be letters, digits and underscores, got {mode.name!r}")
    if mode.name in INPUTS and INPUTS[mode.name] != mode:
        raise ValueError(f"input {mode.name!r} is already registered")
    INPUTS[mode.name] = mode
    return mode


def unregister_input(name: str) -> None:
    """Remove an input (for tests that register a throwaway one)."""
    INPUTS.pop(name, None)


def obs_modes() -> tuple[str, ...]:
    """The names of every registered input, in order."""
    return tuple(INPUTS)


def obs_mode(name: str) -> ObsMode:
    """The registered input ``name``; ValueError naming the inputs if it is not one."""
    if name not in INPUTS:
        raise ValueError(f"obs_mode must be one of {obs_modes()}, got {name!r}")
    return INPUTS[name]


register_input(
    ObsMode(
        "paper",
        label="paper input",
        holds="own cell and budget left",
        note=(
            "saw what the paper's method sees: its own cell (row, col scaled to [0, 1]), the "
            "fraction of budget left, the mean action of the other robots at the previous "
            "timestep (Eq. 6) and which of its 8 moves stay on the grid (the paper's A(v)); it "
            "has no access to the Gaussian process at decision time, the paper's point."
        ),
        look=InputLook(0, "-", "full"),
        paper=True,
    )
)
register_input(
    ObsMode(
        "local",
        label="with uncertainty patches",
        holds="+ (2k+1)² patches of posterior std and visited cells",
        note=(
            "also saw (2k+1)² patches (5×5 by default) of the posterior standard deviation and "
            "of the visited cells around it: our extension, which hands it the GP's state."
        ),
        look=InputLook(1, "--", "none"),
        patches=True,
    )
)
register_input(
    ObsMode(
        "global",
        label="with the global uncertainty map",
        holds="+ the whole posterior std map",
        note="also saw the whole map of the posterior standard deviation: our extension.",
        look=InputLook(0, ":", "left"),
        global_map=True,
    )
)
register_input(
    ObsMode(
        "gains",
        label="with patches and one-step gains",
        holds="+ patches and the 8 moves' one-step gains",
        note=(
            "also saw the patches and each of its 8 moves' one-step MI gain given the visited "
            "cells: it reads the GP at decision time, as SSPG does."
        ),
        look=InputLook(1, (0, (3.0, 1.0, 1.0, 1.0)), "right"),
        patches=True,
        gains="plain",
    )
)
register_input(
    ObsMode(
        "team_gains",
        label="with patches and SSPG-sequential gains",
        holds="+ patches and the 8 moves' gains after SSPG's moves of the robots before",
        note=(
            "also saw the patches and each of its 8 moves' gain after SSPG's moves for the "
            "robots before it in the timestep (PPO-residual's input): it reads the GP at "
            "decision time, as SSPG does."
        ),
        look=InputLook(0, (0, (5.0, 1.5)), "bottom"),
        patches=True,
        gains="team",
    )
)
register_input(
    ObsMode(
        "chosen_gains",
        label="with patches and gains after the team's chosen moves",
        holds="+ patches and the 8 moves' gains after the moves chosen for the robots before",
        note=(
            "also saw the patches and each of its 8 moves' gain after the moves its own policy "
            "chose for the robots before it in the timestep (the team decoded robot by robot, "
            "suite.methods.sequential): it sees what its sequential scores depend on."
        ),
        look=InputLook(1, (0, (1.0, 1.0)), "top"),
        patches=True,
        gains="team",
    )
)
