"""Episode replay: whole team episodes, sampled uniformly or in proportion to their TD error."""

from __future__ import annotations

import numpy as np


class EpisodeReplay:
    """A ring buffer of whole episodes with optional proportional prioritisation.

    Priority p_e = (mean |TD error| of episode e + ε)^α; P(e) = p_e / Σ p; importance weights
    w_e = (N · P(e))^(−β) / max w (Schaul et al., 2016), here over episodes instead of transitions.

    :param capacity: episodes kept.
    :param horizon: T, the steps of every episode.
    :param n_robots: robots per episode.
    :param obs_dim: observation size (mean action included).
    :param prioritized: proportional prioritisation (else uniform).
    :param alpha: prioritisation exponent.
    """

    def __init__(
        self,
        capacity: int,
        horizon: int,
        n_robots: int,
        obs_dim: int,
        prioritized: bool = True,
        alpha: float = 0.6,
        eps: float = 1e-3,
    ) -> None:
        self.capacity = int(capacity)
        self.obs = np.zeros((capacity, n_robots, horizon + 1, obs_dim), dtype=np.float32)
        self.actions = np.zeros((capacity, n_robots, horizon), dtype=np.int64)
        self.rewards = np.zeros((capacity, n_robots, horizon), dtype=np.float32)
        self.priorities = np.zeros(capacity)
        self.prioritized = prioritized
        self.alpha = alpha
        self.eps = eps
        self.size = 0
        self.next = 0

    def add(self, obs: np.ndarray, actions: np.ndarray, rewards: np.ndarray) -> None:
        """Store E episodes: obs (E, n, T+1, d), actions (E, n, T), rewards (E, n, T)."""
        top = self.priorities[: self.size].max() if self.size else 1.0
        for e in range(len(obs)):
            i = self.next
            self.obs[i], self.actions[i], self.rewards[i] = obs[e], actions[e], rewards[e]
            self.priorities[i] = top  # new episodes are replayed at least once soon
            self.next = (i + 1) % self.capacity
            self.size = min(self.size + 1, self.capacity)

    def sample(
        self, batch_size: int, rng: np.random.Generator, beta: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """(indices, importance weights)."""
        if not self.prioritized:
            idx = rng.integers(0, self.size, size=batch_size)
            return idx, np.ones(batch_size)
        p = self.priorities[: self.size] ** self.alpha
        p /= p.sum()
        idx = rng.choice(self.size, size=batch_size, p=p)
        w = (self.size * p[idx]) ** (-beta)
        return idx, w / w.max()

    def update(self, idx: np.ndarray, td_error: np.ndarray) -> None:
        """Set the priorities of sampled episodes from their mean |TD error|."""
        if self.prioritized:
            self.priorities[idx] = np.abs(td_error) + self.eps
