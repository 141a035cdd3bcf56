"""EnvConfig: every parameter of the world, validated before any work is done (docs/DESIGN.md §1, §3)."""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import numbers
import os
from dataclasses import dataclass
from typing import Any, Union

from suite.env import inputs
from suite.gp.information import REWARDS

START_MODES = ("random", "fixed")
#: (drow, dcol) of the 8 actions, in index order N, NE, E, SE, S, SW, W, NW.
MOVES = ((-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1))
ACTION_NAMES = ("N", "NE", "E", "SE", "S", "SW", "W", "NW")

Starts = Union[str, tuple[tuple[int, int], ...]]  # noqa: UP007 (a runtime alias on 3.10)


def _is_int(value: Any) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def require_int(name: str, value: Any, low: int, high: int | None = None) -> None:
    """Raise ValueError naming ``name`` unless ``value`` is an integer in [low, high]."""
    allowed = f"an integer ≥ {low}" if high is None else f"an integer in [{low}, {high}]"
    if not _is_int(value) or value < low or (high is not None and value > high):
        raise ValueError(f"{name} must be {allowed}, got {value!r}")


def _require_positive(name: str, value: Any, high: float | None = None) -> None:
    allowed = "a finite number > 0" if high is None else f"a finite number in (0, {high}]"
    if (
        not _is_number(value)
        or not math.isfinite(value)
        or value <= 0
        or (high is not None and value > high)
    ):
        raise ValueError(f"{name} must be {allowed}, got {value!r}")


#: where the prior's numbers are representable: a lengthscale far below a cell makes Σ the nugget's
#: identity, far above it overflows the kernel; the variance scales every number of the prior
LENGTHSCALE_RANGE = (1e-3, 1e3)
VARIANCE_RANGE = (1e-6, 1e6)


@functools.lru_cache(maxsize=1)
def machine_memory() -> int:
    """Physical memory in bytes (0 where the platform does not say)."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, OSError, ValueError):
        return 0


def _require_range(name: str, value: Any, low: float, high: float) -> None:
    if not _is_number(value) or not math.isfinite(value) or not low <= value <= high:
        raise ValueError(f"{name} must be a number in [{low:g}, {high:g}], got {value!r}")


@dataclass(frozen=True)
class EnvConfig:
    """The world: grid, Gaussian-process prior, team, budget, reward and observations.

    With ``lengthscale ≥ 1.5`` the prior is nearly singular (cond(Σ) ≈ λ_max/nugget) and the MI
    values are set mostly by the nugget: read every number together with its lengthscale and
    nugget.
    """

    height: int = 19
    """Grid rows."""
    width: int = 19
    """Grid columns."""
    n_robots: int = 7
    """Robots robot_0 … robot_{n-1}; at most height × width."""
    budget: int | None = None
    """Moves per robot. Give this or ``budget_pct``, not both."""
    budget_pct: float | None = None
    """p in (0, 100]: budget = max(1, round(p/100 · N / n)). Default 40 when neither is given."""
    lengthscale: float = 1.0
    """Squared-exponential kernel lengthscale, in cells."""
    variance: float = 1.0
    """Kernel variance σ²."""
    nugget: float = 1e-6
    """Diagonal jitter of the prior, relative to the variance; in (0, 1]."""
    reward: str = "mi_gain"
    """``mi_gain`` (team return = F(V_T) − F(V_0)), ``eq4`` or ``diag``; see docs/DESIGN.md §2."""
    starts: Starts = "random"
    """``random`` (from the reset seed), ``fixed`` (from ``start_seed``) or explicit (row, col) cells."""
    start_seed: int = 0
    """Seed of the start cells when ``starts="fixed"``."""
    obs_mode: str = "paper"
    """The learner input, one of ``suite.env.inputs.INPUTS``: ``paper`` (own position, budget
    left), ``local`` (+ patches), ``global`` (+ whole std map), ``gains`` and ``team_gains``
    (+ patches and the 8 moves' one-step gains)."""
    patch_radius: int = 2
    """k of the (2k+1)² patches of ``obs_mode="local"`` and ``"gains"``."""

    def __post_init__(self) -> None:
        require_int("height", self.height, 1)
        require_int("width", self.width, 1)
        n_cells = self.height * self.width
        if n_cells < 2:
            raise ValueError(
                f"height × width must be at least 2 cells (a robot needs somewhere to go), got "
                f"{self.height} × {self.width}"
            )
        # start cells are visited at reset: at least one cell must be left to earn anything
        require_int("n_robots", self.n_robots, 1, n_cells - 1)
        if self.budget is not None and self.budget_pct is not None:
            raise ValueError(
                f"give budget or budget_pct, not both (got budget={self.budget!r}, "
                f"budget_pct={self.budget_pct!r})"
            )
        if self.budget is not None:
            require_int("budget", self.budget, 1)
        elif self.budget_pct is None:
            object.__setattr__(self, "budget_pct", 40.0)
        else:
            _require_positive("budget_pct", self.budget_pct, 100)
        _require_range("lengthscale", self.lengthscale, *LENGTHSCALE_RANGE)
        _require_range("variance", self.variance, *VARIANCE_RANGE)
        _require_positive("nugget", self.nugget, 1)
        if self.reward not in REWARDS:
            raise ValueError(f"reward must be one of {REWARDS}, got {self.reward!r}")
        inputs.obs_mode(self.obs_mode)  # one of the registered inputs (suite.env.inputs)
        require_int("patch_radius", self.patch_radius, 0)
        require_int("start_seed", self.start_seed, 0)
        object.__setattr__(self, "starts", self._checked_starts(self.starts))
        for name in ("height", "width", "n_robots", "budget", "patch_radius", "start_seed"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, int(getattr(self, name)))
        for name in ("budget_pct", "lengthscale", "variance", "nugget"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, float(getattr(self, name)))
        need, have = self.memory_estimate(), machine_memory()
        if have and need > have:
            raise ValueError(
                f"world: one world of {self.height}×{self.width} cells with {self.n_robots} robots "
                f"and {self.budget_moves} moves each needs about {need / 2**30:.1f} GiB for its GP "
                f"state, more than this machine's {have / 2**30:.1f} GiB; use a smaller grid, "
                "fewer robots or a smaller budget"
            )

    def _checked_starts(self, starts: Any) -> Starts:
        if isinstance(starts, str):
            if starts not in START_MODES:
                raise ValueError(
                    f"starts must be one of {START_MODES} or a list of n_robots (row, col) cells, "
                    f"got {starts!r}"
                )
            return starts
        try:
            cells = tuple(tuple(cell) for cell in starts)
        except TypeError:
            raise ValueError(
                f"starts must be one of {START_MODES} or a list of (row, col) cells, got {starts!r}"
            ) from None
        if len(cells) != self.n_robots:
            raise ValueError(
                f"starts must list exactly n_robots={self.n_robots} cells, got {len(cells)}"
            )
        for cell in cells:
            if len(cell) != 2 or not all(_is_int(x) for x in cell):
                raise ValueError(
                    f"starts: each cell must be an integer pair (row, col), got {cell!r}"
                )
            row, col = cell
            if not (0 <= row < self.height and 0 <= col < self.width):
                raise ValueError(
                    f"starts: cell {cell} is off the grid; rows must be in [0, {self.height - 1}] "
                    f"and columns in [0, {self.width - 1}]"
                )
        if len(set(cells)) != len(cells):
            raise ValueError(f"starts: robots must start on distinct cells, got {list(cells)}")
        return tuple((int(row), int(col)) for row, col in cells)

    # ------------------------------------------------------------------------------ derived
    def memory_estimate(self) -> int:
        """Bytes one world's GP state takes: per conditioner (the covariance's, and the
        precision's for ``mi_gain``) two N × C and two C × C float64 arrays, C = the cells an
        episode can visit; the dense prior on small grids; a step's observations."""
        n, cap = self.n_cells, min(self.visits_per_episode, self.n_cells)
        conditioners = 2 if self.reward == "mi_gain" else 1
        total = conditioners * 8 * (2 * n * cap + 2 * cap * cap)
        if n <= 1024:  # suite.gp.prior.DENSE_CELLS: Σ and Λ kept dense
            total += 2 * 8 * n * n
        per_robot = inputs.obs_mode(self.obs_mode).dim(self)
        return int(total + 8 * 4 * self.n_robots * per_robot)

    @property
    def n_cells(self) -> int:
        """N = height × width."""
        return self.height * self.width

    @property
    def budget_moves(self) -> int:
        """The budget in moves per robot, resolved from ``budget`` or ``budget_pct``."""
        if self.budget is not None:
            return self.budget
        assert self.budget_pct is not None
        return max(1, round(self.budget_pct / 100.0 * self.n_cells / self.n_robots))

    @property
    def robot_steps_per_episode(self) -> int:
        """Robot-steps of one team episode (SB3's timesteps): ``n_robots × budget_moves``."""
        return self.n_robots * self.budget_moves

    @property
    def visits_per_episode(self) -> int:
        """Cells a team episode visits at most, the start cells included: the capacity of its GP
        state, ``n_robots × (budget_moves + 1)``."""
        return self.n_robots * (self.budget_moves + 1)

    def replace(self, **changes: Any) -> EnvConfig:
        """A copy with fields changed (``budget`` and ``budget_pct`` replace each other)."""
        if "budget" in changes and changes["budget"] is not None:
            changes.setdefault("budget_pct", None)
        if "budget_pct" in changes and changes["budget_pct"] is not None:
            changes.setdefault("budget", None)
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Field values as plain JSON-able types (explicit starts as lists)."""
        out = dataclasses.asdict(self)
        if not isinstance(self.starts, str):
            out["starts"] = [list(cell) for cell in self.starts]
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> EnvConfig:
        """Inverse of ``to_dict``; unknown keys raise ``ValueError``."""
        fields = {f.name for f in dataclasses.fields(cls)}
        unknown = set(data) - fields
        if unknown:
            raise ValueError(
                f"unknown EnvConfig fields {sorted(unknown)}; allowed: {sorted(fields)}"
            )
        data = dict(data)
        starts = data.get("starts")
        if isinstance(starts, str) and starts.startswith("["):
            data["starts"] = json.loads(starts)
        return cls(**data)
