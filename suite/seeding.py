"""Every random stream of the suite, in one place: what each seed feeds and how it is derived.

A run is reproduced by its seed alone. The streams never share a generator, so a method that
draws more or fewer numbers does not move the start cells of the next episode.

- **Evaluation episodes** (``episode_seeds``): a study's or ``suite.evaluate``'s ``seed`` gives
  one seed per episode, the same for every method, so every method meets the same start cells
  episode by episode; a longer list extends a shorter one.
- **Start cells** (``world_rng``): an episode's seed draws ``starts="random"`` cells;
  ``starts="fixed"`` draws them once from ``start_seed`` (``fixed_start_rng``).
- **A method's choices** (``method_rng``): the episode's seed and ``METHOD_STREAM``, apart from
  the start cells' stream.
- **Training** (``seed_learner``): a learner's ``seed`` seeds torch and its own generator;
  MF-LSTM-DQN's training episode k starts from the cells of ``training_episode_seeds(seed)[k]``
  (so the protocol study's baselines can play the same start sets in the same order); an SB3
  learner's worlds are seeded by SB3's ``VecEnv.seed`` (sub-env k gets ``seed + k``, so world w,
  whose first robot is sub-env ``w · n_robots``, gets ``seed + w · n_robots``).
- **Cloning rounds** (``round_seed``): behaviour cloning's round r (0: the demonstrations,
  r ≥ 1: DAgger round r) shuffles with ``seed`` for r = 0 and ``seed + r`` after.

The bootstrap and coverage simulations of ``suite.stats`` take their own ``seed`` argument
(default 0): they resample results, not worlds.
"""

from __future__ import annotations

import numbers

import numpy as np

#: the stream of a method's own choices, apart from the env's (which draws the start cells)
METHOD_STREAM = 1
#: the stream of a learner's training episodes' world seeds, apart from its own generator
TRAINING_STREAM = 2


def episode_seeds(seed: int, episodes: int) -> list[int]:
    """The episode seeds of an evaluation ``seed``; a longer list extends a shorter one."""
    if not isinstance(seed, numbers.Integral) or isinstance(seed, bool) or seed < 0:
        raise ValueError(f"seed must be an integer ≥ 0, got {seed!r}")
    if not isinstance(episodes, numbers.Integral) or isinstance(episodes, bool) or episodes < 1:
        raise ValueError(f"episodes must be an integer ≥ 1, got {episodes!r}")
    state = np.random.SeedSequence(int(seed)).generate_state(int(episodes), dtype=np.uint32)
    return [int(s) for s in state]


def training_episode_seeds(seed: int, episodes: int) -> list[int]:
    """The world seeds of a training run's first ``episodes`` episodes (episode k, from 0, is
    reset with entry k); a longer list extends a shorter one."""
    state = np.random.SeedSequence([int(seed), TRAINING_STREAM]).generate_state(
        int(episodes), dtype=np.uint32
    )
    return [int(s) for s in state]


def method_rng(episode_seed: int) -> np.random.Generator:
    """The episode's generator handed to the method (independent of the start cells' stream)."""
    return np.random.default_rng(np.random.SeedSequence([episode_seed, METHOD_STREAM]))


def world_rng(seed: int | None) -> np.random.Generator:
    """The start cells' generator of an episode reset with ``seed`` (fresh entropy for None)."""
    return np.random.default_rng(seed)


def fixed_start_rng(start_seed: int) -> np.random.Generator:
    """The generator ``starts="fixed"`` draws its start cells from, once."""
    return np.random.default_rng(start_seed)


def action_space_seed(seed: int, robot: int) -> int:
    """The seed of robot ``robot``'s action space when its env is reset with ``seed``."""
    return seed + robot


def unseeded_rng() -> np.random.Generator:
    """A method's generator before its first episode (``Method.reset`` replaces it)."""
    return np.random.default_rng(0)


def seed_learner(seed: int) -> np.random.Generator:
    """Seed torch with a learner's ``seed``; returns the learner's own generator (exploration,
    replay sampling)."""
    import torch

    torch.manual_seed(seed)
    return np.random.default_rng(seed)


def round_seed(seed: int, round_: int) -> int:
    """The shuffling seed of behaviour cloning's round ``round_`` (0: the demonstrations)."""
    return seed if round_ == 0 else seed + round_
