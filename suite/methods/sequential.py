"""Sequential decoding: each robot decides after the moves already chosen for the robots before it.

A team's timestep is decided robot by robot, in index order, as SSPG's lookahead and Bertsekas's
multiagent rollout decide it and as the routing learners decode (DAN, the Multi-Agent
Transformer): robot i's input is made after the moves chosen for robots 0..i−1 in this timestep
are conditioned into the GP state, so the policy sees what the sequential scores it is fitted to
depend on.

The input is ``chosen_gains`` (``suite.env.inputs``): the ``team_gains`` layout (own cell, budget
left, patches of the timestep's posterior and visited cells, the 8 moves' gains), whose gain block
holds robot i's gains given the visited cells and the cells robots 0..i−1 were moved to by the
moves chosen for them (a cell an earlier robot took earns nothing), squashed as ``team_gains``
squashes them. ``decode`` computes it inside the lookahead of ``VectorisedWorlds._team_gains``,
which hands each robot's gains to the decoder before it places the robot's move; ``decode_env``
does the same on one ``InfoSamplingEnv`` through its ``lookahead``. Outside a decoder (a VecEnv's
step) the gain block is the provisional one, after SSPG's moves of the robots before, which every
decoder here replaces.

Two methods decode this way:

- **Sequential distilled rollout** (``sequential_distilled``): the distilled rollout's policy
  iteration (``suite.methods.distill``), every part sequential. Round r scores each robot's 8
  moves by the rollout of π_r: robots 0..i−1 make the moves the rollout chose for them, robot i
  the scored move, robots i+1..n−1 π_r's moves decoded after them, and π_r decodes every later
  timestep (``rollout_step``); the input fitted is robot i's input after the rollout's moves of
  robots 0..i−1, the one the scores depend on. π_0 (``GreedyResidualPolicy`` untrained) is
  greedy on that input: deterministic SSPG.
- **Rollout on the learned base** (``learned_rollout``): the same training, then the rollout of
  the trained policy as the decision rule (``plan_horizon`` timesteps of completion; None: to
  the episode's end, where the rollout never earns less than its base), so policy iteration
  improves the planner too. It plans every episode of an evaluation chunk together on
  vectorised worlds (``act_worlds``).
"""

from __future__ import annotations

import contextlib
import ctypes
import itertools
import sys
from collections.abc import Iterator, Sequence
from typing import Any, ClassVar

import numpy as np
import torch as th

from suite.env import EnvConfig, InfoSamplingEnv
from suite.env.batch import VectorisedWorlds, can_vectorise
from suite.env.rules import move_targets, observation_dim, team_gain_features
from suite.looks import Family
from suite.meanfield import MeanFieldConfig, learner_observations
from suite.methods.base import WORLDS_TOGETHER, register
from suite.methods.distill import DistilledRollout, _greedy
from suite.methods.masking import N_MOVES
from suite.methods.symmetry import (
    _LINEAR,
    N_SYMMETRIES,
    check_square,
    map_cell,
    move_permutation,
)
from suite.threads import _M_MMAP_THRESHOLD, KEEP_BYTES
from suite.vecenv import MeanFieldVecEnv

#: the learner input that sequential decoding fills (``suite.env.inputs``)
INPUT = "chosen_gains"
#: episodes ``learned_rollout`` plans together in an evaluation
PLAN_EPISODES = 16


class DecodedWorlds(VectorisedWorlds):
    """``VectorisedWorlds`` whose observations leave the gain block to the decoder: the
    provisional lookahead (after SSPG's moves) that a step would compute for it is skipped, its
    features are a placeholder (every on-grid move's gain 0) that ``decode`` replaces for every
    robot. ``decoded_worlds`` turns a batch into one in place; copies (``take``) stay one."""

    def _team_gains(self, choose: Any = None) -> tuple[np.ndarray, np.ndarray]:
        if choose is None:  # a step's observations: the decoder computes the gains
            cells, ok = move_targets(self.config, self._positions)
            return np.zeros(cells.shape), ok
        return super()._team_gains(choose)

    def take(self, worlds: Sequence[int] | np.ndarray) -> DecodedWorlds:
        return decoded_worlds(super().take(worlds))


def decoded_worlds(worlds: VectorisedWorlds) -> DecodedWorlds:
    """``worlds`` as ``DecodedWorlds`` (the same object, its observations from now on without
    the provisional gains)."""
    if not isinstance(worlds, VectorisedWorlds):
        raise ValueError("sequential decoding needs the vectorised worlds (VectorisedWorlds)")
    worlds.__class__ = DecodedWorlds
    return worlds  # type: ignore[return-value]


def most_likely(policy: Any, obs: np.ndarray) -> np.ndarray:
    """The policy's most likely admissible move for each observation row: SB3's
    ``predict(obs, deterministic=True)`` without its per-call set-up (the policy acts in eval
    mode here); a policy without ``get_distribution`` (a test's) through its ``predict``."""
    if not hasattr(policy, "get_distribution"):
        return _greedy(policy, obs)
    with th.no_grad():
        dist = policy.get_distribution(th.as_tensor(np.asarray(obs, dtype=np.float32)))
        return dist.get_actions(deterministic=True).numpy().astype(np.int64).reshape(-1)


def input_image(config: EnvConfig, obs: np.ndarray, g: int) -> np.ndarray:
    """(S, D) the learner inputs ``obs`` (S, D) of ``chosen_gains`` mapped by symmetry ``g`` of
    the square (``suite.methods.symmetry``): the input the same robot has in the image of its
    episode (every cell mapped by g, every move by ``move_permutation(g)``; the prior, and so
    every posterior, gain and visit, maps with them). The own cell is mapped, the budget left
    kept, each patch's offsets mapped by g's linear part, the gains, mean action and admissible
    moves permuted as the moves are."""
    check_square(config, "symmetric images of the inputs")
    obs = np.asarray(obs)
    out = np.empty_like(obs)
    m = config.height - 1
    k = config.patch_radius
    size = 2 * k + 1
    cells = np.rint(obs[:, :2] * m).astype(np.int64)
    mapped = np.array([map_cell((int(r), int(c)), g, config.height) for r, c in cells.tolist()])
    out[:, :2] = (mapped / max(m, 1)).reshape(-1, 2)
    out[:, 2] = obs[:, 2]
    (a, b), (c, d) = _LINEAR[g]
    off = np.arange(size) - k
    dr, dc = np.meshgrid(off, off, indexing="ij")
    target = ((a * dr + b * dc + k) * size + (c * dr + d * dc + k)).reshape(-1)
    for start in (3, 3 + size * size):  # the std patch, then the visited patch
        block = obs[:, start : start + size * size]
        out[:, start + target] = block
    perm = move_permutation(g)
    columns = gain_columns(config)
    for start in (columns.start, obs.shape[1] - 2 * N_MOVES, obs.shape[1] - N_MOVES):
        out[:, start + perm] = obs[:, start : start + N_MOVES]  # gains, mean action, admissible
    return out


def with_images(config: EnvConfig, got: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """A scored batch (``sequential_scores``) with the 8 symmetric images of every scored state
    beside it (identity first): each image's input, its moves' scores and moves permuted alike;
    what the episodes earned is unchanged. A fit on it sees every state from the 8 ways the
    square looks the same, so its corrections do not depend on the grid's orientation."""
    out = dict(got)
    obs, scores = [], []
    policy_moves, rollout_moves = [], []
    for g in range(N_SYMMETRIES):
        perm = move_permutation(g)
        obs.append(input_image(config, got["obs"], g))
        image = np.empty_like(got["scores"])
        image[:, perm] = got["scores"]
        scores.append(image)
        policy_moves.append(perm[got["policy_moves"]])
        rollout_moves.append(perm[got["rollout_moves"]])
    out["obs"] = np.concatenate(obs).astype(np.float32)
    out["scores"] = np.concatenate(scores)
    out["policy_moves"] = np.concatenate(policy_moves)
    out["rollout_moves"] = np.concatenate(rollout_moves)
    return out


def gain_columns(config: EnvConfig) -> slice:
    """Where the 8 gains lie in a learner's observation (before the mean action and the
    admissible moves)."""
    start = observation_dim(config) - N_MOVES
    return slice(start, start + N_MOVES)


def learner_inputs(
    worlds: Any,
    world_obs: np.ndarray,
    previous: np.ndarray | None,
    meanfield: MeanFieldConfig,
) -> np.ndarray:
    """(E, n, D) the learner's observations of E ``VectorisedWorlds``' robots: the worlds'
    observations (E, n, d), the mean action of ``previous`` (the team's moves of the last
    timestep, (E, n); None at an episode's start) and the admissible moves, as
    ``MeanFieldVecEnv`` builds them."""
    positions = worlds.positions
    if previous is None:
        meanact = np.zeros((*positions.shape[:2], N_MOVES), np.float32)
    else:
        meanact = meanfield.of_actions(np.asarray(previous), positions)
    return learner_observations(worlds.config, world_obs, meanact, positions)


def decode(
    worlds: Any, inputs: np.ndarray, policy: Any, forced: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Decode one timestep of every world of a ``VectorisedWorlds`` robot by robot: robot i's
    gain block is recomputed after the moves chosen for robots 0..i−1, then ``policy`` (its most
    likely move, SB3's ``predict``) picks its move, or ``forced[w, i]`` where that is ≥ 0.

    :param inputs: (E, n, D) the robots' learner observations at the timestep's start.
    :param forced: (E, n) moves to make instead of the policy's (−1: the policy decides).
    :returns: the moves (E, n) and the inputs each robot decided on (E, n, D).
    """
    e, n = worlds.n_worlds, worlds.config.n_robots
    seen = np.array(inputs, dtype=np.float32, copy=True)
    columns = gain_columns(worlds.config)
    moves = np.empty((e, n), np.int64)
    scale = worlds._gain_scale

    def choose(i: int, values: np.ndarray, on: np.ndarray) -> np.ndarray:
        seen[:, i, columns] = team_gain_features(values, on, scale)
        pick = None if forced is None else forced[:, i]
        if pick is None or np.any(pick < 0):
            mine = most_likely(policy, seen[:, i])
            pick = mine if pick is None else np.where(pick < 0, mine, pick)
        moves[:, i] = pick
        return moves[:, i]

    worlds._team_gains(choose)
    return moves, seen


def decode_env(
    env: InfoSamplingEnv, inputs: np.ndarray, policy: Any
) -> tuple[np.ndarray, np.ndarray]:
    """``decode`` on one ``InfoSamplingEnv`` (its ``lookahead``, undone after): the team's moves
    (n,) and the inputs (n, D) each robot decided on, from the robots' learner observations
    ``inputs`` (n, D)."""
    seen = np.array(inputs, dtype=np.float32, copy=True)
    columns = gain_columns(env.config)
    moves = np.empty(env.n_robots, np.int64)
    with env.lookahead() as plan:
        for i in range(env.n_robots):
            seen[i, columns] = team_gain_features(plan.gains(i), env.on_grid(i), env._gain_scale)
            moves[i] = most_likely(policy, seen[i : i + 1])[0]
            plan.place(i, int(moves[i]))
    return moves, seen


#: copies of the worlds at least this large are mapped fresh and returned when freed (below)
MAPPED_BYTES = 16 << 20


@contextlib.contextmanager
def mapped_copies() -> Iterator[None]:
    """While the block runs, glibc maps every allocation of at least ``MAPPED_BYTES`` fresh and
    returns it when freed, then keeps freed memory again (``suite.threads.keep_freed_memory``).
    A rollout step copies the worlds once per robot, each copy holding the rows visited so far,
    so each is larger than the last: kept on the heap, the freed copies cannot hold the next one,
    and a 3-robot training grew past 12 GiB in 4 minutes. Changes no value."""
    try:
        mallopt = ctypes.CDLL("libc.so.6").mallopt if sys.platform.startswith("linux") else None
    except (OSError, AttributeError):
        mallopt = None
    if mallopt is not None:
        mallopt(_M_MMAP_THRESHOLD, MAPPED_BYTES)
    try:
        yield
    finally:
        if mallopt is not None:
            mallopt(_M_MMAP_THRESHOLD, KEEP_BYTES)


def free(worlds: Any) -> None:
    """Free a batch of world copies now: a ``VectorisedWorlds`` and its ``WorldView``s refer
    to each other, so without this only the cyclic garbage collector frees the copies, and
    a rollout step's copies (one set per robot, over 100 MiB each on the paper's world) pile up
    between its runs."""
    worlds._views = []


def rollout_step(
    worlds: Any,
    inputs: np.ndarray,
    policy: Any,
    meanfield: MeanFieldConfig,
    horizon: int | None = None,
    improve_tol: float = 1e-9,
) -> dict[str, Any]:
    """One timestep of the multiagent rollout of ``policy``, decoded sequentially, in every world
    of a ``VectorisedWorlds`` (unchanged): for robot i in order, each of its 8 moves a is scored
    by the team's return at the end of the episode (or after ``horizon`` timesteps, this one
    included) when robots 0..i−1 make the moves chosen for them, robot i makes a, robots
    i+1..n−1 the policy's moves decoded after them, and the policy decodes every later timestep;
    robot i's move is the best-scored one, the policy's own (decoded after the chosen moves of
    robots 0..i−1) unless another scores more than ``improve_tol`` above it.

    Returns ``inputs`` (E, n, D) the input of each robot after the chosen moves of the robots
    before it (the one its scores depend on), ``scores`` (E, n, 8) (−inf where a move is not
    admissible), ``base`` (E, n) the policy's move there, ``chosen`` (E, n) the rollout's moves
    and ``simulated`` the robot-steps of the completions."""
    e, n = worlds.n_worlds, worlds.config.n_robots
    ok = np.asarray(inputs[..., -N_MOVES:] > 0.5)  # the admissible moves (the last 8 columns)
    copies = np.repeat(np.arange(e), N_MOVES)  # copy w·8 + a: world w, robot i's move a
    rows = np.arange(e)
    chosen = np.full((e, n), -1, np.int64)
    base = np.empty((e, n), np.int64)
    seen = np.empty(inputs.shape, np.float32)
    scores = np.empty((e, n, N_MOVES))
    simulated = 0
    with mapped_copies():
        for i in range(n):
            sim = decoded_worlds(worlds.take(copies))
            forced = np.full((e * N_MOVES, n), -1, np.int64)
            forced[:, :i] = np.repeat(chosen[:, :i], N_MOVES, axis=0)
            forced[:, i] = np.tile(np.arange(N_MOVES), e)
            moves, decided = decode(sim, inputs[copies], policy, forced)
            seen[:, i] = decided[::N_MOVES, i]  # robot i's input: the same in its 8 copies
            base[:, i] = most_likely(policy, seen[:, i])
            for step in itertools.count():
                world_obs, _, done = sim.step(moves)
                simulated += sim.n_worlds * n
                if done or (horizon is not None and step + 1 == horizon):
                    break
                moves, _ = decode(sim, learner_inputs(sim, world_obs, moves, meanfield), policy)
            score = sim.returns().sum(axis=1).reshape(e, N_MOVES)
            scores[:, i] = np.where(ok[:, i], score, -np.inf)
            best = scores[:, i].argmax(axis=1)
            kept = scores[rows, i, base[:, i]]
            chosen[:, i] = np.where(scores[rows, i, best] > kept + improve_tol, best, base[:, i])
            free(sim)
    return {
        "inputs": seen,
        "scores": scores,
        "base": base,
        "chosen": chosen,
        "simulated": simulated,
    }


def sequential_scores(
    venv: MeanFieldVecEnv, policy: Any, horizon: int | None = None, trunk: str = "rollout"
) -> dict[str, np.ndarray]:
    """``suite.methods.distill.policy_scores`` decoded sequentially: one episode of every world
    of ``venv`` (reset here), every robot-step scored by ``rollout_step``; the episode makes the
    rollout's moves (``trunk="rollout"``) or the policy's own decoded ones (``"policy"``). The
    same outputs, ``obs`` being each robot's input after the chosen moves of the robots before
    it and ``policy_moves`` the policy's move on it."""
    e, n = venv.n_worlds, venv.n_robots
    worlds = decoded_worlds(venv.batch)  # type: ignore[arg-type]  # the learner's VecEnv is vectorised
    inputs = np.asarray(venv.reset()).reshape(e, n, -1)
    out: dict[str, list[np.ndarray]] = {"obs": [], "scores": [], "policy": [], "rollout": []}
    simulated = 0
    while True:
        got = rollout_step(worlds, inputs, policy, venv.meanfield, horizon)
        simulated += got["simulated"]
        out["obs"].append(got["inputs"].reshape(e * n, -1))
        out["scores"].append(got["scores"].reshape(e * n, N_MOVES))
        out["policy"].append(got["base"].reshape(-1))
        out["rollout"].append(got["chosen"].reshape(-1))
        played = got["chosen"] if trunk == "rollout" else decode(worlds, inputs, policy)[0]
        world_obs, _, done = worlds.step(played)
        if done:
            break
        inputs = learner_inputs(worlds, world_obs, played, venv.meanfield)
    returns = worlds.returns()
    return {
        "obs": np.concatenate(out["obs"]).astype(np.float32),
        "scores": np.concatenate(out["scores"]),
        "policy_moves": np.concatenate(out["policy"]),
        "rollout_moves": np.concatenate(out["rollout"]),
        "team_returns": returns.sum(axis=1),
        "robot_returns": returns,
        "completion_robot_steps": np.array(simulated),
    }


def sequential_play(venv: MeanFieldVecEnv, policy: Any) -> np.ndarray:
    """One episode of every world of ``venv`` (reset here) by the policy decoded sequentially;
    the team returns."""
    e, n = venv.n_worlds, venv.n_robots
    worlds = decoded_worlds(venv.batch)  # type: ignore[arg-type]
    inputs = np.asarray(venv.reset()).reshape(e, n, -1)
    while True:
        moves, _ = decode(worlds, inputs, policy)
        world_obs, _, done = worlds.step(moves)
        if done:
            return worlds.returns().sum(axis=1)
        inputs = learner_inputs(worlds, world_obs, moves, venv.meanfield)


@register
class SequentialDistilled(DistilledRollout):
    """The distilled rollout decoded robot by robot (see the module): trained on
    ``chosen_gains`` by sequential rollouts of its own policy, acting by decoding the team
    sequentially with its most likely moves."""

    name = "sequential_distilled"
    display = "Sequential distilled rollout"
    style = Family("#7A0A3E", "#F29CC2", "<")  # crimson, dark and light
    beyond_paper = True
    summary = (
        "the distilled rollout decoded robot by robot: each robot's gains are recomputed after "
        "the moves chosen for the robots before it, in training and in acting; obs_mode "
        "chosen_gains"
    )
    obs_modes = (INPUT,)
    #: the fits are made over fewer epochs than the distilled rollout's, on 8 times the states
    hyperparameters = {**DistilledRollout.hyperparameters, "epochs": 30}
    _played = staticmethod(sequential_play)  # type: ignore[assignment]

    @classmethod
    def _scored(
        cls, venv: MeanFieldVecEnv, policy: Any, horizon: int | None, trunk: str
    ) -> dict[str, np.ndarray]:
        """A batch scored by ``sequential_scores``, with the 8 symmetric images of every state
        (``with_images``) on a square grid: the fit sees each state as the 8 orientations of
        the square show it."""
        got = sequential_scores(venv, policy, horizon, trunk)
        config = venv.config
        return with_images(config, got) if config.height == config.width else got

    @classmethod
    def check_input(cls, config: EnvConfig, flag: str | None = None) -> None:
        super().check_input(config, flag)
        if not can_vectorise(config):
            raise ValueError(
                f"method {cls.name!r} decodes on vectorised worlds: a dense grid with reward "
                f"mi_gain or eq4, got reward={config.reward!r}"
            )

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._previous: np.ndarray | None = None

    def act(self, env: InfoSamplingEnv, observations: dict[str, np.ndarray]) -> dict[str, int]:
        batch = self._observe(env, observations)
        moves, _ = decode_env(env, batch, self.model.policy)
        self._observe.record(moves)
        return {agent: int(a) for agent, a in zip(env.possible_agents, moves)}

    def episodes_together(self, config: EnvConfig) -> int:
        return WORLDS_TOGETHER if can_vectorise(config) else 1

    def act_worlds(self, worlds: Any, rngs: Sequence[np.random.Generator]) -> np.ndarray:
        """The team's moves in every world, decoded sequentially (``act``'s, world by world:
        the policy is deterministic and draws nothing)."""
        if worlds.timestep == 0:
            self._previous = None
        worlds = decoded_worlds(worlds)  # its steps skip the provisional gains from now on
        inputs = learner_inputs(worlds, worlds._observations(), self._previous, self.meanfield)
        moves, _ = decode(worlds, inputs, self.model.policy)
        self._previous = moves
        return moves


@register
class LearnedRollout(SequentialDistilled):
    """The rollout planner on the learned base: trained as ``sequential_distilled`` (the same
    policy for the same seed and options), acting by ``rollout_step`` of the trained policy with
    ``plan_horizon`` timesteps of completion (None: to the episode's end)."""

    name = "learned_rollout"
    display = "Rollout on the learned base"
    style = Family("#0B3C5D", "#8EC9F0", "4")  # navy, dark and light
    beyond_paper = True
    summary = (
        "the rollout planner whose base policy is the sequential distilled rollout's trained "
        "network (completions decoded robot by robot); obs_mode chosen_gains"
    )
    costed_like = ("rollout", 0.5)
    #: judged against the search's plans too (``suite.study.checks.versus_sspg``): the issue's
    #: target for a planner on the learned base is to beat them
    targets_search: ClassVar[bool] = True
    hyperparameters = {**SequentialDistilled.hyperparameters, "plan_horizon": None}
    own_options: ClassVar[tuple[str, ...]] = (*SequentialDistilled.own_options, "plan_horizon")

    @classmethod
    def resolve_hyperparameters(cls, hyperparameters: dict[str, Any] | None) -> dict[str, Any]:
        params = super().resolve_hyperparameters(hyperparameters)
        if params["plan_horizon"] is not None:
            from suite.env.config import require_int

            require_int("plan_horizon", params["plan_horizon"], 1)
        return params

    @property
    def plan_horizon(self) -> int | None:
        """The completions' length in timesteps (None: to the episode's end)."""
        return self.info.get("hyperparameters", {}).get("plan_horizon")

    def act(self, env: InfoSamplingEnv, observations: dict[str, np.ndarray]) -> dict[str, int]:
        raise ValueError(
            f"method {self.name!r} plans on vectorised worlds (act_worlds): evaluate it with "
            "suite.episodes.evaluate on a dense grid with reward mi_gain or eq4, decoded once"
        )

    def episodes_together(self, config: EnvConfig) -> int:
        return PLAN_EPISODES

    def act_worlds(self, worlds: Any, rngs: Sequence[np.random.Generator]) -> np.ndarray:
        if worlds.timestep == 0:
            self._previous = None
        worlds = decoded_worlds(worlds)  # its steps skip the provisional gains from now on
        inputs = learner_inputs(worlds, worlds._observations(), self._previous, self.meanfield)
        got = rollout_step(worlds, inputs, self.model.policy, self.meanfield, self.plan_horizon)
        self._previous = got["chosen"]
        return got["chosen"]


__all__: Sequence[str] = (
    "LearnedRollout",
    "SequentialDistilled",
    "decode",
    "decode_env",
    "rollout_step",
    "sequential_play",
    "sequential_scores",
)
