"""The symmetries of a square world, and decoding an episode from each symmetric image of its start.

On a square grid the prior is invariant under the 8 symmetries of the square (the dihedral group
D4: rotations by 0, 90, 180 and 270 degrees and four reflections): the squared-exponential kernel
is separable with one lengthscale for rows and columns, so Σ[g(u), g(v)] = Σ[u, v]. The king moves
map to king moves, on-grid to on-grid, so a plan mapped by g is a plan of the mapped start, with
the same objective F (F of a visited set depends on the prior only, never on sampled values).
Robots are interchangeable too: relabelling them (reversing their order) changes who decides
first in a timestep, not what a plan earns.

``SymmetricDecoding`` uses this at decision time, as POMO (Kwon et al., NeurIPS 2020) does: it
plays the episode from each image of the start cells with the method it wraps, scores each plan
exactly (``InfoSamplingEnv.objective``), keeps the best, and plays it mapped back to the real
start. A method that is not equivariant (a network, or a tie-break by action index) decodes
different plans from different images, so the best of them is worth more than one; for SSPG and the
rollout planner only their ties differ. Image 0 is the identity, played with the episode's own
generator, so the best of the images never earns less than the single decode of the same episode.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from suite.env import EnvConfig, InfoSamplingEnv
from suite.env.config import MOVES

#: the linear part of each symmetry on a (row, col) offset, identity first
_LINEAR = (
    ((1, 0), (0, 1)),  # identity
    ((0, 1), (-1, 0)),  # rotation by 90°: (r, c) → (c, m − r)
    ((-1, 0), (0, -1)),  # rotation by 180°
    ((0, -1), (1, 0)),  # rotation by 270°: (r, c) → (m − c, r)
    ((-1, 0), (0, 1)),  # reflection of the rows: (r, c) → (m − r, c)
    ((1, 0), (0, -1)),  # reflection of the columns: (r, c) → (r, m − c)
    ((0, 1), (1, 0)),  # transpose: (r, c) → (c, r)
    ((0, -1), (-1, 0)),  # anti-transpose: (r, c) → (m − c, m − r)
)
#: the symmetries of the square
N_SYMMETRIES = len(_LINEAR)
#: the decodings an evaluation may use: one episode as played, or the best of the 8 images
DECODINGS = ("single", "symmetric")
#: how a label names a decoding other than the single one
DECODING_LABEL = {"symmetric": "best of 8 symmetric starts"}


def check_square(config: EnvConfig, what: str) -> None:
    """ValueError unless ``config``'s grid is square (the only grids with all 8 symmetries)."""
    if config.height != config.width:
        raise ValueError(
            f"{what}: the 8 symmetries of the square need a square grid, got "
            f"{config.height}×{config.width}"
        )


def map_cell(
    cell: tuple[int, int], g: int, height: int, width: int | None = None
) -> tuple[int, int]:
    """Symmetry ``g`` (0–7) of an (row, col) cell of a ``height`` × ``width`` grid (square if
    ``width`` is None; on another grid only the symmetries of ``symmetries_of``)."""
    (a, b), (c, d) = _LINEAR[g]
    mr, mc = height - 1, (height if width is None else width) - 1
    r, col = cell[0] - mr / 2, cell[1] - mc / 2  # about the grid's centre
    return int(round(a * r + b * col + mr / 2)), int(round(c * r + d * col + mc / 2))


def move_permutation(g: int) -> np.ndarray:
    """(8,) the action index each action becomes under symmetry ``g`` (N → E under 90°...)."""
    (a, b), (c, d) = _LINEAR[g]
    index = {tuple(m): k for k, m in enumerate(MOVES)}
    return np.array([index[(a * dr + b * dc, c * dr + d * dc)] for dr, dc in MOVES])


def inverse(g: int) -> int:
    """The symmetry that undoes ``g``."""
    (a, b), (c, d) = _LINEAR[g]
    return _LINEAR.index(((a, c), (b, d)))  # orthogonal: the inverse is the transpose


def symmetries_of(config: EnvConfig) -> tuple[int, ...]:
    """The symmetries that map ``config``'s grid onto itself: all 8 on a square grid, the 4 that
    keep rows as rows (identity, rotation by 180°, the two reflections) on another."""
    if config.height == config.width:
        return tuple(range(N_SYMMETRIES))
    return tuple(g for g, ((_, b), (c, _)) in enumerate(_LINEAR) if b == 0 and c == 0)


def images(symmetries: tuple[int, ...], n_orders: int = 1) -> list[tuple[int, bool]]:
    """The images a decoding plays: (symmetry, robots in reversed order), the identity first;
    ``n_orders`` 2 adds every symmetry with the robots' order reversed."""
    return [(g, rev) for rev in (False, True)[:n_orders] for g in symmetries]


def robot_order(n: int, reverse: bool) -> list[int]:
    """Which robot of the episode each robot of an image is: robot j of the image is robot
    ``robot_order(n, reverse)[j]``."""
    return list(range(n))[:: -1 if reverse else 1]


def image_starts(
    starts: list[tuple[int, int]], g: int, reverse: bool, height: int, width: int | None = None
) -> list[tuple[int, int]]:
    """The start cells of an image: robot j of the image starts where robot ``order[j]`` of the
    episode starts, mapped by ``g`` (order: reversed or not)."""
    return [map_cell(starts[k], g, height, width) for k in robot_order(len(starts), reverse)]


class SymmetricDecoding:
    """A method that plays each episode as the best of its images' plans (see the module).

    It acts as the method it wraps does (the same ``name``), so its rows are that method's, with
    ``decoding`` saying how they were decoded. ``scores`` holds the last episode's objective of
    every image, in ``images`` order; ``chosen`` the index of the one played.

    :param inner: the method that decodes each image (a heuristic, a planner or a trained
        learner).
    :param n_orders: 1 (the symmetries) or 2 (each with the robots' order reversed too).
    :param square: require a square grid, all 8 symmetries (else those of ``symmetries_of``).
    :param tol: an image replaces an earlier one only if it earns more than this (nats).
    """

    def __init__(
        self, inner: Any, n_orders: int = 1, square: bool = True, tol: float = 1e-9
    ) -> None:
        if square:
            check_square(inner.config, f"method {inner.name!r} decoded from symmetric starts")
        if n_orders not in (1, 2):
            raise ValueError(f"n_orders must be 1 or 2, got {n_orders!r}")
        self.inner = inner
        self.config = inner.config
        self.name = inner.name
        self.images = images(symmetries_of(inner.config), n_orders)
        self.tol = float(tol)
        self.scores: list[float] = []
        self.chosen = 0
        self._plan: list[list[int]] = []
        self._t = 0

    def _decode(self, env: InfoSamplingEnv, g: int, reverse: bool, rng: np.random.Generator):
        """(objective, moves per timestep in the image's robot order) of one image."""
        cells = image_starts(env.start_cells, g, reverse, env.height, env.width)
        image = InfoSamplingEnv(env.config.replace(starts=tuple(cells)))
        observations, _ = image.reset()
        self.inner.reset(image, rng)
        moves = []
        while image.agents:
            actions = self.inner.act(image, observations)
            moves.append([int(actions[a]) for a in image.possible_agents])
            observations, _, _, _, _ = image.step(actions)
        return image.objective(), moves

    def reset(self, env: InfoSamplingEnv, rng: np.random.Generator) -> None:
        """Decode every image of ``env``'s start cells and keep the best plan."""
        children = rng.spawn(len(self.images) - 1)  # before rng is used: image 0 gets rng itself
        n = env.n_robots
        best: tuple[float, int, list[list[int]]] | None = None
        self.scores = []
        for k, (g, reverse) in enumerate(self.images):
            score, moves = self._decode(env, g, reverse, rng if k == 0 else children[k - 1])
            self.scores.append(float(score))
            if best is None or score > best[0] + self.tol:
                best = (score, k, moves)
        assert best is not None
        _, self.chosen, moves = best
        g, reverse = self.images[self.chosen]
        back = move_permutation(inverse(g))
        order = robot_order(n, reverse)
        self._plan = []
        for step in moves:
            team = [0] * n
            for j, a in enumerate(step):
                team[order[j]] = int(back[a])
            self._plan.append(team)
        self._t = 0

    def act(self, env: InfoSamplingEnv, observations: dict[str, np.ndarray]) -> dict[str, int]:
        if self._t >= len(self._plan):
            raise ValueError("act: the decoded plan is spent; call reset() for a new episode")
        team = self._plan[self._t]
        self._t += 1
        return {agent: team[i] for i, agent in enumerate(env.possible_agents)}


def decoded(method: Any, decoding: str) -> Any:
    """``method`` as a decoding plays it: itself (``"single"``) or ``SymmetricDecoding``."""
    if decoding not in DECODINGS:
        raise ValueError(f"decoding must be one of {list(DECODINGS)}, got {decoding!r}")
    return method if decoding == "single" else SymmetricDecoding(method)
