"""Sequential decoding: robot i's input after the moves chosen for robots 0..i−1 (checked against
the direct log-determinant formula on a state rebuilt from scratch), the rollout decoded the same
way, the learner and the planner on its base."""

import numpy as np
import pytest

from suite.env import EnvConfig, InfoSamplingEnv
from suite.env.env import prior_of
from suite.env.rules import move_targets, team_gain_features
from suite.episodes import evaluate
from suite.gp.reference import mutual_information
from suite.meanfield import MeanFieldConfig, MeanFieldObservation
from suite.methods import METHODS
from suite.methods.masking import N_MOVES, admissible_np
from suite.methods.sequential import (
    decode,
    decode_env,
    gain_columns,
    learner_inputs,
    rollout_step,
    sequential_play,
    sequential_scores,
)
from suite.vecenv import MeanFieldVecEnv

WORLD = EnvConfig(height=5, width=5, n_robots=3, budget=4, obs_mode="chosen_gains")


class RandomAdmissible:
    """A deterministic policy of the learner's input that depends on all of it: the admissible
    move of largest (hashed input · fixed random weights), as SB3's ``predict``."""

    def __init__(self, seed: int, dim: int) -> None:
        self.w = np.random.default_rng(seed).normal(size=(dim, N_MOVES))

    def predict(self, obs, deterministic=True):
        obs = np.asarray(obs, dtype=np.float64)
        values = np.sin(7.0 * obs) @ self.w
        return np.where(admissible_np(obs), values, -np.inf).argmax(axis=1), None


def _direct_gains(config, visited, placed, cells, ok):
    """Each move's gain given the cells ``visited`` and ``placed`` (the earlier robots' cells this
    timestep), by the textbook formula: F(S ∪ {y}) − F(S) with F the mutual information between
    the cells and the rest of the grid, from log-determinants of the prior covariance; 0 off the
    grid and on a cell already in S."""
    sigma = prior_of(config).covariance()
    s = sorted(set(visited) | set(placed))
    base = mutual_information(sigma, s)
    out = np.zeros(N_MOVES)
    for a in range(N_MOVES):
        if ok[a] and cells[a] not in s:
            out[a] = mutual_information(sigma, [*s, int(cells[a])]) - base
    return out


@pytest.mark.parametrize("seed", range(6))
def test_robot_is_input_is_the_one_recomputed_from_scratch_after_the_earlier_chosen_moves(seed):
    rng = np.random.default_rng(seed)
    config = WORLD.replace(
        height=int(rng.integers(4, 7)),
        width=int(rng.integers(4, 7)),
        n_robots=int(rng.integers(2, 5)),
        budget=5,
        lengthscale=float(rng.uniform(0.7, 2.0)),
    )
    e, n = 3, config.n_robots
    venv = MeanFieldVecEnv(config, n_worlds=e, vectorised=True)
    venv.seed(seed)
    obs = np.asarray(venv.reset())
    for _ in range(int(rng.integers(0, 3))):  # a random state mid-episode
        obs = np.asarray(venv.step(rng.integers(0, N_MOVES, e * n))[0])
    policy = RandomAdmissible(seed, obs.shape[1])
    inputs = obs.reshape(e, n, -1)
    moves, seen = decode(venv.batch, inputs, policy)
    cells, ok = move_targets(config, venv.batch.positions)
    columns = gain_columns(config)
    scale = venv.batch._gain_scale
    for w in range(e):
        visited = np.flatnonzero(venv.batch._state.visited[w]).tolist()
        placed: list[int] = []
        for i in range(n):
            assert ok[w, i, moves[w, i]]  # every move admissible
            assert moves[w, i] == policy.predict(seen[w, i : i + 1])[0][0]
            expected = _direct_gains(config, visited, placed, cells[w, i], ok[w, i])
            features = team_gain_features(expected, ok[w, i], scale)
            assert np.allclose(seen[w, i, columns], features, atol=1e-6)
            rest = np.ones(seen.shape[2], bool)
            rest[columns] = False  # every other entry is the timestep's input
            assert np.array_equal(seen[w, i, rest], inputs[w, i, rest])
            placed.append(int(cells[w, i, moves[w, i]]))
    # forced moves are made as given, and the robots after them decide on them
    forced = np.full((e, n), -1)
    forced[:, 0] = np.flatnonzero(ok[0, 0])[0]
    again, seen2 = decode(venv.batch, inputs, policy, forced)
    assert np.all(again[:, 0] == forced[:, 0])
    assert np.array_equal(seen2[:, 0], seen[:, 0])


@pytest.mark.parametrize("seed", range(3))
def test_one_env_decodes_as_the_vectorised_worlds(seed):
    config = WORLD.replace(height=6, width=6, n_robots=4, budget=4)
    env = InfoSamplingEnv(config)
    observations, _ = env.reset(seed=seed + 10)
    venv = MeanFieldVecEnv(config, n_worlds=1, vectorised=True)
    venv.seed(seed + 10)
    obs = np.asarray(venv.reset())
    observe = MeanFieldObservation(MeanFieldConfig())
    policy = RandomAdmissible(seed, obs.shape[1])
    for _ in range(config.budget_moves):
        batch = observe(env, observations)
        assert np.allclose(batch, obs, atol=1e-6)
        moves, seen = decode_env(env, batch, policy)
        ref, ref_seen = decode(venv.batch, obs.reshape(1, config.n_robots, -1), policy)
        assert np.array_equal(moves, ref[0]) and np.allclose(seen, ref_seen[0], atol=1e-6)
        observe.record(moves)
        observations, *_ = env.step(dict(zip(env.possible_agents, moves.tolist())))
        obs = np.asarray(venv.step(moves)[0])


@pytest.mark.parametrize(("trunk", "horizon"), [("rollout", None), ("policy", 2)])
def test_every_moves_score_is_its_completion_decoded_sequentially(trunk, horizon):
    venv = MeanFieldVecEnv(WORLD, n_worlds=2, vectorised=True)
    policy = RandomAdmissible(3, venv.observation_space.shape[0])
    venv.seed(7)
    got = sequential_scores(venv, policy, horizon, trunk)
    e, n, T = 2, WORLD.n_robots, WORLD.budget_moves
    scores = got["scores"].reshape(T, e, n, N_MOVES)
    ok = admissible_np(got["obs"]).reshape(T, e, n, N_MOVES)
    assert np.all(np.isneginf(scores) == ~ok)
    chosen = got["rollout_moves"].reshape(T, e, n)
    base = got["policy_moves"].reshape(T, e, n)
    assert np.all(np.take_along_axis(ok, chosen[..., None], axis=3))  # every move admissible
    best = np.take_along_axis(scores, chosen[..., None], axis=3)[..., 0]
    assert np.allclose(best, scores.max(axis=3))
    kept = np.take_along_axis(scores, base[..., None], axis=3)[..., 0]
    assert np.all((chosen == base) | (best > kept + 1e-9))
    # the trunk played: the rollout's moves, or the policy's own decoded ones
    venv.seed(7)
    played = chosen if trunk == "rollout" else _decoded_trunk(venv, policy)
    checked = 0
    for t, i in [(0, 0), (1, 2), (T - 1, 1)]:
        moves = played[:, 0].copy()
        moves[t, :i] = chosen[t, 0, :i]
        for move in np.flatnonzero(ok[t, 0, i]):
            expected = _team_return(WORLD, 7, policy, moves, t, i, int(move), horizon)
            assert scores[t, 0, i, move] == pytest.approx(expected, abs=1e-8)
            checked += 1
    assert checked >= 10


def _decoded_trunk(venv, policy):
    """(T, E, n) the policy's own decoded moves of every world of ``venv`` (reset here)."""
    e, n = venv.n_worlds, venv.n_robots
    inputs = np.asarray(venv.reset()).reshape(e, n, -1)
    out = []
    while True:
        moves, _ = decode(venv.batch, inputs, policy)
        out.append(moves)
        world_obs, _, done = venv.batch.step(moves)
        if done:
            return np.stack(out)
        inputs = learner_inputs(venv.batch, world_obs, moves, venv.meanfield)


def _team_return(config, seed, policy, trunk, t_star, i_star, move, horizon):
    """``_played_by_hand`` on the vectorised worlds' first world's start (seed ``seed``)."""
    venv = MeanFieldVecEnv(config, n_worlds=1, vectorised=True)
    venv.seed(seed)
    obs = np.asarray(venv.reset())
    worlds, n = venv.batch, config.n_robots
    inputs = obs.reshape(1, n, -1)
    for t in range(config.budget_moves):
        if horizon is not None and t == t_star + horizon:
            break
        if t < t_star:
            moves = trunk[t][None].copy()
        elif t == t_star:
            forced = np.full((1, n), -1)
            forced[0, :i_star] = trunk[t, :i_star]
            forced[0, i_star] = move
            moves, _ = decode(worlds, inputs, policy, forced)
        else:
            moves, _ = decode(worlds, inputs, policy)
        world_obs, _, _ = worlds.step(moves)
        inputs = learner_inputs(worlds, world_obs, moves, venv.meanfield)
    return float(worlds.returns().sum())


def test_the_sequential_rollout_never_earns_less_than_its_base_and_improves_somewhere():
    world = WORLD.replace(height=6, width=6, budget=5)
    venv = MeanFieldVecEnv(world, n_worlds=8, vectorised=True)
    policy = RandomAdmissible(0, venv.observation_space.shape[0])
    venv.seed(3)
    rolled = sequential_scores(venv, policy, trunk="rollout")
    venv.seed(3)
    own = sequential_play(venv, policy)
    assert np.all(rolled["team_returns"] >= own - 1e-9)
    assert np.any(rolled["team_returns"] > own + 1e-6)
    last = rolled["scores"].reshape(world.budget_moves, 8, 3, N_MOVES)[-1, :, -1].max(axis=1)
    assert np.allclose(last, rolled["team_returns"], atol=1e-9)


class GreedyOnGains:
    """Deterministic SSPG as a policy of the learner's input: the admissible move of largest
    gain feature, the lowest index among ties."""

    def __init__(self, config):
        self.columns = gain_columns(config)

    def predict(self, obs, deterministic=True):
        obs = np.asarray(obs)
        values = np.where(admissible_np(obs), obs[:, self.columns], -np.inf)
        return values.argmax(axis=1), None


@pytest.mark.parametrize("seed", range(3))
def test_decoded_with_sspgs_own_moves_the_input_is_team_gains(seed):
    """Decoding the team with SSPG's rule gives SSPG's moves, and the sequential input is then
    the ``team_gains`` input exactly: the two inputs differ only in whose moves come before."""
    config = WORLD.replace(height=7, width=7, n_robots=4, budget=5)
    venv = MeanFieldVecEnv(config, n_worlds=4, vectorised=True)
    team = MeanFieldVecEnv(config.replace(obs_mode="team_gains"), n_worlds=4, vectorised=True)
    venv.seed(seed)
    team.seed(seed)
    obs, ref = np.asarray(venv.reset()), np.asarray(team.reset())
    policy = GreedyOnGains(config)
    rng = np.random.default_rng(seed)
    for _ in range(config.budget_moves):
        moves, seen = decode(venv.batch, obs.reshape(4, config.n_robots, -1), policy)
        assert np.array_equal(seen.reshape(ref.shape), ref)
        cells, ok = move_targets(config, venv.batch.positions)
        gains = team.batch._team_gains()[0]
        assert np.array_equal(moves, np.where(ok, gains, -np.inf).argmax(axis=2))
        step = rng.integers(0, N_MOVES, moves.size)  # then anywhere, to vary the states
        obs, ref = np.asarray(venv.step(step)[0]), np.asarray(team.step(step)[0])


def test_the_planner_never_earns_less_than_its_learned_base():
    """Cost improvement on the trained base, episode by episode (the learners' learning tests,
    ``tests/test_learners.py``, measure what they learn)."""
    config = EnvConfig(height=6, width=6, n_robots=3, budget=5, obs_mode="chosen_gains")
    options = {"rounds": 1, "horizon": 2}
    learner = METHODS["sequential_distilled"].train(
        config, {"episodes": 16}, seed=0, hyperparameters=options
    )
    planner = METHODS["learned_rollout"](
        config, model=learner.model, meanfield=learner.meanfield, info=learner.info
    )
    assert planner.plan_horizon is None
    mine = evaluate(config, learner, 16, 5)
    planned = evaluate(config, planner, 16, 5)
    first = lambda rows: rows.groupby("episode").objective.first()  # noqa: E731
    assert np.all(first(planned) >= first(mine) - 1e-9)
    assert np.any(first(planned) > first(mine) + 1e-6)
    for rows in (mine, planned):  # every move admissible: no robot ever stays in place
        for path in rows.path:
            steps = np.diff(np.array(eval(path)), axis=0)
            assert np.all(np.abs(steps).max(axis=1) == 1)


def test_rollout_step_leaves_the_worlds_as_they_were():
    venv = MeanFieldVecEnv(WORLD, n_worlds=2, vectorised=True)
    venv.seed(1)
    inputs = np.asarray(venv.reset()).reshape(2, WORLD.n_robots, -1)
    policy = RandomAdmissible(1, inputs.shape[2])
    before = (venv.batch.returns(), venv.batch.positions, venv.batch.timestep)
    got = rollout_step(venv.batch, inputs, policy, venv.meanfield, horizon=1)
    after = (venv.batch.returns(), venv.batch.positions, venv.batch.timestep)
    assert all(np.array_equal(a, b) for a, b in zip(before, after))
    assert got["simulated"] == WORLD.n_robots * 2 * N_MOVES * WORLD.n_robots


@pytest.mark.parametrize(
    ("method", "config", "options", "message"),
    [
        ("sequential_distilled", WORLD.replace(obs_mode="team_gains"), {}, "obs_mode in"),
        ("learned_rollout", WORLD, {"plan_horizon": 0}, "plan_horizon"),
        ("sequential_distilled", WORLD.replace(reward="diag"), {}, "vectorised worlds"),
    ],
)
def test_bad_inputs_are_refused_before_any_work(method, config, options, message):
    with pytest.raises(ValueError, match=message):
        METHODS[method].train(config, {"episodes": 1}, seed=0, hyperparameters=options)


def test_the_planner_refuses_to_play_alone():
    learner = METHODS["learned_rollout"].train(
        WORLD, {"episodes": 1}, seed=0, hyperparameters={"rounds": 1, "epochs": 0}
    )
    env = InfoSamplingEnv(WORLD)
    observations, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match="act_worlds"):
        learner.act(env, observations)


def test_the_learners_episodes_played_together_are_its_episodes_played_alone():
    """``evaluate`` plays the sequential learner's episodes 32 at a time (``act_worlds``, on
    vectorised worlds); ``run_episode`` plays each alone through ``act`` (one env's
    lookahead): the same paths and objectives."""
    import json

    from suite.evaluate import run_episode
    from suite.seeding import episode_seeds

    config = WORLD.replace(height=6, width=6, n_robots=3, budget=5, starts="random")
    learner = METHODS["sequential_distilled"].train(
        config, {"episodes": 16}, seed=0, hyperparameters={"rounds": 1, "horizon": 1}
    )
    assert learner.episodes_together(config) > 1
    together = evaluate(config, learner, 12, seed=2)
    env = InfoSamplingEnv(config)
    alone = [run_episode(env, learner, s) for s in episode_seeds(2, 12)]
    for (_, rows), want in zip(together.groupby("episode", sort=True), alone):
        assert [json.loads(p) for p in rows["path"]] == want["paths"]
        assert rows["objective"].iloc[0] == pytest.approx(want["objective"], abs=1e-9)


@pytest.mark.parametrize("g", range(8))
def test_the_image_of_an_input_is_the_input_in_the_image_episode(g):
    """Every symmetry of the square maps a robot's input to the input the same robot has when
    the episode's start cells and every move are mapped alike (the moves forced, so the
    policy does not matter)."""
    from suite.env.batch import VectorisedWorlds
    from suite.methods.sequential import input_image
    from suite.methods.symmetry import map_cell, move_permutation

    config = WORLD.replace(height=7, width=7, n_robots=3, budget=5)
    rng = np.random.default_rng(g)
    starts = rng.choice(config.n_cells, size=(2, config.n_robots), replace=False)
    perm = move_permutation(g)
    mapped = np.array(
        [
            [r * config.width + c for r, c in (map_cell(divmod(int(x), 7), g, 7) for x in row)]
            for row in starts
        ]
    )
    worlds, image = VectorisedWorlds(config, 2), VectorisedWorlds(config, 2)
    obs, obs_image = worlds.reset_to(starts), image.reset_to(mapped)
    previous = None
    meanfield = MeanFieldConfig()
    policy = RandomAdmissible(g, 1)
    for _ in range(3):
        moves = np.stack([rng.permutation(N_MOVES)[: config.n_robots] for _ in range(2)])
        ok = move_targets(config, worlds.positions)[1]
        moves = np.where(np.take_along_axis(ok, moves[..., None], 2)[..., 0], moves, ok.argmax(2))
        a = learner_inputs(worlds, obs, previous, meanfield)
        b = learner_inputs(
            image, obs_image, None if previous is None else perm[previous], meanfield
        )
        _, seen = decode(worlds, a, policy, moves)
        _, seen_image = decode(image, b, policy, perm[moves])
        flat = seen.reshape(-1, seen.shape[2])
        np.testing.assert_allclose(
            input_image(config, flat, g), seen_image.reshape(flat.shape), atol=1e-6
        )
        obs, obs_image = worlds.step(moves)[0], image.step(perm[moves])[0]
        previous = moves
