"""Distilled rollout: approximate policy iteration from SSPG, each round a rollout of the network.

Bertsekas's multiagent rollout (``suite.methods.rollout``) improves on its base policy by scoring,
for each robot in turn, every move it could make: the team's objective when the episode is
completed by the base policy after that move. Distilling it (Expert Iteration, Anthony et al.
2017; multiagent rollout with approximate policy iteration, Bertsekas 2021, Bhattacharya et al.
2020) fits a network to those scores and makes the network the next round's base policy:

- **Round r** plays ``n_worlds`` episodes from random starts. At every robot-step (robot i at
  timestep t) each of robot i's 8 moves a is scored by the rollout of the current policy π_r (its
  most likely move): robots 0..i−1 make the moves the rollout chose for them this timestep, robot
  i makes a, robots i+1..n−1 make π_r's moves from the timestep's observations (a learner's input
  is made before the timestep's moves), and π_r plays every later timestep; the score is the
  team's objective at the end, exactly, since the objective depends on the visited cells only
  (``policy_scores``; with ``horizon`` H the completion stops after H timesteps). The
  completions are copies of the worlds taken mid-episode (``MeanFieldVecEnv.take``), stepped
  together. With full completions (``horizon`` None) the best completion of one decision is a
  candidate of the next, so the rollout of π_r never earns less than π_r (tested); with short
  ones (the default 2 timesteps) it can. The episodes follow the rollout's moves (``trunk =
  "rollout"``, the states of the improved policy) or π_r's own (``"policy"``, DAgger's).
- The network is then fitted to the **whole distribution** of the scores, not the best move alone:
  the cross-entropy to π_r's own distribution tilted by exp(Q_r / τ) over the admissible moves
  (``anchor``, a mirror-descent step that stays near π_r where the scores differ little; without
  it softmax(Q_r / τ)), ``temperature`` τ in nats, on the states of every round so far (DAgger's
  aggregation: each state keeps the scores of the round that visited it), from the previous
  round's weights. Its most likely move is π_{r+1}.

π_0 is ``GreedyResidualPolicy`` untrained, the policy PPO-residual and POMO-residual start from:
its logits are ``gain_scale`` × the one-step gains after SSPG's earlier moves (``team_gains``),
so its most likely move is deterministic SSPG's and round 0's scores are the rollout planner's.
What a round loses is the fit; ``config.json`` measures it: ``policy_team_return_by_round`` (π_0
first, the last fit's last, each over one batch of fresh training starts),
``scored_team_return_by_round`` (the episodes each round scored: the rollout's with the default
trunk), and each fit's agreement with its targets' most likely move and with the rollout's move,
overall and where the rollout's move is not π_r's (``rollout_agreement_where_changed``).

The budget is in team episodes (``train_episodes``): the episodes the rounds play, split over
them. The completions are extra work, counted beside it (``completion_robot_steps``) and timed
(``scoring_seconds``); at decision time the network acts alone, at SSPG's cost.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
import torch as th
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.logger import Logger

from suite.env import EnvConfig
from suite.env.config import require_int
from suite.looks import Family
from suite.meanfield import MeanFieldConfig
from suite.methods.base import Budget, register
from suite.methods.masking import N_MOVES, admissible_np
from suite.methods.ppo_residual import PPOResidual
from suite.seeding import round_seed
from suite.vecenv import MeanFieldVecEnv


def _greedy(policy: Any, obs: np.ndarray) -> np.ndarray:
    """The policy's most likely admissible move for each observation row."""
    with th.no_grad():
        actions, _ = policy.predict(obs, deterministic=True)
    return np.asarray(actions, dtype=np.int64).reshape(-1)


def _episodes(infos: list[dict[str, Any]], n_robots: int) -> list[dict[str, Any]]:
    """Each world's ``team_episode`` record of a VecEnv's last step of an episode (on the info
    of the world's first robot)."""
    return [info["team_episode"] for info in infos[::n_robots]]


def _batches(episodes: int, rounds: int, n_worlds: int) -> int:
    """Batches of ``n_worlds`` episodes a round plays: its share of ``episodes``, rounded up to
    whole batches (at least one)."""
    per_round = -(-int(episodes) // rounds)
    return -(-per_round // n_worlds)


#: the moves the scored episodes follow: the rollout's (the improved policy's states) or the
#: policy's own (DAgger's states)
TRUNKS = ("rollout", "policy")


def policy_scores(
    venv: MeanFieldVecEnv,
    policy: Any,
    horizon: int | None = None,
    trunk: str = "rollout",
    improve_tol: float = 1e-9,
) -> dict[str, np.ndarray]:
    """One episode of every world of ``venv`` (reset here), each robot-step's 8 moves scored by
    the rollout of ``policy`` (its most likely move), robot by robot as Bertsekas's multiagent
    rollout scores them: robot i's move a is scored by the team's objective at the end of the
    episode when robots 0..i−1 make the moves the rollout chose for them this timestep, robot i
    makes a, robots i+1..n−1 the policy's moves from the timestep's observations, and the policy
    plays every later timestep. The rollout's move is the best-scored one (the policy's unless
    another scores more than ``improve_tol`` above it).

    ``trunk`` says which moves the episode then makes: ``"rollout"`` (the rollout's: the states
    of the improved policy, and the rollout planner's own episode when the policy is
    deterministic SSPG) or ``"policy"`` (the policy's: DAgger's states; the scores still
    condition on the rollout's moves of the robots before). With ``horizon`` H a completion
    stops after H timesteps (the current one included) and a move's score is the team's return
    up to there (the rollout planner's ``horizon``).

    Returns ``obs`` (S, d) the robots' observations, ``scores`` (S, 8) (−inf where the move is
    not admissible), ``policy_moves`` and ``rollout_moves`` (S,), ``team_returns`` (E,) the
    objectives of the episodes played and ``completion_robot_steps`` the robot-steps the
    completions took; S = T × E × n, in (timestep, world, robot) order."""
    if trunk not in TRUNKS:
        raise ValueError(f"trunk must be one of {list(TRUNKS)}, got {trunk!r}")
    e, n = venv.n_worlds, venv.n_robots
    obs = np.asarray(venv.reset())
    copies = np.repeat(np.arange(e), N_MOVES)  # copy w·8 + a: world w, robot i's move a
    worlds = np.arange(e)
    out: dict[str, list[np.ndarray]] = {"obs": [], "scores": [], "policy": [], "rollout": []}
    simulated = 0
    done = False
    while not done:
        ok = admissible_np(obs).reshape(e, n, N_MOVES)
        team = _greedy(policy, obs).reshape(e, n)  # the policy's moves this timestep
        chosen = team.copy()  # the rollout's, robot by robot
        scores = np.empty((e, n, N_MOVES))
        for i in range(n):
            sim = venv.take(copies)
            actions = np.repeat(chosen, N_MOVES, axis=0)  # robots < i: the rollout's moves
            actions[:, i] = np.tile(np.arange(N_MOVES), e)
            for step in range(venv.config.budget_moves):
                sim_obs, _, dones, infos = sim.step(actions.reshape(-1))
                simulated += sim.num_envs
                if dones[0]:  # the copies' episodes are over (and their worlds reset)
                    score = [r["team_return"] for r in _episodes(infos, n)]
                    break
                if horizon is not None and step + 1 == horizon:
                    score = sim.batch.returns().sum(axis=1)
                    break
                actions = _greedy(policy, np.asarray(sim_obs)).reshape(-1, n)
            scores[:, i] = np.where(ok[:, i], np.asarray(score).reshape(e, N_MOVES), -np.inf)
            best = scores[:, i].argmax(axis=1)
            base = scores[worlds, i, team[:, i]]
            chosen[:, i] = np.where(scores[worlds, i, best] > base + improve_tol, best, team[:, i])
        out["obs"].append(obs)
        out["scores"].append(scores.reshape(e * n, N_MOVES))
        out["policy"].append(team.reshape(-1))
        out["rollout"].append(chosen.reshape(-1))
        played = chosen if trunk == "rollout" else team
        stepped, _, dones, infos = venv.step(played.reshape(-1))
        obs = np.asarray(stepped)
        done = bool(dones[0])
    return {
        "obs": np.concatenate(out["obs"]).astype(np.float32),
        "scores": np.concatenate(out["scores"]),
        "policy_moves": np.concatenate(out["policy"]),
        "rollout_moves": np.concatenate(out["rollout"]),
        "team_returns": np.array([r["team_return"] for r in _episodes(infos, n)]),
        "robot_returns": np.array([r["robot_returns"] for r in _episodes(infos, n)]),
        "completion_robot_steps": np.array(simulated),
    }


def soft_targets(
    scores: np.ndarray, temperature: float, log_prior: np.ndarray | None = None
) -> np.ndarray:
    """softmax(scores / temperature) over each row's admissible moves (scores −inf elsewhere,
    probability 0 there); with ``log_prior`` (S, 8), the policy's own log-probabilities,
    softmax(log_prior + scores / temperature): the policy's distribution tilted by the scores
    (a mirror-descent step, which stays near the policy where the scores differ little). The
    row's maximum is subtracted first, so large objectives are safe."""
    z = (scores - scores.max(axis=1, keepdims=True)) / temperature
    if log_prior is not None:
        z = np.where(np.isfinite(z), z + log_prior, -np.inf)
        z = z - z.max(axis=1, keepdims=True)
    p = np.exp(z)  # exp(−inf) = 0
    return p / p.sum(axis=1, keepdims=True)


def log_probabilities(policy: Any, obs: np.ndarray) -> np.ndarray:
    """The policy's log-probabilities (S, 8) of every move (very negative where inadmissible)."""
    with th.no_grad():
        return policy.get_distribution(th.as_tensor(obs)).distribution.logits.numpy()


def fit_scores(
    policy: Any,
    obs: np.ndarray,
    targets: np.ndarray,
    epochs: int,
    batch_size: int,
    learning_rate: float,
    seed: int,
    base: np.ndarray | None = None,
    best: np.ndarray | None = None,
) -> dict[str, float]:
    """Adam on the cross-entropy −Σ_a p(a) log π(a | s) of ``policy`` (an SB3 actor-critic with
    masked logits) to the target distributions ``targets`` (S, 8); returns, after the fit and
    over all the states, the mean cross-entropy, its excess over the targets' own entropy (the
    mean KL divergence) and the share of states whose most likely move is the targets'; with
    ``best`` (S,), the rollout's moves (the scores' best), the share whose most likely move is the
    rollout's (``rollout_agreement``), and with ``base`` (S,), the moves of the policy the scores
    improve on, that share among the states where the rollout's move is another
    (``rollout_agreement_where_changed``: how much of the improvement the fit keeps)."""
    rng = np.random.default_rng(seed)
    x, p = th.as_tensor(obs), th.as_tensor(targets, dtype=th.float32)
    optimizer = th.optim.Adam(policy.parameters(), lr=learning_rate)
    policy.set_training_mode(True)
    for _ in range(epochs):
        order = rng.permutation(len(x))
        for start in range(0, len(order), batch_size):
            idx = th.as_tensor(order[start : start + batch_size])
            logits = policy.get_distribution(x[idx]).distribution.logits  # log-probabilities
            loss = -(p[idx] * logits).sum(dim=1).mean()
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
    policy.set_training_mode(False)
    with th.no_grad():
        dist = policy.get_distribution(x).distribution
        probs = dist.probs
        loss_mean = float(-(p * dist.logits).sum(dim=1).mean())
    entropy = float(-(p * th.log(th.where(p > 0, p, th.ones_like(p)))).sum(dim=1).mean())
    same = probs.argmax(dim=1) == p.argmax(dim=1)
    stats = {
        "fit_cross_entropy": loss_mean,
        "fit_kl": loss_mean - entropy,
        "fit_agreement": float(same.float().mean()),
    }
    if best is not None:
        chosen = th.as_tensor(best)
        follows = probs.argmax(dim=1) == chosen
        stats["rollout_agreement"] = float(follows.float().mean())
        if base is not None:
            changed = chosen != th.as_tensor(base)
            stats["states_changed"] = float(changed.float().mean())
            stats["rollout_agreement_where_changed"] = (
                float(follows[changed].float().mean()) if bool(changed.any()) else float("nan")
            )
    return stats


@register
class DistilledRollout(PPOResidual):
    """Approximate policy iteration over the rollout (see the module): ``rounds`` rounds, each
    playing episodes by the rollout of the current policy, every move of them scored by the
    policy's completions (``horizon`` timesteps of them), and fitting the network to the policy's
    own distribution tilted by the scores; the policy is PPO-residual's
    (``GreedyResidualPolicy`` on ``team_gains``, starting as deterministic SSPG) in an SB3 PPO
    model, which is only its container (saved and loaded as PPO-residual's is; PPO never
    trains it). Trains in team episodes: the budget is split evenly over the rounds, each rounded
    up to whole batches of the ``n_worlds`` worlds."""

    name = "distilled_rollout"
    display = "Distilled rollout"
    style = Family("#00573F", "#7FD1B0", ">")  # green, dark and light
    beyond_paper = True
    summary = (
        "approximate policy iteration from SSPG: each round the rollout of the current network "
        "scores every move, and the network is fitted to its own distribution tilted by the "
        "scores; obs_mode team_gains"
    )
    obs_modes = ("team_gains",)
    trains_in: ClassVar[str] = "episodes"
    n_worlds = 16
    hyperparameters = {
        "policy_kwargs": {"net_arch": [256, 256]},
        "gain_scale": 30.0,
        "rounds": 3,
        "temperature": 0.05,  # nats: the spread of the scores the targets keep
        "epochs": 100,
        "batch_size": 256,
        "learning_rate": 1e-3,
        "aggregate": True,  # fit on every round's states so far (DAgger), not the last alone
        "anchor": True,  # targets: the policy's own distribution tilted by the scores
        "horizon": 2,  # timesteps a completion covers (None: to the episode's end)
        "trunk": "rollout",  # the moves the scored episodes make: the rollout's or the policy's
    }
    own_options: ClassVar[tuple[str, ...]] = (
        "rounds",
        "temperature",
        "epochs",
        "aggregate",
        "anchor",
        "horizon",
        "trunk",
    )
    #: what the cost bench trains it with (``suite.bench.costs``): one round, and two budgets
    #: of one and two batches of its worlds (its defaults' rounds would take many minutes)
    bench_options: ClassVar[dict[str, Any]] = {"rounds": 1}
    bench_budgets: ClassVar[tuple[int, int]] = (16, 32)

    @classmethod
    def episodes_played(cls, episodes: int, hyperparameters: dict[str, Any] | None) -> int:
        """The team episodes a budget of ``episodes`` plays: each round's share rounded up to
        whole batches of the worlds (what the dry run costs)."""
        rounds = cls.resolve_hyperparameters(hyperparameters)["rounds"]
        return rounds * _batches(episodes, rounds, cls.n_worlds) * cls.n_worlds

    @classmethod
    def resolve_hyperparameters(cls, hyperparameters: dict[str, Any] | None) -> dict[str, Any]:
        params = super().resolve_hyperparameters(hyperparameters)
        require_int("rounds", params["rounds"], 1)
        require_int("epochs", params["epochs"], 0)
        require_int("batch_size", params["batch_size"], 1)
        for key in ("temperature", "learning_rate"):
            value = params[key]
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
                raise ValueError(f"{key} must be a number > 0, got {value!r}")
        if params["trunk"] not in TRUNKS:
            raise ValueError(f"trunk must be one of {list(TRUNKS)}, got {params['trunk']!r}")
        if params["horizon"] is not None:
            require_int("horizon", params["horizon"], 1)
        for key in ("aggregate", "anchor"):
            if not isinstance(params[key], bool):
                raise ValueError(f"{key} must be true or false, got {params[key]!r}")
        return params

    @staticmethod
    def _scored(
        venv: MeanFieldVecEnv, policy: Any, horizon: int | None, trunk: str
    ) -> dict[str, np.ndarray]:
        """One scored batch of episodes (``policy_scores``; a hook for a learner that decodes
        its team otherwise)."""
        return policy_scores(venv, policy, horizon, trunk)

    @staticmethod
    def _played(venv: MeanFieldVecEnv, policy: Any) -> np.ndarray:
        """The team returns of one episode of every world by the policy (``_play``; a hook as
        ``_scored``)."""
        return _play(venv, policy)

    @classmethod
    def _fit(
        cls,
        config: EnvConfig,
        budget: Budget,
        seed: int,
        params: dict[str, Any],
        meanfield: MeanFieldConfig,
        n_worlds: int,
        tensorboard_log: str | None,
        callbacks: list[BaseCallback],
        progress_bar: bool,
        checkpoints: tuple[int, ...],
    ) -> tuple[Any, dict[int, Any], dict[str, Any]]:
        params = cls._algorithm_kwargs(config, copy.deepcopy(params))
        own = {k: params.pop(k) for k in cls.own_options}
        venv = MeanFieldVecEnv(config, n_worlds=n_worlds, meanfield=meanfield, vectorised=True)
        venv.seed(seed)
        model = PPO(  # the policy's container: PPO's save and load, never its learn
            cls.policy,
            venv,
            n_steps=config.budget_moves,
            batch_size=config.budget_moves * venv.num_envs,  # its buffer: never filled
            learning_rate=params["learning_rate"],
            policy_kwargs=params["policy_kwargs"],
            seed=seed,
            device="cpu",
            verbose=0,
            tensorboard_log=tensorboard_log,
        )
        if tensorboard_log is None:  # SB3's default logger makes an SB3-<date> folder
            model.set_logger(Logger(folder=None, output_formats=[]))
        policy = model.policy
        per_episode = config.robot_steps_per_episode
        batches = _batches(budget.to_episodes(config), own["rounds"], n_worlds)
        total = own["rounds"] * batches * n_worlds * per_episode
        # SB3's own set-up of a learn call: its logger (TensorBoard), the callbacks (a progress
        # bar reads total_timesteps from the locals)
        total_timesteps, callback = model._setup_learn(
            total, CallbackList(callbacks), True, cls.name, progress_bar
        )
        callback.on_training_start(locals(), globals())
        data: dict[str, list[np.ndarray]] = {"obs": [], "targets": [], "base": [], "best": []}
        policy_by_round, scored_by_round, fits = [], [], []
        kept = {c: copy.deepcopy(policy.state_dict()) for c in checkpoints}  # π_0 until a fit
        played = simulated = 0
        scoring = fitting = 0.0
        stop = False
        for r in range(own["rounds"]):
            t0 = time.perf_counter()
            if not own["aggregate"]:
                data = {"obs": [], "targets": [], "base": [], "best": []}
            returns = []
            for _ in range(batches):
                callback.on_rollout_start()
                got = cls._scored(venv, policy, own["horizon"], own["trunk"])
                prior = log_probabilities(policy, got["obs"]) if own["anchor"] else None
                data["obs"].append(got["obs"])
                data["base"].append(got["policy_moves"])
                data["best"].append(got["rollout_moves"])
                data["targets"].append(soft_targets(got["scores"], own["temperature"], prior))
                returns.append(got["team_returns"])
                simulated += int(got["completion_robot_steps"])
                played += n_worlds
                stop = not _report_steps(model, callback, venv, got)
                callback.on_rollout_end()
                if stop:  # as SB3: a callback that stops training stops it before any update
                    break
            scored_by_round.append(float(np.concatenate(returns).mean()))
            policy_by_round.append(float(cls._played(venv, policy).mean()))
            t1 = time.perf_counter()
            if stop:
                scoring += t1 - t0
                break
            fits.append(
                fit_scores(
                    policy,
                    np.concatenate(data["obs"]),
                    np.concatenate(data["targets"]),
                    own["epochs"],
                    params["batch_size"],
                    params["learning_rate"],
                    round_seed(seed, r),
                    np.concatenate(data["base"]),
                    np.concatenate(data["best"]),
                )
            )
            scoring, fitting = scoring + t1 - t0, fitting + time.perf_counter() - t1
            for c in checkpoints:  # the policy at c: the last one fitted on at most c episodes
                if played <= c:
                    kept[c] = copy.deepcopy(policy.state_dict())
            model.logger.record("distillation/round", r + 1)
            model.logger.record("distillation/fit_agreement", fits[-1]["fit_agreement"])
            model.logger.dump(step=model.num_timesteps)
        if not stop:
            policy_by_round.append(float(cls._played(venv, policy).mean()))  # the last fit's own
        callback.on_training_end()
        extra = {
            "distillation": {
                "rounds": own["rounds"],
                "episodes_per_round": batches * n_worlds,
                "episodes": played,
                # the mean team return of each round's policy (π_0 first, the last fit's last)
                # over one batch of fresh training starts, and of the episodes each round
                # scored (the rollout's moves with trunk "rollout", π's own with "policy") over
                # all its batches
                "policy_team_return_by_round": policy_by_round,
                "scored_team_return_by_round": scored_by_round,
                "trunk": own["trunk"],
                "completion_robot_steps": simulated,
                "scoring_seconds": scoring,
                "fitting_seconds": fitting,
                "fits": fits,
            }
        }
        return model, kept, extra


def _report_steps(
    model: Any, callback: BaseCallback, venv: MeanFieldVecEnv, got: dict[str, np.ndarray]
) -> bool:
    """Hand a scored batch to the callbacks as SB3's collection does: one ``on_step`` per
    timestep of the episodes played, the count advanced by every sub-env's robot-step, the
    last step's infos with each world's ``team_episode`` record; False if one stops training."""
    e, n = venv.n_worlds, venv.n_robots
    go = True
    for t in range(venv.config.budget_moves):
        model.num_timesteps += venv.num_envs
        last = t == venv.config.budget_moves - 1
        infos: list[dict[str, Any]] = [{} for _ in range(venv.num_envs)]
        if last:
            for w in range(e):
                infos[w * n]["team_episode"] = {
                    "team_return": float(got["team_returns"][w]),
                    "robot_returns": got["robot_returns"][w].tolist(),
                }
        callback.update_locals({"infos": infos, "dones": np.full(venv.num_envs, last)})
        go = callback.on_step() and go
    return go


def _play(venv: MeanFieldVecEnv, policy: Any) -> np.ndarray:
    """One episode of every world of ``venv`` by the policy's most likely move; team returns."""
    obs = np.asarray(venv.reset())
    while True:
        stepped, _, dones, infos = venv.step(_greedy(policy, obs))
        obs = np.asarray(stepped)
        if dones[0]:
            return np.array([r["team_return"] for r in _episodes(infos, venv.n_robots)])


__all__: Sequence[str] = ("DistilledRollout", "fit_scores", "policy_scores", "soft_targets")
