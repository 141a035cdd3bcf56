"""The symmetries of the grid, the symmetric decoding, the best-known search and POMO-residual."""

import itertools

import numpy as np
import pytest

from suite.env import EnvConfig, InfoSamplingEnv
from suite.env.config import MOVES
from suite.env.env import prior_of
from suite.episodes import evaluate, run_episode
from suite.gp import reference as ref
from suite.methods import learner, make
from suite.methods.pomo import SymmetricStartsVecEnv
from suite.methods.symmetry import (
    N_SYMMETRIES,
    SymmetricDecoding,
    decoded,
    image_starts,
    inverse,
    map_cell,
    move_permutation,
    symmetries_of,
)

SQUARE = EnvConfig(height=7, width=7, n_robots=3, budget=6, starts="random")


def test_the_eight_maps_are_the_symmetries_of_the_square():
    side = 5
    cells = list(itertools.product(range(side), repeat=2))
    seen = set()
    for g in range(N_SYMMETRIES):
        image = [map_cell(c, g, side) for c in cells]
        assert sorted(image) == cells  # a bijection of the grid
        seen.add(tuple(image))
        assert [map_cell(c, inverse(g), side) for c in image] == cells
        perm = move_permutation(g)
        assert sorted(perm) == list(range(len(MOVES)))
        for (r, c), (dr, dc) in itertools.product(cells, MOVES):  # g(p + d) = g(p) + g's move
            if 0 <= r + dr < side and 0 <= c + dc < side:
                moved = map_cell((r + dr, c + dc), g, side)
                there = np.add(map_cell((r, c), g, side), MOVES[perm[MOVES.index((dr, dc))]])
                assert tuple(there) == moved
    assert len(seen) == N_SYMMETRIES  # eight different maps
    assert symmetries_of(SQUARE) == tuple(range(8))
    assert symmetries_of(SQUARE.replace(width=6)) == (0, 2, 4, 5)


@pytest.mark.parametrize("shape", [(6, 6), (5, 7)])
def test_the_prior_and_the_objective_are_invariant(shape):
    """Σ[g(u), g(v)] = Σ[u, v], and F of a visited set equals F of its image (direct
    log-determinants), for every symmetry of the grid."""
    h, w = shape
    cfg = EnvConfig(height=h, width=w, lengthscale=1.3)
    sigma = prior_of(cfg).covariance()
    rng = np.random.default_rng(0)
    for g in symmetries_of(cfg):
        index = np.array(
            [r * w + c for r, c in (map_cell(divmod(k, w), g, h, w) for k in range(h * w))]
        )
        np.testing.assert_allclose(sigma[np.ix_(index, index)], sigma, rtol=0, atol=1e-12)
        for _ in range(5):
            cells = rng.choice(h * w, size=int(rng.integers(2, 12)), replace=False)
            assert ref.mutual_information(sigma, index[cells]) == pytest.approx(
                ref.mutual_information(sigma, cells), rel=1e-10
            )


@pytest.mark.parametrize("name", ["sspg", "rollout", "rw"])
def test_symmetric_decoding_plays_its_best_image_and_never_less_than_the_single(name):
    env = InfoSamplingEnv(SQUARE)
    for seed in range(6):
        single = run_episode(env, make(name, SQUARE), seed)
        method = SymmetricDecoding(make(name, SQUARE))
        best = run_episode(env, method, seed)
        assert len(method.scores) == 8
        assert method.scores[0] == pytest.approx(single["objective"], abs=1e-9)  # image 0
        assert best["objective"] == pytest.approx(max(method.scores), abs=1e-9)
        assert best["objective"] >= single["objective"] - 1e-9
        # the plan played starts where the episode starts, in robot order
        assert [p[0] for p in best["paths"]] == [p[0] for p in single["paths"]]


def test_the_images_differ_and_the_selection_is_real():
    """On some episodes another image's plan earns more than the identity's: the decoding picks
    it (a selection that never changes anything would be no check)."""
    env = InfoSamplingEnv(SQUARE)
    chosen = []
    for seed in range(10):
        method = SymmetricDecoding(make("sspg", SQUARE))
        run_episode(env, method, seed)
        chosen.append(method.chosen)
        assert len(set(np.round(method.scores, 9))) >= 1
    assert any(k != 0 for k in chosen)


def test_symmetric_decoding_refuses_a_grid_that_is_not_square():
    with pytest.raises(ValueError, match="square grid, got 7×6"):
        decoded(make("sspg", SQUARE.replace(width=6)), "symmetric")
    with pytest.raises(ValueError, match="decoding must be one of"):
        decoded(make("sspg", SQUARE), "best")
    assert decoded(make("sspg", SQUARE), "single").name == "sspg"


def test_the_search_is_at_least_the_rollout_on_every_episode():
    for cfg in (SQUARE, SQUARE.replace(width=6)):
        rollout = evaluate(cfg, "rollout", 4, 3).groupby("episode")["objective"].first()
        search = evaluate(cfg, "search", 4, 3).groupby("episode")["objective"].first()
        assert (search >= rollout - 1e-9).all()
        assert len(make("search", cfg)._decoder.images) == len(symmetries_of(cfg))
        both = make("search", cfg, robot_orders=2)
        assert len(both._decoder.images) == 2 * len(symmetries_of(cfg))
    with pytest.raises(ValueError, match="robot_orders must be 1 or 2"):
        make("search", SQUARE, robot_orders=3)


def test_the_pomo_vecenv_starts_each_group_at_the_images_of_one_start():
    cfg = SQUARE.replace(obs_mode="team_gains")
    venv = SymmetricStartsVecEnv(cfg, 16)
    venv.seed(4)
    venv.reset()
    for _ in range(2):  # the first reset, and the reset at the end of an episode
        for group in range(2):
            leader = venv.batch.start_cells(8 * group)
            for g in range(8):
                assert venv.batch.start_cells(8 * group + g) == image_starts(leader, g, False, 7)
        assert venv.batch.start_cells(0) != venv.batch.start_cells(8)
        for _ in range(cfg.budget_moves):
            venv.step(np.zeros(venv.num_envs, dtype=np.int64))
    with pytest.raises(ValueError, match="multiple of 8"):
        SymmetricStartsVecEnv(cfg, 12)
    with pytest.raises(ValueError, match="square grid"):
        SymmetricStartsVecEnv(cfg.replace(width=6), 8)


def test_pomo_advantages_are_centred_on_each_group_of_images():
    """The advantage of robot i's move at timestep t is the team's return from that move on (its
    own and the later robots' rewards of the timestep, then every later timestep's) minus the
    mean of the same over the 8 images of its start: zero-mean within each group, and equal to
    the return recomputed by hand from the rewards."""
    cfg = SQUARE.replace(obs_mode="team_gains")
    cls = learner("pomo_residual")
    seen = {}

    class Spy(cls.algorithm):  # type: ignore[misc, valid-type]
        def train(self):
            seen["adv"] = self.rollout_buffer.advantages.copy()
            seen["rew"] = self.rollout_buffer.rewards.copy()

    original = cls.algorithm
    cls.algorithm = Spy
    try:
        cls.train(cfg, cfg.robot_steps_per_episode * 16, seed=0)
    finally:
        cls.algorithm = original
    t, e, n = cfg.budget_moves, 16, cfg.n_robots
    adv = seen["adv"].reshape(t, 2, 8, n)
    np.testing.assert_allclose(adv.sum(axis=2), 0.0, atol=1e-4)
    rewards = seen["rew"].reshape(t, e, n).astype(np.float64)
    by_hand = np.zeros((t, e, n))
    for step in range(t):
        for i in range(n):
            by_hand[step, :, i] = rewards[step, :, i:].sum(axis=1) + rewards[step + 1 :].sum(
                axis=(0, 2)
            )
    by_hand = by_hand.reshape(t, 2, 8, n)
    np.testing.assert_allclose(adv, by_hand - by_hand.mean(axis=2, keepdims=True), atol=1e-4)
    assert np.abs(adv).max() > 0  # the images' episodes differ: the signal is not zero
