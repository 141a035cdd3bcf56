"""Imitation as a warm start: demonstrations of a planner, and behaviour cloning of a policy.

``demonstrations`` plays whole team episodes in a learner's own ``MeanFieldVecEnv`` with an
expert (``rollout``, or deterministic SSPG: ``rollout`` with ``width=1``) choosing every robot's
move, and keeps what the learner would have seen: each robot's observation with its mean action,
the expert's move, and the robot's discounted return from that step on. ``behaviour_clone`` then
fits an SB3 actor-critic policy to them: the negative log-likelihood of the expert's moves, plus
half the squared error of the value head against the returns, so that the RL that follows starts
from the expert's behaviour with a critic that already values it (a fresh critic would turn the
first advantages into noise and push the policy away from what it cloned).

With ``dagger_rounds`` > 0 the warm start goes on as DAgger (Ross, Gordon and Bagnell, 2011): the
cloned policy plays ``dagger_episodes`` team episodes itself (its most likely move), the expert
labels every robot-step of them with the move it would make there, and the policy is cloned again
on all the data so far. The states a cloned policy reaches are not the expert's, so plain cloning
never sees its own mistakes; DAgger trains on them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch as th

from suite.env.config import require_int
from suite.methods.rollout import Rollout
from suite.seeding import round_seed, unseeded_rng
from suite.vecenv import MeanFieldVecEnv

#: experts: name → options of ``rollout``
EXPERTS = {"rollout": {}, "sspg": {"width": 1}}


@dataclass(frozen=True)
class Imitation:
    """The warm start of an imitation learner (its ``imitation`` hyperparameter, a table).

    :param expert: ``"rollout"`` or ``"sspg"`` (deterministic SSPG through the rollout planner).
    :param episodes: team episodes of demonstrations (rounded up to whole batches of the VecEnv's
        worlds).
    :param epochs: passes of behaviour cloning over them.
    :param batch_size: robot-steps per gradient step.
    :param learning_rate: Adam's step size while cloning.
    :param dagger_rounds: rounds of DAgger after the first cloning (0: behaviour cloning only).
    :param dagger_episodes: team episodes the policy plays, and the expert labels, each round.
    """

    expert: str = "rollout"
    episodes: int = 64
    epochs: int = 50
    batch_size: int = 256
    learning_rate: float = 1e-3
    dagger_rounds: int = 0
    dagger_episodes: int = 32

    def __post_init__(self) -> None:
        if self.expert not in EXPERTS:
            raise ValueError(
                f"imitation: expert must be one of {sorted(EXPERTS)}, got {self.expert!r}"
            )
        require_int("imitation: episodes", self.episodes, 1)
        require_int("imitation: epochs", self.epochs, 0)
        require_int("imitation: batch_size", self.batch_size, 1)
        require_int("imitation: dagger_rounds", self.dagger_rounds, 0)
        require_int("imitation: dagger_episodes", self.dagger_episodes, 1)
        if not (isinstance(self.learning_rate, (int, float)) and self.learning_rate > 0):
            raise ValueError(
                f"imitation: learning_rate must be a number > 0, got {self.learning_rate!r}"
            )

    @classmethod
    def of(cls, value: dict[str, Any] | Imitation) -> Imitation:
        if isinstance(value, Imitation):
            return value
        if not isinstance(value, dict):
            raise ValueError(f"imitation must be a table of options, got {value!r}")
        allowed = set(cls.__dataclass_fields__)
        unknown = set(value) - allowed
        if unknown:
            raise ValueError(
                f"imitation: unknown options {sorted(unknown)}; allowed: {sorted(allowed)}"
            )
        return cls(**value)


def demonstrations(
    venv: MeanFieldVecEnv, expert: str, episodes: int, gamma: float
) -> dict[str, np.ndarray]:
    """Expert team episodes in ``venv`` (reset here, and left after a finished batch of
    episodes): ``obs`` (steps, d), ``actions`` (steps,), ``returns`` (steps,) discounted by
    ``gamma``, robot by robot, and ``team_returns`` (one per world episode)."""
    return _play(venv, expert, episodes, gamma, policy=None)


def relabelled(
    venv: MeanFieldVecEnv, policy: Any, expert: str, episodes: int, gamma: float
) -> dict[str, np.ndarray]:
    """DAgger's data: team episodes that ``policy`` plays (its most likely move), each robot-step
    labelled with the move ``expert`` would make in that state; ``returns`` and
    ``team_returns`` are the policy's own, as in ``demonstrations``."""
    return _play(venv, expert, episodes, gamma, policy=policy)


def _play(
    venv: MeanFieldVecEnv, expert: str, episodes: int, gamma: float, policy: Any | None
) -> dict[str, np.ndarray]:
    """Whole batches of team episodes in ``venv``; the expert labels every robot-step, and the
    moves played are the expert's (``policy`` None) or the policy's."""
    e, n = venv.n_worlds, venv.n_robots
    experts = [Rollout(venv.config, **EXPERTS[expert]) for _ in range(e)]
    budget = venv.config.budget_moves
    obs_all: list[np.ndarray] = []
    act_all: list[np.ndarray] = []
    ret_all: list[np.ndarray] = []
    teams: list[float] = []
    for _ in range(-(-episodes // e)):  # whole batches: every world plays an episode
        obs = np.asarray(venv.reset())
        for m, world in zip(experts, venv.worlds):
            m.reset(world, unseeded_rng())  # type: ignore[arg-type]
        step_obs: list[np.ndarray] = []
        step_act: list[np.ndarray] = []
        step_rew: list[np.ndarray] = []
        for _ in range(budget):
            moves = [m.act(world, {}) for m, world in zip(experts, venv.worlds)]
            labels = np.array(
                [
                    [move[a] for a in world.possible_agents]
                    for move, world in zip(moves, venv.worlds)
                ],
                dtype=np.int64,
            ).reshape(-1)
            if policy is None:
                played = labels
            else:
                with th.no_grad():
                    played, _ = policy.predict(obs, deterministic=True)
                played = np.asarray(played, dtype=np.int64)
            step_obs.append(obs)
            step_act.append(labels)
            next_obs, rewards, _, infos = venv.step(played)
            obs = np.asarray(next_obs)
            step_rew.append(rewards)
        teams += [infos[w * n]["team_episode"]["team_return"] for w in range(e)]
        rewards = np.array(step_rew, dtype=np.float64)  # (T, E·n)
        returns = np.zeros_like(rewards)
        running = np.zeros(e * n)
        for t in range(budget - 1, -1, -1):
            running = rewards[t] + gamma * running
            returns[t] = running
        obs_all.append(np.concatenate(step_obs))
        act_all.append(np.concatenate(step_act))
        ret_all.append(returns.reshape(-1))
    return {
        "obs": np.concatenate(obs_all).astype(np.float32),
        "actions": np.concatenate(act_all),
        "returns": np.concatenate(ret_all).astype(np.float32),
        "team_returns": np.array(teams),
    }


def warm_start(
    policy: Any, venv: MeanFieldVecEnv, options: Imitation, gamma: float, seed: int
) -> dict[str, Any]:
    """The whole warm start: demonstrations, cloning, then ``options.dagger_rounds`` rounds of
    DAgger; returns what it did for ``config.json`` (the cloning statistics are the last
    round's; ``team_return_by_round`` is the policy's own mean team return in each DAgger
    round, before that round's cloning)."""
    start = time.perf_counter()
    demos = demonstrations(venv, options.expert, options.episodes, gamma)
    expert_mean = float(demos["team_returns"].mean())
    seconds = time.perf_counter() - start
    stats = behaviour_clone(policy, demos, options, round_seed(seed, 0))
    by_round = []
    for r in range(options.dagger_rounds):
        t0 = time.perf_counter()
        new = relabelled(venv, policy, options.expert, options.dagger_episodes, gamma)
        seconds += time.perf_counter() - t0
        by_round.append(float(new["team_returns"].mean()))
        demos = {k: np.concatenate([demos[k], new[k]]) for k in demos}
        stats = behaviour_clone(policy, demos, options, round_seed(seed, r + 1))
    return {
        "expert": options.expert,
        "episodes": int(len(demos["team_returns"])),
        "robot_steps": int(len(demos["actions"])),
        "expert_team_return_mean": expert_mean,
        "dagger_rounds": options.dagger_rounds,
        "team_return_by_round": by_round,
        "demonstration_seconds": seconds,
        "cloning_seconds": time.perf_counter() - start - seconds,
        **stats,
    }


def behaviour_clone(
    policy: Any, demos: dict[str, np.ndarray], options: Imitation, seed: int
) -> dict[str, float]:
    """Fit an SB3 ``ActorCriticPolicy`` to ``demos``: Adam on −log π(expert move) + ½ (V − G)²;
    returns the last epoch's mean losses and the share of the expert's moves the policy's most
    likely move matches."""
    rng = np.random.default_rng(seed)
    obs = th.as_tensor(demos["obs"])
    actions = th.as_tensor(demos["actions"])
    returns = th.as_tensor(demos["returns"])
    optimizer = th.optim.Adam(policy.parameters(), lr=options.learning_rate)
    policy.set_training_mode(True)
    nll = value = 0.0
    for _ in range(options.epochs):
        order = rng.permutation(len(actions))
        losses = []
        for start in range(0, len(order), options.batch_size):
            idx = th.as_tensor(order[start : start + options.batch_size])
            values, log_prob, _ = policy.evaluate_actions(obs[idx], actions[idx])
            a, b = -log_prob.mean(), 0.5 * ((values.flatten() - returns[idx]) ** 2).mean()
            optimizer.zero_grad()
            (a + b).backward()
            optimizer.step()
            losses.append((a.item(), b.item()))
        nll, value = (float(x) for x in np.mean(losses, axis=0))
    policy.set_training_mode(False)
    with th.no_grad():
        dist = policy.get_distribution(obs)
        agree = float((dist.distribution.probs.argmax(dim=1) == actions).float().mean())
    return {"bc_nll": nll, "bc_value_loss": value, "bc_agreement": agree}
