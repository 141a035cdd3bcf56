"""MF-LSTM-DQN: the mean-field recurrent deep Q-learner of Said et al. (IEEE SMC 2021), Algorithm 1.

Each robot's Q-function Qⁱ takes its own observation (location, budget left) and the mean action
of the other robots at the previous timestep (Eq. 5–6), is an LSTM over the episode, and outputs
one value per action of the admissible set A(v) (the on-grid moves, marked at the end of the
observation). Robots act ε-greedily among admissible moves; whole team episodes go to a prioritised episode replay;
after every episode a batch of stored episodes updates the network with Adam on the mean-squared TD
error towards r + γ max_{a ∈ A(v')} Q_target(x', a, ā') (Eq. 7); the episode with the highest team return is
kept as the final solution.

Choices the paper leaves open, with their defaults (each an argument):

- one network per robot (default, the paper's Qⁱ) or one shared by all robots (``shared=True``,
  a named variant: it lets a model trained with n robots act for m);
- target ``"max"`` (the paper) or ``"boltzmann"``: Σ_a π(a) Q_target(x', a), π = softmax(Q/τ), the
  mean-field value of Yang et al. (2018);
- mean action of the others (default) or of the whole group (``MeanFieldConfig.include_self``),
  or none (``MeanFieldConfig.zeroed``: the ablation of the mean field);
- prioritised episode replay, proportional to the episode's mean |TD error| (default), or uniform;
- hard target-network updates every ``target_update_interval`` episodes;
- the last move's target is its reward alone: the budget is in the observation and nothing is
  earned after it.

Batched: ``n_worlds`` worlds are stepped together and all their robots go through the network in
one forward pass per timestep; updates run the LSTM over whole episodes at once (every episode has
exactly ``budget`` steps, so a batch of episodes needs no padding).
"""

from __future__ import annotations

import copy
import io
import json
import math
import os
import sys
import time
import zipfile
from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.logger import HumanOutputFormat, KVWriter, Logger
from stable_baselines3.common.utils import configure_logger
from tqdm import tqdm

from suite.env import EnvConfig, WorldBatch, world_batch
from suite.env.config import require_int
from suite.env.rules import observation_dim
from suite.io import atomic_path, json_text
from suite.meanfield import LEARNER_EXTRA, N_ACTIONS, MeanFieldConfig, learner_observations
from suite.methods.base import exploration_rate
from suite.methods.callbacks import TeamReturnLogger
from suite.methods.masking import uniform_admissible
from suite.methods.mf_lstm_dqn.buffer import EpisodeReplay
from suite.methods.mf_lstm_dqn.policies import RobotQNetworks
from suite.seeding import seed_learner, training_episode_seeds


class _EpisodeEnv:
    """What SB3 callbacks read of ``training_env`` when MF-LSTM-DQN calls them once per episode."""

    num_envs = 1


def _has(callback: BaseCallback, kind: type) -> bool:
    if isinstance(callback, kind):
        return True
    return isinstance(callback, CallbackList) and any(_has(c, kind) for c in callback.callbacks)


def _as_callback(callback: BaseCallback | Sequence[BaseCallback] | None) -> BaseCallback:
    """One SB3 callback from None, a callback or a list (as SB3's ``_init_callback`` does)."""
    if callback is None:
        return CallbackList([])
    if isinstance(callback, BaseCallback):
        return callback
    if callable(callback):
        raise ValueError(
            "callback must be a Stable-Baselines3 BaseCallback (or a list of them), got a plain "
            "function; suite.methods.callbacks.EpisodeLog keeps every episode's record"
        )
    return CallbackList(list(callback))


TARGETS = ("max", "boltzmann")


@dataclass(frozen=True)
class Hyperparameters:
    """MF-LSTM-DQN's hyperparameters and their defaults: the one place they are defined (the
    registered method's ``hyperparameters``, the saved model and the docs all read this)."""

    learning_rate: float = 1e-3
    """Adam step size."""
    gamma: float = 0.99
    """Discount factor."""
    hidden_size: int = 64
    """Width of the input layer and of the LSTM."""
    buffer_size: int = 2000
    """Episodes kept in the replay memory."""
    batch_size: int = 16
    """Episodes per gradient step (each gives one sequence per robot)."""
    learning_starts: int = 32
    """Episodes collected before the first update."""
    gradient_steps_per_episode: float = 1.0
    """Gradient steps per collected episode (Algorithm 1: 1)."""
    target_update_interval: int = 50
    """Episodes between hard target-network updates."""
    target: str = "max"
    """``"max"`` (r + γ max Q, the paper) or ``"boltzmann"`` (r + γ Σ softmax(Q/τ) Q)."""
    temperature: float = 0.1
    """τ of the Boltzmann target."""
    exploration_initial_eps: float = 1.0
    """ε at the start."""
    exploration_final_eps: float = 0.05
    """ε at the end of the schedule."""
    exploration_fraction: float = 0.3
    """Fraction of the training episodes over which ε decays linearly."""
    prioritized_replay: bool = True
    """Proportional prioritisation by TD error (else uniform)."""
    prioritized_alpha: float = 0.6
    """Prioritisation exponent α."""
    prioritized_beta0: float = 0.4
    """Initial importance-sampling exponent β (annealed to 1)."""
    shared: bool = False
    """One network shared by every robot (parameter sharing, a variant) instead of one per robot
    (the paper's Qⁱ)."""
    max_grad_norm: float = 10.0
    """Gradient clipping norm."""

    def __post_init__(self) -> None:
        if self.target not in TARGETS:
            raise ValueError(f"target must be one of {TARGETS}, got {self.target!r}")
        for name, low in (
            ("hidden_size", 1),
            ("buffer_size", 1),
            ("batch_size", 1),
            ("learning_starts", 0),
            ("target_update_interval", 1),
        ):
            require_int(name, getattr(self, name), low)
        for name, lo, hi in (
            ("learning_rate", 0.0, math.inf),
            ("gamma", 0.0, 1.0),
            ("temperature", 0.0, math.inf),
            ("gradient_steps_per_episode", 0.0, math.inf),
            ("max_grad_norm", 0.0, math.inf),
        ):
            value = getattr(self, name)
            ok = isinstance(value, (int, float)) and not isinstance(value, bool)
            if not (ok and lo < value <= hi) and not (name == "gamma" and value == 0.0):
                raise ValueError(f"{name} must be a number in ({lo}, {hi}], got {value!r}")
        for name in (
            "exploration_initial_eps",
            "exploration_final_eps",
            "exploration_fraction",
            "prioritized_alpha",
            "prioritized_beta0",
        ):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and 0.0 <= value <= 1.0):
                raise ValueError(f"{name} must be a number in [0, 1], got {value!r}")
        for name in ("prioritized_replay", "shared"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be True or False, got {getattr(self, name)!r}")

    @classmethod
    def of(cls, values: dict[str, Any] | None = None) -> Hyperparameters:
        """The defaults with ``values`` over them; an unknown name is an error listing the
        allowed ones."""
        allowed = [f.name for f in fields(cls)]
        unknown = set(values or {}) - set(allowed)
        if unknown:
            raise ValueError(
                f"hyperparameters {sorted(unknown)} are not options of MF-LSTM-DQN; allowed: "
                f"{sorted(allowed)}"
            )
        return cls(**(values or {}))


class MFLSTMDQN:
    """Mean-field LSTM-DQN (Said et al., "Multi-robot Information Sampling Using Deep Mean Field
    Reinforcement Learning", IEEE SMC 2021).

    :param config: the training world.
    :param hyperparameters: a ``Hyperparameters``; keyword ``overrides`` replace its fields (so
        ``MFLSTMDQN(config, learning_starts=4)`` works as with SB3's algorithms).
    :param n_worlds: worlds stepped together (episodes collected per round).
    :param meanfield: which robots the mean action averages over.
    :param seed: seed of the worlds, exploration, replay and network initialisation.
    :param tensorboard_log: folder for TensorBoard logs (None: no logs).
    :param verbose: 0 silent, 1 progress messages.
    """

    def __init__(
        self,
        config: EnvConfig,
        hyperparameters: Hyperparameters | None = None,
        n_worlds: int = 16,
        meanfield: MeanFieldConfig | None = None,
        seed: int = 0,
        tensorboard_log: str | None = None,
        verbose: int = 0,
        **overrides: Any,
    ) -> None:
        require_int("n_worlds", n_worlds, 1)
        require_int("seed", seed, 0)
        base = asdict(hyperparameters) if hyperparameters is not None else {}
        self.hyperparameters = Hyperparameters.of({**base, **overrides})
        hp = self.hyperparameters
        self.config = config
        self.meanfield = meanfield or MeanFieldConfig()
        #: the hyperparameters as a dict, with the worlds and the seed (what ``save`` writes)
        self.params: dict[str, Any] = {"n_worlds": int(n_worlds), **asdict(hp), "seed": int(seed)}
        self.tensorboard_log = tensorboard_log
        self.verbose = verbose
        self.n_robots = config.n_robots
        self.horizon = config.budget_moves
        self._batch: WorldBatch | None = None
        self._world_seeds: list[int] = []  # of the run's episodes (``_episode_seeds``)
        env_dim = observation_dim(config)
        self.input_dim = env_dim + LEARNER_EXTRA
        self.observation_space = spaces.Box(0.0, 1.0, shape=(self.input_dim,), dtype=np.float32)
        self.action_space = spaces.Discrete(N_ACTIONS)
        self.rng = seed_learner(seed)
        self.q_net = RobotQNetworks(self.input_dim, hp.hidden_size, self.n_robots, hp.shared)
        self.q_target = copy.deepcopy(self.q_net)
        self.q_target.requires_grad_(False)
        self.optimizer = torch.optim.Adam(self.q_net.parameters(), lr=hp.learning_rate)
        self.num_episodes = 0
        self.num_timesteps = 0
        self.best_episode: dict[str, Any] | None = None
        self.episode_log: list[dict[str, Any]] = []
        self.checkpoints: dict[int, dict[str, Any]] = {}
        self._logger: Logger | None = None
        self._schedule_start = 0  # the episode the ε and β schedules count from
        self.exploration_rate = hp.exploration_initial_eps

    # ------------------------------------------------------------------------------ acting
    def predict(
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, np.ndarray] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
        """Actions for a batch of robot observations (B, d), robots of a team in index order.

        ``state`` is the LSTM's (h, c), each (1, B, hidden); rows with ``episode_start`` restart
        from zeros. ``deterministic=False`` acts ε-greedily with the final ε.
        """
        obs = np.asarray(observation, dtype=np.float32).reshape(-1, self.input_dim)
        b = len(obs)
        n = 1 if self.params["shared"] else self.n_robots
        if b % n:
            raise ValueError(f"observation must hold whole teams of {n} robots, got {b} rows")
        x = torch.from_numpy(obs).view(b // n, n, 1, self.input_dim)
        torch_state = None
        if state is not None:
            h, c = (torch.as_tensor(s, dtype=torch.float32).clone() for s in state)
            if episode_start is not None:
                reset = torch.as_tensor(np.asarray(episode_start, dtype=bool))
                h[:, reset] = 0.0
                c[:, reset] = 0.0
            torch_state = (h, c)
        with torch.no_grad():
            q, (h, c) = self.q_net(x, torch_state)
        actions = q.reshape(b, N_ACTIONS).argmax(dim=1).numpy()
        if not deterministic:
            explore = self.rng.random(b) < self.params["exploration_final_eps"]
            actions = np.where(explore, self._random_moves(obs), actions)
        return actions, (h.numpy(), c.numpy())

    def _random_moves(self, obs: np.ndarray) -> np.ndarray:
        """A uniformly random admissible move for each observation (…, d), by its generator."""
        return uniform_admissible(self.rng, obs)

    def at_checkpoint(self, episodes: int) -> MFLSTMDQN:
        """A copy of this model acting with the network kept at ``episodes`` (see ``learn``)."""
        if episodes not in self.checkpoints:
            raise ValueError(
                f"checkpoints: no network kept at episode {episodes}; kept: {sorted(self.checkpoints)}"
            )
        model = copy.copy(self)
        model.q_net = copy.deepcopy(self.q_net)
        model.q_net.load_state_dict(self.checkpoints[episodes])
        return model

    def _epsilon(self, progress: float) -> float:
        return exploration_rate(self.params, progress)

    # ----------------------------------------------------------------------------- learning
    @property
    def logger(self) -> Logger:
        """The SB3 logger of the current ``learn`` (what callbacks record into)."""
        if self._logger is None:
            self._logger = Logger(folder=None, output_formats=[])
        return self._logger

    def get_env(self) -> _EpisodeEnv:
        """SB3's ``get_env``: MF-LSTM-DQN steps its own ``WorldBatch``, not a VecEnv; callbacks
        see a stand-in with ``num_envs = 1``, as they are called once per team episode."""
        return _EpisodeEnv()

    def learn(
        self,
        total_episodes: int,
        callback: BaseCallback | Sequence[BaseCallback] | None = None,
        progress_bar: bool = False,
        tb_log_name: str = "MFLSTMDQN",
        reset_num_timesteps: bool = True,
        checkpoints: Sequence[int] = (),
    ) -> MFLSTMDQN:
        """Train for ``total_episodes`` team episodes (each of ``budget`` steps of every robot).

        As SB3's ``learn``: ``callback`` is an SB3 callback (or a list), called once per collected
        team episode (so its ``n_calls`` counts episodes, and ``training_env`` is a stand-in with
        ``num_envs = 1``: ``StopTrainingOnMaxEpisodes`` counts episodes) with
        ``locals()["infos"]`` holding that episode's ``"team_episode"`` record and
        ``locals()["total_timesteps"]`` the run's robot-steps; returning False stops training.
        SB3's ``ProgressBarCallback`` counts environment steps: use ``progress_bar=True``. The team
        return is logged as ``rollout/team_return_mean`` whatever the callbacks.
        ``reset_num_timesteps=True`` (SB3's default) starts a new run: the counters, the ε and β
        schedules, the kept checkpoints and the best episode start afresh; False continues them,
        the schedules then running over all the episodes learned so far and the new ones together.
        The replay memory carries over either way.

        ``checkpoints``: episode counts N at which to keep a copy of the network, the one that
        collected episode N (``self.checkpoints[N]``, a state dict; see ``at_checkpoint``).

        The loop is SB3's off-policy one: ``_setup_learn``, then per batch of worlds
        ``collect_episodes`` (one ε-greedy episode per world into the replay) and ``train`` (the
        gradient steps owed), then the hard target update.
        """
        require_int("total_episodes", total_episodes, 1)
        for e in checkpoints:
            require_int("checkpoints", e, 1)
        p = self.params
        end, cb, replay = self._setup_learn(
            total_episodes, callback, reset_num_timesteps, tb_log_name
        )
        schedule_start = self._schedule_start
        total_timesteps = int(total_episodes) * self.config.robot_steps_per_episode  # noqa: F841 (SB3's locals)
        cb.on_training_start(locals(), globals())
        bar = tqdm(
            total=int(total_episodes), desc="mf_lstm_dqn", unit="episode", disable=not progress_bar
        )
        updates_owed = 0.0
        last_target = self.num_episodes // p["target_update_interval"]
        start_time, first = time.perf_counter(), self.num_episodes
        stop = False
        while self.num_episodes < end and not stop:
            progress = (self.num_episodes - schedule_start) / (end - schedule_start)
            epsilon = self._epsilon(progress)
            self.exploration_rate = epsilon
            cb.on_rollout_start()
            take, returns, stop = self.collect_episodes(replay, epsilon, end, checkpoints, cb)
            bar.update(take)
            cb.on_rollout_end()
            # the gradient steps owed by the episodes just collected (Algorithm 1: one each)
            steps = 0
            if replay.size >= max(p["learning_starts"], 1):
                updates_owed += p["gradient_steps_per_episode"] * take
                while updates_owed >= 1.0:
                    steps += 1
                    updates_owed -= 1.0
            beta = p["prioritized_beta0"] + (1.0 - p["prioritized_beta0"]) * min(1.0, progress)
            losses = self.train(steps, replay, beta)
            # hard target update every target_update_interval episodes
            if self.num_episodes // p["target_update_interval"] > last_target:
                last_target = self.num_episodes // p["target_update_interval"]
                self.q_target.load_state_dict(self.q_net.state_dict())
            self._log(returns, epsilon, losses, start_time, first)
        bar.close()
        cb.on_training_end()
        return self

    def _setup_learn(
        self,
        total_episodes: int,
        callback: BaseCallback | Sequence[BaseCallback] | None,
        reset_num_timesteps: bool,
        tb_log_name: str,
    ) -> tuple[int, BaseCallback, EpisodeReplay]:
        """SB3's ``_setup_learn``: the counters of a new run (or the old ones, continued), the
        worlds, the replay memory, the logger and the callbacks; returns (the episode count to
        stop at, the callback, the replay)."""
        p = self.params
        if reset_num_timesteps:  # a new run: its own counts, schedules, checkpoints and best
            self.num_episodes = 0
            self.num_timesteps = 0
            self._schedule_start = 0
            self.checkpoints = {}
            self.best_episode = None
        n_worlds = min(p["n_worlds"], int(total_episodes))
        if self._batch is None or self._batch.n_worlds != n_worlds:
            self._batch = world_batch(self.config, n_worlds)
        replay = getattr(self, "_replay", None)
        if replay is None:
            replay = EpisodeReplay(
                p["buffer_size"],
                self.horizon,
                self.n_robots,
                self.input_dim,
                p["prioritized_replay"],
                p["prioritized_alpha"],
            )
            self._replay = replay
        if self.tensorboard_log is None:  # SB3's configure_logger would make a temp folder
            formats: list[KVWriter] = [HumanOutputFormat(sys.stdout)] if self.verbose else []
            self._logger = Logger(folder=None, output_formats=formats)
        else:
            self._logger = configure_logger(
                self.verbose, self.tensorboard_log, tb_log_name, reset_num_timesteps
            )
        cb = _as_callback(callback)
        if not _has(cb, TeamReturnLogger):  # every learner logs rollout/team_return_mean
            cb = CallbackList([TeamReturnLogger(), cb])
        cb.init_callback(self)  # type: ignore[arg-type]  # SB3 reads model.logger, get_env()
        end = self.num_episodes + int(total_episodes)
        self.exploration_rate = self._epsilon(
            (self.num_episodes - self._schedule_start) / (end - self._schedule_start)
        )
        return end, cb, replay

    def collect_episodes(
        self,
        replay: EpisodeReplay,
        epsilon: float,
        end: int,
        checkpoints: Sequence[int],
        callback: BaseCallback,
    ) -> tuple[int, np.ndarray, bool]:
        """SB3's ``collect_rollouts``: one ε-greedy team episode in each world, the first ones
        up to episode ``end`` stored in the replay; each episode counted, logged, checkpointed,
        kept if it is the best so far and handed to the callback. Returns (episodes taken, their
        robots' returns (E, n), whether the callback stopped training)."""
        batch = self._batch
        assert batch is not None
        obs, actions, rewards = self._collect(batch, epsilon)
        take = min(batch.n_worlds, end - self.num_episodes)
        replay.add(obs[:take], actions[:take], rewards[:take])
        returns = rewards[:take].sum(axis=2)  # (E, n)
        stop = False
        for w in range(take):
            self.num_episodes += 1
            self.num_timesteps += self.config.robot_steps_per_episode
            team = float(returns[w].sum())
            info = {
                "episode": self.num_episodes,
                "robot_returns": returns[w].astype(float).tolist(),
                "team_return": team,
                "epsilon": epsilon,
            }
            self.episode_log.append(info)
            if self.num_episodes in checkpoints:
                self.checkpoints[self.num_episodes] = copy.deepcopy(self.q_net.state_dict())
            if self.best_episode is None or team > self.best_episode["team_return"]:
                self.best_episode = {  # the paper's final solution: the best episode so far
                    "episode": self.num_episodes,
                    "team_return": team,
                    "objective": batch.objective(w),
                    "start_cells": [list(c) for c in batch.start_cells(w)],
                    "paths": [[list(c) for c in path] for path in batch.paths(w)],
                    "actions": actions[w].T.tolist(),  # (T, n)
                }
            callback.update_locals({"infos": [{"team_episode": info}], "dones": np.array([True])})
            if not callback.on_step():
                stop = True
        return take, returns, stop

    def train(self, gradient_steps: int, replay: EpisodeReplay, beta: float) -> list[float]:
        """SB3's ``train``: ``gradient_steps`` updates on batches of stored episodes (importance
        exponent ``beta`` of the prioritised replay); returns each step's loss."""
        return [self._train_step(replay, beta) for _ in range(gradient_steps)]

    def _collect(
        self, batch: WorldBatch, epsilon: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One episode in each world: obs (E, n, T+1, d), actions (E, n, T), rewards (E, n, T)."""
        e, n, t_max = batch.n_worlds, self.n_robots, self.horizon
        obs_buf = np.empty((e, n, t_max + 1, self.input_dim), dtype=np.float32)
        act_buf = np.empty((e, n, t_max), dtype=np.int64)
        rew_buf = np.empty((e, n, t_max), dtype=np.float32)
        seeds = self._episode_seeds(self.num_episodes, e)
        zeros = np.zeros((e, n, N_ACTIONS))
        x = learner_observations(self.config, batch.reset(seeds), zeros, batch.positions)
        state = None
        mf = self.meanfield
        for t in range(t_max):
            obs_buf[:, :, t] = x
            with torch.no_grad():
                q, state = self.q_net(torch.from_numpy(x).unsqueeze(2), state)
            actions = q[:, :, 0].argmax(dim=-1).numpy()  # among admissible moves (masked Q)
            explore = self.rng.random((e, n)) < epsilon
            actions = np.where(explore, self._random_moves(x), actions)
            env_obs, rewards, _ = batch.step(actions)
            # the mean action of the timestep just taken enters the next observation (Eq. 6)
            positions = batch.positions
            meanact = mf.of_actions(actions, positions)
            x = learner_observations(self.config, env_obs, meanact, positions)
            act_buf[:, :, t] = actions
            rew_buf[:, :, t] = rewards
        obs_buf[:, :, t_max] = x
        return obs_buf, act_buf, rew_buf

    def _episode_seeds(self, first: int, count: int) -> list[int]:
        """The world seeds of the run's episodes ``first`` to ``first + count`` (episode k starts
        from the cells of its k-th training seed), kept and doubled as the run goes on."""
        if len(self._world_seeds) < first + count:
            self._world_seeds = training_episode_seeds(self.params["seed"], 2 * (first + count))
        return self._world_seeds[first : first + count]

    def _train_step(self, replay: EpisodeReplay, beta: float) -> float:
        p = self.params
        idx, weights = replay.sample(p["batch_size"], self.rng, beta)
        obs = torch.from_numpy(replay.obs[idx])  # (B, n, T+1, d)
        actions = torch.from_numpy(replay.actions[idx])
        rewards = torch.from_numpy(replay.rewards[idx])
        q, _ = self.q_net(obs)
        q_taken = q[:, :, :-1].gather(-1, actions.unsqueeze(-1)).squeeze(-1)  # (B, n, T)
        with torch.no_grad():
            q_next = self.q_target(obs)[0][:, :, 1:]  # (B, n, T, 8)
            if p["target"] == "max":
                value = q_next.max(dim=-1).values
            else:  # mean-field (Boltzmann) value: Σ_a softmax(Q/τ)_a Q_a
                value = (torch.softmax(q_next / p["temperature"], dim=-1) * q_next).sum(dim=-1)
            value[:, :, -1] = 0.0  # nothing is earned after the budget
            target = rewards + p["gamma"] * value
        td = target - q_taken
        w = torch.as_tensor(weights, dtype=torch.float32).view(-1, 1, 1)
        loss = (w * td.pow(2)).mean()
        self.optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.q_net.parameters(), p["max_grad_norm"])
        self.optimizer.step()
        replay.update(idx, td.detach().abs().mean(dim=(1, 2)).numpy())
        return float(loss.detach())

    def _log(
        self, returns: np.ndarray, epsilon: float, losses: list[float], start: float, first: int
    ) -> None:
        logger = self._logger
        if logger is None:
            return
        elapsed = max(time.perf_counter() - start, 1e-9)
        logger.record("rollout/robot_return_min", float(returns.min()))
        logger.record("rollout/robot_return_max", float(returns.max()))
        logger.record("rollout/exploration_rate", epsilon)
        if losses:
            logger.record("train/loss", float(np.mean(losses)))
        logger.record("time/episodes", self.num_episodes)
        logger.record(
            "time/robot_steps_per_s",
            (self.num_episodes - first) * self.config.robot_steps_per_episode / elapsed,
        )
        logger.dump(step=self.num_timesteps)

    # ---------------------------------------------------------------------------- save/load
    def save(self, path: str | os.PathLike) -> Path:
        """Write the model as a zip (``.zip`` appended if missing), the SB3 way."""
        path = Path(path)
        if path.suffix != ".zip":
            path = (
                path.with_suffix(path.suffix + ".zip") if path.suffix else path.with_suffix(".zip")
            )
        path.parent.mkdir(parents=True, exist_ok=True)
        data = {
            "class": type(self).__name__,
            "config": self.config.to_dict(),
            "meanfield": self.meanfield.to_dict(),
            "params": self.params,
            "num_episodes": self.num_episodes,
            "num_timesteps": self.num_timesteps,
            "best_episode": self.best_episode,
        }
        weights = io.BytesIO()
        torch.save(
            {"q_net": self.q_net.state_dict(), "q_target": self.q_target.state_dict()}, weights
        )
        with atomic_path(path) as tmp, zipfile.ZipFile(tmp, "w") as archive:
            archive.writestr("data.json", json_text(data))
            archive.writestr("policy.pth", weights.getvalue())
        return path

    @classmethod
    def load(cls, path: str | os.PathLike, device: str = "cpu") -> MFLSTMDQN:
        """A model saved by ``save``."""
        path = Path(path)
        if not path.is_file() and path.with_suffix(".zip").is_file():
            path = path.with_suffix(".zip")
        if not path.is_file():
            raise ValueError(f"model: no such file {str(path)!r}")
        try:
            with zipfile.ZipFile(path) as archive:
                data = json.loads(archive.read("data.json"))
                weights = torch.load(io.BytesIO(archive.read("policy.pth")), map_location=device)
        except Exception as err:  # not a zip, another library's zip, a damaged file
            raise ValueError(
                f"model: {str(path)!r} is not an MF-LSTM-DQN model ({type(err).__name__}: {err})"
            ) from None
        mf = data["meanfield"]
        model = cls(
            EnvConfig.from_dict(data["config"]),
            meanfield=MeanFieldConfig.from_dict(mf),
            **data["params"],
        )
        model.q_net.load_state_dict(weights["q_net"])
        model.q_target.load_state_dict(weights["q_target"])
        model.num_episodes = data["num_episodes"]
        model.num_timesteps = data["num_timesteps"]
        model.best_episode = data["best_episode"]
        return model


def seconds_per_episode(
    config: EnvConfig,
    warmup_episodes: int,
    timed_episodes: int,
    seed: int = 0,
    hyperparameters: dict[str, Any] | None = None,
) -> float:
    """Wall seconds per MF-LSTM-DQN training episode in ``config``'s world (the paper's Fig. 3):
    ``warmup_episodes`` first fill the replay memory (learning starts halfway through them), so that
    every one of the ``timed_episodes`` collects and trains."""
    require_int("warmup_episodes", warmup_episodes, 1)
    require_int("timed_episodes", timed_episodes, 1)
    values = {**(hyperparameters or {}), "learning_starts": max(1, warmup_episodes // 2)}
    model = MFLSTMDQN(config, Hyperparameters.of(values), seed=seed)
    model.learn(warmup_episodes)
    start = time.perf_counter()
    model.learn(timed_episodes, reset_num_timesteps=False)
    return (time.perf_counter() - start) / timed_episodes
